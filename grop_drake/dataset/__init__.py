"""grop_drake.dataset."""
