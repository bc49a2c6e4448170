"""The dead-reckoning square (run.py), its section."""
