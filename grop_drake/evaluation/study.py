"""What every study computes, as library code: the validated inputs (:class:`StudySetup`),
the tasks and runs (:class:`StudyPlan`), and the resumable run (:func:`run_study`).

The command-line side -- flags, the :class:`~grop_drake.cli.study.Study` base class with its
figure and markdown, :func:`~grop_drake.cli.study.study_main` -- lives in
:mod:`grop_drake.cli.study`; this module takes typed values only. The order of work is:

1. validate everything -- scenario (and its world: :func:`grop_drake.trials.trial.
   check_scenario_world`), checkpoint (against the scenario's image geometry), the tasks, the
   evaluation/training disjointness -- *before* the output folder is claimed, so a mistake
   leaves nothing behind and the corrected command is not refused as "another run";
2. open the :class:`~.store.ResultStore` (``resume`` / ``overwrite`` / a new folder) and
   compute the missing records through the executor (:func:`run_study`);
3. aggregate and report (the study's own code).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.run import ExecutorSettings, RunSpec, pending_units, run_units
from grop_drake.evaluation.store import OutputMode, ResultStore, StudyError
from grop_drake.evaluation.tasks import TaskSpec
from grop_drake.feasibility.calibration import FeaCalibrationError
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.learning.fea_calibration import CheckpointCalibrations, truth_of
from grop_drake.planning.config import goal_rule_key
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import check_scenario_world
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import (
    WORLD_PARAMETERS,
    dump_scenario,
    scenario_fingerprint,
    scenario_values,
)

__all__ = ["StudyPlan", "StudyRun", "StudySetup", "calibration_identity", "check_cache_dir",
           "open_store", "run_study", "world_summary"]


@dataclass(frozen=True)
class StudySetup:
    """The validated inputs of a study (nothing has been written yet).

    Attributes:
        scenario: The scenario.
        scenario_yaml: Its YAML (sent to workers).
        checkpoint: The FCN checkpoint (None for studies without one).
        seed: Root seed.
        out: The output folder.
        mode: ``new``, ``resume`` or ``overwrite``.
        executor: Where the work units run.
        train_data: The checkpoint's training data folder, if given.
        command: The command line that reproduces the run.
        cache_dir: A folder for caches that outlive the run and are shared between runs
            (the IRM's lattice nodes, ``cache_dir/irm_nodes``); None: none. It changes no
            record, so it is no part of the study's identity.
        judge: Who decides every attempt (:mod:`grop_drake.trials.judge`); part of the
            identity, so a folder of one judge never resumes as another.
    """

    scenario: Scenario
    scenario_yaml: str
    checkpoint: CheckpointRef | None
    seed: int
    out: Path
    mode: OutputMode
    executor: ExecutorSettings
    train_data: Path | None
    command: str
    cache_dir: Path | None = None
    judge: Judge = KINEMATIC

    @classmethod
    def create(cls, scenario: Scenario, checkpoint: CheckpointRef | None, *, seed: int,
               out: Path, mode: OutputMode, executor: ExecutorSettings,
               train_data: Path | None, command: str,
               cache_dir: Path | None = None, judge: Judge = KINEMATIC) -> StudySetup:
        """Checks the scenario's world, the checkpoint (against the scenario's image
        geometry) and the cache folder before anything is written.

        Raises:
            ScenarioError, ModelError, CheckpointError: naming the problem.
            StudyError: a cache folder that is a file, or lies inside ``out``.
        """
        if cache_dir is not None:
            check_cache_dir(Path(cache_dir), Path(out))
        check_scenario_world(scenario)
        if checkpoint is not None:
            checkpoint.load_for(scenario)
            mismatch = checkpoint.scenario_mismatch(scenario)
            if mismatch:
                print(mismatch, file=sys.stderr)
        return cls(scenario, dump_scenario(scenario), checkpoint, int(seed), Path(out), mode,
                   executor, train_data, command,
                   Path(cache_dir) if cache_dir is not None else None, judge)

    def identity(self, study: str, **extra) -> dict:
        """The study identity for :class:`~.store.ResultStore`."""
        return {"experiment": study, "scenario_sha256": scenario_fingerprint(self.scenario),
                "checkpoint_sha256": self.checkpoint.sha256 if self.checkpoint else None,
                "seed": self.seed, **self.judge.manifest(), **extra}

    def checkpoint_info(self) -> dict:
        return self.checkpoint.info() if self.checkpoint is not None else {}


@dataclass(frozen=True)
class StudyPlan:
    """What a study computes.

    Attributes:
        name: The study name (``fig3``, ``table1``, ...): part of every task seed.
        tasks: The tasks.
        runs: The method configurations run on every task.
        identity: Extra identity fields (what else must match for a resume).
        gt_trials: Ground-truth trials per label cell (0: none).
        difficulty: Also compute each task's difficulty record.
    """

    name: str
    tasks: list[TaskSpec]
    runs: list[RunSpec]
    identity: dict = field(default_factory=dict)
    gt_trials: int = 0
    difficulty: bool = False


@dataclass
class StudyRun:
    """A finished (or resumed) run of a plan: the store holds every record.

    The store is still open (it holds the folder's lock), so the results written from these
    records land before another run can claim the folder: use the run as a context manager,
    or call :meth:`close` after the last output."""

    setup: StudySetup
    plan: StudyPlan
    store: ResultStore
    disjointness: dict
    task_wall_s: float
    units: int

    def close(self) -> None:
        """Releases the output folder's lock."""
        self.store.close()

    def __enter__(self) -> StudyRun:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def check_cache_dir(cache_dir: Path, out: Path) -> None:
    """A cache folder must be a folder (or not exist yet) outside the output folder: it
    outlives the run, and ``--overwrite`` deletes what the output folder holds.

    Raises:
        StudyError: naming the problem.
    """
    if cache_dir.exists() and not cache_dir.is_dir():
        raise StudyError(f"--cache_dir {cache_dir} exists and is not a folder")
    cache, output = cache_dir.resolve(), out.resolve()
    if cache == output or output in cache.parents:
        raise StudyError(f"--cache_dir {cache_dir} lies inside --out {out}; choose a folder "
                         f"outside it (the cache outlives the run)")


def calibration_identity(setup: StudySetup, plan: StudyPlan) -> dict:
    """For a plan with runs that calibrate Fea^t (``calibrated_fea``): the calibration file's
    digest, after checking that it holds every goal rule they use in this world (so a
    missing calibration fails before any work, and a refit is another run); else nothing.

    Raises:
        FeaCalibrationError: no checkpoint, no file, or no entry for a rule in this world.
    """
    rules = sorted({goal_rule_key(r.config.goals) for r in plan.runs if r.config.calibrated_fea})
    if not rules:
        return {}
    if setup.checkpoint is None:
        raise FeaCalibrationError("methods with calibrated Fea^t need an FCN checkpoint")
    calibrations = CheckpointCalibrations(setup.checkpoint, setup.scenario,
                                          truth_of(setup.judge.name))
    for rule in rules:
        calibrations.get(rule)
    return {"fea_calibration_sha256": calibrations.sha256}


def open_store(setup: StudySetup, plan: StudyPlan) -> ResultStore:
    """The plan's result store, opened (locked, claimed, records read)."""
    store = ResultStore(setup.out, setup.identity(plan.name, **plan.identity,
                                                  **calibration_identity(setup, plan)),
                        setup.mode, setup.command)
    store.open()
    return store


def run_study(setup: StudySetup, plan: StudyPlan) -> StudyRun:
    """Checks disjointness, claims the folder and computes the missing records; the returned
    run holds the folder's lock until it is closed.

    Raises:
        StudyError: overlapping training/evaluation environments, or an output folder that
            cannot be used (both before anything is written).
    """
    disjoint = check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in plan.tasks},
                                         setup.train_data)
    store = open_store(setup, plan)
    try:
        units = pending_units(store, plan.tasks, plan.runs, setup.scenario_yaml,
                              setup.checkpoint, gt_trials=plan.gt_trials,
                              difficulty=plan.difficulty, cache_dir=setup.cache_dir,
                              judge=setup.judge)
        wall = run_units(store, units, setup.executor, plan.name)
    except BaseException:
        store.close()
        raise
    return StudyRun(setup, plan, store, disjoint, wall, len(units))


#: The world parameters a results summary gives beside the calibrated ones.
SUMMARY_PARAMETERS = {"people_probability": "environment.people_probability",
                      "sigma_theta": "noise.sigma_theta",
                      "reach_radius": "baselines.reach_radius",
                      "velocity": "navigation.velocity"}
#: The table clutter of a world family, summarised apart.
TABLETOP_PARAMETERS = {"glass_probability": "tabletop.glass_probability",
                       "centrepieces": "tabletop.centrepieces"}


def world_summary(scenario: Scenario) -> dict[str, Any]:
    """The world parameters a reader of the results needs (the scenario's fingerprint and the
    calibrated fields: target placement, chairs, landing noise, the baselines' reach)."""
    return {"fingerprint": scenario_fingerprint(scenario),
            **scenario_values(scenario, {**WORLD_PARAMETERS, **SUMMARY_PARAMETERS}),
            "tabletop": scenario_values(scenario, TABLETOP_PARAMETERS)}
