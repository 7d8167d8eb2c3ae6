"""Monte-Carlo feasibility heatmaps: many trials at every cell of a label grid around a target.

The building block of dataset collection (paper Sec. IV-B: a task's label is the success rate
of N trials per cell) and of every ground truth the planners and studies use (difficulty,
oracle Psi, goal-quality diagnostics). A cell's goal is its centre facing the target; trial
``k`` at cell ``(r, c)`` is ``judge.trial(..., seed=(*seed_key, r, c, k))``, so a heatmap is a
pure function of the world, the target, the grid, the seed key and the judge
(:mod:`grop_drake.trials.judge`: kinematic by default, or physics), whoever computes it.
Work travels to executors as plain-data :class:`WorkUnit` s (:func:`run_unit`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import resource
import time
from collections.abc import Iterable, Sequence
from concurrent import futures
from dataclasses import dataclass

import numpy as np

from grop_drake.feasibility.image_geometry import LabelGrid
from grop_drake.parallel import map_grouped
from grop_drake.trials.cache import cached_renderer, cached_trial_world
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import FailureReason, TrialWorld, facing_heading
from grop_drake.world.navigation import NavigationError
from grop_drake.world.scenario import LabelGridParams, Scenario
from grop_drake.world.scenario_io import dump_scenario
from grop_drake.world.scene import Environment, validate_target

__all__ = ["TrialHeatmap", "UnitResult", "WorkUnit", "compute_heatmap", "ground_truth_heatmap",
           "run_unit", "scenario_label_grid"]


def scenario_label_grid(scenario: Scenario, grid: tuple[int, int] | None = None) -> LabelGrid:
    """The scenario's label grid, optionally with (cols, rows) replaced (same pitches)."""
    g = scenario.label_grid
    cols, rows = (g.cols, g.rows) if grid is None else grid
    return LabelGrid(int(rows), int(cols), g.pitch_along, g.pitch_across)


# ---------------------------------------------------------------------------------------------
# Heatmaps.

@dataclass(frozen=True)
class TrialHeatmap:
    """Outcomes of N trials at every cell of a label grid around one target (plain arrays).

    Attributes:
        label: (rows, cols) float32 success rate.
        successes: (rows, cols) int16.
        trial_success: (rows, cols, N) bool.
        trial_reason: (rows, cols, N) int8 FailureReason.
        trial_landed: (rows, cols, N, 3) float32 landed poses x'.
        goal_theta: (rows, cols) float32 commanded headings (facing the target).
        cell_xy: (rows, cols, 2) float32 cell centres (world).
        trial_kinematic: (rows, cols, N) bool: the kinematic verdict of the same attempts,
            when the judge reports it (``both``); None otherwise.
    """

    label: np.ndarray
    successes: np.ndarray
    trial_success: np.ndarray
    trial_reason: np.ndarray
    trial_landed: np.ndarray
    goal_theta: np.ndarray
    cell_xy: np.ndarray
    trial_kinematic: np.ndarray | None = None

    @property
    def trials(self) -> int:
        return int(self.trial_success.shape[2])

    @staticmethod
    def concat(parts: Sequence[TrialHeatmap]) -> TrialHeatmap:
        """Stacks row blocks (in order) into one heatmap."""
        fields = {}
        for f in dataclasses.fields(TrialHeatmap):
            values = [getattr(p, f.name) for p in parts]
            fields[f.name] = None if any(v is None for v in values) else np.concatenate(values)
        return TrialHeatmap(**fields)


def compute_heatmap(world: TrialWorld, target: np.ndarray, grid: LabelGrid, trials: int,
                   seed_key: Sequence[int], rows: Iterable[int] | None = None,
                   shift: Sequence[float] | None = None, *,
                   judge: Judge = KINEMATIC) -> TrialHeatmap:
    """Runs ``trials`` trials at every cell (or at the given grid rows only).

    Cell ``(r, c)``'s goal is its centre (``grid.cell_positions(target, shift)``), facing the
    target; trial ``k`` is seeded with ``(*seed_key, r, c, k)``. A goal outside the navigation
    map counts as NAVIGATION_BLOCKED (landed = goal), so grids of any extent work.

    Args:
        world: The environment's TrialWorld.
        target: Target y, (3,).
        grid: The label grid (any resolution or extent).
        trials: N >= 1.
        seed_key: Prefix of every trial seed (e.g. ``task_seed_key(seed, env, task)``).
        rows: Grid rows to compute (a block, for parallel ground truth); default all.
        shift: Translation [dx, dy] of the whole grid (world metres); default none.
        judge: Who decides each trial (default the kinematic model).

    Returns:
        The heatmap of the selected rows, in the order given.
    """
    if int(trials) < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    target = validate_target(world.environment, target)
    rows = list(range(grid.rows)) if rows is None else [int(r) for r in rows]
    key = tuple(int(v) for v in seed_key)
    cells = grid.cell_positions(target, shift)[rows]
    n_rows, n_cols = len(rows), grid.cols
    success = np.zeros((n_rows, n_cols, trials), dtype=bool)
    reason = np.zeros((n_rows, n_cols, trials), dtype=np.int8)
    landed = np.zeros((n_rows, n_cols, trials, 3), dtype=np.float32)
    kinematic = (np.zeros((n_rows, n_cols, trials), dtype=bool) if judge.reports_kinematic
                 else None)
    theta = np.zeros((n_rows, n_cols), dtype=np.float32)
    for i, r in enumerate(rows):
        for c in range(n_cols):
            xy = cells[i, c]
            goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
            theta[i, c] = goal[2]
            if not _goal_navigable(world, goal):
                # run_trial's first check, and it does not depend on the seed: every trial
                # of the cell is NAVIGATION_BLOCKED (landed = goal).
                reason[i, c, :] = FailureReason.NAVIGATION_BLOCKED
                landed[i, c, :] = goal
                continue
            for k in range(trials):
                try:
                    outcome = judge.trial(world, target, goal, (*key, r, c, k))
                except NavigationError:  # Goal off the map: not navigable.
                    success[i, c, k] = False
                    reason[i, c, k] = FailureReason.NAVIGATION_BLOCKED
                    landed[i, c, k] = goal
                    continue
                success[i, c, k] = outcome.success
                reason[i, c, k] = int(outcome.reason)
                landed[i, c, k] = outcome.landed
                if kinematic is not None:
                    kinematic[i, c, k] = bool(outcome.kinematic_success)
    successes = success.sum(axis=2).astype(np.int16)
    return TrialHeatmap(label=(successes / np.float32(trials)).astype(np.float32),
                   successes=successes, trial_success=success, trial_reason=reason,
                   trial_landed=landed, goal_theta=theta, cell_xy=cells.astype(np.float32),
                   trial_kinematic=kinematic)


def _goal_navigable(world: TrialWorld, goal: np.ndarray) -> bool:
    """run_trial's navigation check of a goal from the world's start (False off the map)."""
    if not bool(world.occupancy.grid.inside(goal[:2])):
        return False
    free, distance = world.goal_check(world.start, goal)
    return bool(free) and math.isfinite(distance)


@dataclass(frozen=True)
class WorkUnit:
    """Plain-data description of one unit of work (crosses process boundaries).

    Attributes:
        scenario_yaml: ``dump_scenario(scenario)``.
        environment_json: ``environment.to_json()``.
        target: Target y.
        grid: (rows, cols, pitch_along, pitch_across).
        trials: N.
        seed_key: Trial seed prefix.
        rows: Grid rows to run (None: all).
        render: Also render IM^y.
        env_index, task_index: Identify the task.
        shift: Translation [dx, dy] of the grid's cells (world metres).
        judge: Who decides each trial (:mod:`grop_drake.trials.judge`).
    """

    scenario_yaml: str
    environment_json: str
    target: tuple[float, float, float]
    grid: tuple[int, int, float, float]
    trials: int
    seed_key: tuple[int, ...]
    rows: tuple[int, ...] | None = None
    render: bool = False
    env_index: int = 0
    task_index: int = 0
    shift: tuple[float, float] = (0.0, 0.0)
    judge: Judge = KINEMATIC


@dataclass(frozen=True)
class UnitResult:
    """What a worker sends back: the heatmap, the image if asked, and resource use."""

    heatmap: TrialHeatmap
    image: np.ndarray | None
    pid: int
    peak_rss_mib: float
    seconds: float
    cpu_seconds: float


def run_unit(unit: WorkUnit) -> UnitResult:
    """Worker entry point: runs a WorkUnit on this process's cached world."""
    start, cpu = time.perf_counter(), time.process_time()
    world = cached_trial_world(unit.scenario_yaml, unit.environment_json)
    image = None
    if unit.render:
        image = cached_renderer(unit.scenario_yaml, unit.environment_json).render(
            np.asarray(unit.target))
    heatmap = compute_heatmap(world, np.asarray(unit.target), LabelGrid(*unit.grid),
                             unit.trials, unit.seed_key, unit.rows, unit.shift,
                             judge=unit.judge)
    return UnitResult(heatmap, image, os.getpid(), _peak_rss_mib(), time.perf_counter() - start,
                      time.process_time() - cpu)


def _peak_rss_mib() -> float:
    # ru_maxrss is in KiB on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def ground_truth_heatmap(scenario: Scenario, environment: Environment, target: np.ndarray,
                       trials: int, grid: LabelGrid | LabelGridParams | None = None,
                       seed: int | Sequence[int] = 0, *,
                       executor: futures.Executor | None = None, lanes: int = 1,
                       judge: Judge = KINEMATIC) -> TrialHeatmap:
    """Dense ground truth: ``trials`` trials at every cell of any grid around ``target``.

    Uses the same trial machinery as dataset collection. Passing a dataset task's
    ``task_seed_key(seed, env, task)`` as ``seed`` reproduces (and with more trials extends)
    that task's label; for ground truth independent of the training labels use another key,
    e.g. ``(*task_seed_key(seed, env, task), 1)``.

    Args:
        scenario: The scenario.
        environment: The chair configuration.
        target: Target y, (3,) (or (2,): the table top height is used).
        trials: Trials per cell (e.g. 50).
        grid: Grid (a LabelGrid, or LabelGridParams e.g. with finer pitches); default the
            scenario's.
        seed: Trial seed prefix (an int or a tuple of ints >= 0).
        executor: Optional executor: the grid rows are then run in parallel, one unit each.
        lanes: Units in flight (the executor's worker count).
        judge: Who decides each trial (default the kinematic model).

    Returns:
        The TrialHeatmap.
    """
    if grid is None:
        grid = scenario_label_grid(scenario)
    elif isinstance(grid, LabelGridParams):
        grid = LabelGrid(grid.rows, grid.cols, grid.pitch_along, grid.pitch_across)
    if grid.rows < 1 or grid.cols < 1:
        raise ValueError(f"grid must have rows, cols >= 1, got {grid}")
    target = np.asarray(target, dtype=float).reshape(-1)
    if target.shape == (2,):
        target = np.append(target, environment.table.top_z)
    key = (int(seed),) if isinstance(seed, int | np.integer) else tuple(int(v) for v in seed)
    scenario_yaml, env_json = dump_scenario(scenario), environment.to_json()
    if executor is None:
        return compute_heatmap(cached_trial_world(scenario_yaml, env_json), target, grid, trials,
                              key, judge=judge)
    units = [WorkUnit(scenario_yaml, env_json, tuple(map(float, target)),
                      dataclasses.astuple(grid),
                      int(trials), key, rows=(r,), judge=judge) for r in range(grid.rows)]
    parts: list[TrialHeatmap | None] = [None] * len(units)
    for index, result in map_grouped(executor, run_unit, units, lanes=lanes):
        parts[index] = result.heatmap
    return TrialHeatmap.concat(parts)
