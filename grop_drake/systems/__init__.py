"""Drake systems of GROP, to build into your own diagrams.

* :class:`FeasibilityPredictor`: ``color_image`` + ``target`` -> ``feasibility_map`` (Psi, Eq. 3);
* :class:`GropPlanner`: ``feasibility_map_i`` (one per target) + ``robot_pose`` -> ``plan``
  (the :class:`~grop_drake.planning.plans.GropResult`) and ``base_goals`` (Algorithm 1);
* :func:`MakeGropPlanningDiagram`: top-down cameras -> a FeasibilityPredictor per target ->
  GropPlanner, as one Diagram (:class:`GropPlanningDiagram`);

The station and the closed-loop plan executor are :mod:`grop_drake.station`.
"""

from grop_drake.systems.diagrams import GropPlanningDiagram, MakeGropPlanningDiagram
from grop_drake.systems.feasibility_predictor import FeasibilityPredictor
from grop_drake.systems.grop_planner import GropPlanner

__all__ = ["FeasibilityPredictor", "GropPlanner", "GropPlanningDiagram",
           "MakeGropPlanningDiagram"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["diagrams", "feasibility_predictor", "grop_planner"]
