"""Fig. 5's real-robot loading demo, in simulation (trials T1 and T2).

    python -m experiments.loading_demo --out DIR [--json] [--paper_values]
        [--trials 20 --decide mc|fcn --executions 20 --seed 0 --workers 2]
        [--checkpoint CKPT] [--resume | --overwrite] [--scenario_file F
        --scenario_name loading_demo_t1 --t2_scenario_name loading_demo_t2 --scenario_text YAML]

An object sits on a small table (scenarios ``loading_demo_t1`` / ``loading_demo_t2``, world
``models/sdf/loading_demo.dmd.yaml``) with two loading sides: *south*, near the robot's start
in the south-west, and *east*, behind two walls (a long detour). In T1 a box
(``obstacle_box.sdf``, ``loading_demo_obstacle.dmd.yaml``) stands near the south side; T2 is
the same scene without it. Deviation from the paper: there the arm robot on the table
placed the object onto the mobile base; here the mobile manipulator itself reaches the object
from its base pose, so "loading from a side" is the same navigate-and-manipulate trial as an
unload (:func:`grop_drake.trials.trial.run_trial` at the object).

The decision itself is library code (:mod:`grop_drake.studies.loading`): the side's
candidate poses, Fea^t from the FCN (out of distribution here) or Monte-Carlo ground truth
(``--trials`` per cell), U = R F - C through the planner's ``score_plan``, and ``--executions``
noisy executions of the decided goal. ``--decide`` picks the heatmap that decides (default
``mc``); both are printed.

``--paper_values`` instead reproduces the published arithmetic (T1: south 0.377, 4.5 m ->
U 7.6; east 0.721, 11.6 m -> U 9.5 -> east; T2: south 0.520 -> U 13.3 -> south) through
``score_plan``/``rank_plans``. ``--json`` prints each trial's per-side feasibility, cost,
utility and the decision as one JSON object on stdout.

Writes ``DIR/results.json``, ``DIR/results.md`` and ``DIR/loading_demo.png``
(``DIR/paper_values.json`` with ``--paper_values``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    add_executor_arguments,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    non_negative_float,
    non_negative_int,
    output_mode,
    positive_int,
    quiet_drake_logging,
    run_main,
    seed_int,
)
from grop_drake.evaluation.paper import PAPER_FIG5, PAPER_FIG5_DECISION, PAPER_FIG5_UTILITY
from grop_drake.evaluation.report.markdown import markdown_table
from grop_drake.evaluation.run import ExecutorSettings, run_units
from grop_drake.evaluation.store import (
    ResultStore,
    command_line,
    record_run_info,
    write_json,
    write_text,
)
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.fileio import save_figure
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import PAPER_R
from grop_drake.studies.loading import (
    SIDES,
    LoadingUnit,
    demo_environment,
    paper_values,
    run_loading_unit,
)
from grop_drake.world.scenario_io import LoadScenario, dump_scenario, scenario_fingerprint

STUDY = "loading_demo"


def build_parser() -> ArgumentParser:
    """The command line."""
    parser = ArgumentParser("python -m experiments.loading_demo", __doc__)
    add_output_arguments(parser, help_out="output folder")
    parser.add_argument("--seed", type=seed_int, default=0, help="root seed")
    add_executor_arguments(parser)
    parser.add_argument("--checkpoint", default=None,
                        help="FCN checkpoint (default: the shipped fcn_small.pt)")
    add_quiet_argument(parser)
    add_scenario_arguments(parser)
    parser.add_argument("--t2_scenario_name", default="loading_demo_t2",
                        help="scenario of trial T2; --scenario_name is T1's "
                             "(default loading_demo_t1)")
    parser.add_argument("--trials", type=positive_int, default=20,
                        help="Monte-Carlo trials per label cell")
    parser.add_argument("--executions", type=non_negative_int, default=20,
                        help="noisy executions of the decided goal")
    parser.add_argument("--decide", choices=("mc", "fcn"), default="mc",
                        help="heatmap the decision uses (mc: ground truth; the FCN is out of "
                             "distribution here)")
    parser.add_argument("--R", type=non_negative_float, default=PAPER_R, help="success bonus")
    parser.add_argument("--json", action="store_true",
                        help="print each trial's per-side values and decision as JSON")
    parser.add_argument("--paper_values", action="store_true",
                        help="reproduce the paper's published arithmetic instead")
    return parser


def plot(results: dict, scenarios: dict, path) -> None:
    """Two panels (T1, T2): scene, ground-truth heatmap, flags, start, decision."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from grop_drake.trials.cache import cached_trial_world
    from grop_drake.world.tables import table_geometry

    fig = Figure(figsize=(13, 5.5), dpi=110)
    axes = fig.subplots(1, 2)
    for ax, (trial, scenario) in zip(axes, scenarios.items(), strict=True):
        world = cached_trial_world(dump_scenario(scenario), demo_environment(scenario).to_json())
        g = world.occupancy.grid
        ax.imshow(world.occupancy.occupied.T, origin="lower", cmap="Greys", alpha=0.4,
                  extent=(g.x0, g.x0 + g.nx * g.resolution, g.y0, g.y0 + g.ny * g.resolution),
                  interpolation="nearest")
        r = results["trials"][trial]
        target = np.asarray(r["object"])
        est = r["estimators"][results["decide"]]
        # The obstacle of T1 (drawn dotted in T2, where it is absent), read from T1's plant.
        box = table_geometry(scenarios["T1"], "obstacle")
        (ox, oy), (sx, sy) = box.center, box.size
        ax.add_patch(Rectangle((ox - sx / 2 - 0.05, oy - sy / 2 - 0.05), sx + 0.1, sy + 0.1,
                               fill=False, ec="green", lw=2.0,
                               ls="-" if trial == "T1" else ":"))
        _, grid = geometry_from_scenario(scenario)
        label = np.asarray(r["mc_label"], dtype=float)
        hx, hy = grid.rows * grid.pitch_along / 2, grid.cols * grid.pitch_across / 2
        ax.imshow(np.ma.masked_less(label.T, 0.02), origin="lower", cmap="RdYlGn", vmin=0,
                  vmax=1, alpha=0.8, extent=(target[0] - hx, target[0] + hx,
                                             target[1] - hy, target[1] + hy), zorder=2)
        ax.plot(target[0], target[1], "s", color="darkorange", ms=9, mec="k", zorder=6)
        start = world.start
        ax.plot(start[0], start[1], "o", color="royalblue", ms=9, zorder=6)
        for side in SIDES:
            flag = scenario.loading_poses.get(side)
            s = est["sides"][side]
            if flag is not None:
                ax.plot(flag[0], flag[1], "^", color="red", ms=11, zorder=6)
            goal = s.get("goal")
            text = f"{side}: F={s['feasibility']:.3f} C={s['cost']:.1f} U={s['utility']:.1f}"
            if goal is not None:
                ax.plot(goal[0], goal[1], "x", color="k", ms=8, zorder=7)
                route = world.navigator.plan(start, np.asarray(goal))
                if route is not None and side == est["decision"]:
                    p = np.asarray(route.waypoints)
                    ax.plot(p[:, 0], p[:, 1], "-", color="royalblue", lw=1.5, zorder=4)
            ax.text(0.02, 0.97 - 0.06 * SIDES.index(side), text, transform=ax.transAxes,
                    fontsize=9, va="top", bbox=dict(fc="white", ec="none", alpha=0.8))
        ax.set_title(f"{trial}: decision {est['decision']} (ground truth heatmap shown; "
                     f"decided with {results['decide']})", fontsize=10)
        room = scenario.room
        ax.set_xlim(room[0] - 0.1, room[1] + 0.1)
        ax.set_ylim(room[2] - 0.1, room[3] + 0.1)
        ax.set_aspect("equal")
    fig.tight_layout()
    save_figure(fig, path)


def markdown(results: dict, trials: dict, command: str, info: dict) -> str:
    """results.md."""
    md = ["# Loading demo (paper Fig. 5) in simulation", "", f"Command: `{command}`", "",
          f"Object at {results['object'][:2]} (relative to the object table), R = "
          f"{results['R']:g}, cost = drive / {results['velocity']} m/s, "
          f"{results['trials_per_cell']} Monte-Carlo trials per cell, decision with "
          f"**{results['decide']}**, wall time "
          f"{info['wall_s']:.1f} s.", "", "![loading demo](loading_demo.png)", ""]
    rows = []
    for t, r in trials.items():
        for e, est in r["estimators"].items():
            for s in SIDES:
                d = est["sides"][s]
                p = PAPER_FIG5[t][s]
                rows.append([t, e, s, f"{d['feasibility']:.3f}", f"{d.get('distance_m', 0):.1f}",
                             f"{d['cost']:.1f}", f"{d['utility']:.1f}",
                             f"{p[0]:.3f} / {p[1]:.1f} / {PAPER_FIG5_UTILITY[t][s]}"])
            ex = est.get("executed", {})
            rows.append([t, e, "**decision**", f"**{est['decision']}**", "", "",
                         f"exec {ex.get('success_rate', '-')}",
                         f"paper: {PAPER_FIG5_DECISION[t]}"])
    md += [markdown_table(["trial", "Psi", "side", "Fea^t", "drive (m)", "C (s)", "U",
                           "paper F / d / U"], rows), ""]
    md += ["Paper arithmetic through `score_plan`: " + "; ".join(
        f"{t}: " + ", ".join(f"{s} U={v['sides'][s]['utility']:.2f}" for s in SIDES) +
        f" -> {v['decision']}" for t, v in results["paper"].items()) + ".", ""]
    return "\n".join(md)


def main(argv: list[str] | None = None) -> int:
    """Runs the demo (or prints the paper's arithmetic); returns the exit status."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args, argv))


def _run(args, argv) -> int:
    quiet_drake_logging(args.verbose)
    out = Path(args.out)
    if args.paper_values:
        values = paper_values(args.R)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "paper_values.json", values)
        if args.json:
            print(json.dumps(values, sort_keys=True))
        else:
            for trial, v in values.items():
                for s, d in v["sides"].items():
                    print(f"{trial} {s:>5}: F={d['feasibility']:.3f} d={d['distance_m']:.1f} m "
                          f"C={d['cost']:.2f} U={d['utility']:.2f} "
                          f"(paper U {v['paper_utility'][s]})")
                print(f"{trial} decision: {v['decision']} (paper: {v['paper_decision']})")
        return 0
    start = time.perf_counter()
    from grop_drake.trials.trial import check_scenario_world

    names = {"T1": args.scenario_name or "loading_demo_t1", "T2": args.t2_scenario_name}
    scenarios = {t: LoadScenario(filename=args.scenario_file, scenario_name=n,
                                 scenario_text=args.scenario_text) for t, n in names.items()}
    for scenario in scenarios.values():
        check_scenario_world(scenario)
    checkpoint = CheckpointRef.resolve(args.checkpoint, scenarios["T1"])
    checkpoint.load_for(scenarios["T1"])
    yamls = {t: dump_scenario(s) for t, s in scenarios.items()}
    identity = {"experiment": STUDY, "checkpoint_sha256": checkpoint.sha256,
                "seed": args.seed, "trials": args.trials, "executions": args.executions,
                "R": args.R, "scenarios": {t: scenario_fingerprint(s)
                                           for t, s in scenarios.items()}}
    settings = ExecutorSettings(args.executor, args.workers, args.scheduler, not args.quiet)
    with ResultStore(out, identity, output_mode(args)) as store:
        units = [LoadingUnit(t, i, yamls[t], checkpoint, args.trials, args.executions,
                             args.seed, args.R)
                 for i, t in enumerate(scenarios) if f"trial/{t}" not in store]
        run_units(store, units, settings, STUDY, fn=run_loading_unit)
        # The outputs are written under the folder's lock (a concurrent --overwrite waits).
        trials = {t: store.get(f"trial/{t}") for t in scenarios}
        first = trials["T1"]
        results = {"experiment": STUDY, "decide": args.decide, "object": first["object"],
                   "velocity": first["velocity"], "R": args.R, "trials_per_cell": args.trials,
                   "trials": {t: {k: v for k, v in r.items() if k != "mc_label"}
                              for t, r in trials.items()},
                   "paper": paper_values(args.R),
                   "decisions": {t: r["estimators"][args.decide]["decision"]
                                 for t, r in trials.items() if args.decide in r["estimators"]},
                   "checkpoint_sha256": checkpoint.sha256}
        write_json(out / "results.json", results)
        plot({"trials": trials, "decide": args.decide}, scenarios, out / "loading_demo.png")
        command = command_line("experiments.loading_demo", argv)
        info = record_run_info(out, command, time.perf_counter() - start, len(units),
                               {"workers": args.workers, "executor": args.executor})
        write_text(out / "results.md", markdown(results, trials, command, info))
    if args.json:
        print(json.dumps({t: {e: {"sides": est["sides"], "decision": est["decision"]}
                              for e, est in r["estimators"].items()}
                          for t, r in results["trials"].items()}, sort_keys=True))
    else:
        for t, r in trials.items():
            for e, est in r["estimators"].items():
                for s in SIDES:
                    d = est["sides"][s]
                    print(f"{t} [{e:>3}] {s:>5}: F={d['feasibility']:.3f} C={d['cost']:.2f} "
                          f"U={d['utility']:.2f}")
                mark = " <- used" if e == args.decide else ""
                print(f"{t} [{e:>3}] decision: {est['decision']}{mark}  "
                      f"(executed: {est.get('executed')})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
