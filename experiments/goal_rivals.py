"""Goal rivals: the true success of the one goal each selector picks, per class.

    # 1. choose the standoff rule and the refinement radii on calibration seeds (>= 7000):
    python -m experiments.goal_rivals --mode calibrate --out runs/rivals_calib \\
        [--num_tasks 30 --num_envs 10 --trials 20 --seed 7000 --workers 2]
    # 1b. fit the checkpoint's task-level Fea^t calibration on calibration seeds (writes
    #     DIR/fea_calibration.json; ship it as grop_drake/checkpoints/<stem>.fea_calibration.json):
    python -m experiments.goal_rivals --mode calibrate_fea --out runs/fea_calib \\
        [--num_tasks 90 --num_envs 30 --trials 20 --seed 7000 --workers 1]
    # 2. score every selector with the decided rules on evaluation seeds (< 7000):
    python -m experiments.goal_rivals --mode evaluate --out runs/rivals_eval \\
        --decision runs/rivals_calib/results.json [--num_tasks 40 --num_envs 20 --trials 30
        --seed 0 --workers 2]

Selectors: the baselines' uniform-close rule, the standoff rule, the FCN's Smp / argmax /
refined argmax, the IRM's argmax / refined argmax, and the argmax of a Monte-Carlo Psi
computed at planning time with 1, 3 and 10 trials per cell; where the checkpoint has a Fea^t
calibration for the world, the FCN rules again with calibrated Fea^t (``*_cal``, planned as
``grop_calibrated`` plans; same goals). Every goal gets --trials fresh
noisy trials with the same draws for every selector. Reports, per (target, side) class (own-
side interior, far side, end seat): mean truth and the paired difference to ``standoff``
(task-clustered 95 % CIs); the error of each Psi selector's own Fea^t; and the speed-quality
frontier (true success against seconds per target). Library: grop_drake.studies.goal_rivals.

Writes DIR/results.json, DIR/results.md, DIR/run_info.json (and DIR/frontier.png when
evaluating); DIR/records.jsonl holds one record per task (--resume computes what is missing).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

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
)
from grop_drake.evaluation.report.markdown import fmt, markdown_table
from grop_drake.evaluation.tasks import MIN_ROOT_SEED
from grop_drake.fileio import save_figure
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME

MODULE = "experiments.goal_rivals"
STUDY = "goal_rivals"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    add_output_arguments(p, help_out="output folder (a new or empty one; see --resume and "
                                     "--overwrite)")
    p.add_argument("--mode", choices=("calibrate", "calibrate_fea", "evaluate"), required=True,
                   help="calibrate: candidates on calibration seeds; calibrate_fea: the FCN "
                        "rules on calibration seeds, fitting the checkpoint's Fea^t "
                        "calibration; evaluate: every selector")
    p.add_argument("--decision", default=None,
                   help="evaluate: the calibration's results.json (its decided rules)")
    p.add_argument("--checkpoint", default=None,
                   help="FCN checkpoint (default: the shipped fcn_small.pt)")
    p.add_argument("--seed", type=int, default=None,
                   help=f"root seed (calibrate: >= {MIN_ROOT_SEED}, default {MIN_ROOT_SEED}; "
                        f"evaluate: < {MIN_ROOT_SEED}, default 0)")
    p.add_argument("--num_envs", type=positive_int, default=10, help="environments")
    p.add_argument("--num_tasks", type=positive_int, default=30, help="tasks")
    p.add_argument("--trials", type=positive_int, default=20, help="trials per goal")
    add_executor_arguments(p)
    add_judge_argument(p)
    add_quiet_argument(p)
    add_scenario_arguments(p)
    return p


def _pm(v: dict) -> str:
    ci = v.get("ci95")
    return "-" if v["mean"] is None else f"{v['mean']:.3f} [{ci[0]:+.3f}, {ci[1]:+.3f}]"


def markdown(result: dict, command: str, wall_s: float) -> str:
    from grop_drake.studies.goal_rivals import CLASSES

    sel = result["selectors"]
    classes = [c for c in (*CLASSES, "all")]
    world = result.get("world", DEFAULT_SCENARIO_NAME)
    lines = [f"# Goal rivals ({result['mode']}, world {world})",
             "", f"Command: `{command}`", "",
             f"{result['tasks']} tasks, {result['sides']} (target, side) pairs "
             f"({', '.join(f'{c}: {n}' for c, n in result['class_counts'].items())}); "
             f"{result['trials']} trials per goal, the same draws for every selector.", "",
             "Mean true success (task-clustered 95 % CI):", ""]
    rows = [[name] + [_pm(v[c]["truth"]) if c in v else "-" for c in classes]
            for name, v in sel.items()]
    lines.append(markdown_table(["selector", *classes], rows))
    ref = result.get("reference")
    if ref:
        lines += ["", f"Paired difference to `{ref}`:", ""]
        rows = [[name] + [_pm(v[c][f"minus_{ref}"]) if c in v else "-" for c in classes]
                for name, v in sel.items() if name != ref]
        lines.append(markdown_table(["selector", *classes], rows))
    vs = result.get("vs_best_no_learning")
    if vs:
        lines += ["", f"Paired difference to `{vs['reference']}` (the refined IRM, GROP-IRM's "
                  f"rule):", ""]
        rows = [[name] + [_pm(v[c]) if c in v else "-" for c in classes]
                for name, v in vs["selectors"].items()]
        lines.append(markdown_table(["selector", *classes], rows))
    psi = result["psi_of"]
    rows = [[name, fmt(v["all"]["fea_abs_err"], 3), fmt(v["all"]["fea_bias"], 3)]
            for name, v in sel.items() if psi[name] != "uniform"]
    lines += ["", "Fea^t (the selector's own expectation of its goal) minus truth:", "",
              markdown_table(["selector", "mean |Fea^t - truth|", "bias"], rows)]
    if result.get("fea_diagnostics"):
        rows = [[name, fmt(sel[name]["all"]["fea_abs_err"], 3), fmt(v["noise_floor"], 3),
                 fmt(v["isotonic_in_sample"], 3)]
                for name, v in result["fea_diagnostics"].items()]
        lines += ["", "Where the Fea^t error comes from: the error a perfect Fea^t would still "
                  "show against a truth of this many trials (noise floor), and the error of "
                  "the best monotone map of this Fea^t fitted on these very pairs (in-sample, "
                  "optimistic: the floor of any calibration g(Fea^t)):", "",
                  markdown_table(["selector", "mean |Fea^t - truth|", "noise floor",
                                  "isotonic in-sample"], rows)]
    if result["mode"] != "evaluate" and result.get("fea_calibration"):
        methods = None
        rows = []
        for name, c in result["fea_calibration"].items():
            fit = c["fit"]
            cv = dict(fit["cv_mae"])
            methods = methods or list(cv)
            rows.append([name, fit["method"], *(fmt(cv[m], 4) for m in methods),
                         len(c["x"]), fit["pairs"]])
        lines += ["", "Task-level Fea^t calibration (fitted on these calibration records; "
                  "mean |g(Fea^t) - truth| on held-out tasks, 5-fold, per candidate):", "",
                  markdown_table(["selector", "chosen", *methods, "knots", "pairs"], rows)]
        if result.get("fea_calibration_file"):
            lines += ["", f"Written to `{result['fea_calibration_file']}`; ship it beside the "
                      f"checkpoint as `{result['install_as']}`."]
    if result.get("calibrated_fea"):
        rows = [[name, fmt(v["fea_abs_err"], 3), fmt(v["fea_bias"], 3), v["n"]]
                for name, v in result["calibrated_fea"].items()]
        lines += ["", "After the task-level calibration fitted on the calibration seeds "
                  "(isotonic g(Fea^t) -> truth):", "",
                  markdown_table(["selector", "mean |g(Fea^t) - truth|", "bias", "pairs"],
                                 rows)]
    if "seconds" in result:
        rows = [[name, fmt(s["per_target_s"], 4), fmt(s["psi_s"], 4), fmt(s["select_s"], 4),
                 fmt(s["irm_node_s"], 3), fmt(sel[name]["all"]["truth"]["mean"], 3)]
                for name, s in result["seconds"].items()]
        lines += ["", "Speed-quality frontier (seconds per target, both sides; the IRM's "
                  "lattice nodes are a one-off build per process, shown apart):", "",
                  markdown_table(["selector", "per target s (frontier)", "Psi s",
                                  "selection s", "of Psi: IRM node builds s", "truth (all)"],
                                 rows),
                  "", "![frontier](frontier.png)"]
    if "decision" in result:
        lines += ["", f"Decision: `{json.dumps(result['decision'])}`"]
    lines += ["", f"Wall time: {wall_s:.1f} s this invocation.", ""]
    return "\n".join(lines)


def world_label(args: argparse.Namespace, scenario) -> str:
    """The world the run scored, for its title: the scenario's name, marked when a file or
    YAML text changed it from the shipped entry of that name."""
    from grop_drake.world.scenario_io import scenario_fingerprint, shipped_fingerprint

    name = args.scenario_name or DEFAULT_SCENARIO_NAME
    same = (args.scenario_file is None
            and shipped_fingerprint(name) == scenario_fingerprint(scenario))
    return name if same else f"{name}, modified"


def frontier_figure(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for name, s in result["seconds"].items():
        t = result["selectors"][name]["all"]["truth"]
        x = s["per_target_s"]
        ax.errorbar([x], [t["mean"]], yerr=[[t["mean"] - t["ci95"][0]],
                                           [t["ci95"][1] - t["mean"]]], fmt="o", capsize=3)
        ax.annotate(name, (x, t["mean"]), textcoords="offset points", xytext=(4, 4),
                    fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("seconds per target (Psi + goal selection, both sides; IRM map built)")
    ax.set_ylabel("true success of the chosen goal")
    ax.set_title(f"Speed-quality frontier ({result.get('world', DEFAULT_SCENARIO_NAME)})")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the study; returns the exit status."""
    args = build_parser().parse_args(argv)

    def body() -> int:
        from grop_drake.cli import scenario_from_args
        from grop_drake.evaluation.run import ExecutorSettings, run_units
        from grop_drake.evaluation.store import (
            ResultStore,
            command_line,
            record_run_info,
            write_json,
            write_text,
        )
        from grop_drake.evaluation.tasks import make_tasks
        from grop_drake.feasibility.calibration import FeaCalibration, FeaCalibrationFile
        from grop_drake.feasibility.image_geometry import geometry_from_scenario
        from grop_drake.learning.checkpoint import CheckpointRef
        from grop_drake.learning.fea_calibration import (
            CheckpointCalibrations,
            truth_of,
            world_sha256,
        )
        from grop_drake.planning.config import StandoffGoals
        from grop_drake.station.physics import make_judge
        from grop_drake.studies.calibration.candidates import calibration_environment_seed
        from grop_drake.studies.goal_rivals import (
            BEST_NO_LEARNING,
            Decision,
            RivalsUnit,
            calibrated_fea_errors,
            calibrated_selectors,
            decide,
            evaluate_selectors,
            fea_diagnostics,
            fit_calibrations,
            psi_of_selectors,
            rivals_key,
            run_rivals_unit,
            selector_seconds,
        )
        from grop_drake.trials.trial import check_scenario_world
        from grop_drake.world.scenario_io import dump_scenario, scenario_fingerprint

        calibrate = args.mode in ("calibrate", "calibrate_fea")
        seed = args.seed if args.seed is not None else (MIN_ROOT_SEED if calibrate else 0)
        if calibrate and seed < MIN_ROOT_SEED:
            raise UserError(f"--seed: calibration uses root seeds >= {MIN_ROOT_SEED}")
        if not calibrate and seed >= MIN_ROOT_SEED:
            raise UserError(f"--seed: evaluation seeds are < {MIN_ROOT_SEED} (the calibration's "
                            f"are >= {MIN_ROOT_SEED})")
        decision, fea_maps = None, {}
        if not calibrate:
            if args.decision is None:
                raise UserError("--mode evaluate needs --decision (the calibration's "
                                "results.json)")
            try:
                calibration = json.loads(Path(args.decision).read_text())
                d = calibration["decision"]
                fea_maps = calibration.get("fea_calibration", {})
                if any("goal_rule" not in m for m in fea_maps.values()):
                    fea_maps = {}  # maps without a FeaCalibration: not read
                fea_maps = {n: FeaCalibration.from_json(m) for n, m in fea_maps.items()}
                decision = Decision(StandoffGoals(standoff=d["standoff"],
                                                  nudge_step=d["nudge_step"],
                                                  max_nudge=d["max_nudge"]),
                                    float(d["fcn_refine"]), float(d["irm_refine"]))
            except (OSError, ValueError, KeyError, TypeError) as e:
                raise UserError(f"--decision {args.decision}: not a calibration result "
                                f"({e})") from None
        quiet_drake_logging(args.verbose)
        command = command_line(MODULE, argv)
        start = time.perf_counter()
        scenario = scenario_from_args(args)
        check_scenario_world(scenario)
        judge = make_judge(args.judge)
        checkpoint = CheckpointRef.resolve(args.checkpoint, scenario)
        checkpoint.load(geometry_from_scenario(scenario)[0])
        world = world_sha256(scenario, truth_of(judge.name))
        calibrations = CheckpointCalibrations(checkpoint, scenario, truth_of(judge.name))
        calibrated = () if calibrate else calibrated_selectors(decision, calibrations.find)
        if calibrate:
            tasks = make_tasks(scenario, args.num_tasks, args.num_envs, seed, STUDY,
                               env_seed=calibration_environment_seed)
        else:
            tasks = make_tasks(scenario, args.num_tasks, args.num_envs, seed, STUDY)
        identity = {"experiment": STUDY, "mode": args.mode,
                    "scenario_sha256": scenario_fingerprint(scenario),
                    "checkpoint_sha256": checkpoint.sha256, "seed": seed,
                    "num_envs": args.num_envs, "trials": args.trials,
                    "decision": decision.to_json() if decision else None,
                    **judge.manifest()}
        if calibrated:  # only then: stores without calibrated selectors resume as they were
            identity.update(calibrated=list(calibrated),
                            fea_calibration_sha256=calibrations.sha256)
        out = Path(args.out)
        yaml = dump_scenario(scenario)
        executor = ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet)
        with ResultStore(out, identity, output_mode(args)) as store:
            units = sorted((RivalsUnit(yaml, checkpoint, t, args.trials, args.mode, decision,
                                       calibrated, judge)
                            for t in tasks if rivals_key(t.index) not in store),
                           key=lambda u: (u.task.env_index, u.task.index))
            run_units(store, units, executor, STUDY, fn=run_rivals_unit)
            records = [store.get(rivals_key(t.index)) for t in tasks]
            counts: dict[str, int] = {}
            for r in records:
                for s in r["sides"]:
                    counts[s["class"]] = counts.get(s["class"], 0) + 1
            psi_of = psi_of_selectors(args.mode, decision, calibrated)
            result = {"experiment": STUDY, "mode": args.mode, "world": world_label(args, scenario),
                      "tasks": len(tasks),
                      "seed": seed, "trials": args.trials,
                      "sides": sum(counts.values()), "class_counts": counts,
                      "psi_of": psi_of}
            if args.mode == "calibrate":
                chosen, means = decide(records)
                fitted = fit_calibrations(records, args.mode, chosen, world)
                result.update(selectors=evaluate_selectors(records), decision=chosen.to_json(),
                              candidate_means=means,
                              fea_calibration={n: c.to_json() for n, c in fitted.items()})
            elif args.mode == "calibrate_fea":
                fitted = fit_calibrations(records, args.mode, None, world)
                result.update(selectors=evaluate_selectors(records),
                              fea_calibration={n: c.to_json() for n, c in fitted.items()},
                              fea_calibration_file="fea_calibration.json",
                              install_as=checkpoint.fea_calibration_path.name)
                FeaCalibrationFile(checkpoint.sha256, tuple(fitted.values())).save(
                    out / "fea_calibration.json")
            else:
                best = BEST_NO_LEARNING
                vs_best = evaluate_selectors(records, best)
                result.update(reference="standoff",
                              selectors=evaluate_selectors(records, "standoff"),
                              vs_best_no_learning={
                                  "reference": best,
                                  "selectors": {n: {c: v[f"minus_{best}"] for c, v in t.items()}
                                                for n, t in vs_best.items()
                                                if psi_of[n] in ("fcn", "mc1", "mc3",
                                                                 "mc10")}},
                              seconds=selector_seconds(records, psi_of),
                              decision=decision.to_json(),
                              calibrated_fea=calibrated_fea_errors(records, fea_maps),
                              fea_diagnostics=fea_diagnostics(
                                  records, [n for n, p in psi_of.items() if p != "uniform"]))
                frontier_figure(result, out / "frontier.png")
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
