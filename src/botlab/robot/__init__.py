"""botlab.robot: what a robot is to the experiments.

- ``protocol``: the ``Robot`` interface every experiment drives (commands in,
  ``Telemetry`` out) and its optional fault-injection capability;
- ``profile``: a robot's profile (``botlab/robots/*.toml``);
- ``config``: the one place where a profile and a calibration become the
  ``FirmwareConfig`` the robot's firmware runs with.

The simulator implements the protocol (``botlab.sim.SimRobot``)."""
