"""Collects the feasibility dataset of paper Sec. IV-B (or dense ground truth with more trials).

    python -m experiments.collect_dataset --out DIR [--num_envs 10 --tasks_per_env 10
        --grid 24x8 --trials 5 --seed 0] [--workers 2 --executor process|dask|serial
        --scheduler ADDRESS] [--scenario_file F --scenario_name N --scenario_text YAML] [--json]

Rerunning the same command resumes: verified shards are kept, missing or damaged ones are
computed again, and the result is byte-identical to an uninterrupted run. ``--trials 50``
gives dense ground-truth heatmaps of the same tasks. Exit status: 0 done, 1 stopped (the
message says why; a rerun resumes), 2 bad arguments, scenario or output directory.
"""

from __future__ import annotations

import argparse
import json
import sys

from grop_drake.dataset.collect import (
    CollectionError,
    CollectParams,
    prepare_collection,
    run_collection,
)
from grop_drake.dataset.store import DatasetError
from grop_drake.parallel import EXECUTOR_KINDS, make_executor
from grop_drake.scenario import ScenarioError, add_scenario_arguments, scenario_from_args


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def parse_grid(text: str) -> tuple[int, int]:
    """``"24x8"`` -> (cols, rows)."""
    parts = text.lower().split("x")
    try:
        cols, rows = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"grid must be COLSxROWS, e.g. 24x8, got {text!r}") \
            from None
    if cols < 1 or rows < 1:
        raise argparse.ArgumentTypeError(f"grid needs cols, rows >= 1, got {text!r}")
    return cols, rows


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="dataset directory (created or resumed)")
    parser.add_argument("--num_envs", type=_positive, default=10)
    parser.add_argument("--tasks_per_env", type=_positive, default=10)
    parser.add_argument("--grid", type=parse_grid, default=None,
                        help="label grid COLSxROWS (default: the scenario's, 24x8)")
    parser.add_argument("--trials", type=_positive, default=5, help="trials per cell (N)")
    parser.add_argument("--seed", type=_non_negative, default=0)
    parser.add_argument("--workers", type=_positive, default=2,
                        help="worker processes (with --scheduler: tasks kept in flight)")
    parser.add_argument("--executor", choices=EXECUTOR_KINDS, default="process")
    parser.add_argument("--scheduler", default=None,
                        help="dask scheduler address (default: start a LocalCluster)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON summary object on stdout at the end")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_scenario_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    report = sys.stderr if args.json else sys.stdout

    def log(message: str) -> None:
        print(message, file=sys.stderr)

    try:
        scenario = scenario_from_args(args)
        grid = args.grid or (scenario.label_grid.cols, scenario.label_grid.rows)
        params = CollectParams(args.num_envs, args.tasks_per_env, grid, args.trials, args.seed)
        plan = prepare_collection(args.out, scenario, params)
    except (ScenarioError, DatasetError, ValueError) as e:
        log(f"error: {e}")
        return 2
    try:
        if plan.pending:
            kind = args.executor
            with make_executor(kind, args.workers, args.scheduler) as executor:
                summary = run_collection(plan, scenario, executor, lanes=args.workers,
                                        progress=not args.quiet, log=log)
        else:
            summary = run_collection(plan, scenario, None, log=log)
    except CollectionError as e:
        log(f"error: {e}")
        return 1
    except KeyboardInterrupt:
        log(f"interrupted; the shards listed in {args.out}/manifest.json are valid: rerun the "
            f"same command to resume")
        return 130
    print(summary.format(), file=report)
    if args.json:
        print(json.dumps(summary.to_json()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
