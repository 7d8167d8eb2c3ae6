"""The paper's Fig. 5 loading demo (T1, T2) as a decision: from which side to load an object.

An object sits on a small table (scenarios ``loading_demo_t1`` / ``loading_demo_t2``, whose
``banquet_table`` and ``loading_table`` are that ``object_table``) with two loading sides:
*south*, near the robot's start, and *east*, behind walls (a long detour). The candidate base
poses of a side are the label-grid cells around the object on that side (south: below the
table's south edge; east: beyond its east edge), free in the inflated map and facing the
object. Load feasibility Fea^t (Eq. 4, N = 100) comes from a heatmap of the object's
neighbourhood (the FCN's, out of distribution here, or Monte-Carlo ground truth); the goal is
Smp(l', h); the cost is the geodesic drive from the start at the scenario's velocity (no
manipulation cost, as in the paper's example); U = R F - C through the planner's own
``score_plan`` / ``rank_plans`` over the task planner's two plans (one object, loading sides
south and east, goal in hand). The decided goal is then executed ``executions`` times with
landing noise.

Deviation from the paper: there an arm robot on the table placed the object onto the mobile
base; here the mobile manipulator reaches the object itself, so "loading from a side" is the
same navigate-and-manipulate trial as an unload (:func:`grop_drake.trials.trial.run_trial`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.paper import (
    PAPER_FIG5,
    PAPER_FIG5_DECISION,
    PAPER_FIG5_UTILITY,
)
from grop_drake.feasibility.heatmap import Heatmap, fea_t, fea_t_expected, smp
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.costs import CostModel
from grop_drake.planning.scoring import rank_plans, score_plan
from grop_drake.task_planning import IN_HAND, TaskDescription, TaskPlanner
from grop_drake.trials.cache import cached_scenario
from grop_drake.trials.monte_carlo import compute_heatmap
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment, make_environment

__all__ = ["OBJECT_OFFSET", "SIDES", "LoadingUnit", "demo_environment", "demo_object",
           "loading_regions", "loading_task", "paper_values", "run_loading_unit",
           "score_sides"]

#: The object's position relative to the object table's top centre (m): near its south-east
#: corner, as in the paper's Fig. 5.
OBJECT_OFFSET = (0.4, -0.12)
SIDES = ("south", "east")
_LOAD_TAG = 0x10AD


def demo_environment(scenario: Scenario) -> Environment:
    """The demo's environment: the scenario's object table, no chairs (``max_chairs: 0``)."""
    return make_environment(scenario, 0)


def demo_object(environment: Environment) -> np.ndarray:
    """The object's world position [x, y, z], relative to the table."""
    t = environment.table
    return np.array([t.center[0] + OBJECT_OFFSET[0], t.center[1] + OBJECT_OFFSET[1], t.top_z])


def loading_task() -> TaskDescription:
    """One object on the table, loading sides south and east, goal in the robot's hand (2
    satisficing plans)."""
    return TaskDescription(objects=("o1",), goals={"o1": IN_HAND}, targets=(),
                           loading_sides=SIDES)


def score_sides(side_values: Mapping[str, tuple[float, float]], R: float) -> dict:
    """Scores the task planner's plans with ``score_plan`` and ranks them.

    Args:
        side_values: Side -> (Fea^t, cost in s).
        R: Success bonus.

    Returns:
        ``{"sides": {side: {"feasibility", "cost", "utility"}}, "decision": side,
        "plans": [side per plan, best first]}``.
    """
    plans = TaskPlanner().plan(loading_task())
    sides, scores = [], []
    for plan in plans:
        (pair,) = plan.pairs
        side = pair.location.side
        f, c = side_values[side]
        sides.append(side)
        scores.append(score_plan([f], [c], R))
    order = rank_plans(scores, "utility")
    return {"sides": {s: {"feasibility": round(sc.F, 4), "cost": round(sc.C, 3),
                          "utility": round(sc.U, 3)} for s, sc in zip(sides, scores,
                                                                       strict=True)},
            "decision": sides[order[0]], "plans": [sides[i] for i in order]}


def paper_values(R: float, velocity: float = 0.6) -> dict:
    """The published arithmetic of Fig. 5 through the planner's ``score_plan``."""
    out = {}
    for trial, sides in PAPER_FIG5.items():
        values = {s: (f, d / velocity) for s, (f, d) in sides.items()}
        scored = score_sides(values, R)
        for s, (_, d) in sides.items():
            scored["sides"][s]["distance_m"] = d
        scored["paper_utility"] = PAPER_FIG5_UTILITY[trial]
        scored["paper_decision"] = PAPER_FIG5_DECISION[trial]
        out[trial] = scored
    return out


def loading_regions(world: TrialWorld, target: np.ndarray) -> dict[str, np.ndarray]:
    """Side -> (M, 3) candidate base poses: free label cells on that side, facing the object."""
    _, grid = geometry_from_scenario(world.scenario)
    xy = grid.cell_positions(target).reshape(-1, 2)
    table = world.environment.table
    ymin = table.center[1] - table.half[1]
    xmax = table.center[0] + table.half[0]
    occ = world.occupancy
    inside = occ.grid.inside(xy)
    ij = np.clip(occ.grid.to_index(xy), 0, [occ.grid.nx - 1, occ.grid.ny - 1])
    free = inside & ~occ.inflated[ij[:, 0], ij[:, 1]]
    masks = {"south": (xy[:, 1] < ymin) & free, "east": (xy[:, 0] > xmax) & (xy[:, 1] >= ymin)
             & free}
    return {s: np.array([[p[0], p[1], facing_heading(p, target)] for p in xy[m]]).reshape(-1, 3)
            for s, m in masks.items()}


@dataclass(frozen=True)
class LoadingUnit:
    """Plain-data work unit: one demo trial (T1 or T2)."""

    name: str
    index: int
    scenario_yaml: str
    checkpoint: CheckpointRef | None
    trials: int
    executions: int
    seed: int
    R: float


def run_loading_unit(unit: LoadingUnit) -> list[tuple[str, dict]]:
    """Worker entry point: evaluates, decides and executes one demo trial."""

    scenario = cached_scenario(unit.scenario_yaml)
    environment = demo_environment(scenario)
    context = Context.get(unit.scenario_yaml, environment.to_json(), unit.checkpoint)
    world = context.world
    target = demo_object(environment)
    image_geometry, grid = geometry_from_scenario(scenario)
    regions = loading_regions(world, target)
    labels = compute_heatmap(world, target, grid, unit.trials, (_LOAD_TAG, unit.seed,
                                                                unit.index))
    heatmaps = {"mc": Heatmap.from_label_grid(labels.label, grid, image_geometry, target)}
    if unit.checkpoint is not None:
        heatmaps["fcn"] = context.fcn_evaluator().heatmap(target)
    cost_model = CostModel.from_scenario(scenario, manipulation="none")
    flags = {s: np.asarray(p, dtype=float) for s, p in scenario.loading_poses.items()}
    out = {"name": unit.name, "trials_per_cell": unit.trials,
           "regions": {s: len(r) for s, r in regions.items()},
           "flag_distance_m": {s: round(float(world.navigator.distance(world.start, flags[s])),
                                        3) for s in SIDES if s in flags},
           "estimators": {}, "object": [round(float(v), 6) for v in target],
           "velocity": cost_model.velocity,
           "mc_label": np.round(labels.label.astype(float), 4).tolist()}
    for e, h in heatmaps.items():
        values, goals, info = {}, {}, {}
        for k, side in enumerate(SIDES):
            region = regions[side]
            if len(region) == 0:
                values[side] = (0.0, float("inf"))
                continue
            rng = np.random.default_rng(np.random.SeedSequence((_LOAD_TAG, unit.seed,
                                                                unit.index, k, 1)))
            f = fea_t(h, region[:, :2], 100, rng)
            xy = smp(h, region[:, :2], 1, np.random.default_rng(np.random.SeedSequence(
                (_LOAD_TAG, unit.seed, unit.index, k, 2))))[0]
            goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
            d = float(world.navigator.distance(world.start, goal))
            values[side] = (f, cost_model.navigation_cost(d))
            goals[side] = goal
            info[side] = {"fea_t_expected": round(fea_t_expected(h, region[:, :2]), 4),
                          "distance_m": round(d, 3), "goal": [round(float(v), 4) for v in goal],
                          "max_fea_m": round(float(h.fea_m(region[:, :2]).max()), 4)}
        scored = score_sides(values, unit.R)
        for side in SIDES:
            scored["sides"][side].update(info.get(side, {}))
        decision = scored["decision"]
        if decision in goals:
            runs = [bool(run_trial(world, target, goals[decision],
                                   (_LOAD_TAG, unit.seed, unit.index, 7, j)).success)
                    for j in range(unit.executions)]
            scored["executed"] = {"first_success": runs[0] if runs else None,
                                  "success_rate": round(float(np.mean(runs)), 4) if runs
                                  else None, "executions": len(runs)}
        out["estimators"][e] = scored
    return [(f"trial/{unit.name}", out)]
