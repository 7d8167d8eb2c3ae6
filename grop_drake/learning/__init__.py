"""grop_drake.learning."""
