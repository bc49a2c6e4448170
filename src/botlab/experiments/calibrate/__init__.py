"""Wheel-speed calibration: polarity check, duty sweep and line fit (run.py), its section."""
