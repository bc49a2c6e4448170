"""UMBmark odometry calibration: the pure algebra (analysis.py), the runs (run.py), the section."""
