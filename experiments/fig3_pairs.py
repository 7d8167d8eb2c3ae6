"""Methods of two Fig. 3 runs (same tasks and draws) compared task by task.

    python -m experiments.fig3_pairs --pair RUN_A:METHOD RUN_B:METHOD [--pair ...] --out FILE
        [--overwrite]

Each ``--pair`` gives the paired difference A - B of the completion rate (and, with the judge
``both``, of the kinematic judge's completion on the same attempts) and of the execution time
over the tasks both runs hold, with 95 % paired t intervals; the runs must share every task's
ground truth (the check that they are the same tasks and draws). Writes FILE (JSON) and
prints one line per pair. Library: grop_drake.studies.fig3_pairs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from grop_drake.cli import ArgumentParser, add_output_arguments, claim_output, run_main
from grop_drake.fileio import write_json
from grop_drake.studies.fig3_pairs import pair_runs


def _run_method(text: str) -> tuple[Path, str]:
    folder, sep, method = text.rpartition(":")
    if not sep or not folder or not method:
        raise argparse.ArgumentTypeError(f"expected RUN_DIR:METHOD, got {text!r}")
    return Path(folder), method


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser("python -m experiments.fig3_pairs", __doc__)
    parser.add_argument("--pair", nargs=2, type=_run_method, action="append", required=True,
                        metavar=("RUN_A:METHOD", "RUN_B:METHOD"), help="a pair to compare")
    add_output_arguments(parser, help_out="the JSON file to write", resume=False)
    args = parser.parse_args(argv)

    def body() -> int:
        results = pair_runs([tuple(p) for p in args.pair])
        out = claim_output(args.out, args, folder=False)
        write_json(out, results)
        for p in results["pairs"]:
            c, k = p["completion_rate"], p.get("kinematic_completion_rate")
            extra = f"; kinematic {k['mean']:+.4f} {k['ci95']}" if k else ""
            print(f"{p['a']} - {p['b']} ({p['tasks']} tasks): completion {c['mean']:+.4f} "
                  f"{c['ci95']}{extra}")
        return 0

    return run_main(body)


if __name__ == "__main__":
    sys.exit(main())
