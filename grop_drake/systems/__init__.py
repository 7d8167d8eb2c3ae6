"""grop_drake.systems."""
