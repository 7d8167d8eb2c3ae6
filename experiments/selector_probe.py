"""Goal-selector probe: which one goal per (target, side)? (a measurement; GROP unchanged)

    python -m experiments.selector_probe --out runs/probe [--checkpoint runs/fcn/model.pt
        --train_data data/x] [--scenario_name banquet_original --scenario_text '...']
        [--num_tasks 45 --num_envs 15 --trials 24 --seed 7000 --workers 2]
        [--resume | --overwrite]

For every (target, side) of the world calibration's tasks (its environment namespace, study
name and root seeds >= 7000) in one world (default: the shipped, calibrated banquet), each
goal selector turns the FCN heatmap over the side's obstacle-free cells into a distribution;
the probe reports its mean true success (Monte-Carlo truth, --trials per cell) and
|Fea^t - truth|. Library: grop_drake.studies.selector_probe.

Writes DIR/results.json (strict JSON), DIR/results.md, DIR/run_info.json; DIR/records.jsonl
holds one record per task (--resume computes only what is missing).
"""

from __future__ import annotations

import time
from pathlib import Path

from grop_drake.cli import (
    ArgumentParser,
    add_executor_arguments,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    int_at_least,
    output_mode,
    positive_int,
    quiet_drake_logging,
    run_main,
)
from grop_drake.evaluation.report.markdown import fmt, markdown_table
from grop_drake.evaluation.tasks import MIN_ROOT_SEED

MODULE = "experiments.selector_probe"


def _trials(text: str) -> int:
    # The library's bound, imported when a value is parsed (the module loads Drake and torch,
    # which --help should not).
    from grop_drake.studies.selector_probe import MIN_TRIALS

    return int_at_least(MIN_TRIALS, "ground-truth trials per cell")(text)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    add_output_arguments(p, help_out="output folder (a new or empty one; see --resume and "
                                     "--overwrite)")
    p.add_argument("--checkpoint", default=None,
                   help="FCN checkpoint (default: the shipped fcn_small.pt)")
    p.add_argument("--train_data", default=None,
                   help="the checkpoint's dataset (checks probe/training disjointness)")
    p.add_argument("--seed", type=int_at_least(MIN_ROOT_SEED, "calibration root seeds"),
                   default=MIN_ROOT_SEED, help=f"root seed (>= {MIN_ROOT_SEED})")
    p.add_argument("--num_envs", type=positive_int, default=15, help="environments")
    p.add_argument("--num_tasks", type=positive_int, default=45, help="tasks")
    p.add_argument("--trials", type=_trials, default=24,
                   help="ground-truth trials per cell (>= 20: halves of >= 10 for the cross-fit)")
    add_executor_arguments(p)
    add_quiet_argument(p)
    add_scenario_arguments(p)
    return p


def markdown(result: dict, command: str, wall_s: float) -> str:
    rows = [[name, f"{fmt(v['truth_all'], 3)} ± {fmt(v['truth_all_se'], 3)}",
             fmt(v["abs_err_all"], 3), f"{fmt(v['truth_pos'], 3)} ± {fmt(v['truth_pos_se'], 3)}",
             fmt(v["abs_err_pos"], 3)] for name, v in result["selectors"].items()]
    return (f"# Selector probe\n\nCommand: `{command}`\n\n{result['tasks']} tasks, "
            f"{result['sides']} (target, side) pairs with candidates, "
            f"{result['sides_with_success']} with any ground-truth success; truth: "
            f"{result['trials']} trials per cell; reach radius {result['reach_radius']} m\n\n"
            + markdown_table(["selector", "truth (all sides)", "|Fea^t - truth| (all)",
                              "truth (sides with success)", "|Fea^t - truth| (those)"], rows)
            + f"\n\nWall time: {wall_s:.1f} s this invocation.\n")


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the probe; returns the exit status."""
    args = build_parser().parse_args(argv)

    def body() -> int:
        from grop_drake.cli import scenario_from_args
        from grop_drake.evaluation.disjoint import check_eval_train_disjoint
        from grop_drake.evaluation.run import ExecutorSettings, run_units
        from grop_drake.evaluation.store import (
            ResultStore,
            command_line,
            record_run_info,
            write_json,
            write_text,
        )
        from grop_drake.evaluation.tasks import make_tasks
        from grop_drake.learning.checkpoint import CheckpointRef
        from grop_drake.studies.calibration.candidates import STUDY, calibration_environment_seed
        from grop_drake.studies.selector_probe import (
            ProbeUnit,
            evaluate_selectors,
            probe_key,
            run_probe_unit,
        )
        from grop_drake.trials.trial import check_scenario_world
        from grop_drake.world.scenario_io import dump_scenario, scenario_fingerprint

        quiet_drake_logging(args.verbose)
        command = command_line(MODULE, argv)
        start = time.perf_counter()
        scenario = scenario_from_args(args)
        check_scenario_world(scenario)
        checkpoint = CheckpointRef.resolve(args.checkpoint, scenario)
        checkpoint.load_for(scenario)
        tasks = make_tasks(scenario, args.num_tasks, args.num_envs, args.seed, STUDY,
                           env_seed=calibration_environment_seed)
        disjoint = check_eval_train_disjoint(checkpoint, {t.env_seed for t in tasks},
                                             args.train_data)
        disjoint["namespace"] = ("calibration environments: SeedSequence((0xca11e, seed, e)); "
                                 "training (collect.py): SeedSequence((0xe7a1, seed, e))")
        identity = {"experiment": "selector_probe",
                    "scenario_sha256": scenario_fingerprint(scenario),
                    "checkpoint_sha256": checkpoint.sha256, "seed": args.seed,
                    "num_envs": args.num_envs, "trials": args.trials}
        out = Path(args.out)
        yaml = dump_scenario(scenario)
        executor = ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet)
        with ResultStore(out, identity, output_mode(args)) as store:
            units = sorted((ProbeUnit(yaml, checkpoint, t, args.trials) for t in tasks
                            if probe_key(t.index) not in store),
                           key=lambda u: (u.task.env_index, u.task.index))
            run_units(store, units, executor, "probe", fn=run_probe_unit)
            records = [store.get(probe_key(t.index)) for t in tasks]
            reach = scenario.baselines.reach_radius
            result = {"experiment": "selector_probe", "tasks": len(tasks),
                      "trials": args.trials, "reach_radius": reach, "disjointness": disjoint,
                      **evaluate_selectors(records, reach)}
            write_json(out / "results.json", result)
            wall = time.perf_counter() - start
            write_text(out / "results.md", markdown(result, command, wall))
            record_run_info(out, command, wall, len(units))
        print(markdown(result, command, wall))
        return 0

    return run_main(body, interrupted=f"stopped; the records in {args.out} are kept: rerun "
                                      f"with --resume to continue")


if __name__ == "__main__":
    raise SystemExit(main())
