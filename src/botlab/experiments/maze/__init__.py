"""The maze: the world format and planner (world.py), the runs (run.py), the section."""
