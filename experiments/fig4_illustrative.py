"""Fig. 4: one task, three targets, GROP vs. PETLON vs. DVH side by side.

    python -m experiments.fig4_illustrative --out DIR [--num_candidates 40 --num_envs 30
        --seed 0 --workers 2] [--checkpoint CKPT --train_data DATASET]
        [--scenario_file F --scenario_name N --scenario_text YAML]

The task is picked by a fixed rule, not by hand: candidate tasks ``k = 0, 1, ...`` of the
``fig4`` study (evaluation environments, the harness's seeds) are planned and executed with
the three methods; the figure shows the first candidate whose three side assignments
(target -> side) are pairwise different; if there is none, the first where GROP's differs
from both baselines', then from either; else candidate 0. The outcome is whatever that task
gives.

Each panel: the scene from above (occupancy, banquet table, chairs), the FCN heatmaps of the
three targets overlaid, GROP's task-level feasibility Fea^t of each side printed beside each
target (N: north side, S: south side), the targets (blue stars), the commanded goals (black
crosses), the landings (green dots: unload succeeded, purple circles: failed), the driven
paths; under it the total navigation distance and completion.

Writes ``DIR/fig4_illustrative.png``, ``DIR/results.json`` (the chosen task, per method the
sides, completion, distance, time and the rule's trace) and ``DIR/results.md``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from experiments import common as C

METHODS = ("grop", "petlon", "dvh")
STUDY = "fig4"


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.fig4_illustrative",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    C.add_common_arguments(parser)
    parser.add_argument("--num_candidates", type=int, default=40,
                        help="candidate tasks searched by the rule (default 40)")
    parser.add_argument("--num_envs", type=int, default=30,
                        help="evaluation environments of the candidates (default 30)")
    return parser


def choose_task(records: dict[str, list[dict]], ids: list[int]) -> tuple[int, str]:
    """The rule of the module docstring: ``(task index, which clause picked it)``."""
    def sides(m, i):
        return records[m][i]["sides"]

    for clause in ("pairwise different", "GROP differs from both", "GROP differs from one"):
        for i, k in enumerate(ids):
            g, p, d = sides("grop", i), sides("petlon", i), sides("dvh", i)
            if clause == "pairwise different":
                ok = g != p and g != d and p != d
            elif clause == "GROP differs from both":
                ok = g != p and g != d
            else:
                ok = g != p or g != d
            if ok:
                return k, clause
    return ids[0], "fallback: first candidate"


def draw_panel(ax, environment, occupancy, execution, grop_result, grid, targets, title: str,
              footer: str) -> None:
    """One panel of Fig. 4 (see the module docstring)."""

    from grop_drake.planning.episode import draw_scene, draw_unloads

    draw_scene(ax, environment, occupancy)
    (cx, cy), (lx, ly) = environment.table.center, environment.table.size
    hx, hy = grid.rows * grid.pitch_along / 2, grid.cols * grid.pitch_across / 2
    for name, h in grop_result.heatmaps.items():
        t = h.target
        values = h.fea_m(grid.cell_positions(t))
        ax.imshow(np.ma.masked_less(values.T, 0.02), origin="lower", cmap="RdYlGn", vmin=0.0,
                  vmax=1.0, alpha=0.75, extent=(t[0] - hx, t[0] + hx, t[1] - hy, t[1] + hy),
                  interpolation="nearest", zorder=2)
        fs = [grop_result.side_feasibility.get((name, side)) for side in ("north", "south")]
        text = "\n".join(f"{side[0].upper()} {f:.3f}" for side, f in zip(("north", "south"), fs,
                                                                          strict=True)
                         if f is not None)
        # Beside the target: north value above south value, on a white box.
        ax.text(t[0] + 0.18, t[1] - 0.02, text, ha="left", va="center", fontsize=8, zorder=8,
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", alpha=0.85))
    for a in execution.actions:
        if a.base_path is not None:
            p = np.asarray(a.base_path)
            ax.plot(p[:, 0], p[:, 1], "-", color="0.3", lw=1.0, zorder=3)
    for name, t in targets.items():
        ax.plot(t[0], t[1], "*", color="blue", ms=15, zorder=6)
        ax.annotate(name, (t[0], t[1]), textcoords="offset points", xytext=(-16, 6),
                    color="blue", fontsize=9, zorder=6)
    draw_unloads(ax, execution)
    s = execution.actions[0].start if execution.actions else None
    if s is not None:
        ax.plot(s[0], s[1], "o", color="royalblue", ms=7, zorder=6)
    ax.set_xlim(cx - lx / 2 - 1.4, cx + lx / 2 + 1.4)
    ax.set_ylim(min(cy - ly / 2 - 2.9, -3.3), cy + ly / 2 + 1.6)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=11)
    ax.set_xlabel(footer, fontsize=10)
    ax.tick_params(labelsize=7)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    args = build_parser().parse_args(argv)
    if args.num_candidates < 1:
        print("error: --num_candidates >= 1", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        setup = C.Setup.from_args(args)
        velocity = float(setup.scenario.navigation.velocity)
        tasks = C.make_tasks(setup.scenario, args.num_candidates, args.num_envs, args.seed,
                            STUDY)
        disjoint = C.check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in tasks},
                                            args.train_data)
        store = C.ResultStore(args.out, setup.identity(STUDY, num_envs=args.num_envs,
                                                       velocity=velocity))
        runs = [C.RunSpec(m, velocity) for m in METHODS]
        units = C.pending_units(store, tasks, runs, setup.scenario_yaml, setup.checkpoint,
                               setup.checkpoint_sha256)
        setup.run(store, units, STUDY)
    except C.ExperimentError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    ids = [t.index for t in tasks]
    records = {m: [store.get(C.run_key(k, m)) for k in ids] for m in METHODS}
    chosen, clause = choose_task(records, ids)
    task = tasks[chosen]

    # Replay the chosen task in this process with paths recorded (same seeds, same results).
    from matplotlib.figure import Figure

    from grop_drake.image_geometry import geometry_from_scenario

    context = C.Context.get(setup.scenario_yaml, task.environment_json, setup.checkpoint,
                            setup.checkpoint_sha256)
    evaluator = context.fcn_evaluator()
    runs_out = {}
    for m in METHODS:
        result, execution, _ = C.plan_and_execute(m, task, velocity, context,
                                                evaluator=evaluator, record_paths=True)
        stored = records[m][chosen]
        if abs(execution.completion_rate - stored["completion_rate"]) > 1e-6:
            print(f"error: replay of task {chosen} ({m}) differs from its record",
                  file=sys.stderr)
            return 1
        runs_out[m] = (result, execution)
    _, grid = geometry_from_scenario(setup.scenario)
    fig = Figure(figsize=(18, 5.0), dpi=110)
    axes = fig.subplots(1, len(METHODS))
    grop_result = runs_out["grop"][0]
    for ax, m in zip(axes, METHODS, strict=True):
        _, ex = runs_out[m]
        done = sum(ex.seats.values())
        footer = (f"navigation distance {ex.nav_distance:.1f} m, completion {done}/"
                  f"{len(ex.seats)} ({ex.total_time:.1f} s)")
        draw_panel(ax, context.environment, context.world.occupancy, ex, grop_result, grid,
                  task.target_map(), C.METHOD_LABELS[m], footer)
    fig.suptitle(f"Fig. 4 (reproduction): task {chosen} of the fig4 study (evaluation "
                 f"environment {task.env_index}), picked by the rule: {clause}; heatmaps and "
                 f"side Fea^t from the FCN", fontsize=10)
    fig.tight_layout()
    out = Path(args.out)
    fig.savefig(out / "fig4_illustrative.png")
    results = {"experiment": STUDY, "task": chosen, "rule": clause,
               "env_index": task.env_index, "env_seed": task.env_seed,
               "targets": {n: list(t) for n, t in zip(task.names, task.targets, strict=True)},
               "side_feasibility": {f"{t}/{s}": round(float(f), 4)
                                    for (t, s), f in sorted(grop_result.side_feasibility.items())},
               "methods": {m: {k: records[m][chosen][k] for k in
                               ("sides", "order", "completion_rate", "seats", "nav_distance_m",
                                "time_s", "reasons")} for m in METHODS},
               "candidates": len(ids), "disjointness": disjoint,
               "checkpoint_sha256": setup.checkpoint_sha256}
    C.write_json(out / "results.json", results)
    command = C.command_line("experiments.fig4_illustrative", argv)
    info = C.record_run_info(out, command, time.perf_counter() - start, len(units),
                           setup.run_info())
    rows = [[C.METHOD_LABELS[m], " ".join(f"{t}:{s[0].upper()}" for t, s in
                                          sorted(results["methods"][m]["sides"].items())),
             f"{sum(results['methods'][m]['seats'].values())}/3",
             f"{results['methods'][m]['nav_distance_m']:.1f}",
             f"{results['methods'][m]['time_s']:.1f}"] for m in METHODS]
    md = ["# Fig. 4: three illustrative trials", "", f"Command: `{command}`", "",
          f"Task {chosen} of {len(ids)} candidates (rule: first candidate whose side "
          f"assignments are pairwise different, falling back as documented; matched clause: "
          f"*{clause}*); evaluation environment {task.env_index}; wall time "
          f"{info['wall_s']:.1f} s.", "", "![Fig. 4](fig4_illustrative.png)", "",
          C.markdown_table(["method", "sides", "completion", "nav distance (m)", "time (s)"],
                          rows), "",
          "FCN task-level feasibility per side: " + ", ".join(
              f"{k} {v:.3f}" for k, v in results["side_feasibility"].items()) + ".", ""]
    C.write_text(out / "results.md", "\n".join(md))
    for r in rows:
        print("  ".join(r))
    print(f"wrote {out / 'fig4_illustrative.png'} (task {chosen}, {clause})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
