"""GROP and the paper's four baselines (Sec. V), all through :class:`~.grop.Grop`'s machinery.

=============  ==========================  ===========  ===========  =================
method         ranks by                    Psi (FCN)    nav goals    ties
=============  ==========================  ===========  ===========  =================
grop           U = R F - C                 yes          Smp(l', h)   planner order
fcn_planning   U = R F - C                 yes          random       planner order
dvh            F (ignores cost)            yes          random       seeded random
petlon         -C (ignores feasibility)    uniform 1    random       planner order
satisficing    nothing (arbitrary plan)    uniform 1    random       seeded random
=============  ==========================  ===========  ===========  =================

"All baselines select navigation goals by randomly sampling an obstacle-free position that is
close to the unloading position": a uniformly random cell of ``near(t, side)``'s region (label
grid on that side, free in the inflated map) within ``reach_radius`` (1.05 m, the largest
base-target distance of any measured successful unload, rounded up) of the target whose
exact base footprint is collision-free (:func:`~.grop._random_close_goal`). Satisficing and
DVH choose among equally scored plans arbitrarily, i.e. by a seeded random permutation; DVH's
F only depends on the sides, so many plans tie and DVH does not avoid long drives.
"""

from __future__ import annotations

from collections.abc import Callable

from grop_drake.image_geometry import TopDownImageGeometry
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FeasibilityEvaluator, UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.task_planning.planner import TaskPlanner

__all__ = ["METHODS", "make_planner"]

PlannerFactory = Callable[..., Grop]


def _uniform(evaluator, image_geometry: TopDownImageGeometry | None) -> UniformEvaluator:
    geometry = image_geometry or getattr(evaluator, "image_geometry", None) \
        or TopDownImageGeometry()
    return UniformEvaluator(1.0, geometry)


def _need(evaluator, method: str) -> FeasibilityEvaluator:
    if evaluator is None:
        raise ValueError(f"method {method!r} needs a feasibility evaluator (e.g. FcnEvaluator)")
    return evaluator


def _grop(evaluator=None, cost_model=None, seed=0, task_planner=None, image_geometry=None,
          **overrides) -> Grop:
    return Grop(task_planner, _need(evaluator, "grop"), cost_model, seed=seed,
                **{"name": "grop", **overrides})


def _fcn_planning(evaluator=None, cost_model=None, seed=0, task_planner=None,
                  image_geometry=None, **overrides) -> Grop:
    return Grop(task_planner, _need(evaluator, "fcn_planning"), cost_model, seed=seed,
                **{"name": "fcn_planning", "goal_selection": "random", **overrides})


def _dvh(evaluator=None, cost_model=None, seed=0, task_planner=None, image_geometry=None,
         **overrides) -> Grop:
    return Grop(task_planner, _need(evaluator, "dvh"), cost_model, seed=seed,
                **{"name": "dvh", "goal_selection": "random", "objective": "feasibility",
                   "tie_break": "random", **overrides})


def _petlon(evaluator=None, cost_model=None, seed=0, task_planner=None, image_geometry=None,
            **overrides) -> Grop:
    return Grop(task_planner, _uniform(evaluator, image_geometry), cost_model, seed=seed,
                **{"name": "petlon", "goal_selection": "random", "objective": "cost",
                   **overrides})


def _satisficing(evaluator=None, cost_model=None, seed=0, task_planner=None,
                 image_geometry=None, **overrides) -> Grop:
    return Grop(task_planner, _uniform(evaluator, image_geometry), cost_model, seed=seed,
                **{"name": "satisficing", "goal_selection": "random", "objective": "none",
                   "tie_break": "random", **overrides})


#: Method name -> planner factory ``(evaluator, cost_model, seed, task_planner,
#: image_geometry, **Grop overrides) -> Grop``.
METHODS: dict[str, PlannerFactory] = {
    "grop": _grop,
    "satisficing": _satisficing,
    "petlon": _petlon,
    "dvh": _dvh,
    "fcn_planning": _fcn_planning,
}


def make_planner(method: str, evaluator: FeasibilityEvaluator | None = None,
                cost_model: CostModel | None = None, seed: int = 0,
                task_planner: TaskPlanner | None = None,
                image_geometry: TopDownImageGeometry | None = None, **overrides) -> Grop:
    """The planner of ``method`` (a key of :data:`METHODS`).

    Args:
        method: ``grop``, ``satisficing``, ``petlon``, ``dvh`` or ``fcn_planning``.
        evaluator: Psi; required by grop, dvh and fcn_planning, ignored by the others (they
            use a uniform feasibility of 1).
        cost_model: Cst (default ``CostModel()``).
        seed: The planner's seed.
        task_planner: Plnr^t (default ``TaskPlanner()``).
        image_geometry: Geometry of the uniform heatmaps (default: the evaluator's).
        **overrides: Further :class:`~.grop.Grop` keyword arguments (e.g. ``R``).

    Raises:
        KeyError: unknown method (the message lists the known ones).
    """
    try:
        factory = METHODS[method]
    except KeyError:
        raise KeyError(f"unknown method {method!r}; known: {sorted(METHODS)}") from None
    return factory(evaluator=evaluator, cost_model=cost_model, seed=seed,
                   task_planner=task_planner, image_geometry=image_geometry, **overrides)
