"""Where physics and the kinematic model disagree, from a dataset labelled by ``--judge both``.

    python -m experiments.collect_dataset --out DATA --judge both [--num_envs 20 --trials 1
        --subcell_shift]
    python -m experiments.judge_agreement DATA --out DIR [--overwrite]

Writes DIR/results.json, DIR/results.md and DIR/judge_agreement.png: per label cell the
fraction of kinematic successes that physics fails, the same by the landed base's distance
to the table and to the nearest chair, by target class and by physics' reason, and the
landed poses in the target's frame. Library: grop_drake.studies.judges.
"""

from __future__ import annotations

import sys

from grop_drake.cli import ArgumentParser, add_output_arguments, claim_output, run_main
from grop_drake.dataset.store import load_dataset
from grop_drake.evaluation.store import command_line
from grop_drake.fileio import json_safe, write_json, write_text
from grop_drake.studies.judges import judge_disagreement, markdown, plot_disagreement

MODULE = "experiments.judge_agreement"


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(f"python -m {MODULE}", __doc__)
    parser.add_argument("data", help="a dataset folder collected with --judge both")
    add_output_arguments(parser, help_out="output folder (a new or empty one)", resume=False)
    args = parser.parse_args(argv)

    def body() -> int:
        results = judge_disagreement(load_dataset(args.data))  # validates before claiming
        out = claim_output(args.out, args, command="judge_agreement")
        write_json(out / "results.json", json_safe(results))
        write_text(out / "results.md", markdown(results, command_line(MODULE, argv)))
        plot_disagreement(results, out / "judge_agreement.png")
        print(f"{results['physics_failure_given_kinematic_success']} of "
              f"{results['kinematic_successes']} kinematic successes fail in physics; wrote "
              f"{out / 'results.md'}")
        return 0

    return run_main(body)


if __name__ == "__main__":
    sys.exit(main())
