"""grop_drake: GROP (Grounded RObot task and motion Planning) on Drake."""

__version__ = "0.1.0"
