"""The runner every study command uses: the shared flags, the :class:`Study` base class
(a study's own flags, plan, aggregate, figure and markdown) and :func:`study_main`, which
parses, validates (:meth:`grop_drake.evaluation.study.StudySetup.create`), runs resumably
(:func:`grop_drake.evaluation.study.run_study`), aggregates and writes the results.

Written files: ``results.json`` (strict JSON), the figure, ``results.md`` and
``run_info.json``; a summary is printed.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from grop_drake.cli.args import (
    ArgumentParser,
    add_executor_arguments,
    add_judge_argument,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    output_mode,
    quiet_drake_logging,
    scenario_from_args,
    seed_int,
)
from grop_drake.cli.running import run_main
from grop_drake.evaluation.run import ExecutorSettings
from grop_drake.evaluation.store import (
    command_line,
    read_run_info,
    record_run_info,
    write_json,
    write_text,
)
from grop_drake.evaluation.study import StudyPlan, StudyRun, StudySetup, run_study, world_summary
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.station.physics import make_judge

__all__ = ["Study", "add_study_arguments", "setup_from_args", "study_main"]


def add_study_arguments(parser: argparse.ArgumentParser, *, seed: int = 0,
                        checkpoint: bool = True) -> None:
    """The flags every study has: output, seed, executor, judge, checkpoint, cache folder,
    scenario, --quiet."""
    add_output_arguments(parser, help_out="output folder (a new or empty one; see --resume "
                                          "and --overwrite)")
    parser.add_argument("--seed", type=seed_int, default=seed, help="root seed")
    add_executor_arguments(parser)
    add_judge_argument(parser)
    if checkpoint:
        parser.add_argument("--checkpoint", default=None,
                            help="FCN checkpoint (default: the shipped fcn_small.pt)")
        parser.add_argument("--train_data", default=None,
                            help="the checkpoint's training dataset folder, if available: "
                                 "evaluation/training disjointness is then checked against "
                                 "its shards")
    parser.add_argument("--cache_dir", default=None,
                        help="a folder (outside --out) for caches shared between runs: the "
                             "no-learning rival GROP-IRM's lattice nodes, built once and kept "
                             "in CACHE_DIR/irm_nodes (default: none, built in every worker)")
    add_quiet_argument(parser)
    add_scenario_arguments(parser)


def setup_from_args(args: argparse.Namespace, module: str, argv: Sequence[str] | None, *,
                    checkpoint: bool = True) -> StudySetup:
    """The validated :class:`StudySetup` of the flags of :func:`add_study_arguments`.

    Raises:
        ScenarioError, CheckpointError: naming the problem.
    """
    scenario = scenario_from_args(args)
    ref = CheckpointRef.resolve(args.checkpoint, scenario) if checkpoint else None
    return StudySetup.create(
        scenario, ref, seed=int(args.seed), out=Path(args.out),
        mode=output_mode(args),
        executor=ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet),
        train_data=Path(args.train_data) if checkpoint and args.train_data else None,
        command=command_line(module, argv),
        cache_dir=Path(args.cache_dir) if args.cache_dir else None,
        judge=make_judge(args.judge))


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
        setup = setup_from_args(args, study.module, argv, checkpoint=study.uses_checkpoint)
        plan = study.plan(setup, args)
        with study.run(setup, plan) as run:  # the folder's lock, until the last output
            return _write_outputs(study, args, setup, run, start)

    return run_main(body, interrupted=f"stopped; the records in {args.out} are kept: rerun "
                                      f"with --resume to continue")


def _write_outputs(study: Study, args: argparse.Namespace, setup: StudySetup, run: StudyRun,
                   start: float) -> int:
    results = study.results(run, args)
    results["disjointness"] = run.disjointness
    results["world"] = world_summary(setup.scenario)
    results["judge"] = setup.judge.manifest()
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
