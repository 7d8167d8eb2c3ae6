"""Fits the inverse-reachability rival on a training dataset's labels (as Psi is trained).

    python -m experiments.fit_rivals DATA --out DIR [--max_tasks 100] [--cache_dir C]
        [--scenario_file F --scenario_name N --scenario_text YAML] [--overwrite]

Tries every (irm_clearance, irm_noise_scale) of grop_drake.studies.rival_fit's candidates on
the tasks of DATA (the training environments only) and keeps the lowest Brier score against
their labels. Writes DIR/results.json and DIR/results.md; ``results.json["scenario_text"]``
is the override every study takes (``--scenario_text``) to run the fitted rival.
"""

from __future__ import annotations

import sys

from grop_drake.cli import (
    ArgumentParser,
    UserError,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    claim_output,
    positive_int,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
)
from grop_drake.dataset.store import load_dataset
from grop_drake.evaluation.store import command_line
from grop_drake.fileio import write_json, write_text
from grop_drake.studies.rival_fit import fit_irm, markdown
from grop_drake.world.scenario_io import dump_scenario, scenario_from_yaml

MODULE = "experiments.fit_rivals"


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(f"python -m {MODULE}", __doc__)
    parser.add_argument("data", help="the training dataset folder")
    parser.add_argument("--max_tasks", type=positive_int, default=None,
                        help="fit on the dataset's first tasks only (default: all)")
    parser.add_argument("--cache_dir", default=None, help="the IRM's node cache folder")
    add_output_arguments(parser, help_out="output folder (a new or empty one)", resume=False)
    add_quiet_argument(parser)
    add_scenario_arguments(parser)
    args = parser.parse_args(argv)

    def body() -> int:
        quiet_drake_logging(args.verbose)
        dataset = load_dataset(args.data)
        scenario = scenario_from_args(args)
        data_world = scenario_from_yaml(dataset.manifest["scenario_yaml"])
        if dump_scenario(data_world) != dump_scenario(scenario):
            raise UserError(f"{args.data} was collected in another scenario than the one "
                            f"given: pass its --scenario_* flags")
        out = claim_output(args.out, args, command="fit_rivals")

        def progress(done: int, total: int) -> None:
            if not args.quiet:
                print(f"\r{done}/{total} tasks", end="", file=sys.stderr, flush=True)

        results = fit_irm(dataset, scenario, max_tasks=args.max_tasks,
                          cache_dir=args.cache_dir, progress=progress)
        command = command_line(MODULE, argv)
        results["command"] = command
        write_json(out / "results.json", results)
        write_text(out / "results.md", markdown(results, command))
        print(f"\nchosen {results['scenario_text']} (Brier {results['chosen']['brier']}, "
              f"unfitted {results['default_brier']}); wrote {out / 'results.md'}")
        return 0

    return run_main(body)


if __name__ == "__main__":
    sys.exit(main())
