"""Step responses of the wheel and frame controllers (run.py), the open/closed and frame sections."""
