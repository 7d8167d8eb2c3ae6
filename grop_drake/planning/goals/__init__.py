"""Goal rules that need more than a heatmap lookup: the no-learning standoff rule and the
continuous refinement of an argmax goal off the label grid (the rules' configurations are
:class:`~grop_drake.planning.config.StandoffGoals` and
:class:`~grop_drake.planning.config.HeatmapGoals`).

* :mod:`~.standoff`: stand a fixed distance clear of the nearest table edge in front of the
  target, nudged along the edge to a collision-free pose;
* :mod:`~.refine`: the best point of a fine lattice around the argmax cell.
"""

__all__ = ["refine", "standoff"]
