"""Planning and executing tasks with methods, in workers, into the result store.

Work is cut into one :class:`TaskUnit` per task (all requested method configurations of that
task plus, if asked, its ground-truth difficulty); units travel as plain data to the
executor's workers (:func:`grop_drake.parallel.make_executor`), which build the TrialWorld,
the renderer and the FCN once per process and environment (:class:`~.context.Context`). The
parent alone appends each finished record to the :class:`~.store.ResultStore`, so a rerun
skips what is done and gives the same results.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent import futures
from dataclasses import dataclass
from pathlib import Path

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.methods import Psi, get_method, select_psi
from grop_drake.evaluation.records import RunRecord, rounded
from grop_drake.evaluation.store import ResultStore, StudyError
from grop_drake.evaluation.tasks import TaskSpec
from grop_drake.evaluation.truth import (
    ground_truth_feasibility,
    ground_truth_heatmaps,
    ground_truth_scores,
    task_difficulty,
)
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.parallel import make_executor, map_grouped
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FeasibilityEvaluator, FixedEvaluator
from grop_drake.planning.execution import ExecutionResult, execute_plan
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.plans import GropResult
from grop_drake.planning.replanning import ClosedLoopGrop, ClosedLoopResult
from grop_drake.task_planning import TaskDescription, TaskPlanner
from grop_drake.trials.judge import KINEMATIC, Judge

__all__ = ["ExecutorSettings", "RunSpec", "TaskUnit", "difficulty_key",
           "pending_units", "plan_and_execute", "run_key", "run_task", "run_task_unit",
           "run_units"]


@dataclass(frozen=True)
class RunSpec:
    """One method configuration to run on a task: the planner configuration is resolved here,
    once, and everything below takes it (nothing below has a default of its own).

    Attributes:
        method: A name of :data:`~grop_drake.evaluation.methods.METHODS` (its Psi, its loop,
            its record name).
        velocity: Base speed (m/s): the cost model's and the execution time's.
        config: The planner configuration (default: the method's own,
            ``METHODS[method].planner``; a study's R is ``config.replace(R=...)``).
        label: Record key (default ``method``).
    """

    method: str
    velocity: float
    config: PlannerConfig | None = None
    label: str = ""

    def __post_init__(self) -> None:
        method = get_method(self.method)  # raises KeyError naming the known methods
        if not (math.isfinite(self.velocity) and self.velocity > 0):
            raise ValueError(f"velocity must be a finite number > 0, got {self.velocity}")
        if self.config is None:
            object.__setattr__(self, "config", method.planner)
        elif not isinstance(self.config, PlannerConfig):
            raise TypeError(f"config must be a PlannerConfig, got {type(self.config).__name__}")

    @classmethod
    def with_success_bonus(cls, method: str, velocity: float, R: float, label: str = "") -> RunSpec:
        """``method``'s own configuration with the success bonus ``R``."""
        return cls(method, velocity, get_method(method).planner.replace(R=float(R)), label)

    @property
    def key(self) -> str:
        return self.label or self.method

    @property
    def R(self) -> float:
        return self.config.R


@dataclass(frozen=True)
class ExecutorSettings:
    """Where the work units run (see :func:`grop_drake.parallel.make_executor`)."""

    kind: str = "process"
    workers: int = 2
    scheduler: str | None = None
    progress: bool = True


def plan_and_execute(run: RunSpec, task: TaskSpec, context: Context, *,
                     evaluator: FeasibilityEvaluator | None = None,
                     record_paths: bool = False, task_planner: TaskPlanner | None = None
                     ) -> tuple[GropResult | ClosedLoopResult, ExecutionResult, float]:
    """Plans ``task`` with ``run``'s method and configuration and executes p* in the true world.

    Args:
        run: The method, its planner configuration and the base speed (m/s).
        task: The task.
        context: The environment's context.
        evaluator: Psi to plan with (default: the method's own: the context's FCN, or the
            uniform one); oracle methods must be given theirs.
        record_paths: Record driven paths (figures).
        task_planner: Plnr^t to share between the methods of a task (and its memo of the
            task's plans).

    Returns:
        ``(result, execution, planning_seconds)``; for closed-loop methods ``result`` is the
        :class:`~grop_drake.planning.replanning.ClosedLoopResult` and ``execution`` its
        ExecutionResult view.
    """
    method, velocity = get_method(run.method), run.velocity
    cost_model = CostModel(velocity=float(velocity))
    if evaluator is None:
        if method.psi is Psi.ORACLE:
            raise ValueError(f"method {method.name!r} plans with ground-truth heatmaps: pass "
                             f"them as the evaluator")
        evaluator = select_psi(
            method, learned=context.fcn_evaluator() if method.uses_fcn else None,
            uniform=context.uniform_evaluator(),
            irm=context.irm_evaluator() if method.psi is Psi.IRM else None)
    geometry = LocationGeometry(context.world, task.target_map())
    description = TaskDescription.for_targets(task.names)
    start = time.perf_counter()
    if method.closed_loop:
        loop = ClosedLoopGrop(run.config, cost_model, task.plan_seed, task_planner=task_planner,
                              name=method.name)
        closed = loop.run(context.world, evaluator, description, geometry.targets,
                          task.exec_seed, velocity=velocity, record_paths=record_paths,
                          judge=context.judge)
        return closed, closed.execution(), time.perf_counter() - start
    planner = Grop(evaluator, cost_model, run.config, task.plan_seed, task_planner=task_planner)
    result = planner.plan(description, geometry)
    seconds = time.perf_counter() - start
    execution = execute_plan(context.world, result, task.exec_seed, record_paths=record_paths,
                             judge=context.judge)
    return result, dataclasses.replace(execution, velocity=float(velocity)), seconds


def run_task(run: RunSpec, task: TaskSpec, context: Context, *,
             evaluator: FeasibilityEvaluator | None = None,
             gt: Mapping | None = None, task_planner: TaskPlanner | None = None
             ) -> RunRecord:
    """Plans and executes one task; returns its :class:`RunRecord`.

    Args:
        run: The method, its planner configuration and the base speed (m/s).
        task: The task.
        context: The environment's context (world, FCN).
        evaluator: Psi to plan with (see :func:`plan_and_execute`).
        gt: Target -> ground-truth :class:`~grop_drake.feasibility.heatmap.Heatmap`; fills the
            ``gt_*`` fields (:func:`~.truth.ground_truth_scores`).
        task_planner: Plnr^t to share (see :func:`plan_and_execute`).
    """
    method, velocity = get_method(run.method), run.velocity
    result, execution, seconds = plan_and_execute(run, task, context, evaluator=evaluator,
                                                  task_planner=task_planner)
    if isinstance(result, ClosedLoopResult):
        first = result.rounds[0].result
        seats = result.seats
        attempts = [[a.target_name, a.pair.location.side, bool(a.success)]
                    for a in result.unload_attempts]
        unloads = result.unload_attempts
        completion = result.completion_rate
        replans = len(result.rounds)
    else:
        first = result
        seats = execution.seats
        attempts = [[a.target_name, a.pair.location.side, bool(a.success)]
                    for a in execution.unloads]
        unloads = execution.unloads
        completion = execution.completion_rate
        replans = 1
    sides = {t: s for t, s, _ in attempts}
    order = list(dict.fromkeys(t for t, _, _ in attempts))
    reasons = {a.target_name: a.reason for a in execution.unloads}
    unload_fea = {a.target_name: rounded(a.predicted_feasibility) for a in execution.unloads}
    best = first.best_plan
    world = context.world
    side_dist: dict[str, dict[str, float | None]] = {}
    for (t, s), goal in sorted(first.side_goals.items()):
        d = world.navigator.distance(world.start, goal) if goal is not None else math.inf
        side_dist.setdefault(t, {})[s] = rounded(d, 3)
    far = 0
    for t, s in sides.items():
        d = side_dist.get(t, {})
        other = [v for k, v in d.items() if k != s]
        mine = d.get(s)
        if mine is not None and other and other[0] is not None and mine > other[0]:
            far += 1
    side_fea: dict[str, dict[str, float | None]] = {}
    if method.psi is not Psi.UNIFORM:
        for (t, s), f in sorted(first.side_feasibility.items()):
            side_fea.setdefault(t, {})[s] = rounded(f)
    record = RunRecord(
        task=task.index, env_index=task.env_index, method=method.name,
        velocity=float(velocity), R=float(run.R), completion_rate=rounded(completion),
        seats_set=int(sum(seats.values())), time_s=rounded(execution.total_time),
        nav_distance_m=rounded(execution.nav_distance), arm_time_s=rounded(execution.arm_time),
        sides=sides, order=order, F=rounded(best.F), C=rounded(best.C), U=rounded(best.U),
        unload_fea=unload_fea, side_feasibility=side_fea, side_distance_m=side_dist,
        far_sides=far, seats={t: bool(v) for t, v in seats.items()}, reasons=reasons,
        replans=replans, attempts=attempts, planning_s=round(seconds, 4),
        judge=context.judge.name, kinematic_seats=_kinematic_seats(context, seats, unloads))
    if gt is not None:
        record = dataclasses.replace(record, **ground_truth_scores(record, execution, gt,
                                                                   context, task))
    return record


def _kinematic_seats(context: Context, seats: Mapping[str, bool],
                     unloads: Sequence) -> dict[str, bool] | None:
    """Target -> whether the kinematic judge set its seat on the same attempts (a seat is
    set by its last successful attempt; judge ``both`` only, else None)."""
    if not context.judge.reports_kinematic:
        return None
    out = {t: False for t in seats}
    for a in unloads:
        if a.kinematic_success:
            out[a.target_name] = True
    return out


# ------------------------------------------------------------------------------ work units
@dataclass(frozen=True)
class TaskUnit:
    """Plain-data work unit: some runs and optionally the difficulty of one task.

    Attributes:
        scenario_yaml: ``dump_scenario(scenario)``.
        checkpoint: The FCN checkpoint (None: no FCN).
        task: The task.
        runs: The method configurations still to run.
        gt_trials: Trials per cell of the ground-truth heatmaps (0: none). They give the
            difficulty, the oracle methods' Psi and the ``gt_*`` fields of records.
        need_difficulty: Also return the difficulty record.
        cache_dir: The study's cache folder (:attr:`~.context.Context.cache_dir`; None: none).
            Caches change no record, so it is no part of the study's identity.
        judge: Who decides every attempt (:mod:`grop_drake.trials.judge`).
    """

    scenario_yaml: str
    checkpoint: CheckpointRef | None
    task: TaskSpec
    runs: tuple[RunSpec, ...] = ()
    gt_trials: int = 0
    need_difficulty: bool = False
    cache_dir: Path | None = None
    judge: Judge = KINEMATIC


def run_key(task_index: int, label: str) -> str:
    """Record key of one method run on one task."""
    return f"run/{int(task_index)}/{label}"


def difficulty_key(task_index: int) -> str:
    """Record key of a task's difficulty."""
    return f"difficulty/{int(task_index)}"


def run_task_unit(unit: TaskUnit) -> list[tuple[str, dict]]:
    """Worker entry point: ``[(record key, record JSON), ...]`` for one unit.

    Shared by every method of the task: the FCN heatmaps (and ground-truth heatmaps) of its
    targets, its task plans (one :class:`~grop_drake.task_planning.TaskPlanner`), and, through
    the world's memo (:func:`~grop_drake.trials.cached_trial`), every trial two methods both run
    (the same goal with the same seed) -- so sharing changes no record.
    """
    context = Context.get(unit.scenario_yaml, unit.task.environment_json, unit.checkpoint,
                          unit.cache_dir, unit.judge)
    out: list[tuple[str, dict]] = []
    fcn = context.fcn_evaluator() if unit.checkpoint is not None else None
    uniform = context.uniform_evaluator()
    irm = context.irm_evaluator()  # cheap: the map's nodes are built on first use
    task_planner = TaskPlanner()
    gt = oracle = None
    if unit.gt_trials > 0:
        labels = ground_truth_heatmaps(unit.task, context, unit.gt_trials)
        gt = ground_truth_feasibility(unit.task, context, labels)
        oracle = FixedEvaluator(gt.values())
        if unit.need_difficulty:
            record = task_difficulty(unit.task, context, unit.gt_trials, labels, fcn)
            out.append((difficulty_key(unit.task.index), record.to_json()))
    for run in unit.runs:
        evaluator = select_psi(get_method(run.method), learned=fcn, uniform=uniform, irm=irm,
                               oracle=oracle)
        record = run_task(run, unit.task, context, evaluator=evaluator, gt=gt,
                          task_planner=task_planner)
        out.append((run_key(unit.task.index, run.key), record.to_json()))
    return out


def pending_units(store: ResultStore, tasks: Sequence[TaskSpec], runs: Sequence[RunSpec],
                  scenario_yaml: str, checkpoint: CheckpointRef | None, gt_trials: int = 0,
                  difficulty: bool = False, cache_dir: Path | None = None,
                  judge: Judge = KINEMATIC) -> list[TaskUnit]:
    """One unit per task with something missing in ``store``, sorted by environment
    (``cache_dir``, ``judge``: the units' :attr:`TaskUnit.cache_dir` and
    :attr:`TaskUnit.judge`)."""
    units = []
    for task in tasks:
        todo = tuple(r for r in runs if run_key(task.index, r.key) not in store)
        need_diff = difficulty and gt_trials > 0 and difficulty_key(task.index) not in store
        if todo or need_diff:
            units.append(TaskUnit(scenario_yaml, checkpoint, task, todo, gt_trials, need_diff,
                                  cache_dir, judge))
    units.sort(key=lambda u: (u.task.env_index, u.task.index))
    return units


def run_units(store: ResultStore, units: Sequence[TaskUnit], settings: ExecutorSettings,
              desc: str = "tasks", fn: Callable = run_task_unit) -> float:
    """Runs the units through the project's executor and appends their records.

    Returns:
        Wall seconds spent.
    """
    from tqdm import tqdm


    start = time.perf_counter()
    if not units:
        return 0.0
    bar = tqdm(total=len(units), desc=desc, unit="task", disable=not settings.progress,
               dynamic_ncols=True)
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        # Never more workers than units: each spawned process costs seconds and a Drake world.
        workers = max(1, min(settings.workers, len(units)))
        ex = stack.enter_context(make_executor(settings.kind, workers, settings.scheduler))
        try:
            for _, records in map_grouped(ex, fn, list(units), lanes=workers):
                for key, data in records:
                    store.append(key, data)
                bar.update(1)
        except futures.BrokenExecutor as e:
            # A worker killed (OOM killer, kill -9) is the machine's situation, not a bug:
            # every record finished so far is in the store, so say how to continue.
            raise StudyError(f"a worker process died ({type(e).__name__}: {e}); the "
                             f"{len(store)} records in {store.out_dir} are kept: rerun the "
                             f"same command with --resume to continue") from e
    return time.perf_counter() - start


def record_of(store: ResultStore, task_index: int, label: str) -> RunRecord:
    """The stored run record of a task and a run label."""
    return RunRecord.from_json(store.get(run_key(task_index, label)))
