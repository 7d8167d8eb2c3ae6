"""Feasibility data collection (paper Sec. IV-B) and dense ground-truth heatmaps.

A *task* is (environment, target y); a *trial* navigates to a label-grid cell x (facing y)
and tries to unload at y. Every cell gets N trials; the success rate is the label heatmap.
Randomness derives from ``seed`` and indices only:

* environment ``e``: ``make_environment(scenario, environment_seed(seed, e))``;
* target of task ``t``: ``sample_targets(scenario, env, 1, target_seed(seed, e, t))[0]``;
* trial ``k`` at cell ``(r, c)``: ``run_trial(..., seed=(seed, e, t, r, c, k))``, i.e.
  ``(*seed_key, r, c, k)`` with ``seed_key = task_seed_key(seed, e, t)``;
* with ``CollectParams.subcell_shift``, the grid of task ``t``: translated by
  ``subcell_shift(seed, e, t, grid)``, uniform within half a cell along and across (its own
  stream), so the labels of many tasks sample every sub-cell phase, not only cell centres;
* the judge of every trial: ``CollectParams.judge`` (:mod:`grop_drake.trials.judge`; the
  kinematic model by default, physics with :class:`grop_drake.station.physics.PhysicsJudge`),
  recorded in the manifest's params, so a folder of one judge never resumes as the other.

So results never depend on which worker ran what, and any subset (a resumed run) is
reproducible. The work unit is one task (render IM^y + rows x cols x N trials), or a block of
grid rows for ground truth; workers receive plain data and build the Drake world once per
environment (:mod:`grop_drake.trials.cache`); the parent alone writes shards.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import importlib.metadata
import os
import subprocess
import time
from collections import Counter
from collections.abc import Callable
from concurrent import futures
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import grop_drake
from grop_drake.dataset import store
from grop_drake.errors import UserError
from grop_drake.feasibility.image_geometry import LabelGrid, geometry_from_scenario
from grop_drake.fileio import (
    OWNER_MARKER,
    FolderLock,
    FolderLockedError,
    OutputFolderError,
    claim_folder,
)
from grop_drake.parallel import SerialExecutor, map_grouped
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.monte_carlo import (
    UnitResult,
    WorkUnit,
    run_unit,
    scenario_label_grid,
)
from grop_drake.trials.trial import FailureReason
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import dump_scenario
from grop_drake.world.scene import Environment, make_environment, sample_targets

# Domain tags keep the environment and target seed streams apart (SeedSequence ignores
# trailing zero words, so (seed, e) alone would equal (seed, e, 0)).
_ENV_TAG = 0xE7A1
_TARGET_TAG = 0x7A26
_SHIFT_TAG = 0x5F17
#: Successes are stored as int16.
MAX_TRIALS = 32767


class CollectionError(UserError, RuntimeError):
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
        subcell_shift: Translate each task's grid by its own :func:`subcell_shift` (labels
            off the cell centres: supervision for a Psi read between cells); False: the
            paper's grid, centred on the target.
        judge: Who decides every trial (default the kinematic model).
    """

    num_envs: int = 10
    tasks_per_env: int = 10
    grid: tuple[int, int] = (24, 8)
    trials: int = 5
    seed: int = 0
    subcell_shift: bool = False
    judge: Judge = KINEMATIC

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
        if not isinstance(self.subcell_shift, bool):
            raise ValueError(f"subcell_shift must be true or false, got {self.subcell_shift!r}")
        if not callable(getattr(self.judge, "trial", None)):
            raise ValueError(f"judge must be a Judge (grop_drake.trials.judge), got "
                             f"{self.judge!r}")
        return self

    def to_manifest(self) -> dict:
        cols, rows = self.grid
        out = {"num_envs": int(self.num_envs), "tasks_per_env": int(self.tasks_per_env),
               "grid": {"cols": int(cols), "rows": int(rows)}, "trials": int(self.trials),
               "seed": int(self.seed), **self.judge.manifest()}
        if self.subcell_shift:  # absent when off: every earlier manifest still matches
            out["subcell_shift"] = True
        return out


def environment_seed(seed: int, env_index: int) -> int:
    """The ``make_environment`` seed of environment ``env_index``."""
    return int(np.random.SeedSequence((_ENV_TAG, int(seed), int(env_index)))
               .generate_state(1)[0])


def target_seed(seed: int, env_index: int, task_index: int) -> int:
    """The ``sample_targets`` seed of task ``task_index`` of environment ``env_index``."""
    return int(np.random.SeedSequence((_TARGET_TAG, int(seed), int(env_index), int(task_index)))
               .generate_state(1)[0])


def subcell_shift(seed: int, env_index: int, task_index: int, grid: LabelGrid) -> np.ndarray:
    """The grid translation [dx, dy] (world metres) of a task collected with
    ``subcell_shift``: uniform in [-pitch/2, pitch/2) along (x) and across (y), from its own
    seed stream (the environment, target and trial draws are those of the unshifted dataset).
    """
    u = np.random.default_rng(np.random.SeedSequence(
        (_SHIFT_TAG, int(seed), int(env_index), int(task_index)))).random(2)
    return (u - 0.5) * np.array([grid.pitch_along, grid.pitch_across])


def task_seed_key(seed: int, env_index: int, task_index: int) -> tuple[int, int, int]:
    """The prefix of the trial seeds of a task: trial seeds are ``(*key, r, c, k)``."""
    return int(seed), int(env_index), int(task_index)


def dataset_environment(scenario: Scenario, seed: int, env_index: int) -> Environment:
    """Environment ``env_index`` of the dataset with root ``seed``."""
    return make_environment(scenario, environment_seed(seed, env_index))


def dataset_target(scenario: Scenario, environment: Environment, seed: int, env_index: int,
                   task_index: int) -> np.ndarray:
    """Target y (3,) of task ``task_index`` in ``environment`` (= environment ``env_index``),
    drawn like every study's targets (``scenario.targets``)."""
    return sample_targets(scenario, environment, 1,
                          target_seed(seed, env_index, task_index))[0]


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
    label_grid = scenario_label_grid(scenario, params.grid)
    grid = dataclasses.astuple(label_grid)
    units = []
    for e in range(params.num_envs):
        env = dataset_environment(scenario, params.seed, e)
        env_json = env.to_json()
        for t in range(params.tasks_per_env):
            target = dataset_target(scenario, env, params.seed, e, t)
            shift = (subcell_shift(params.seed, e, t, label_grid) if params.subcell_shift
                     else np.zeros(2))
            units.append(WorkUnit(scenario_yaml, env_json, tuple(map(float, target)), grid,
                                  params.trials, task_seed_key(params.seed, e, t), render=True,
                                  env_index=e, task_index=t,
                                  shift=(float(shift[0]), float(shift[1])),
                                  judge=params.judge))
    return units


def _is_our_temp(name: str) -> bool:
    return name.startswith(".") and name.endswith(".tmp")


def prepare_collection(out_dir: str | Path, scenario: Scenario, params: CollectParams,
                       mode: str = "new") -> CollectionPlan:
    """Checks the output directory and lists the tasks still to compute.

    Everything is validated (params, the scenario's environments and targets) before the
    directory is touched. Then, by ``mode``:

    * ``new``: a new or empty directory gets a manifest with no shards; a directory that
      holds a dataset is refused (pass ``resume`` or ``overwrite``);
    * ``resume``: a directory holding this same dataset (params and scenario) is resumed:
      shards whose size and sha256 match the manifest are kept, missing, truncated or
      modified ones (and shards the manifest does not list yet) are computed again;
    * ``overwrite``: a directory holding a dataset is emptied of it first.

    Hold :class:`grop_drake.fileio.FolderLock` on the directory while preparing and running
    (:func:`collect_dataset` does).

    Raises:
        ValueError: invalid params or mode.
        DatasetError: the directory holds something else (another dataset, a corrupt
            manifest, unrelated files), or a dataset in ``new`` mode; nothing is changed then.
    """
    params.validate()
    if mode not in ("new", "resume", "overwrite"):
        raise ValueError(f"mode must be new, resume or overwrite, got {mode!r}")
    units = _task_units(scenario, params)  # validates the environments and targets first
    out_dir = Path(out_dir)
    scenario_yaml = dump_scenario(scenario)
    wanted = params.to_manifest()
    notes: list[str] = []
    if out_dir.exists() and not out_dir.is_dir():
        raise store.DatasetError(f"{out_dir} exists and is not a directory")
    manifest_path = out_dir / store.MANIFEST
    if manifest_path.exists() and mode == "new":
        raise store.DatasetError(f"{out_dir} holds a dataset: pass --resume to continue it, "
                                 f"--overwrite to replace it, or choose another --out")
    # Ownership (grop_drake.fileio.claim_folder): --overwrite deletes exactly the files this
    # project wrote here (the marker lists them), and only after checking that the folder
    # holds nothing else: a user's README.txt or own *.npz refuses it before anything is
    # deleted.
    try:
        claim_folder(out_dir, mode, command="collect_dataset")
    except OutputFolderError as e:
        raise store.DatasetError(str(e)) from e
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
                with contextlib.suppress(OSError):  # left by a killed run
                    os.unlink(out_dir / name)
                notes.append(f"removed stale temporary file {name}")
        if len(good) != len(manifest["shards"]):
            manifest["shards"] = good
            store.write_manifest(out_dir, manifest)
    else:
        if out_dir.is_dir():
            others = [n for n in os.listdir(out_dir) if not _is_our_temp(n)
                      and n not in (FolderLock.NAME, OWNER_MARKER)]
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
    pending = [u for u in units if (u.env_index, u.task_index) not in done]
    return CollectionPlan(out_dir, manifest, pending, notes)


def _shard_arrays(unit: WorkUnit, result: UnitResult, image_geometry) -> dict:
    h = result.heatmap
    grid = LabelGrid(*unit.grid)
    return {
        "image": result.image, "label": h.label,
        "label_uv": grid.cell_uv(image_geometry, unit.shift), "cell_xy": h.cell_xy,
        "target": np.asarray(unit.target), "env_index": unit.env_index,
        "task_index": unit.task_index, "trials": unit.trials, "successes": h.successes,
        "trial_success": h.trial_success, "trial_reason": h.trial_reason,
        "trial_landed": h.trial_landed, "goal_theta": h.goal_theta,
        "environment_json": unit.environment_json, "seed_key": np.asarray(unit.seed_key),
        **({} if h.trial_kinematic is None else {"trial_kinematic_success": h.trial_kinematic}),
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

            executor = SerialExecutor()
        results = map_grouped(executor, run_unit, units, lanes=lanes)
        while True:
            try:
                item = next(results, None)
            except Exception as e:
                raise CollectionError(
                    f"a worker failed or died ({type(e).__name__}: {e}); the "
                    f"{len(manifest['shards'])} shards in {plan.out_dir} are valid: rerun the "
                    f"same command with --resume to continue") from e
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
                    f"command with --resume") from e
            manifest["shards"].append(entry)
            n = _unit_trials(unit)
            computed_trials += n
            successes += int(result.heatmap.successes.sum())
            rss[result.pid] = max(rss.get(result.pid, 0.0), result.peak_rss_mib)
            bar.update(n)
            bar.set_postfix(success=f"{successes / max(computed_trials, 1):.1%}", refresh=False)
    wall = time.perf_counter() - start
    return _summarize(plan, len(units), computed_trials, wall, rss)


def _summarize(plan: CollectionPlan, computed_tasks: int, computed_trials: int, wall: float,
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
                    progress: bool = False, mode: str = "new",
                    log: Callable[[str], None] | None = None) -> CollectSummary:
    """Collects (or resumes) a dataset: :func:`prepare_collection` then :func:`run_collection`,
    holding the directory's lock (a second collector into it is refused)."""
    try:
        with FolderLock(out_dir):
            plan = prepare_collection(out_dir, scenario, params, mode)
            return run_collection(plan, scenario, executor, lanes=lanes, progress=progress,
                                  log=log)
    except FolderLockedError as e:
        raise store.DatasetError(str(e)) from e
