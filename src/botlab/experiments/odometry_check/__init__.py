"""Odometry against the ground truth: straights and rotations (run.py), its section."""
