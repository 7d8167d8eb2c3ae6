"""One runner for every study: parse, validate, plan, run (resumably), aggregate, report.

A study (Fig. 3, Table I, the trade-off sweep, ...) is a :class:`Study`: what to add to the
command line, which tasks and method configurations to run (:class:`StudyPlan`), how to
aggregate the records, and how to plot and describe the results. :func:`study_main` does the
rest, in this order, for all of them:

1. parse the flags (:mod:`grop_drake.cli` conventions);
2. validate everything -- scenario (and its world: :func:`grop_drake.trials.trial.
   check_scenario_world`), checkpoint (against the scenario's image geometry), the tasks, the
   evaluation/training disjointness -- *before* the output folder is claimed, so a mistake
   leaves nothing behind and the corrected command is not refused as "another run";
3. open the :class:`~.store.ResultStore` (``--resume`` / ``--overwrite`` / a new folder) and
   compute the missing records through the executor (:meth:`Study.run`);
4. aggregate, write ``results.json`` (strict JSON), the figure, ``results.md`` and
   ``run_info.json``, and print a summary.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grop_drake.cli import (
    ArgumentParser,
    add_executor_arguments,
    add_output_arguments,
    add_quiet_argument,
    non_negative_int,
    output_mode,
    quiet_drake_logging,
    run_main,
)
from grop_drake.evaluation.disjoint import check_eval_train_disjoint
from grop_drake.evaluation.run import ExecutorSettings, RunSpec, pending_units, run_units
from grop_drake.evaluation.store import (
    ResultStore,
    command_line,
    read_run_info,
    record_run_info,
    write_json,
    write_text,
)
from grop_drake.evaluation.tasks import TaskSpec
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.world.scenario import (
    Scenario,
    add_scenario_arguments,
    dump_scenario,
    scenario_fingerprint,
    scenario_from_args,
)

__all__ = ["Study", "StudyPlan", "StudyRun", "StudySetup", "add_study_arguments", "run_study",
           "study_main", "world_summary"]


def add_study_arguments(parser: argparse.ArgumentParser, *, seed: int = 0,
                        checkpoint: bool = True) -> None:
    """The flags every study has: output, seed, executor, checkpoint, scenario, --quiet."""
    add_output_arguments(parser, help_out="output folder (a new or empty one; see --resume "
                                          "and --overwrite)")
    parser.add_argument("--seed", type=non_negative_int, default=seed, help="root seed")
    add_executor_arguments(parser)
    if checkpoint:
        parser.add_argument("--checkpoint", default=None,
                            help="FCN checkpoint (default: the shipped fcn_small.pt)")
        parser.add_argument("--train_data", default=None,
                            help="the checkpoint's training dataset folder, if available: "
                                 "evaluation/training disjointness is then checked against "
                                 "its shards")
    add_quiet_argument(parser)
    add_scenario_arguments(parser)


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
    """

    scenario: Scenario
    scenario_yaml: str
    checkpoint: CheckpointRef | None
    seed: int
    out: Path
    mode: str
    executor: ExecutorSettings
    train_data: Path | None
    command: str

    @classmethod
    def from_args(cls, args: argparse.Namespace, module: str,
                  argv: Sequence[str] | None) -> StudySetup:
        """Loads and checks the scenario, its world and the checkpoint.

        Raises:
            ScenarioError, CheckpointError: naming the problem.
        """
        from grop_drake.trials.trial import check_scenario_world

        scenario = scenario_from_args(args)
        check_scenario_world(scenario)
        checkpoint = None
        if hasattr(args, "checkpoint"):
            checkpoint = (CheckpointRef.from_path(args.checkpoint) if args.checkpoint
                          else CheckpointRef.shipped())
            checkpoint.load(geometry_from_scenario(scenario)[0])
        return cls(scenario, dump_scenario(scenario), checkpoint, int(args.seed), Path(args.out),
                   output_mode(args),
                   ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet),
                   Path(args.train_data) if getattr(args, "train_data", None) else None,
                   command_line(module, argv))

    def identity(self, study: str, **extra) -> dict:
        """The study identity for :class:`~.store.ResultStore`."""
        return {"experiment": study, "scenario_sha256": scenario_fingerprint(self.scenario),
                "checkpoint_sha256": self.checkpoint.sha256 if self.checkpoint else None,
                "seed": self.seed, **extra}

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
    """A finished (or resumed) run of a plan: the store holds every record."""

    setup: StudySetup
    plan: StudyPlan
    store: ResultStore
    disjointness: dict
    task_wall_s: float
    units: int


def run_study(setup: StudySetup, plan: StudyPlan) -> StudyRun:
    """Checks disjointness, claims the folder and computes the missing records.

    Raises:
        StudyError: overlapping training/evaluation environments, or an output folder that
            cannot be used (both before anything is written).
    """
    disjoint = check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in plan.tasks},
                                         setup.train_data)
    store = ResultStore(setup.out, setup.identity(plan.name, **plan.identity), setup.mode)
    with store:
        units = pending_units(store, plan.tasks, plan.runs, setup.scenario_yaml,
                              setup.checkpoint, gt_trials=plan.gt_trials,
                              difficulty=plan.difficulty)
        wall = run_units(store, units, setup.executor, plan.name)
    return StudyRun(setup, plan, store, disjoint, wall, len(units))


def world_summary(scenario: Scenario) -> dict[str, Any]:
    """The world parameters a reader of the results needs (the scenario's fingerprint and the
    calibrated fields: target placement, chairs, landing noise, the baselines' reach)."""
    t, e = scenario.targets, scenario.environment
    return {"fingerprint": scenario_fingerprint(scenario), "placement": t.placement,
            "edge_offset_range": list(t.edge_offset_range), "edge_margin": t.edge_margin,
            "chairs": [e.min_chairs, e.max_chairs], "edge_gap_range": list(e.edge_gap_range),
            "people_probability": e.people_probability, "sigma_xy": scenario.noise.sigma_xy,
            "sigma_theta": scenario.noise.sigma_theta,
            "reach_radius": scenario.baselines.reach_radius,
            "velocity": scenario.navigation.velocity,
            "tabletop": {"glass_probability": scenario.tabletop.glass_probability,
                         "centrepieces": list(scenario.tabletop.centrepieces)}}


class Study:
    """A study's own parts; subclasses override what they need (see the module docstring).

    Attributes:
        name: Study name (seeds, identity).
        module: ``experiments.<module>`` (for the reproducing command line).
        figure: The figure's file name in the output folder.
        description: The command's ``--help`` text.
        uses_checkpoint: Whether the study has ``--checkpoint`` / ``--train_data``.
    """

    name = "study"
    module = "experiments.study"
    figure = "figure.png"
    description = ""
    uses_checkpoint = True

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Adds the study's own flags."""

    def plan(self, setup: StudySetup, args: argparse.Namespace) -> StudyPlan:
        """The tasks and runs (raise UserError / TaskError for bad flags)."""
        raise NotImplementedError

    def run(self, setup: StudySetup, plan: StudyPlan) -> StudyRun:
        """Claims the output folder and computes the missing records (default:
        :func:`run_study`; a study whose settings differ per task overrides it)."""
        return run_study(setup, plan)

    def results(self, run: StudyRun, args: argparse.Namespace) -> dict[str, Any]:
        """The aggregate written to ``results.json``."""
        raise NotImplementedError

    def plot(self, results: dict, path: Path) -> None:
        """Draws the study's figure into ``path``."""

    def markdown(self, results: dict, run: StudyRun, info: dict) -> str:
        """``results.md``."""
        return f"# {self.name}\n\nCommand: `{run.setup.command}`\n"

    def summary(self, results: dict) -> list[str]:
        """Lines printed at the end."""
        return []


def study_main(study: Study, argv: Sequence[str] | None = None) -> int:
    """Runs (or resumes) ``study`` from a command line; returns the exit status."""
    parser = ArgumentParser(prog=f"python -m {study.module}", description=study.description)
    add_study_arguments(parser, checkpoint=study.uses_checkpoint)
    study.add_arguments(parser)
    args = parser.parse_args(argv)

    def body() -> int:
        quiet_drake_logging(args.verbose)
        start = time.perf_counter()
        setup = StudySetup.from_args(args, study.module, argv)
        plan = study.plan(setup, args)
        run = study.run(setup, plan)
        results = study.results(run, args)
        results["disjointness"] = run.disjointness
        results["world"] = world_summary(setup.scenario)
        out = setup.out
        write_json(out / "results.json", results)
        study.plot(results, out / study.figure)
        ck = setup.checkpoint_info()
        info = record_run_info(out, setup.command, time.perf_counter() - start, run.units, {
            "workers": setup.executor.workers, "executor": setup.executor.kind,
            "task_wall_s": round(run.task_wall_s, 2),
            "checkpoint": {k: ck.get(k) for k in ("path", "sha256", "mtime", "size")}
            if ck else None})
        info["total_s"] = sum(r["wall_s"] for r in read_run_info(out))
        write_text(out / "results.md", study.markdown(results, run, info))
        for line in study.summary(results):
            print(line)
        print(f"wrote {out / 'results.json'}, results.md, {study.figure} "
              f"({info['wall_s']:.1f} s, {run.units} task units computed)")
        return 0

    return run_main(body, interrupted=f"stopped; the records in {args.out} are kept: rerun "
                                      f"with --resume to continue")
