"""grop_drake.planning."""
