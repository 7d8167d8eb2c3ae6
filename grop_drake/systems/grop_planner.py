"""GROP as a Drake LeafSystem: heatmaps h^y and the robot pose in, the ranked plans out.

Ports:

* inputs ``feasibility_map_0 .. feasibility_map_{n-1}`` (abstract
  :class:`~grop_drake.feasibility.heatmap.Heatmap`, one per target in ``target_names`` order, e.g.
  from :class:`~grop_drake.systems.feasibility_predictor.FeasibilityPredictor`) and
  ``robot_pose`` (3-vector x^init = [x, y, theta]; when unconnected the geometry's start
  pose is used);
* outputs ``plan`` (abstract :class:`~grop_drake.planning.plans.GropResult`) and
  ``base_goals`` (3n-vector: the goal of target i's unload in p* at ``[3i:3i+3]``, NaN when p*
  has no goal for it).

Both outputs are cached by Drake on their inputs; ``base_goals`` evaluates ``plan``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FixedEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.plans import GropResult
from grop_drake.planning.targets import target_key
from grop_drake.task_planning import TaskDescription

__all__ = ["GropPlanner"]


class GropPlanner(LeafSystem):
    """Runs Algorithm 1 (:meth:`Grop.plan`) on the heatmaps arriving at its input ports.

    Args:
        geometry: The location binding of the environment.
        task: The task description T.
        config: The planner configuration (default: GROP as in the paper; any method's
            ``METHODS[name].planner`` works).
        cost_model: Cst (default: the geometry's scenario velocity, planned unloads).
        seed: The planner's seed.
        target_names: Order of the ``feasibility_map_i`` ports (default ``task.targets``).
    """

    def __init__(self, geometry: LocationGeometry, task: TaskDescription,
                 config: PlannerConfig | None = None, cost_model: CostModel | None = None,
                 seed: int = 0, target_names: Sequence[str] | None = None):
        super().__init__()
        cost_model = cost_model if cost_model is not None else \
            CostModel.from_scenario(geometry.scenario)
        # No evaluator of its own: every evaluation plans with the ports' heatmaps.
        self._grop = Grop(None, cost_model, config, seed)
        self._geometry = geometry
        self._task = task
        self.target_names = tuple(task.targets if target_names is None else target_names)
        if not self.target_names:
            raise ValueError("GropPlanner needs at least one target")
        image_geometry = geometry.image_geometry
        self._map_ports = []
        for i, name in enumerate(self.target_names):
            model = Heatmap.uniform(0.0, image_geometry, geometry.target_position(name))
            self._map_ports.append(self.DeclareAbstractInputPort(
                f"feasibility_map_{i}", AbstractValue.Make(model)))
        self._pose_port = self.DeclareVectorInputPort("robot_pose", 3)
        self._plan_port = self.DeclareAbstractOutputPort(
            # A Value[object] for the GropResult (newer Drakes hold no None in one).
            "plan", lambda: AbstractValue.Make(object()), self._CalcPlan)
        self.DeclareVectorOutputPort("base_goals", 3 * len(self.target_names),
                                     self._CalcBaseGoals)

    @property
    def config(self) -> PlannerConfig:
        return self._grop.config

    def __repr__(self) -> str:
        return f"GropPlanner({self._grop.name}, targets={list(self.target_names)})"

    def _heatmaps(self, context) -> list[Heatmap]:
        maps = []
        for i, (port, name) in enumerate(zip(self._map_ports, self.target_names, strict=True)):
            h = port.Eval(context)
            if not isinstance(h, Heatmap):
                raise TypeError(f"feasibility_map_{i} must carry a Heatmap, got "
                                f"{type(h).__name__}")
            expected = self._geometry.target_position(name)
            if target_key(h.target) != target_key(expected):
                raise ValueError(f"feasibility_map_{i} is centred on {np.round(h.target, 3)}, "
                                 f"but target {name!r} is at {np.round(expected, 3)}")
            maps.append(h)
        return maps

    def _CalcPlan(self, context, output) -> None:
        x_init = (np.asarray(self._pose_port.Eval(context), dtype=float)
                  if self._pose_port.HasValue(context) else None)
        output.set_value(self._grop.plan(self._task, self._geometry, x_init,
                                         evaluator=FixedEvaluator(self._heatmaps(context))))

    def _CalcBaseGoals(self, context, output: BasicVector) -> None:
        result: GropResult = self._plan_port.Eval(context)
        goals = np.full((len(self.target_names), 3), np.nan)
        index = {name: i for i, name in enumerate(self.target_names)}
        for ps in result.best.scored.pairs:
            if ps.is_unload and ps.goal is not None:
                goals[index[ps.pair.manipulate.target]] = ps.goal
        output.SetFromVector(goals.reshape(-1))
