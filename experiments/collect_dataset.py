"""Collects the feasibility dataset of paper Sec. IV-B (or dense ground truth with more trials).

    python -m experiments.collect_dataset --out DIR [--num_envs 10 --tasks_per_env 10
        --grid 24x8 --trials 5 --seed 0 --subcell_shift --judge kinematic|physics|both]
        [--workers 2 --executor process|dask|serial
        --scheduler ADDRESS] [--resume | --overwrite]
        [--scenario_file F --scenario_name N --scenario_text YAML] [--json]

``--resume`` continues a dataset in DIR: verified shards are kept, missing or damaged ones
are computed again, and the result is byte-identical to an uninterrupted run. ``--trials 50``
gives dense ground-truth heatmaps of the same tasks. ``--subcell_shift`` translates each
task's grid by its own draw within half a cell (labels off the cell centres). ``--judge
physics`` labels every trial by the simulated station (``both`` also stores the kinematic
verdict of each trial, ``trial_kinematic_success``); the manifest names the judge. Exit status:
0 done, 1 stopped (the message says why; ``--resume`` continues), 2 bad arguments, scenario
or output directory, 130 interrupted (SIGINT), 143 terminated (SIGTERM): finished shards are kept.
"""

from __future__ import annotations

import argparse
import json
import sys

from grop_drake.cli import (
    ArgumentParser,
    UserError,
    add_executor_arguments,
    add_judge_argument,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    output_mode,
    positive_int,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
    seed_int,
)
from grop_drake.dataset.collect import (
    CollectionError,
    CollectParams,
    prepare_collection,
    run_collection,
)
from grop_drake.fileio import FolderLock
from grop_drake.parallel import make_executor
from grop_drake.station.physics import make_judge

#: The largest label grid side (``label_grid.cols``/``rows`` in the scenario: 1000).
MAX_GRID = 1000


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
    if cols > MAX_GRID or rows > MAX_GRID:  # the scenario's label_grid has the same bound
        raise argparse.ArgumentTypeError(f"grid needs cols, rows <= {MAX_GRID}, got {text!r}")
    return cols, rows


def build_parser() -> ArgumentParser:
    parser = ArgumentParser("python -m experiments.collect_dataset", __doc__)
    add_output_arguments(parser, help_out="dataset directory (a new or empty one; see --resume "
                                          "and --overwrite)")
    parser.add_argument("--num_envs", type=positive_int, default=10, help="environments")
    parser.add_argument("--tasks_per_env", type=positive_int, default=10,
                        help="targets per environment")
    parser.add_argument("--grid", type=parse_grid, default=None,
                        help="label grid COLSxROWS (default: the scenario's, 24x8)")
    parser.add_argument("--trials", type=positive_int, default=5, help="trials per cell (N)")
    parser.add_argument("--seed", type=seed_int, default=0, help="root seed")
    parser.add_argument("--subcell_shift", action="store_true",
                        help="translate each task's label grid by its own uniform draw within "
                             "half a cell along and across (supervision off the cell centres)")
    add_judge_argument(parser)
    add_executor_arguments(parser)
    parser.add_argument("--json", action="store_true",
                        help="print one JSON summary object on stdout at the end")
    add_quiet_argument(parser)
    add_scenario_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args), interrupted=f"the shards listed in {args.out}/"
                                                    f"manifest.json are valid: rerun with "
                                                    f"--resume to continue")


def _run(args) -> int:
    quiet_drake_logging(args.verbose)
    report = sys.stderr if args.json else sys.stdout

    def log(message: str) -> None:
        print(message, file=sys.stderr)

    scenario = scenario_from_args(args)
    grid = args.grid or (scenario.label_grid.cols, scenario.label_grid.rows)
    try:
        params = CollectParams(args.num_envs, args.tasks_per_env, grid, args.trials,
                               args.seed, args.subcell_shift,
                               make_judge(args.judge)).validate()
    except ValueError as e:
        raise UserError(str(e)) from e
    try:
        with FolderLock(args.out):
            plan = prepare_collection(args.out, scenario, params, output_mode(args))
            if not plan.pending:  # nothing to compute: no workers to start
                summary = run_collection(plan, scenario, None, log=log)
            else:
                workers = min(args.workers, len(plan.pending))  # never more than units
                with make_executor(args.executor, workers, args.scheduler) as executor:
                    summary = run_collection(plan, scenario, executor, lanes=workers,
                                             progress=not args.quiet, log=log)
    except CollectionError as e:
        log(f"error: {e}")
        return 1
    print(summary.format(), file=report)
    if args.json:
        print(json.dumps(summary.to_json()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
