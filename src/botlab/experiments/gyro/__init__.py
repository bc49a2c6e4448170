"""Gyrodometry scenarios: slip, lift and IMU faults, three heading estimators (run.py), its section."""
