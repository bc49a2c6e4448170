"""The lab's tuning section: the report's wheel gains against tuned and robust ones (botlab.tune)."""
