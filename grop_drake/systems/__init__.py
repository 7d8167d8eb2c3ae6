"""Drake systems of GROP, to build into your own diagrams.

* :class:`FeasibilityPredictor`: ``color_image`` + ``target`` -> ``feasibility_map`` (Psi, Eq. 3);
* :class:`GropPlanner`: ``feasibility_map_i`` (one per target) + ``robot_pose`` -> ``plan``
  (the :class:`~grop_drake.planning.plans.GropResult`) and ``base_goals`` (Algorithm 1);
* :func:`MakeGropPlanningDiagram`: top-down cameras -> a FeasibilityPredictor per target ->
  GropPlanner, as one Diagram (:class:`GropPlanningDiagram`);
* :class:`PlanExecutor`: plays an :class:`ExecutionSchedule` (:func:`MakeExecutionSchedule` of
  an executed plan) on the station's ``base_pose_command`` / ``arm_position_command`` /
  ``grasp_command``; :func:`MakeExecutionDiagram` + :func:`simulate_schedule` run it and judge
  each release under physics.
"""

from grop_drake.systems.diagrams import GropPlanningDiagram, MakeGropPlanningDiagram
from grop_drake.systems.feasibility_predictor import FeasibilityPredictor
from grop_drake.systems.grop_planner import GropPlanner
from grop_drake.systems.plan_executor import (
    ExecutionSchedule,
    MakeExecutionSchedule,
    PlanExecutor,
)
from grop_drake.systems.simulation import MakeExecutionDiagram, simulate_schedule

__all__ = ["ExecutionSchedule", "FeasibilityPredictor", "GropPlanner", "GropPlanningDiagram",
           "MakeExecutionDiagram", "MakeExecutionSchedule", "MakeGropPlanningDiagram",
           "PlanExecutor", "simulate_schedule"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["diagrams", "feasibility_predictor", "grop_planner", "plan_executor", "simulation"]
