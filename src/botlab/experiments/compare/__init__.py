"""Open loop against feedback, on mat and sand, on every shipped robot (run.py), its section."""
