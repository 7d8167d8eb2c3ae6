"""Examples of the Drake systems in a diagram of your own (``python -m grop_drake.examples.X``
from an installed wheel, or ``python examples/X.py`` in the repository)."""
