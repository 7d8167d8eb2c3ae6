"""Shared harness of the paper's simulation experiments (GROP, Sec. V).

A *task* (:class:`TaskSpec`) is one evaluation environment (a chair layout), three unloading
targets on the banquet table and the robot at the loading table holding nothing, with the
three objects on the loading table (``grop_drake.demo`` is the single-task model of this).
:func:`run_task` plans one task with one method at one velocity and executes the plan in the
true world; it returns a flat, JSON-ready record (completion, execution time, navigation
distance, the chosen sides, predicted F / C / U, per-seat outcomes).

Seeds (all from ``--seed`` and indices; a method never changes another method's numbers):

* evaluation environment ``e``: ``make_environment(scenario, eval_environment_seed(seed, e))``,
  a SeedSequence over ``(EVAL_ENV_TAG, seed, e)``. The dataset collector
  (:mod:`grop_drake.dataset.collect`) derives its environments from ``(0xE7A1, seed, e)``; the
  different leading tag makes the two streams disjoint namespaces, and
  :func:`check_eval_train_disjoint` verifies it against the checkpoint's training data;
* task ``k`` of a study: environment ``k mod num_envs``; targets from
  ``sample_targets(env, 16, seed')`` with ``seed'`` over ``(EVAL_TARGET_TAG, study, seed, k)``
  (the first three that are >= ``MIN_TARGET_SEPARATION`` apart, sorted by x, named t1..t3);
* planning seed of task ``k``: over ``(PLAN_TAG, study, seed, k)``, the same for every method;
* execution seed of task ``k``: over ``(EXEC_TAG, study, seed, k)``, the same for every
  method, so the i-th action pair of every method's plan sees the same landing noise
  (``execute_plan`` seeds pair ``i`` with ``(exec_seed, i)``): comparisons are paired;
* ground-truth difficulty trials: ``(DIFFICULTY_TAG, study, seed, k, j, r, c, trial)`` for
  target ``j``, disjoint from both the training labels and the execution noise.

Work is cut into one unit per task (all requested methods of that task plus, if asked, its
ground-truth difficulty); units travel as plain data to the executor's workers
(:func:`grop_drake.parallel.make_executor`), which build the TrialWorld, the renderer and the
FCN once per process and environment (:func:`Context`). The parent alone appends each
finished record to ``--out/records.jsonl`` (:class:`ResultStore`), so a rerun skips what is
done and gives the same results.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import hashlib
import json
import math
import os
import time
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import grop_drake

__all__ = [
    "DEFAULT_CHECKPOINT",
    "GROUPS",
    "PAPER_R",
    "PAPER_TABLE1",
    "Context",
    "ExperimentError",
    "ResultStore",
    "RunSpec",
    "TaskSpec",
    "TaskUnit",
    "add_common_arguments",
    "check_eval_train_disjoint",
    "covariance_ellipse",
    "eval_environment_seed",
    "make_tasks",
    "run_task",
    "run_task_unit",
    "run_units",
    "Setup",
    "task_difficulty",
]

#: The FCN checkpoint shipped with the package (resolved next to the package, not the cwd).
DEFAULT_CHECKPOINT = Path(grop_drake.__file__).resolve().parent / "checkpoints" / "fcn_small.pt"
#: The paper's success bonus R (Sec. V).
PAPER_R = 40.0
#: Difficulty groups, easiest first (largest feasible area first).
GROUPS = ("easy", "normal", "hard")
#: Methods of Fig. 3 (the paper's five and our closed-loop variant).
FIG3_METHODS = ("grop", "satisficing", "petlon", "dvh", "fcn_planning", "grop_replan")
#: Minimum distance between the three targets of a task (m): different place settings.
MIN_TARGET_SEPARATION = 0.5
#: Table I of the paper: method -> velocity (m/s) -> (completion rate, mean execution time s).
PAPER_TABLE1 = {
    "grop": {0.2: (0.80, 166.16), 0.4: (0.82, 95.42), 0.8: (0.88, 59.56)},
    "petlon": {0.2: (0.63, 166.46), 0.4: (0.63, 93.23), 0.8: (0.63, 56.62)},
    "dvh": {0.2: (0.73, 204.04), 0.4: (0.73, 112.02), 0.8: (0.73, 66.01)},
}
#: Display names.
METHOD_LABELS = {"grop": "GROP", "satisficing": "Satisficing", "petlon": "PETLON",
                 "dvh": "DVH", "fcn_planning": "FCN-Planning", "grop_replan": "GROP-replan",
                 "grop_oracle": "GROP (oracle Psi)"}
#: Plot colours.
METHOD_COLORS = {"grop": "tab:red", "satisficing": "tab:gray", "petlon": "tab:blue",
                 "dvh": "tab:green", "fcn_planning": "tab:orange", "grop_replan": "tab:purple",
                 "grop_oracle": "black"}
#: Diagnostic methods (not in the paper).
DIAGNOSTIC_METHODS = ("grop_oracle",)

# Domain tags of the evaluation seed streams (collect.py uses 0xE7A1 / 0x7A26 for training).
EVAL_ENV_TAG = 0xE7A1E7A1
EVAL_TARGET_TAG = 0x7A26E7A1
PLAN_TAG = 0x9A11
EXEC_TAG = 0xE8EC
DIFFICULTY_TAG = 0xD1FF
#: Training-data seed roots checked when the checkpoint's dataset is not available.
FALLBACK_TRAIN_ROOTS = 256


class ExperimentError(RuntimeError):
    """An experiment cannot run or resume; the message says why and what to do."""


def _seed(*words: int) -> int:
    """One 32-bit seed from a SeedSequence over ``words``."""
    return int(np.random.SeedSequence([int(w) for w in words]).generate_state(1)[0])


def study_tag(study: str) -> int:
    """The integer tag of a study name (part of every task seed of that study)."""
    return zlib.crc32(study.encode())


def eval_environment_seed(seed: int, env_index: int) -> int:
    """The ``make_environment`` seed of evaluation environment ``env_index``."""
    return _seed(EVAL_ENV_TAG, seed, env_index)


# ------------------------------------------------------------------------------------ tasks
@dataclass(frozen=True)
class TaskSpec:
    """One evaluation task, as plain data (crosses process boundaries).

    Attributes:
        index: Task index ``k`` within its study.
        env_index: Evaluation environment index.
        environment_json: ``environment.to_json()``.
        targets: Three [x, y, z] targets, sorted by x (named t1, t2, t3).
        seed_key: ``(study tag, seed, k)``; every seed of the task derives from it.
    """

    index: int
    env_index: int
    environment_json: str
    targets: tuple[tuple[float, float, float], ...]
    seed_key: tuple[int, int, int]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"t{i + 1}" for i in range(len(self.targets)))

    @property
    def env_seed(self) -> int:
        return int(json.loads(self.environment_json)["seed"])

    @property
    def plan_seed(self) -> int:
        """The planners' seed (the same for every method)."""
        return _seed(PLAN_TAG, *self.seed_key)

    @property
    def exec_seed(self) -> int:
        """The execution seed (the same for every method: paired landing noise)."""
        return _seed(EXEC_TAG, *self.seed_key)

    def target_map(self) -> dict[str, np.ndarray]:
        """Target name -> [x, y, z]."""
        return {n: np.asarray(t, dtype=float) for n, t in zip(self.names, self.targets,
                                                              strict=True)}

    def environment(self):
        """The :class:`~grop_drake.scene.Environment`."""
        from grop_drake.scene import Environment

        return Environment.from_dict(json.loads(self.environment_json))


def _task_targets(environment, seed_key: tuple[int, ...], count: int = 3,
                 separation: float = MIN_TARGET_SEPARATION) -> np.ndarray:
    from grop_drake.scene import sample_targets

    for attempt in range(64):
        pool = sample_targets(environment, 16, _seed(EVAL_TARGET_TAG, *seed_key, attempt))
        chosen: list[np.ndarray] = []
        for p in pool:
            if all(np.linalg.norm(p[:2] - q[:2]) >= separation for q in chosen):
                chosen.append(p)
            if len(chosen) == count:
                out = np.array(sorted(chosen, key=lambda q: float(q[0])))
                return np.round(out, 6)
    raise ExperimentError(f"cannot place {count} targets {separation} m apart on the table")


def make_tasks(scenario, num_tasks: int, num_envs: int, seed: int, study: str,
              env_indices: Sequence[int] | None = None) -> list[TaskSpec]:
    """The tasks of a study: task ``k`` lives in environment ``env_indices[k mod n]``.

    Args:
        scenario: The scenario (environment generator parameters).
        num_tasks: Number of tasks.
        num_envs: Number of evaluation environments (ignored with ``env_indices``).
        seed: Root seed.
        study: Study name (``fig3``, ``table1``, ...): separates the task streams.
        env_indices: Explicit evaluation environment indices (e.g. ``[0]`` for one env).

    Returns:
        The tasks, in index order.
    """
    from grop_drake.scene import make_environment

    if num_tasks < 1 or num_envs < 1:
        raise ValueError(f"num_tasks and num_envs must be >= 1, got {num_tasks}, {num_envs}")
    envs = list(range(num_envs)) if env_indices is None else [int(e) for e in env_indices]
    cache: dict[int, tuple[object, str]] = {}
    tasks = []
    tag = study_tag(study)
    for k in range(num_tasks):
        e = envs[k % len(envs)]
        if e not in cache:
            env = make_environment(scenario, eval_environment_seed(seed, e))
            cache[e] = (env, env.to_json())
        env, env_json = cache[e]
        key = (tag, int(seed), k)
        targets = _task_targets(env, key)
        tasks.append(TaskSpec(k, e, env_json, tuple(tuple(map(float, t)) for t in targets),
                              key))
    return tasks


# ---------------------------------------------------------------------------- worker context
@functools.lru_cache(maxsize=2)
def _load_model(path: str, sha256: str):
    """The checkpoint's model (cached per process by path and content digest)."""
    from grop_drake.learning.checkpoint import load_checkpoint

    model, meta = load_checkpoint(path)
    if file_sha256(path) != sha256:
        raise ExperimentError(f"checkpoint {path} changed while the experiment ran")
    return model, meta


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class Context:
    """What one process needs for the tasks of one environment (built once, cached).

    Attributes:
        scenario: The scenario.
        environment: The chair configuration.
        world: Its :class:`~grop_drake.trial.TrialWorld` (from the per-process cache).
        checkpoint: FCN checkpoint path (None: no FCN; FCN methods then fail).
        checkpoint_sha256: Its digest (guards against a replaced file).
    """

    scenario: object
    environment: object
    world: object
    checkpoint: str | None = None
    checkpoint_sha256: str | None = None
    scenario_yaml: str = ""
    environment_json: str = ""

    @classmethod
    def get(cls, scenario_yaml: str, environment_json: str, checkpoint: str | None,
            checkpoint_sha256: str | None) -> Context:
        """This process's context (world and renderer come from grop_drake.parallel's cache)."""
        from grop_drake.parallel import cached_trial_world, scenario_from_yaml

        world = cached_trial_world(scenario_yaml, environment_json)
        return cls(scenario_from_yaml(scenario_yaml), world.environment, world, checkpoint,
                   checkpoint_sha256, scenario_yaml, environment_json)

    def fcn_evaluator(self):
        """A fresh :class:`~grop_drake.planning.evaluators.FcnEvaluator` (empty heatmap cache)
        sharing this process's model and the environment's renderer."""
        from grop_drake.image_geometry import geometry_from_scenario
        from grop_drake.parallel import cached_renderer
        from grop_drake.planning.evaluators import FcnEvaluator

        if self.checkpoint is None:
            raise ExperimentError("this method needs an FCN checkpoint")
        model, meta = _load_model(self.checkpoint, self.checkpoint_sha256 or
                                 file_sha256(self.checkpoint))
        geometry = geometry_from_scenario(self.scenario)[0]
        trained = meta.get("image_geometry")
        if trained is not None and trained != geometry:
            raise ExperimentError(f"checkpoint {self.checkpoint} was trained on images "
                                  f"{trained}, the scenario renders {geometry}")
        renderer = cached_renderer(self.scenario_yaml, self.environment_json)
        return FcnEvaluator(model, renderer, geometry, num_threads=1)


# ------------------------------------------------------------------------------- one task
@dataclass(frozen=True)
class RunSpec:
    """One method configuration to run on a task.

    Attributes:
        method: A key of ``baselines.METHODS`` or ``grop_replan``.
        velocity: Base speed (m/s): the cost model's and the execution time's.
        R: Success bonus.
        label: Record key (default ``method``).
    """

    method: str
    velocity: float
    R: float = PAPER_R
    label: str = ""

    @property
    def key(self) -> str:
        return self.label or self.method


def _r(x: float, nd: int = 6):
    """Rounded float for records (None for non-finite)."""
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


def _planner(method: str, evaluator, velocity: float, seed: int, R: float):
    from grop_drake.planning.baselines import make_planner
    from grop_drake.planning.costs import CostModel

    return make_planner(method, evaluator, CostModel(velocity=float(velocity)), seed, R=R)


def plan_and_execute(method: str, task: TaskSpec, velocity: float, context: Context, *,
                   R: float = PAPER_R, evaluator=None, record_paths: bool = False):
    """Plans ``task`` with ``method`` and executes p* in the true world.

    Returns:
        ``(result, execution, planning_seconds)``; for ``grop_replan`` ``result`` is the
        :class:`~grop_drake.planning.replanning.ClosedLoopResult` and ``execution`` its
        ExecutionResult view.
    """
    from grop_drake.planning.execution import execute_plan
    from grop_drake.planning.locations import LocationGeometry
    from grop_drake.systems.diagrams import default_task

    evaluator = evaluator if evaluator is not None else context.fcn_evaluator()
    geometry = LocationGeometry(context.world, task.target_map())
    description = default_task(task.names)
    start = time.perf_counter()
    if method == "grop_replan":
        from grop_drake.planning.replanning import ClosedLoopGrop

        loop = ClosedLoopGrop(
            lambda seed, ev: _planner("grop", ev, velocity, seed, R), task.plan_seed)
        closed = loop.run(context.world, evaluator, description, geometry.targets,
                          task.exec_seed, velocity=velocity, record_paths=record_paths)
        return closed, closed.execution(), time.perf_counter() - start
    planner = _planner("grop" if method == "grop_oracle" else method, evaluator, velocity,
                       task.plan_seed, R)
    planner.name = method
    result = planner.plan(description, geometry)
    seconds = time.perf_counter() - start
    execution = execute_plan(context.world, result, task.exec_seed, record_paths=record_paths)
    return result, dataclasses.replace(execution, velocity=float(velocity)), seconds


def run_task(method: str, task: TaskSpec, velocity: float, context: Context, *,
            R: float = PAPER_R, evaluator=None, gt: Mapping | None = None) -> dict:
    """Plans and executes one task; returns its JSON-ready record.

    Args:
        method: ``grop``, ``satisficing``, ``petlon``, ``dvh``, ``fcn_planning`` or
            ``grop_replan``.
        task: The task.
        velocity: Base speed (m/s) of the cost model and of the execution time.
        context: The environment's context (world, FCN).
        R: Success bonus.
        evaluator: Psi to plan with (default: a fresh FCN evaluator of the context; for
            ``grop_oracle``, GROP with ground-truth heatmaps, pass a FixedEvaluator of them).
        gt: Target -> ground-truth :class:`~grop_drake.feasibility.Heatmap`; adds
            ``gt_goal_fea`` / ``gt_side_fea`` (:func:`ground_truth_scores`).

    Returns:
        ``completion_rate``, ``seats_set``, ``time_s``, ``nav_distance_m``, ``arm_time_s``,
        ``sides`` (target -> chosen side, the last attempt's for ``grop_replan``),
        ``order`` (unload order), ``F``/``C``/``U`` (p*'s predicted score),
        ``unload_fea`` (target -> Fea^t the planner used), ``side_feasibility``
        (target -> side -> Fea^t, for the methods that use Psi), ``seats`` (target -> set),
        ``reasons`` (target -> outcome of the last attempt), ``attempts``, ``planning_s``
        (wall time, not part of results.json) and identifiers.
    """
    result, execution, seconds = plan_and_execute(method, task, velocity, context, R=R,
                                                evaluator=evaluator)
    if method == "grop_replan":
        first = result.rounds[0].result
        attempts = [[a.target_name, a.pair.location.side, bool(a.success)]
                    for a in result.unload_attempts]
        seats = result.seats
        sides = {t: s for t, s, _ in attempts}
        order = []
        for t, _, _ in attempts:
            if t not in order:
                order.append(t)
        reasons = {a.target_name: a.reason for a in result.unload_attempts}
        completion = result.completion_rate
        unload_fea = {a.target_name: _r(a.predicted_feasibility) for a in result.unload_attempts}
        extra = {"replans": len(result.rounds), "attempts": attempts}
    else:
        first = result
        seats = execution.seats
        sides = {t: s for t, s in result.best_plan.unload_sides}
        order = [t for t, _ in result.best_plan.unload_sides]
        reasons = {a.target_name: a.reason for a in execution.unloads}
        completion = execution.completion_rate
        unload_fea = {a.target_name: _r(a.predicted_feasibility) for a in execution.unloads}
        extra = {"replans": 1, "attempts": [[a.target_name, a.pair.location.side,
                                             bool(a.success)] for a in execution.unloads]}
    best = first.best_plan
    world = context.world
    side_dist: dict[str, dict[str, float | None]] = {}
    for (t, s), goal in sorted(first.side_goals.items()):
        d = world.navigator.distance(world.start, goal) if goal is not None else math.inf
        side_dist.setdefault(t, {})[s] = _r(d, 3)
    far = 0
    for t, s in sides.items():
        d = side_dist.get(t, {})
        other = [v for k, v in d.items() if k != s]
        mine = d.get(s)
        if mine is not None and other and other[0] is not None and mine > other[0]:
            far += 1
    uses_psi = method in ("grop", "dvh", "fcn_planning", "grop_replan", "grop_oracle")
    side_fea: dict[str, dict[str, float]] = {}
    if uses_psi:
        for (t, s), f in sorted(first.side_feasibility.items()):
            side_fea.setdefault(t, {})[s] = _r(f)
    record = {
        "task": task.index, "env_index": task.env_index, "method": method,
        "velocity": float(velocity), "R": float(R),
        "completion_rate": _r(completion), "seats_set": int(sum(seats.values())),
        "time_s": _r(execution.total_time), "nav_distance_m": _r(execution.nav_distance),
        "arm_time_s": _r(execution.arm_time),
        "sides": sides, "order": order,
        "F": _r(best.F), "C": _r(best.C), "U": _r(best.U),
        "unload_fea": unload_fea, "side_feasibility": side_fea,
        "side_distance_m": side_dist, "far_sides": far,
        "seats": {t: bool(v) for t, v in seats.items()}, "reasons": reasons,
        **extra, "planning_s": round(seconds, 4),
    }
    if gt is not None:
        record.update(ground_truth_scores(record, execution, gt, context, task))
    return record


def ground_truth_heatmaps(task: TaskSpec, context: Context, trials: int) -> dict:
    """Monte-Carlo ground truth around each target of a task (label grids, plain arrays).

    Every label-grid cell gets ``trials`` trials (:func:`grop_drake.dataset.collect.
    compute_heatmap`, navigating from the loading pose), seeded
    ``(DIFFICULTY_TAG, *task.seed_key, j, r, c, trial)`` for target ``j``.

    Returns:
        Target name -> :class:`grop_drake.dataset.collect.TrialHeatmap`.
    """
    from grop_drake.dataset.collect import compute_heatmap
    from grop_drake.image_geometry import geometry_from_scenario

    _, grid = geometry_from_scenario(context.scenario)
    return {name: compute_heatmap(context.world, target, grid, trials,
                                 (DIFFICULTY_TAG, *task.seed_key, j))
            for j, (name, target) in enumerate(task.target_map().items())}


def ground_truth_feasibility(task: TaskSpec, context: Context, labels: Mapping) -> dict:
    """Target name -> :class:`grop_drake.feasibility.Heatmap` of ground-truth labels."""
    from grop_drake.feasibility import Heatmap
    from grop_drake.image_geometry import geometry_from_scenario

    image_geometry, grid = geometry_from_scenario(context.scenario)
    targets = task.target_map()
    return {n: Heatmap.from_label_grid(h.label, grid, image_geometry, targets[n])
            for n, h in labels.items()}


def task_difficulty(task: TaskSpec, context: Context, trials: int,
                   labels: Mapping | None = None, evaluator=None) -> dict:
    """Ground-truth difficulty of a task: the area (m^2) from which unloading can succeed.

    A label-grid cell around a target counts when at least one of its ``trials`` Monte-Carlo
    trials succeeds (:func:`ground_truth_heatmaps`), with area ``pitch_along * pitch_across``;
    the difficulty is the sum over the three targets (smaller = harder). Also returns, per
    target and side, the ground-truth Fea^t (the exact expectation of Eq. 4 on the
    ground-truth heatmap over the side's free cells) and the FCN's, when an evaluator is
    given, for judging Psi on the evaluation tasks.

    Args:
        task: The task.
        context: Its environment's context.
        trials: Trials per cell.
        labels: Precomputed :func:`ground_truth_heatmaps` (computed when None).
        evaluator: The FCN evaluator (None: no ``fcn_fea``).

    Returns:
        ``area_m2`` (total), ``target_area_m2`` (per target), ``side_area_m2`` (target ->
        side -> area), ``gt_fea`` and ``fcn_fea`` (target -> side -> Fea^t), ``trials`` and
        ``goal_quality`` (target -> side -> expected ground-truth success of one goal drawn
        by Smp from the FCN heatmap, ``fcn_smp_gt``, and uniformly from the cells within the
        baselines' reach radius, ``close_uniform_gt``, and from those whose exact base
        footprint is collision-free, ``close_free_uniform_gt`` (the baselines' goal rule);
        the FCN's probability mass on cells
        where no ground-truth trial succeeded, ``fcn_infeasible_mass``).
    """
    from grop_drake.feasibility import fea_t_expected
    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.planning.locations import DEFAULT_REACH_RADIUS, LocationGeometry
    from grop_drake.task_planning.planner import Location

    _, grid = geometry_from_scenario(context.scenario)
    labels = labels if labels is not None else ground_truth_heatmaps(task, context, trials)
    gt = ground_truth_feasibility(task, context, labels)
    cell = grid.pitch_along * grid.pitch_across
    geometry = LocationGeometry(context.world, task.target_map())
    split = context.environment.table.center[1]
    out = {"trials": int(trials), "target_area_m2": {}, "side_area_m2": {}, "gt_fea": {},
           "fcn_fea": {}}
    total = 0.0
    for name, heat in labels.items():
        positive = heat.label > 0
        area = float(positive.sum()) * cell
        total += area
        out["target_area_m2"][name] = _r(area)
        south = heat.cell_xy[..., 1] < split
        out["side_area_m2"][name] = {"south": _r(float((positive & south).sum()) * cell),
                                     "north": _r(float((positive & ~south).sum()) * cell)}
        fcn = evaluator.heatmap(geometry.target_position(name)) if evaluator is not None \
            else None
        for side in ("south", "north"):
            region = geometry.region(Location.near(name, side))
            g = fea_t_expected(gt[name], region.xy) if len(region) else 0.0
            out["gt_fea"].setdefault(name, {})[side] = _r(g)
            gv = gt[name].fea_m(region.xy) if len(region) else np.zeros(0)
            close = np.linalg.norm(region.xy - region.target[:2], axis=1) <= DEFAULT_REACH_RADIUS \
                if len(region) else np.zeros(0, dtype=bool)
            goals = out.setdefault("goal_quality", {}).setdefault(name, {})
            free = close.copy()
            for i in np.flatnonzero(close):
                free[i] = geometry.pose_free(region.poses[i])
            goals[side] = {"any_feasible": bool(gv.sum() > 0),
                           "close_uniform_gt": _r(gv[close].mean()) if close.any() else None,
                           "close_free_uniform_gt": _r(gv[free].mean()) if free.any() else None}
            if fcn is not None:
                f = fea_t_expected(fcn, region.xy) if len(region) else 0.0
                out["fcn_fea"].setdefault(name, {})[side] = _r(f)
                fv = fcn.fea_m(region.xy) if len(region) else np.zeros(0)
                mass = float(fv.sum())
                goals[side]["fcn_smp_gt"] = _r((fv * gv).sum() / mass) if mass > 0 else None
                goals[side]["fcn_infeasible_mass"] = (_r(fv[gv == 0].sum() / mass)
                                                      if mass > 0 else None)
    out["area_m2"] = _r(total)
    return out


def ground_truth_scores(record: dict, execution, gt: Mapping, context: Context,
                      task: TaskSpec) -> dict:
    """Ground-truth view of a run: GT Fea^m at every executed goal, GT Fea^t of the sides.

    Returns:
        ``gt_goal_fea`` (mean GT success probability at the commanded unload goals),
        ``gt_side_fea`` (mean GT Fea^t of the chosen (target, side) pairs).
    """
    from grop_drake.feasibility import fea_t_expected
    from grop_drake.planning.locations import LocationGeometry
    from grop_drake.task_planning.planner import Location

    goals = [float(gt[a.target_name].fea_m(a.goal[:2])) if a.goal is not None else 0.0
             for a in execution.unloads]
    geometry = LocationGeometry(context.world, task.target_map())
    sides = []
    for t, s, _ in record["attempts"]:
        region = geometry.region(Location.near(t, s))
        sides.append(fea_t_expected(gt[t], region.xy) if len(region) else 0.0)
    return {"gt_goal_fea": _r(np.mean(goals)) if goals else None,
            "gt_side_fea": _r(np.mean(sides)) if sides else None}


# ---------------------------------------------------------------------------- work units
@dataclass(frozen=True)
class TaskUnit:
    """Plain-data work unit: some runs and optionally the difficulty of one task.

    Attributes:
        scenario_yaml: ``dump_scenario(scenario)``.
        checkpoint: FCN checkpoint path (None: no FCN).
        checkpoint_sha256: Its digest.
        task: The task.
        runs: The method configurations still to run.
        gt_trials: Trials per cell of the ground-truth heatmaps (0: none). They give the
            difficulty, the ``grop_oracle`` planner's Psi and the ``gt_*`` fields of records.
        need_difficulty: Also return the difficulty record.
    """

    scenario_yaml: str
    checkpoint: str | None
    checkpoint_sha256: str | None
    task: TaskSpec
    runs: tuple[RunSpec, ...] = ()
    gt_trials: int = 0
    need_difficulty: bool = False


def run_task_unit(unit: TaskUnit) -> list[tuple[str, dict]]:
    """Worker entry point: ``[(record key, record), ...]`` for one unit.

    The FCN heatmaps (and ground-truth heatmaps) of the task's targets are computed once and
    shared by every method.
    """
    from grop_drake.planning.evaluators import FixedEvaluator, UniformEvaluator

    context = Context.get(unit.scenario_yaml, unit.task.environment_json, unit.checkpoint,
                          unit.checkpoint_sha256)
    out = []
    evaluator = context.fcn_evaluator() if unit.checkpoint is not None else \
        UniformEvaluator.from_scenario(1.0, context.scenario)
    gt = oracle = None
    if unit.gt_trials > 0:
        labels = ground_truth_heatmaps(unit.task, context, unit.gt_trials)
        gt = ground_truth_feasibility(unit.task, context, labels)
        oracle = FixedEvaluator(gt.values())
        if unit.need_difficulty:
            fcn = evaluator if unit.checkpoint is not None else None
            out.append((difficulty_key(unit.task.index),
                        task_difficulty(unit.task, context, unit.gt_trials, labels, fcn)))
    for run in unit.runs:
        if run.method == "grop_oracle" and oracle is None:
            raise ExperimentError("grop_oracle needs ground-truth heatmaps (gt_trials > 0)")
        ev = oracle if run.method == "grop_oracle" else evaluator
        record = run_task(run.method, unit.task, run.velocity, context, R=run.R, evaluator=ev,
                         gt=gt)
        out.append((run_key(unit.task.index, run.key), record))
    return out


def run_key(task_index: int, label: str) -> str:
    """Record key of one method run on one task."""
    return f"run/{int(task_index)}/{label}"


def difficulty_key(task_index: int) -> str:
    """Record key of a task's difficulty."""
    return f"difficulty/{int(task_index)}"


# ----------------------------------------------------------------------------------- store
class ResultStore:
    """Append-only per-record store in an output folder, with a config guard.

    ``DIR/config.json`` holds the identity of the study (scenario, checkpoint digest, seeds,
    grid of tasks); a rerun with another identity is refused (nothing is changed), a rerun
    with the same identity resumes. ``DIR/records.jsonl`` holds one ``{"key", "data"}`` line
    per finished record, written and fsynced by the parent process only; a torn last line
    (a killed run) is dropped on open.

    Args:
        out_dir: The output folder (created).
        identity: JSON-ready identity of the study.
    """

    CONFIG = "config.json"
    RECORDS = "records.jsonl"

    def __init__(self, out_dir: str | Path, identity: Mapping):
        self.out_dir = Path(out_dir)
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise ExperimentError(f"{self.out_dir} exists and is not a folder")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        identity = json.loads(json.dumps(identity, sort_keys=True))
        config = self.out_dir / self.CONFIG
        if config.exists():
            try:
                old = json.loads(config.read_text())
            except json.JSONDecodeError as e:
                raise ExperimentError(f"{config} is corrupt ({e}); choose another --out") from e
            if old != identity:
                diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
                raise ExperimentError(
                    f"{self.out_dir} holds a run with another configuration (differs in "
                    f"{diff}); refusing to mix them: choose another --out (nothing was changed)")
        else:
            _atomic_write(config, json.dumps(identity, indent=1, sort_keys=True))
        self.identity = identity
        self.records: dict[str, dict] = {}
        path = self.out_dir / self.RECORDS
        if path.exists():
            raw = path.read_bytes()
            good = 0
            for line in raw.splitlines(keepends=True):
                if not line.endswith(b"\n"):
                    break
                try:
                    item = json.loads(line)
                except json.JSONDecodeError:
                    break
                self.records[item["key"]] = item["data"]
                good += len(line)
            if good != len(raw):
                with open(path, "r+b") as f:
                    f.truncate(good)

    def __contains__(self, key: str) -> bool:
        return key in self.records

    def __len__(self) -> int:
        return len(self.records)

    def get(self, key: str) -> dict | None:
        return self.records.get(key)

    def append(self, key: str, data: dict) -> None:
        """Stores one record (durably) unless the key is already there."""
        if key in self.records:
            return
        line = json.dumps({"key": key, "data": data}, sort_keys=True) + "\n"
        with open(self.out_dir / self.RECORDS, "a") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.records[key] = json.loads(line)["data"]


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_text(path: str | Path, text: str) -> Path:
    """Writes a text file atomically; returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, text)
    return path


def write_json(path: str | Path, data) -> Path:
    """Writes strict, sorted JSON atomically."""
    return write_text(path, json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n")


def pending_units(store: ResultStore, tasks: Sequence[TaskSpec], runs: Sequence[RunSpec],
                 scenario_yaml: str, checkpoint: str | None, checkpoint_sha: str | None,
                 gt_trials: int = 0, difficulty: bool = False) -> list[TaskUnit]:
    """One unit per task with something missing in ``store``, sorted by environment."""
    units = []
    for task in tasks:
        todo = tuple(r for r in runs if run_key(task.index, r.key) not in store)
        need_diff = difficulty and gt_trials > 0 and difficulty_key(task.index) not in store
        if todo or need_diff:
            units.append(TaskUnit(scenario_yaml, checkpoint, checkpoint_sha, task, todo,
                                  gt_trials, need_diff))
    units.sort(key=lambda u: (u.task.env_index, u.task.index))
    return units


def run_units(store: ResultStore, units: Sequence[TaskUnit], *, executor: str = "process",
             workers: int = 2, scheduler: str | None = None, progress: bool = True,
             desc: str = "tasks", fn: Callable = run_task_unit) -> float:
    """Runs the units through the project's executor and appends their records.

    Returns:
        Wall seconds spent.
    """
    from tqdm import tqdm

    from grop_drake.parallel import make_executor, map_grouped

    start = time.perf_counter()
    if not units:
        return 0.0
    bar = tqdm(total=len(units), desc=desc, unit="task", disable=not progress,
               dynamic_ncols=True)
    kind = "serial" if executor == "serial" else executor
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        ex = stack.enter_context(make_executor(kind, max(1, workers), scheduler))
        for _, records in map_grouped(ex, fn, list(units), lanes=max(1, workers)):
            for key, data in records:
                store.append(key, data)
            bar.update(1)
    return time.perf_counter() - start


# ------------------------------------------------------------------------ disjointness
def _training_environment_seeds(meta: Mapping, train_data: str | Path | None,
                              ) -> tuple[set[int] | None, str]:
    """Environment seeds of the checkpoint's training data, and how they were found."""
    from grop_drake.dataset.collect import environment_seed

    recorded = meta.get("dataset_manifest_sha256")
    split = meta.get("split") or {}
    env_ids = sorted({int(e) for v in split.values() for e in v})
    if train_data is not None:
        from grop_drake.dataset import store
        from grop_drake.learning.data import manifest_sha256

        digest = manifest_sha256(train_data)
        if recorded is not None and digest != recorded:
            raise ExperimentError(f"--train_data {train_data} is not the checkpoint's training "
                                  f"data (manifest sha256 {digest[:12]}..., the checkpoint "
                                  f"records {str(recorded)[:12]}...)")
        manifest = store.read_manifest(train_data)
        seeds = set()
        for entry in manifest["shards"]:
            arrays = store.read_shard(Path(train_data) / entry["file"])
            if "environment_json" in arrays:
                seeds.add(int(json.loads(str(arrays["environment_json"]))["seed"]))
        params = manifest.get("params", {})
        root = params.get("seed")
        if root is not None and params.get("num_envs") is not None:
            seeds |= {environment_seed(int(root), e) for e in range(int(params["num_envs"]))}
        if not seeds:
            raise ExperimentError(f"--train_data {train_data}: no environment seeds found "
                                  f"(not a collect_dataset dataset?)")
        return seeds, (f"read from the training dataset {Path(train_data).name} (manifest "
                       f"sha256 {digest[:12]}..., matching the checkpoint): {len(seeds)} "
                       f"environment seeds (root seed {root})")
    if not env_ids:
        return None, ("the checkpoint records no environment split; checked against "
                      f"collect.environment_seed(root, e) for every root < "
                      f"{FALLBACK_TRAIN_ROOTS} and e < 100")
    hi = max(max(env_ids) + 1, 100)
    seeds = {environment_seed(r, e) for r in range(FALLBACK_TRAIN_ROOTS) for e in range(hi)}
    return seeds, (f"the checkpoint records training environment indices {env_ids[:3]}..."
                   f"{env_ids[-1]} (dataset manifest sha256 {str(recorded)[:12]}...) but not "
                   f"the dataset's root seed: checked against collect.environment_seed(root, e) "
                   f"for every root < {FALLBACK_TRAIN_ROOTS} and e < {hi} "
                   f"({len(seeds)} seeds)")


def check_eval_train_disjoint(checkpoint: str | Path | None, eval_env_seeds: Iterable[int],
                           train_data: str | Path | None = None) -> dict:
    """Verifies that no evaluation environment is a training environment.

    Args:
        checkpoint: The FCN checkpoint (its meta: dataset digest and environment split).
        eval_env_seeds: ``make_environment`` seeds of the evaluation environments.
        train_data: The checkpoint's training dataset folder, when available (its shards'
            environment seeds are compared directly).

    Returns:
        ``{"disjoint": bool, "method": str, "overlap": [...], "eval_seeds": n}``.

    Raises:
        ExperimentError: an evaluation environment is a training environment.
    """
    from grop_drake.dataset.collect import environment_seed

    eval_seeds = sorted({int(s) for s in eval_env_seeds})
    if checkpoint is None:
        meta: dict = {}
    else:
        meta = _load_model(str(checkpoint), file_sha256(checkpoint))[1]
    seeds, how = _training_environment_seeds(meta, train_data)
    if seeds is None:
        seeds = {environment_seed(r, e) for r in range(FALLBACK_TRAIN_ROOTS) for e in range(100)}
    overlap = sorted(set(eval_seeds) & seeds)
    out = {"disjoint": not overlap, "method": how, "overlap": overlap,
           "eval_seeds": len(eval_seeds),
           "namespace": f"evaluation environments: SeedSequence(({EVAL_ENV_TAG:#x}, seed, e)); "
                        f"training (collect.py): SeedSequence((0xe7a1, seed, e))"}
    if overlap:
        raise ExperimentError(f"evaluation environments {overlap} are training environments "
                              f"({how})")
    return out


# ------------------------------------------------------------------------------- statistics
def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and (population) standard deviation; (nan, nan) when empty."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std())


def summarize(records: Sequence[dict]) -> dict:
    """Aggregate of run records: counts, completion and time means/stds, seats."""
    cr = [r["completion_rate"] for r in records]
    ts = [r["time_s"] for r in records]
    nd = [r["nav_distance_m"] for r in records]
    m_cr, s_cr = mean_std(cr)
    m_t, s_t = mean_std(ts)
    m_d, _ = mean_std(nd)
    return {"tasks": len(records), "completion_rate": _r(m_cr, 4), "completion_std": _r(s_cr, 4),
            "mean_time_s": _r(m_t, 3), "time_std_s": _r(s_t, 3), "mean_nav_distance_m": _r(m_d, 3),
            "seats_set": int(sum(r["seats_set"] for r in records)),
            "seats": int(sum(len(r["seats"]) for r in records))}


def chunk_means(records: Sequence[dict], size: int = 10) -> np.ndarray:
    """(n, 2) [mean time, mean completion] of consecutive chunks of ``size`` records (a last
    partial chunk is kept when it holds at least half of ``size``)."""
    pts = []
    for i in range(0, len(records), size):
        chunk = records[i:i + size]
        if len(chunk) * 2 < size and pts:
            continue
        pts.append((np.mean([r["time_s"] for r in chunk]),
                    np.mean([r["completion_rate"] for r in chunk])))
    return np.array(pts, dtype=float).reshape(-1, 2)


def covariance_ellipse(points: np.ndarray, n_std: float = 1.0):
    """``(center, width, height, angle_deg)`` of the ``n_std`` covariance ellipse of points.

    With fewer than two points, or a singular covariance, the axes degenerate gracefully.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    center = pts.mean(axis=0) if len(pts) else np.zeros(2)
    if len(pts) < 2:
        return center, 0.0, 0.0, 0.0
    cov = np.cov(pts.T)
    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 0.0, None)
    order = np.argsort(vals)[::-1]
    vals, vecs = vals[order], vecs[:, order]
    angle = math.degrees(math.atan2(vecs[1, 0], vecs[0, 0]))
    width, height = 2 * n_std * np.sqrt(vals)
    return center, float(width), float(height), angle


# --------------------------------------------------------------------------------- CLI setup
def add_common_arguments(parser: argparse.ArgumentParser, *, seed: int = 0,
                       workers: int = 2, checkpoint: bool = True) -> None:
    """``--out --seed --workers --executor --scheduler --checkpoint --train_data --quiet`` and
    the scenario flags."""
    from grop_drake.parallel import EXECUTOR_KINDS
    from grop_drake.scenario import add_scenario_arguments

    parser.add_argument("--out", required=True,
                        help="output folder (created; a rerun resumes and skips finished "
                             "tasks)")
    parser.add_argument("--seed", type=int, default=seed, help=f"root seed (default {seed})")
    parser.add_argument("--workers", type=int, default=workers,
                        help=f"worker processes (default {workers})")
    parser.add_argument("--executor", choices=EXECUTOR_KINDS, default="process",
                        help="process (spawn pool, default), dask or serial")
    parser.add_argument("--scheduler", default=None,
                        help="dask scheduler address (default: a LocalCluster)")
    if checkpoint:
        parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT),
                            help="FCN checkpoint (default: the shipped "
                                 "grop_drake/checkpoints/fcn_small.pt)")
        parser.add_argument("--train_data", default=None,
                            help="the checkpoint's training dataset folder, if available: "
                                 "evaluation/training environment disjointness is then "
                                 "checked against its shards")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_scenario_arguments(parser)


@dataclass
class Setup:
    """Everything an experiment's main needs after parsing.

    Attributes:
        args: Parsed arguments.
        scenario: The scenario.
        scenario_yaml: Its YAML (sent to workers).
        checkpoint: Checkpoint path (None when the experiment has none).
        checkpoint_sha256: Its digest.
        checkpoint_info: ``{"path", "sha256", "mtime", "size", "metrics"}`` for reports.
    """

    args: argparse.Namespace
    scenario: object
    scenario_yaml: str
    checkpoint: str | None
    checkpoint_sha256: str | None
    checkpoint_info: dict = field(default_factory=dict)

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> Setup:
        """Loads the scenario and checks the checkpoint.

        Raises:
            ExperimentError: missing or unusable checkpoint, bad scenario.
        """
        from grop_drake.learning.checkpoint import CheckpointError
        from grop_drake.scenario import ScenarioError, dump_scenario, scenario_from_args

        try:
            scenario = scenario_from_args(args)
        except ScenarioError as e:
            raise ExperimentError(f"scenario: {e}") from e
        ckpt = getattr(args, "checkpoint", None)
        sha, info = None, {}
        if ckpt is not None:
            path = Path(ckpt)
            if not path.is_file():
                raise ExperimentError(f"checkpoint not found: {path} (train one with "
                                      f"experiments.train_fcn, or pass --checkpoint)")
            sha = file_sha256(path)
            try:
                _, meta = _load_model(str(path), sha)
            except CheckpointError as e:
                raise ExperimentError(str(e)) from e
            stat = path.stat()
            info = {"path": path.name, "sha256": sha, "size": stat.st_size,
                    "mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(stat.st_mtime)),
                    "model": getattr(meta.get("model_config"), "name", None),
                    "metrics": meta.get("metrics") or {},
                    "dataset_manifest_sha256": meta.get("dataset_manifest_sha256")}
            ckpt = str(path.resolve())
        return cls(args, scenario, dump_scenario(scenario), ckpt, sha, info)

    @property
    def scenario_sha256(self) -> str:
        return hashlib.sha256(self.scenario_yaml.encode()).hexdigest()

    def identity(self, experiment: str, **extra) -> dict:
        """The study identity for :class:`ResultStore`."""
        return {"experiment": experiment, "scenario_sha256": self.scenario_sha256,
                "checkpoint_sha256": self.checkpoint_sha256, "seed": int(self.args.seed),
                **extra}

    def run_info(self, **extra) -> dict:
        """Per-invocation facts for :func:`record_run_info` (executor, checkpoint file)."""
        a = self.args
        return {"workers": a.workers, "executor": a.executor,
                "checkpoint": {k: self.checkpoint_info.get(k) for k in
                               ("path", "sha256", "mtime", "size")} if self.checkpoint_info
                else None, **extra}

    def run(self, store: ResultStore, units: Sequence[TaskUnit], desc: str,
            fn: Callable = run_task_unit) -> float:
        """Runs units with the parsed executor settings."""
        a = self.args
        return run_units(store, units, executor=a.executor, workers=a.workers,
                        scheduler=a.scheduler, progress=not a.quiet, desc=desc, fn=fn)


def command_line(module: str, argv: Sequence[str] | None) -> str:
    """The command that reproduces this run (for reports)."""
    import shlex
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    return "python -m " + module + (" " + " ".join(shlex.quote(a) for a in args) if args else "")


def record_run_info(out_dir: str | Path, command: str, wall_s: float, computed: int,
                  extra: Mapping | None = None) -> dict:
    """Appends this invocation's wall time to ``DIR/run_info.json`` (not part of results)."""
    path = Path(out_dir) / "run_info.json"
    runs = []
    if path.exists():
        with contextlib.suppress(json.JSONDecodeError, OSError):
            runs = json.loads(path.read_text()).get("invocations", [])
    info = {"command": command, "wall_s": round(wall_s, 2), "units_computed": int(computed),
            "cpu_count": os.cpu_count(), **(dict(extra) if extra else {})}
    runs.append(info)
    write_json(path, {"invocations": runs})
    return info


def read_run_info(out_dir: str | Path) -> list[dict]:
    """The invocations recorded by :func:`record_run_info` (empty when none)."""
    path = Path(out_dir) / "run_info.json"
    try:
        return list(json.loads(path.read_text()).get("invocations", []))
    except (OSError, json.JSONDecodeError):
        return []


def markdown_table(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A GitHub markdown table."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(str(c) for c in row) + " |")
    return "\n".join(lines)


def fmt(x, nd: int = 2) -> str:
    """A number for tables (``-`` for None/nan)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"
