"""The report's experiments, each a pure procedure over a ``Robot``
(botlab.robot.protocol), one folder each: ``<name>/run.py`` runs it,
``<name>/section.py`` turns its results into the report's section (tables,
figures as data, metrics); nothing here plots or writes files.

    calibrate/       polarity check, duty sweep, line fit
    step/            open loop against the wheel PID, the frame controllers
    odometry_check/  straights and rotations against the ground truth
    gyro/            gyrodometry scenarios (slip, lift, IMU faults)
    square/          the dead-reckoning square
    compare/         open loop against feedback on mat and sand, both robots
    maze/            the maze world (world.py), its runs and section
    umbmark/         UMBmark: the algebra (analysis.py), the runs, the section
    maneuvers.py     drive a distance, turn an angle (shared)
    registry.py      every experiment of the lab, once, in the report's order
    lab.py           the lab: the registry run on one robot into one report
"""
