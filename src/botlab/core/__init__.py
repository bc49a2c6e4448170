"""botlab.core: thin Python wrappers of the C core modules (``core/`` in C, run
through the private extension ``botlab._core``): the low-pass filter and PID
(``control``), the drive controller (``drive``), the firmware tick
(``firmware``), the gyro bias and gyrodometry (``gyro``), odometry
(``odometry``), the path follower (``path_follower``) and the wheel
calibration lines (``wheel_calibration``).  No experiment lives here."""
