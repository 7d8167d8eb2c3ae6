"""World calibration on the paper's baselines (PETLON and DVH, never GROP).

    python -m experiments.calibrate_world --out runs/calib [--seed 7000 --num_envs 15
        --tasks_per_env 8 --gt_trials 3 --gt_cutoff 1.2 --dvh_worlds 3 --workers 2]
        [--resume | --overwrite]
    python -m experiments.calibrate_world --out runs/calib --rerun_fcn CANDIDATE_ID
        --checkpoint runs/fcn_x/model.pt [--train_data data/x] (same settings flags)

Picks the target placement, the chairs, their seat-edge gap, the landing noise sigma_xy and
the baselines' reach radius so that PETLON and DVH land near the paper's Table I completion
(0.63 and 0.73). Screens A (targets x noise) and B (chairs, gap, target offsets around A's
best) run PETLON only, every world at the reach radii --radii; then worlds are scored in full
(oracle-Psi DVH from region Monte-Carlo ground truth, --gt_trials per cell within --gt_cutoff
m) in order of their bound |PETLON - 0.63| until --dvh_worlds are done or the next bound cannot
beat the best score |PETLON - 0.63| + |DVH - 0.73| (branch and bound). Every candidate world
is written out in full on top of the scenario banquet_original (the world before the
calibration; so there are no scenario flags). Library: grop_drake.studies.calibration.candidates
(model), .calibration_truth (oracle Psi, work unit), .calibration_run (procedure).

Writes DIR/results.json (strict JSON, a function of the records only), DIR/results.md (the
candidate table and the best world's --scenario_text), DIR/run_info.json (wall times);
DIR/records.jsonl holds one record per (world, Psi, task, radius), so --resume computes only
what is missing. --rerun_fcn replans a scored candidate's tasks with --checkpoint as DVH's Psi
into DIR/fcn_<sha>/ (its own store: --resume/--overwrite apply to it) and checks that PETLON
comes out identical.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from grop_drake.cli import (
    ArgumentParser,
    UserError,
    add_executor_arguments,
    add_output_arguments,
    add_quiet_argument,
    float_list,
    int_at_least,
    non_negative_int,
    output_mode,
    positive_float,
    positive_int,
    quiet_drake_logging,
    run_main,
)
from grop_drake.evaluation.report.markdown import fmt, markdown_table
from grop_drake.evaluation.tasks import MIN_ROOT_SEED

MODULE = "experiments.calibrate_world"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    add_output_arguments(p, help_out="output folder (a new or empty one; see --resume and "
                                     "--overwrite)")
    p.add_argument("--seed", type=int_at_least(MIN_ROOT_SEED, "calibration root seeds"),
                   default=MIN_ROOT_SEED, help=f"root seed (>= {MIN_ROOT_SEED})")
    p.add_argument("--num_envs", type=positive_int, default=15,
                   help="calibration environments")
    p.add_argument("--tasks_per_env", type=positive_int, default=8, help="tasks per environment")
    p.add_argument("--gt_trials", type=positive_int, default=3,
                   help="Monte-Carlo trials per region cell of DVH's oracle Psi")
    p.add_argument("--gt_cutoff", type=positive_float, default=1.2,
                   help="oracle cells farther than this from the target are 0 (m)")
    p.add_argument("--radii", type=float_list, default="0.85,0.95,1.05",
                   help="the baselines' reach radii (m), comma separated")
    p.add_argument("--velocity", type=positive_float, default=0.6, help="base speed (m/s)")
    p.add_argument("--dvh_worlds", type=non_negative_int, default=3,
                   help="at most this many worlds get the full (ground truth + DVH) score")
    p.add_argument("--stages", choices=("A", "A,B"), default="A,B", metavar="A|A,B",
                   help="the screens to run, in order (A alone: a quick look)")
    add_executor_arguments(p)
    p.add_argument("--rerun_fcn", default=None, metavar="CANDIDATE_ID",
                   help="replan a scored candidate's tasks with --checkpoint as DVH's Psi")
    p.add_argument("--checkpoint", default=None,
                   help="FCN checkpoint (with --rerun_fcn; default: the shipped fcn_small.pt)")
    p.add_argument("--train_data", default=None,
                   help="the checkpoint's dataset (checks calibration/training disjointness)")
    add_quiet_argument(p)
    return p


def _settings(args: argparse.Namespace):
    from grop_drake.studies.calibration.procedure import CalibrationSettings

    return CalibrationSettings(seed=args.seed, num_envs=args.num_envs,
                               tasks_per_env=args.tasks_per_env, gt_trials=args.gt_trials,
                               gt_cutoff=args.gt_cutoff, radii=tuple(args.radii),
                               velocity=args.velocity, dvh_worlds=args.dvh_worlds,
                               stages=tuple(args.stages.split(",")))


def _executor(args: argparse.Namespace):
    from grop_drake.evaluation.run import ExecutorSettings

    return ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet)


def _log(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------ reports
def _pm(stats, nd: int = 3, sign: bool = False) -> str:
    if stats is None:
        return "–"
    mean = f"{stats.mean:+.{nd}f}" if sign else f"{stats.mean:.{nd}f}"
    return f"{mean} ± {fmt(stats.se_env, nd)}"


def _targets(world) -> str:
    if world.placement == "uniform":
        return f"uniform m={world.edge_margin:.2f}"
    lo, hi = world.edge_offset_range
    return f"seats [{lo:.2f}, {hi:.2f}]"


def candidate_table(result) -> str:
    """The candidate table (docs/world_calibration.md's layout)."""
    header = ["stage", "candidate", "targets", "chairs", "gap (m)", "σ_xy (m)", "r (m)",
              "PETLON", "DVH oracle-Ψ", "DVH − PETLON", "score"]
    rows = []
    for c in result.candidates:
        w, s = c.world, c.summary
        score = (f"{s.score:.3f}" if s.score is not None else
                 f"≥ {s.bound:.3f} ({c.status.replace('_', ' ')})")
        rows.append([c.stage, f"`{c.id}`", _targets(w), f"{w.chairs[0]}–{w.chairs[1]}",
                     f"{w.gap[0]:.2f}–{w.gap[1]:.2f}", f"{w.sigma_xy:.2f}", f"{c.radius:.2f}",
                     _pm(s.petlon), _pm(s.dvh), _pm(s.dvh_minus_petlon, sign=True), score])
    return markdown_table(header, rows)


def decision_line(result) -> str:
    """What the calibration decides about the shipped default world (the incumbent)."""
    from .report_studies import decision_text

    d = result.decision
    inc = result.candidate(d.incumbent) if d.incumbent else None
    return decision_text(d.to_json(), inc.summary.score if inc is not None else None)


def markdown(result, command: str, info: dict, stage_wall: dict) -> str:
    from grop_drake.studies.calibration.candidates import BASE_SCENARIO, PAPER_TARGETS
    from grop_drake.world.scenario_io import LoadScenario, dump_scenario

    st = result.settings
    lines = ["# World calibration on the baselines (never GROP)", "",
             f"Command: `{command}`", "",
             f"Seeds: environments `SeedSequence((0xCA11E, {st['seed']}, e))`, e < "
             f"{st['num_envs']}, study `calibrate_world`, {st['num_envs'] * st['tasks_per_env']}"
             f" tasks ({st['tasks_per_env']} per environment), {st['velocity']} m/s. Means are "
             f"over environments, ± the clustered standard error (spread of the environment "
             f"means / √envs). Score = |PETLON − {PAPER_TARGETS['petlon']}| "
             f"+ |DVH − {PAPER_TARGETS['dvh']}| (paper Table I). Oracle Ψ: "
             f"{st['gt_trials']} Monte-Carlo trials per free region cell within "
             f"{st['gt_cutoff']} m. Worlds are overrides on `{BASE_SCENARIO}`. A PETLON-only "
             f"row shows its bound |PETLON − 0.63|: pruned (it cannot beat the best score) or "
             f"over budget (--dvh_worlds {st['dvh_worlds']} spent).", "",
             candidate_table(result), ""]
    best = result.best
    if best is None:
        lines += ["No world was scored in full (--dvh_worlds 0?).", ""]
    else:
        shipped = dump_scenario(LoadScenario()) == dump_scenario(best.world.scenario(best.radius))
        lines += [f"Best: `{best.id}` {best.world.label} r = {best.radius:.2f} m (score "
                  f"{best.summary.score:.3f}):", "",
                  f"`--scenario_name {BASE_SCENARIO} --scenario_text "
                  f"'{best.world.scenario_text(best.radius)}'`", "",
                  f"The shipped default scenario (`banquet`) is this world: "
                  f"{'yes' if shipped else 'no'}.", ""]
    lines += [decision_line(result), ""]
    lines += [f"Wall time: {info['wall_s']:.1f} s this invocation ({info['units_computed']} "
              f"units computed; {', '.join(f'{k} {v:.0f} s' for k, v in stage_wall.items())}), "
              f"{info['total_s']:.1f} s over all invocations in this folder, "
              f"{info.get('workers')} worker(s) on {info['cpu_count']} CPU(s).", ""]
    return "\n".join(lines)


# ------------------------------------------------------------------------------ commands
def _calibrate(args: argparse.Namespace, command: str, start: float) -> int:
    from grop_drake.evaluation.store import (
        ResultStore,
        read_run_info,
        record_run_info,
        write_json,
        write_text,
    )
    from grop_drake.studies.calibration.procedure import calibrate
    # Everything is validated before the folder is claimed (the settings, and the base
    # scenario by settings.identity()). The static world is always the shipped
    # banquet_original (there are no scenario flags), so its plant-level check
    # (trial.check_scenario_world) is left to the scenario tests.
    settings = _settings(args)
    out = Path(args.out)
    with ResultStore(out, settings.identity(), output_mode(args)) as store:
        run = calibrate(settings, store, _executor(args), _log)
        write_json(out / "results.json", run.result.to_json())
        info = record_run_info(out, command, time.perf_counter() - start, run.units, {
            "workers": 1 if args.executor == "serial" else args.workers,
            "executor": args.executor,
            "stage_wall_s": run.stage_wall_s})
        info["total_s"] = sum(r["wall_s"] for r in read_run_info(out))
        write_text(out / "results.md", markdown(run.result, command, info, run.stage_wall_s))
    best = run.result.best
    if best is not None:
        s = best.summary
        print(f"best {best.id} {best.world.label} r={best.radius:.2f}: PETLON {_pm(s.petlon)}, "
              f"DVH {_pm(s.dvh)}, score {s.score:.3f}")
        print(f"  --scenario_name banquet_original --scenario_text "
              f"'{best.world.scenario_text(best.radius)}'")
    print(f"wrote {out / 'results.json'}, results.md ({info['wall_s']:.1f} s, {run.units} "
          f"units computed)")
    return 0


def _rerun(args: argparse.Namespace, command: str, start: float) -> int:
    from grop_drake.evaluation.store import (
        ResultStore,
        StudyError,
        record_run_info,
        write_json,
        write_text,
    )
    from grop_drake.learning.checkpoint import CheckpointRef
    from grop_drake.studies.calibration.candidates import CalibrationError
    from grop_drake.studies.calibration.procedure import CalibrationResult, rerun_fcn

    out = Path(args.out)
    path = out / "results.json"
    try:
        result = CalibrationResult.from_json(json.loads(path.read_text()))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise UserError(f"--rerun_fcn reads a finished calibration's {path} ({e}); run the "
                        f"calibration into --out first") from e
    candidate = result.candidate(args.rerun_fcn)
    if candidate is None:
        raise UserError(f"no candidate {args.rerun_fcn!r} in {path}; the best ones: "
                        f"{', '.join(result.ranked[:5])}")
    checkpoint = CheckpointRef.resolve(args.checkpoint, candidate.world.scenario())
    checkpoint.load_for(candidate.world.scenario())
    settings = _settings(args)
    fcn_dir = out / f"fcn_{checkpoint.sha256[:10]}"
    oracle = ResultStore(out, settings.identity(), "resume")
    try:
        oracle.open()
    except StudyError as e:
        raise CalibrationError(f"--rerun_fcn needs the calibration's own settings flags: "
                               f"{e}") from e
    try:
        with ResultStore(fcn_dir, {**settings.identity(), "checkpoint_sha256":
                                   checkpoint.sha256}, output_mode(args)) as fcn_store:
            rerun, units = rerun_fcn(settings, oracle, fcn_store, candidate, checkpoint,
                                     _executor(args), args.train_data)
            name = candidate.id.replace("@", "_")
            write_json(fcn_dir / f"{name}.json", rerun.to_json())
            f, o = rerun.fcn, rerun.oracle
            text = (f"{candidate.id} {candidate.world.label} r={candidate.radius:.2f}\n"
                    f"PETLON {_pm(f.petlon)} (identical to the oracle run: "
                    f"{rerun.petlon_identical})\n"
                    f"DVH FCN {_pm(f.dvh)}, oracle {_pm(o.dvh)}; score FCN {f.score:.3f}, "
                    f"oracle {o.score:.3f}; side Fea^t MAE vs oracle "
                    f"{fmt(rerun.side_fea_mae_vs_oracle, 3)}; same DVH sides "
                    f"{rerun.dvh_same_sides_as_oracle:.2f}")
            write_text(fcn_dir / f"{name}.md",
                       f"# FCN rerun\n\nCommand: `{command}`\n\n{text}\n")
            record_run_info(fcn_dir, command, time.perf_counter() - start, units)
    finally:
        oracle.close()
    print(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the calibration, or its FCN rerun; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.rerun_fcn and not args.checkpoint:
        parser.error("--rerun_fcn needs --checkpoint")
    if not args.rerun_fcn and (args.checkpoint or args.train_data):
        parser.error("--checkpoint and --train_data are read with --rerun_fcn only")

    def body() -> int:
        from grop_drake.evaluation.store import command_line

        quiet_drake_logging(args.verbose)
        command = command_line(MODULE, argv)
        start = time.perf_counter()
        return (_rerun if args.rerun_fcn else _calibrate)(args, command, start)

    return run_main(body, interrupted=f"stopped; the records in {args.out} are kept: rerun "
                                      f"with --resume to continue")


if __name__ == "__main__":
    raise SystemExit(main())
