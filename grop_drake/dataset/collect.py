"""Feasibility data collection (paper Sec. IV-B) and dense ground-truth heatmaps.

A *task* is (environment, target y); a *trial* navigates to a label-grid cell x (facing y)
and tries to unload at y. Every cell gets N trials; the success rate is the label heatmap.
Randomness derives from ``seed`` and indices only:

* environment ``e``: ``make_environment(scenario, environment_seed(seed, e))``;
* target of task ``t``: ``sample_targets(env, 1, target_seed(seed, e, t))[0]``;
* trial ``k`` at cell ``(r, c)``: ``run_trial(..., seed=(seed, e, t, r, c, k))``, i.e.
  ``(*seed_key, r, c, k)`` with ``seed_key = task_seed_key(seed, e, t)``.

So results never depend on which worker ran what, and any subset (a resumed run) is
reproducible. The work unit is one task (render IM^y + rows x cols x N trials), or a block of
grid rows for ground truth; workers receive plain data and build the Drake world once per
environment (:mod:`grop_drake.parallel`); the parent alone writes shards.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import importlib.metadata
import os
import resource
import subprocess
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent import futures
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import grop_drake
from grop_drake.dataset import store
from grop_drake.image_geometry import LabelGrid, geometry_from_scenario
from grop_drake.navigation import NavigationError
from grop_drake.parallel import (
    cached_renderer,
    cached_trial_world,
    map_grouped,
)
from grop_drake.scenario import LabelGridParams, Scenario, dump_scenario
from grop_drake.scene import Environment, make_environment, sample_targets
from grop_drake.trial import FailureReason, TrialWorld, facing_heading, run_trial

# Domain tags keep the environment and target seed streams apart (SeedSequence ignores
# trailing zero words, so (seed, e) alone would equal (seed, e, 0)).
_ENV_TAG = 0xE7A1
_TARGET_TAG = 0x7A26
#: Successes are stored as int16.
MAX_TRIALS = 32767


class CollectionError(RuntimeError):
    """Collection stopped; the message says what happened and that a rerun resumes."""


@dataclass(frozen=True)
class CollectParams:
    """What a dataset is made of (the manifest's ``params``).

    Attributes:
        num_envs: Random environments.
        tasks_per_env: Targets per environment.
        grid: Label grid (cols, rows); the pitches come from the scenario.
        trials: Trials N per cell.
        seed: Root seed (>= 0).
    """

    num_envs: int = 10
    tasks_per_env: int = 10
    grid: tuple[int, int] = (24, 8)
    trials: int = 5
    seed: int = 0

    def validate(self) -> CollectParams:
        """Raises ValueError naming the first bad value; returns self."""
        cols, rows = self.grid
        for name, value in (("num_envs", self.num_envs), ("tasks_per_env", self.tasks_per_env),
                            ("grid cols", cols), ("grid rows", rows), ("trials", self.trials)):
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.trials > MAX_TRIALS:
            raise ValueError(f"trials must be <= {MAX_TRIALS}, got {self.trials}")
        if int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        return self

    def to_manifest(self) -> dict:
        cols, rows = self.grid
        return {"num_envs": int(self.num_envs), "tasks_per_env": int(self.tasks_per_env),
                "grid": {"cols": int(cols), "rows": int(rows)}, "trials": int(self.trials),
                "seed": int(self.seed)}


def environment_seed(seed: int, env_index: int) -> int:
    """The ``make_environment`` seed of environment ``env_index``."""
    return int(np.random.SeedSequence((_ENV_TAG, int(seed), int(env_index)))
               .generate_state(1)[0])


def target_seed(seed: int, env_index: int, task_index: int) -> int:
    """The ``sample_targets`` seed of task ``task_index`` of environment ``env_index``."""
    return int(np.random.SeedSequence((_TARGET_TAG, int(seed), int(env_index), int(task_index)))
               .generate_state(1)[0])


def task_seed_key(seed: int, env_index: int, task_index: int) -> tuple[int, int, int]:
    """The prefix of the trial seeds of a task: trial seeds are ``(*key, r, c, k)``."""
    return int(seed), int(env_index), int(task_index)


def dataset_environment(scenario: Scenario, seed: int, env_index: int) -> Environment:
    """Environment ``env_index`` of the dataset with root ``seed``."""
    return make_environment(scenario, environment_seed(seed, env_index))


def dataset_target(environment: Environment, seed: int, env_index: int,
                  task_index: int) -> np.ndarray:
    """Target y (3,) of task ``task_index`` in ``environment`` (= environment ``env_index``)."""
    return sample_targets(environment, 1, target_seed(seed, env_index, task_index))[0]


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
    """

    label: np.ndarray
    successes: np.ndarray
    trial_success: np.ndarray
    trial_reason: np.ndarray
    trial_landed: np.ndarray
    goal_theta: np.ndarray
    cell_xy: np.ndarray

    @property
    def trials(self) -> int:
        return int(self.trial_success.shape[2])

    @staticmethod
    def concat(parts: Sequence[TrialHeatmap]) -> TrialHeatmap:
        """Stacks row blocks (in order) into one heatmap."""
        return TrialHeatmap(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                          for f in dataclasses.fields(TrialHeatmap)})


def compute_heatmap(world: TrialWorld, target: np.ndarray, grid: LabelGrid, trials: int,
                   seed_key: Sequence[int], rows: Iterable[int] | None = None) -> TrialHeatmap:
    """Runs ``trials`` trials at every cell (or at the given grid rows only).

    Cell ``(r, c)``'s goal is its centre, facing the target; trial ``k`` is seeded with
    ``(*seed_key, r, c, k)``. A goal outside the navigation map counts as
    NAVIGATION_BLOCKED (landed = goal), so grids of any extent work.

    Args:
        world: The environment's TrialWorld.
        target: Target y, (3,).
        grid: The label grid (any resolution or extent).
        trials: N >= 1.
        seed_key: Prefix of every trial seed (e.g. ``task_seed_key(seed, env, task)``).
        rows: Grid rows to compute (a block, for parallel ground truth); default all.

    Returns:
        The heatmap of the selected rows, in the order given.
    """
    if int(trials) < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    target = np.asarray(target, dtype=float)
    rows = list(range(grid.rows)) if rows is None else [int(r) for r in rows]
    key = tuple(int(v) for v in seed_key)
    cells = grid.cell_positions(target)[rows]
    n_rows, n_cols = len(rows), grid.cols
    success = np.zeros((n_rows, n_cols, trials), dtype=bool)
    reason = np.zeros((n_rows, n_cols, trials), dtype=np.int8)
    landed = np.zeros((n_rows, n_cols, trials, 3), dtype=np.float32)
    theta = np.zeros((n_rows, n_cols), dtype=np.float32)
    for i, r in enumerate(rows):
        for c in range(n_cols):
            xy = cells[i, c]
            goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
            theta[i, c] = goal[2]
            for k in range(trials):
                try:
                    outcome = run_trial(world, target, goal, (*key, r, c, k))
                except NavigationError:  # Goal off the map: not navigable.
                    success[i, c, k] = False
                    reason[i, c, k] = FailureReason.NAVIGATION_BLOCKED
                    landed[i, c, k] = goal
                    continue
                success[i, c, k] = outcome.success
                reason[i, c, k] = int(outcome.reason)
                landed[i, c, k] = outcome.landed
    successes = success.sum(axis=2).astype(np.int16)
    return TrialHeatmap(label=(successes / np.float32(trials)).astype(np.float32),
                   successes=successes, trial_success=success, trial_reason=reason,
                   trial_landed=landed, goal_theta=theta, cell_xy=cells.astype(np.float32))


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
                             unit.trials, unit.seed_key, unit.rows)
    return UnitResult(heatmap, image, os.getpid(), _peak_rss_mib(), time.perf_counter() - start,
                      time.process_time() - cpu)


def _peak_rss_mib() -> float:
    # ru_maxrss is in KiB on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _grid_tuple(grid: LabelGrid) -> tuple[int, int, float, float]:
    return (grid.rows, grid.cols, grid.pitch_along, grid.pitch_across)


def ground_truth_heatmap(scenario: Scenario, environment: Environment, target: np.ndarray,
                       trials: int, grid: LabelGrid | LabelGridParams | None = None,
                       seed: int | Sequence[int] = 0, *,
                       executor: futures.Executor | None = None, lanes: int = 1) -> TrialHeatmap:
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
                              key)
    units = [WorkUnit(scenario_yaml, env_json, tuple(map(float, target)), _grid_tuple(grid),
                      int(trials), key, rows=(r,)) for r in range(grid.rows)]
    parts: list[TrialHeatmap | None] = [None] * len(units)
    for index, result in map_grouped(executor, run_unit, units, lanes=lanes):
        parts[index] = result.heatmap
    return TrialHeatmap.concat(parts)


# ---------------------------------------------------------------------------------------------
# Dataset collection.

@dataclass
class CollectSummary:
    """End-of-run figures.

    Attributes:
        tasks: Tasks in the dataset now.
        trials: Trials in the dataset now.
        computed_tasks: Tasks computed by this run (the rest were already on disk).
        computed_trials: Trials run by this run.
        wall_s: Wall time of this run (s).
        trials_per_s: computed_trials / wall_s.
        mean_label: Mean success rate over every cell of the dataset.
        failure_reasons: Trial count per FailureReason name (NONE = success).
        peak_worker_rss_mib: Peak resident memory per worker process id (MiB).
        out_dir: The dataset directory.
    """

    tasks: int
    trials: int
    computed_tasks: int
    computed_trials: int
    wall_s: float
    trials_per_s: float
    mean_label: float
    failure_reasons: dict[str, int]
    peak_worker_rss_mib: dict[int, float]
    out_dir: str

    def to_json(self) -> dict:
        """The ``--json`` object."""
        return {"tasks": self.tasks, "trials": self.trials, "wall_s": round(self.wall_s, 3),
                "trials_per_s": round(self.trials_per_s, 1),
                "mean_label": round(self.mean_label, 6), "failure_reasons": self.failure_reasons,
                "computed_tasks": self.computed_tasks, "computed_trials": self.computed_trials,
                "peak_worker_rss_mib": round(max(self.peak_worker_rss_mib.values(), default=0.0),
                                             1)}

    def format(self) -> str:
        total = max(sum(self.failure_reasons.values()), 1)
        hist = ", ".join(f"{k}: {v} ({v / total:.1%})" for k, v in self.failure_reasons.items())
        rss = max(self.peak_worker_rss_mib.values(), default=0.0)
        return (f"{self.out_dir}: {self.tasks} tasks, {self.trials} trials "
                f"({self.computed_tasks} tasks computed now, {self.computed_trials} trials in "
                f"{self.wall_s:.1f} s = {self.trials_per_s:.0f} trials/s)\n"
                f"success rate (mean label) {self.mean_label:.3f}; outcomes: {hist}\n"
                f"peak worker RSS {rss:.0f} MiB over {len(self.peak_worker_rss_mib)} process(es)")


@dataclass
class CollectionPlan:
    """A validated output directory and the work still to do there.

    Attributes:
        out_dir: The dataset directory.
        manifest: The manifest as it is on disk now (verified shards only).
        pending: Work units of the tasks whose shards are missing or bad.
        notes: What was found (re-done shards, stale temporary files), for the log.
    """

    out_dir: Path
    manifest: dict
    pending: list[WorkUnit]
    notes: list[str]

    @property
    def pending_trials(self) -> int:
        return sum(_unit_trials(u) for u in self.pending)


def _unit_trials(unit: WorkUnit) -> int:
    rows = unit.grid[0] if unit.rows is None else len(unit.rows)
    return rows * unit.grid[1] * unit.trials


def code_version() -> str:
    """``grop_drake.__version__`` plus ``git describe`` when available (never fails)."""
    version = grop_drake.__version__
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--tags"],
                             cwd=Path(grop_drake.__file__).parent, capture_output=True,
                             text=True, timeout=10, check=False)
        if out.returncode == 0 and out.stdout.strip():
            version += "+" + out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return version


def drake_version() -> str:
    import pydrake

    version = getattr(pydrake, "__version__", None)
    if version:
        return str(version)
    try:
        return importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _task_units(scenario: Scenario, params: CollectParams) -> list[WorkUnit]:
    scenario_yaml = dump_scenario(scenario)
    grid = _grid_tuple(scenario_label_grid(scenario, params.grid))
    units = []
    for e in range(params.num_envs):
        env = dataset_environment(scenario, params.seed, e)
        env_json = env.to_json()
        for t in range(params.tasks_per_env):
            target = dataset_target(env, params.seed, e, t)
            units.append(WorkUnit(scenario_yaml, env_json, tuple(map(float, target)), grid,
                                  params.trials, task_seed_key(params.seed, e, t), render=True,
                                  env_index=e, task_index=t))
    return units


def _is_our_temp(name: str) -> bool:
    return name.startswith(".") and name.endswith(".tmp")


def prepare_collection(out_dir: str | Path, scenario: Scenario,
                      params: CollectParams) -> CollectionPlan:
    """Checks the output directory and lists the tasks still to compute.

    A new or empty directory gets a manifest with no shards. A directory holding this same
    dataset (params and scenario) is resumed: shards whose size and sha256 match the manifest
    are kept, missing, truncated or modified ones (and shards the manifest does not list yet)
    are computed again.

    Raises:
        ValueError: invalid params.
        DatasetError: the directory holds something else (another dataset, a corrupt
            manifest, unrelated files); nothing is changed then.
    """
    params.validate()
    out_dir = Path(out_dir)
    scenario_yaml = dump_scenario(scenario)
    wanted = params.to_manifest()
    notes: list[str] = []
    if out_dir.exists() and not out_dir.is_dir():
        raise store.DatasetError(f"{out_dir} exists and is not a directory")
    manifest_path = out_dir / store.MANIFEST
    if manifest_path.exists():
        manifest = store.read_manifest(out_dir)
        if manifest["params"] != wanted:
            diff = {k: (manifest["params"].get(k), wanted[k]) for k in wanted
                    if manifest["params"].get(k) != wanted[k]}
            raise store.DatasetError(
                f"{out_dir} holds a dataset with other params (existing vs this run: {diff}); "
                f"refusing to mix them: choose another --out (nothing was changed)")
        if manifest["scenario_sha256"] != store.sha256_hex(scenario_yaml.encode()):
            raise store.DatasetError(
                f"{out_dir} holds a dataset of another scenario (sha256 "
                f"{manifest['scenario_sha256'][:12]}...); refusing to mix them: choose another "
                f"--out (nothing was changed)")
        if manifest.get("drake_version") != drake_version():
            notes.append(f"note: dataset started with Drake {manifest.get('drake_version')}, "
                         f"this is {drake_version()}")
        good = []
        for entry in manifest["shards"]:
            problem = store.verify_shard(out_dir, entry)
            if problem is None:
                good.append(entry)
            else:
                notes.append(f"redo: {problem}")
        for name in sorted(os.listdir(out_dir)):
            if _is_our_temp(name):
                # Left by a killed run (single writer per directory is assumed).
                with contextlib.suppress(OSError):
                    os.unlink(out_dir / name)
                notes.append(f"removed stale temporary file {name}")
        if len(good) != len(manifest["shards"]):
            manifest["shards"] = good
            store.write_manifest(out_dir, manifest)
    else:
        if out_dir.is_dir():
            others = [n for n in os.listdir(out_dir) if not _is_our_temp(n)]
            if others:
                raise store.DatasetError(
                    f"{out_dir} is not empty and has no {store.MANIFEST} (found "
                    f"{sorted(others)[:5]}); refusing to write a dataset there: choose an empty "
                    f"or new --out")
        out_dir.mkdir(parents=True, exist_ok=True)
        created = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        manifest = store.new_manifest(wanted, scenario_yaml, code_version=code_version(),
                                     drake_version=drake_version(), created=created)
        store.write_manifest(out_dir, manifest)
    done = {(e["env_index"], e["task_index"]) for e in manifest["shards"]}
    pending = [u for u in _task_units(scenario, params)
               if (u.env_index, u.task_index) not in done]
    return CollectionPlan(out_dir, manifest, pending, notes)


def _shard_arrays(unit: WorkUnit, result: UnitResult, image_geometry) -> dict:
    h = result.heatmap
    grid = LabelGrid(*unit.grid)
    return {
        "image": result.image, "label": h.label,
        "label_uv": grid.cell_uv(image_geometry), "cell_xy": h.cell_xy,
        "target": np.asarray(unit.target), "env_index": unit.env_index,
        "task_index": unit.task_index, "trials": unit.trials, "successes": h.successes,
        "trial_success": h.trial_success, "trial_reason": h.trial_reason,
        "trial_landed": h.trial_landed, "goal_theta": h.goal_theta,
        "environment_json": unit.environment_json, "seed_key": np.asarray(unit.seed_key),
    }


def run_collection(plan: CollectionPlan, scenario: Scenario,
                  executor: futures.Executor | None = None, *, lanes: int = 1,
                  progress: bool = False,
                  log: Callable[[str], None] | None = None) -> CollectSummary:
    """Computes the plan's pending tasks and writes their shards (parent process only).

    Args:
        plan: From :func:`prepare_collection`.
        scenario: The scenario the plan was made for.
        executor: Runs the work units (None: in this process).
        lanes: Units in flight; use the executor's worker count.
        progress: Show a tqdm bar over trials (stderr).
        log: Receives notes (default: discarded).

    Raises:
        CollectionError: a worker died or failed, or a shard could not be written; every
            shard already written stays valid and rerunning the same command resumes.
    """
    from tqdm import tqdm

    for note in plan.notes:
        if log is not None:
            log(note)
    image_geometry, _ = geometry_from_scenario(scenario)
    manifest = plan.manifest
    units = plan.pending
    rss: dict[int, float] = {}
    start = time.perf_counter()
    computed_trials = 0
    bar = tqdm(total=plan.pending_trials, unit="trials", unit_scale=False, smoothing=0.05,
               disable=not progress, dynamic_ncols=True)
    successes = 0
    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        if executor is None:
            from grop_drake.parallel import SerialExecutor

            executor = SerialExecutor()
        results = map_grouped(executor, run_unit, units, lanes=lanes)
        while True:
            try:
                item = next(results, None)
            except Exception as e:
                raise CollectionError(
                    f"a worker failed or died ({type(e).__name__}: {e}); the "
                    f"{len(manifest['shards'])} shards in {plan.out_dir} are valid: rerun the "
                    f"same command to resume") from e
            if item is None:
                break
            index, result = item
            unit = units[index]
            try:
                entry = store.write_shard(plan.out_dir,
                                         _shard_arrays(unit, result, image_geometry))
                store.write_manifest(plan.out_dir,
                                    {**manifest, "shards": [*manifest["shards"], entry]})
            except OSError as e:
                # The shard may be on disk but not in the manifest: a rerun recomputes it.
                raise CollectionError(
                    f"writing to {plan.out_dir} failed ({e}); the {len(manifest['shards'])} "
                    f"shards listed in its manifest are intact: free space and rerun the same "
                    f"command to resume") from e
            manifest["shards"].append(entry)
            n = _unit_trials(unit)
            computed_trials += n
            successes += int(result.heatmap.successes.sum())
            rss[result.pid] = max(rss.get(result.pid, 0.0), result.peak_rss_mib)
            bar.update(n)
            bar.set_postfix(success=f"{successes / max(computed_trials, 1):.1%}", refresh=False)
    wall = time.perf_counter() - start
    return _Summarize(plan, len(units), computed_trials, wall, rss)


def _Summarize(plan: CollectionPlan, computed_tasks: int, computed_trials: int, wall: float,
               rss: dict[int, float]) -> CollectSummary:
    labels, counts, trials = [], Counter(), 0
    for entry in plan.manifest["shards"]:
        arrays = store.read_shard(plan.out_dir / entry["file"])
        labels.append(arrays["label"].ravel())
        counts.update(arrays["trial_reason"].ravel().tolist())
        trials += arrays["trial_reason"].size
    mean_label = float(np.concatenate(labels).mean()) if labels else 0.0
    reasons = {r.name: int(counts.get(int(r), 0)) for r in FailureReason}
    return CollectSummary(
        tasks=len(plan.manifest["shards"]), trials=trials, computed_tasks=computed_tasks,
        computed_trials=computed_trials, wall_s=wall,
        trials_per_s=computed_trials / wall if wall > 0 else 0.0, mean_label=mean_label,
        failure_reasons=reasons, peak_worker_rss_mib=rss, out_dir=str(plan.out_dir))


def collect_dataset(out_dir: str | Path, scenario: Scenario, params: CollectParams,
                   executor: futures.Executor | None = None, *, lanes: int = 1,
                   progress: bool = False,
                   log: Callable[[str], None] | None = None) -> CollectSummary:
    """Collects (or resumes) a dataset: :func:`prepare_collection` then :func:`run_collection`."""
    plan = prepare_collection(out_dir, scenario, params)
    return run_collection(plan, scenario, executor, lanes=lanes, progress=progress, log=log)
