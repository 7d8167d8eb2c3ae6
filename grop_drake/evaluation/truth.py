"""Monte-Carlo ground truth of evaluation tasks: difficulty, oracle Psi, goal-quality.

Every label-grid cell around each target of a task gets ``trials`` trials
(:func:`grop_drake.trials.monte_carlo.compute_heatmap`, navigating from the loading pose), seeded
``(DIFFICULTY_TAG, *task.seed_key, j, r, c, trial)`` for target ``j``: disjoint from the
training labels and from the execution noise.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.methods import METHODS, Psi
from grop_drake.evaluation.records import DifficultyRecord, RunRecord, rounded
from grop_drake.evaluation.tasks import DIFFICULTY_TAG, TaskSpec
from grop_drake.feasibility.heatmap import Heatmap, fea_t_expected, selection_probabilities
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.planning.config import HeatmapGoals
from grop_drake.planning.evaluators import FeasibilityEvaluator
from grop_drake.planning.execution import ExecutionResult
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location
from grop_drake.trials.monte_carlo import TrialHeatmap, compute_heatmap

__all__ = ["ground_truth_feasibility", "ground_truth_heatmaps", "ground_truth_scores",
           "task_difficulty"]

SIDES = ("south", "north")


def ground_truth_heatmaps(task: TaskSpec, context: Context,
                          trials: int) -> dict[str, TrialHeatmap]:
    """Target name -> Monte-Carlo label grid (``trials`` trials per cell)."""
    _, grid = geometry_from_scenario(context.scenario)
    return {name: compute_heatmap(context.world, target, grid, trials,
                                  (DIFFICULTY_TAG, *task.seed_key, j), judge=context.judge)
            for j, (name, target) in enumerate(task.target_map().items())}


def ground_truth_feasibility(task: TaskSpec, context: Context,
                             labels: Mapping[str, TrialHeatmap]) -> dict[str, Heatmap]:
    """Target name -> :class:`~grop_drake.feasibility.Heatmap` of the ground-truth labels."""
    image_geometry, grid = geometry_from_scenario(context.scenario)
    targets = task.target_map()
    return {n: Heatmap.from_label_grid(h.label, grid, image_geometry, targets[n])
            for n, h in labels.items()}


def _selector_methods() -> dict[str, HeatmapGoals]:
    """The learned-Psi methods that choose goals from the heatmap's cells, and how (refined
    goals lie off the grid: a cell diagnostic would describe the grid argmax instead)."""
    return {n: m.planner.goals for n, m in METHODS.items()
            if m.psi is Psi.LEARNED and isinstance(m.planner.goals, HeatmapGoals)
            and not m.closed_loop and not m.planner.goals.refines}


def task_difficulty(task: TaskSpec, context: Context, trials: int,
                    labels: Mapping[str, TrialHeatmap] | None = None,
                    evaluator: FeasibilityEvaluator | None = None) -> DifficultyRecord:
    """Ground-truth difficulty of a task: the area (m^2) from which unloading can succeed.

    A label-grid cell around a target counts when at least one of its ``trials`` Monte-Carlo
    trials succeeds, with area ``pitch_along * pitch_across``; the difficulty is the sum over
    the targets (smaller = harder). Also records, per target and side, the ground-truth Fea^t
    and the FCN's (when an evaluator is given), and the goal-quality diagnostics: the expected
    ground-truth success of one goal chosen by the FCN-driven selectors of the registry, by
    uniform sampling within the baselines' reach radius (``scenario.baselines``), and by the
    baselines' rule (those cells whose exact footprint is collision-free).
    """
    _, grid = geometry_from_scenario(context.scenario)
    labels = labels if labels is not None else ground_truth_heatmaps(task, context, trials)
    gt = ground_truth_feasibility(task, context, labels)
    cell = grid.pitch_along * grid.pitch_across
    geometry = LocationGeometry(context.world, task.target_map())
    split = context.environment.table.center[1]
    selectors = _selector_methods()
    reach = context.scenario.baselines.reach_radius
    target_area, side_area, gt_fea, fcn_fea, quality = {}, {}, {}, {}, {}
    total = 0.0
    for name, heat in labels.items():
        positive = heat.label > 0
        area = float(positive.sum()) * cell
        total += area
        target_area[name] = rounded(area)
        south = heat.cell_xy[..., 1] < split
        side_area[name] = {"south": rounded(float((positive & south).sum()) * cell),
                           "north": rounded(float((positive & ~south).sum()) * cell)}
        fcn = evaluator.heatmap(geometry.target_position(name)) if evaluator is not None \
            else None
        for side in SIDES:
            region = geometry.region(Location.near(name, side))
            g = fea_t_expected(gt[name], region.xy) if len(region) else 0.0
            gt_fea.setdefault(name, {})[side] = rounded(g)
            gv = gt[name].fea_m(region.xy) if len(region) else np.zeros(0)
            close = (np.linalg.norm(region.xy - region.target[:2], axis=1)
                     <= reach) if len(region) else np.zeros(0, dtype=bool)
            free = close.copy()
            for i in np.flatnonzero(close):
                free[i] = geometry.pose_free(region.poses[i])
            q = {"any_feasible": bool(gv.sum() > 0),
                 "close_uniform_gt": rounded(gv[close].mean()) if close.any() else None,
                 "close_free_uniform_gt": rounded(gv[free].mean()) if free.any() else None}
            if fcn is not None:
                f = fea_t_expected(fcn, region.xy) if len(region) else 0.0
                fcn_fea.setdefault(name, {})[side] = rounded(f)
                fv = fcn.fea_m(region.xy) if len(region) else np.zeros(0)
                mass = float(fv.sum())
                q["fcn_smp_gt"] = rounded((fv * gv).sum() / mass) if mass > 0 else None
                q["fcn_infeasible_mass"] = (rounded(fv[gv == 0].sum() / mass)
                                            if mass > 0 else None)
                per = {}
                for method, goals in selectors.items():
                    if len(region) == 0:
                        per[method] = None
                        continue
                    _, p = selection_probabilities(fcn, region.xy, goals.power,
                                                   goals.smooth_sigma)
                    per[method] = rounded(float((p * gv).sum()))
                q["fcn_selector_gt"] = per
            quality.setdefault(name, {})[side] = q
    return DifficultyRecord(trials=int(trials), area_m2=rounded(total),
                            target_area_m2=target_area, side_area_m2=side_area, gt_fea=gt_fea,
                            fcn_fea=fcn_fea, goal_quality=quality)


def ground_truth_scores(record: RunRecord, execution: ExecutionResult,
                        gt: Mapping[str, Heatmap], context: Context,
                        task: TaskSpec) -> dict[str, float | None]:
    """Ground-truth view of a run: GT Fea^m at every executed goal, GT Fea^t of the sides.

    Returns:
        ``gt_goal_fea`` (mean GT success probability at the commanded unload goals) and
        ``gt_side_fea`` (mean GT Fea^t of the chosen (target, side) pairs).
    """
    goals = [float(gt[a.target_name].fea_m(a.goal[:2])) if a.goal is not None else 0.0
             for a in execution.unloads]
    geometry = LocationGeometry(context.world, task.target_map())
    sides = []
    for t, s, _ in record.attempts:
        region = geometry.region(Location.near(t, s))
        sides.append(fea_t_expected(gt[t], region.xy) if len(region) else 0.0)
    return {"gt_goal_fea": rounded(np.mean(goals)) if goals else None,
            "gt_side_fea": rounded(np.mean(sides)) if sides else None}
