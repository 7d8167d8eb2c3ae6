"""Algorithm 1, lines 3-21, computed without enumerating the task plans.

Every quantity Algorithm 1 sums over a plan's pairs depends only on the pair's location and
the location it drives from: Fea^t and the goal x' of ``near(t, side)`` (lines 8-11), the
unload's Cst(a^m) at x', the loads' constants, and Cst(a^n) = geodesic(x_prev, x') / v between
consecutive goals (line 12). So :func:`plan_weights` computes every such term once, with the
very session that scores enumerated plans (:class:`~grop_drake.planning.grop.Grop`'s
``_Session``), turns the method's objective into integer weights, and the
:class:`~grop_drake.task_planning.optimizer.OptimizingTaskPlanner` returns the best plan of the
*same* plan set under them. The plans it finds are then scored exactly as enumerated plans
are (lines 4-21 on those plans only), so U, F and C are never the integer approximation.

Objectives as weights (minimised; loads are constants of every plan and left out):

* ``utility`` (GROP, FCN-Planning): unload ``Cst(a^m) - R Fea^t``, drive ``Cst(a^n)``;
* ``cost`` (PETLON): unload ``Cst(a^m)``, drive ``Cst(a^n)``;
* ``feasibility`` (DVH): unload ``-Fea^t``, drives free;
* ``none`` (Satisficing): nothing; the first plan is optimal.

Integer scaling: seconds (and R Fea^t) are multiplied by :data:`SECONDS_SCALE` (1e4: 0.1 ms),
feasibilities of ``feasibility`` by :data:`FEASIBILITY_SCALE` (1e6), then rounded. A plan of
``N`` pairs has at most ``2 N`` weighted terms, each off by at most ``0.5/scale``, so the plan
optimal for the integers is within ``2 N / scale`` of the true optimum (16 objects, 32 pairs:
6.4 ms of U; DVH: 6.4e-5 of F), which :attr:`SearchSummary.scaling_error` reports.

Random tie breaks (DVH, Satisficing) cannot permute an enumeration that never happens; they
seed the search heuristic instead (a seeded random order of targets and sides), so among
equally good plans an arbitrary, reproducible one is returned first.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from grop_drake.task_planning import Location, TaskDescription, TaskPlan, TaskPlanner
from grop_drake.task_planning.optimizer import OptimizingTaskPlanner, PlanWeights

__all__ = ["FEASIBILITY_SCALE", "SECONDS_SCALE", "SearchSummary", "optimized_plans",
           "plan_weights"]

#: Integer units per second of U (and of R Fea^t).
SECONDS_SCALE = 10_000
#: Integer units per unit of F when the objective is F alone (DVH).
FEASIBILITY_SCALE = 1_000_000


@dataclass(frozen=True)
class SearchSummary:
    """How the optimising search ended (``GropResult.search``; None for enumeration).

    Attributes:
        proved: The best plan is proven optimal for the integer weights.
        bound: An upper bound on the objective (U, -C or F) of every plan (equal to the
            best's up to the scaling error when proved).
        scaling_error: The integer optimum is within this of the real optimum.
        first_plan_s: Seconds from the start of the search (grounding included) to the
            first plan.
        search_s: Seconds of the whole search.
        terms_s: Seconds spent computing the per-pair terms (Fea^t, goals, costs).
        num_found: Improving plans found.
        solver: Which search ran: ``set_partition`` (exact) or ``clingo``.
    """

    proved: bool
    bound: float
    scaling_error: float
    first_plan_s: float
    search_s: float
    terms_s: float
    num_found: int
    solver: str = "clingo"

    def to_json(self) -> dict:
        return {"proved": self.proved, "bound": self.bound,
                "scaling_error": self.scaling_error, "first_plan_s": self.first_plan_s,
                "search_s": self.search_s, "terms_s": self.terms_s,
                "num_found": self.num_found, "solver": self.solver}


def _scale(objective: str) -> int:
    return FEASIBILITY_SCALE if objective == "feasibility" else SECONDS_SCALE


def _locations(task: TaskDescription) -> list[Location]:
    near = [Location.near(task.goals[o], s) for o in task.objects_to_unload()
            for s in task.free_sides(task.goals[o])]
    return [*task.loading_locations(), *near]


def plan_weights(task: TaskDescription, session, objective: str, R: float,
                 x_init: np.ndarray) -> tuple[PlanWeights, float]:
    """The integer weights of ``objective`` for ``task``, and their constant (the loads).

    Args:
        task: The task.
        session: The planner's per-call session (goals, Fea^t, costs, distances).
        objective: ``utility``, ``cost``, ``feasibility`` or ``none``.
        R: The success bonus.
        x_init: Where the first pair drives from.

    Returns:
        The weights, and what every plan adds to the objective outside them (in objective
        units: the loads' ``R load_feasibility - Cst``, ``-Cst`` or ``load_feasibility``).
    """
    grop, geometry = session.grop, session.geometry
    scale = _scale(objective)
    locations = _locations(task)
    # Every target's heatmap in one batch (one render each, one FCN forward for all).
    batch = getattr(session.evaluator, "heatmaps", None)
    if batch is not None:
        names = sorted({loc.target for loc in locations if loc.kind == "near"})
        for name, h in zip(names, batch([geometry.target_position(t) for t in names]),
                           strict=True):
            session.heatmaps.setdefault(name, h)
    goals: dict[Location, np.ndarray | None] = {}
    unload: dict[Location, int] = {}
    for loc in locations:
        if loc.kind == "loading":
            goals[loc] = geometry.region(loc).poses[0]
            continue
        key = (loc.target, loc.side)
        if key not in session.fea:
            session._evaluate_side(loc, key)  # lines 8-11, shared with enumeration
        goals[loc] = session.goals[key]
        manip, fea = session.manip[key], session.fea[key]
        term = {"utility": manip - R * fea, "cost": manip, "feasibility": -fea,
                "none": 0.0}[objective]
        unload[loc] = int(round(term * scale))
    blocked = frozenset(loc for loc, g in goals.items() if g is None)
    drives = objective in ("utility", "cost")

    def weight(a: np.ndarray, b: np.ndarray) -> int | None:
        cost = grop.cost_model.navigation_cost(session.distance(a, b))
        if not math.isfinite(cost):
            return None
        return int(round(cost * scale)) if drives else 0

    first_nav, nav, blocked_first, blocked_edges = {}, {}, set(), set()
    for b in locations:
        if b in blocked:
            continue
        w = weight(x_init, goals[b])
        if w is None:
            blocked_first.add(b)
        else:
            first_nav[b] = w
        for a in locations:
            if a == b or a in blocked:
                continue
            w = weight(goals[a], goals[b])
            if w is None:
                blocked_edges.add((a, b))
            else:
                nav[(a, b)] = w
    loads = len(task.objects_to_load())
    c = grop.config
    load_cost = grop.cost_model.load_cost()
    constant = {"utility": loads * (R * c.load_feasibility - load_cost),
                "cost": -loads * load_cost, "feasibility": loads * c.load_feasibility,
                "none": 0.0}[objective]
    terms = 2 * TaskPlanner.minimal_horizon(task)
    return PlanWeights(unload, first_nav, nav, blocked, frozenset(blocked_first),
                       frozenset(blocked_edges), terms), constant


def optimized_plans(task: TaskDescription, session, planner: OptimizingTaskPlanner,
                    x_init: np.ndarray) -> tuple[list[TaskPlan], SearchSummary]:
    """The improving plans of the optimising search (best last) and how it ended.

    Args:
        task: The task.
        session: The planner's per-call session.
        planner: The optimising task planner (its time limit).
        x_init: Where the first pair drives from.
    """
    c = session.grop.config
    t0 = time.perf_counter()
    weights, constant = plan_weights(task, session, c.objective, c.R, x_init)
    terms_s = time.perf_counter() - t0
    seed = session.grop.seed if c.tie_break == "random" else None
    result = planner.optimize(task, weights, seed)
    scale = _scale(c.objective)
    error = weights.terms_per_plan / scale
    # Objective = constant - cost; every plan's true cost >= bound/scale - (terms/2)/scale.
    bound = constant - result.bound / scale + 0.5 * error
    plans: list[TaskPlan] = []
    for found in result.found:
        if found.plan not in plans:
            plans.append(found.plan)
    summary = SearchSummary(result.proved, float(bound), float(error), result.first_seconds,
                            result.seconds, terms_s, len(result.found), result.solver)
    return plans, summary
