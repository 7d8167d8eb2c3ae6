"""Table I: GROP, PETLON and DVH at three robot velocities in one environment.

    python -m experiments.table1_velocity --out DIR [--num_tasks 60 --env_index 0 --seed 0
        --velocities 0.2,0.4,0.8 --workers 2] [--checkpoint CKPT --train_data DATASET]
        [--executor process|dask|serial] [--scenario_file F --scenario_name N --scenario_text Y]

The paper ran this "in one of the environments": here every task lives in evaluation
environment ``--env_index`` (default 0, the first evaluation environment: a fixed rule, not a
choice after seeing results). Each (method, velocity) plans with the cost model of that
velocity (C = distance / v + arm time) and executes with the same landing noise, so only the
velocity differs. The paper's numbers appear beside ours. To see whether GROP "weights
feasibility more when fast", the table also reports GROP's mean predicted unload Fea^t and
the fraction of its unloads on the far side (the side whose goal is the longer drive from the
loading table) per velocity.

Writes ``DIR/results.json`` (per method and velocity: completion_rate, mean_time_s, ...),
``DIR/results.md`` and ``DIR/table1_velocity.png``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from experiments import common as C

METHODS = ("grop", "petlon", "dvh")
VELOCITY_NAMES = {0.2: "Slow", 0.4: "Medium", 0.8: "Fast"}
STUDY = "table1"


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.table1_velocity",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    C.add_common_arguments(parser)
    parser.add_argument("--num_tasks", type=int, default=60, help="tasks (default 60)")
    parser.add_argument("--env_index", type=int, default=0,
                        help="the evaluation environment (default 0)")
    parser.add_argument("--velocities", default="0.2,0.4,0.8",
                        help="comma-separated velocities in m/s (default 0.2,0.4,0.8)")
    parser.add_argument("--R", type=float, default=C.PAPER_R, help="success bonus (default 40)")
    return parser


def label(method: str, velocity: float) -> str:
    """Record label of a (method, velocity) run."""
    return f"{method}@v{velocity:g}"


def aggregate(store: C.ResultStore, tasks: list, velocities: list[float]) -> dict:
    """results.json's content."""
    ids = [t.index for t in tasks]
    out: dict = {"experiment": STUDY, "methods": list(METHODS),
                 "velocities": velocities, "by_method": {}, "paper": {}}
    for m in METHODS:
        out["by_method"][m] = {}
        out["paper"][m] = {}
        for v in velocities:
            rs = [store.get(C.run_key(k, label(m, v))) for k in ids]
            s = C.summarize(rs)
            fea = [f for r in rs for f in r["unload_fea"].values() if f is not None]
            s["mean_unload_fea"] = round(float(np.mean(fea)), 4) if fea else None
            n_sides = sum(len(r["sides"]) for r in rs)
            s["far_side_fraction"] = round(sum(r["far_sides"] for r in rs) / n_sides, 4) \
                if n_sides else None
            north = [side == "north" for r in rs for side in r["sides"].values()]
            s["north_fraction"] = round(float(np.mean(north)), 4) if north else None
            out["by_method"][m][f"{v:g}"] = s
            paper = C.PAPER_TABLE1.get(m, {}).get(round(v, 3))
            out["paper"][m][f"{v:g}"] = (None if paper is None else
                                         {"completion_rate": paper[0], "mean_time_s": paper[1]})
    # Does GROP beat both baselines at every velocity (completion)?
    wins = {}
    for v in velocities:
        key = f"{v:g}"
        g = out["by_method"]["grop"][key]["completion_rate"]
        wins[key] = bool(all(g > out["by_method"][m][key]["completion_rate"]
                             for m in METHODS if m != "grop"))
    out["grop_highest_completion"] = wins
    return out


def markdown(results: dict, settings: dict, command: str, wall: dict, disjoint: dict) -> str:
    """results.md."""
    vs = results["velocities"]
    lines = ["# Table I: completion rate / average execution time (s) vs. robot velocity", "",
             f"Command: `{command}`", "",
             f"Settings: {settings['num_tasks']} tasks, all in evaluation environment "
             f"{settings['env_index']} (env seed {settings['env_seed']}, "
             f"{settings['chairs']} chairs), seed {settings['seed']}, R = {settings['R']:g}; "
             f"checkpoint `{settings['checkpoint']}` (sha256 "
             f"{str(settings['checkpoint_sha256'])[:12]}..., modified "
             f"{settings['checkpoint_mtime']}).", "",
             f"Wall time: {wall['this_run_s']:.1f} s this invocation ({wall['units']} task "
             f"units), {wall['total_s']:.1f} s over all invocations, {wall['workers']} "
             f"worker(s).", "", "Ours (paper in parentheses):", ""]
    rows = []
    for v in vs:
        key = f"{v:g}"
        row = [f"{VELOCITY_NAMES.get(round(v, 3), '')} {v:g} m/s"]
        for m in results["methods"]:
            s = results["by_method"][m][key]
            p = results["paper"][m][key]
            cell = f"{s['completion_rate']:.2f} / {s['mean_time_s']:.2f}"
            if p is not None:
                cell += f" ({p['completion_rate']:.2f} / {p['mean_time_s']:.2f})"
            row.append(cell)
        rows.append(row)
    lines += [C.markdown_table(["velocity", *(C.METHOD_LABELS[m] for m in results["methods"])],
                              rows), ""]
    lines += ["Does GROP weight feasibility more when the robot is fast? GROP's chosen plans:",
              ""]
    rows = []
    for v in vs:
        s = results["by_method"]["grop"][f"{v:g}"]
        p = results["by_method"]["petlon"][f"{v:g}"]
        rows.append([f"{v:g} m/s", C.fmt(s["mean_unload_fea"], 3),
                     C.fmt(s["far_side_fraction"], 3), C.fmt(p["far_side_fraction"], 3),
                     "yes" if results["grop_highest_completion"][f"{v:g}"] else "no"])
    lines += [C.markdown_table(["velocity", "GROP mean predicted unload Fea^t",
                               "GROP far-side fraction", "PETLON far-side fraction",
                               "GROP highest completion"], rows), "",
              "![Table I](table1_velocity.png)", "",
              f"Evaluation vs. training environments: disjoint = {disjoint['disjoint']}; "
              f"{disjoint['namespace']}; {disjoint['method']}.", ""]
    return "\n".join(lines)


def plot(results: dict, path) -> None:
    """Completion and time per velocity, ours (bars) and the paper's (markers)."""
    from matplotlib.figure import Figure

    vs = results["velocities"]
    fig = Figure(figsize=(11, 4), dpi=110)
    ax1, ax2 = fig.subplots(1, 2)
    width = 0.8 / len(results["methods"])
    x = np.arange(len(vs))
    for i, m in enumerate(results["methods"]):
        ours = [results["by_method"][m][f"{v:g}"] for v in vs]
        paper = [results["paper"][m][f"{v:g}"] for v in vs]
        color = C.METHOD_COLORS[m]
        xs = x + (i - (len(results["methods"]) - 1) / 2) * width
        ax1.bar(xs, [s["completion_rate"] for s in ours], width, color=color, alpha=0.8,
                label=C.METHOD_LABELS[m])
        ax2.bar(xs, [s["mean_time_s"] for s in ours], width, color=color, alpha=0.8,
                label=C.METHOD_LABELS[m])
        for ax, k in ((ax1, "completion_rate"), (ax2, "mean_time_s")):
            pv = [p[k] if p else np.nan for p in paper]
            ax.plot(xs, pv, "k_", ms=14, mew=2)
    for ax, title in ((ax1, "completion rate"), (ax2, "mean execution time (s)")):
        ax.set_xticks(x, [f"{v:g} m/s" for v in vs])
        ax.set_title(f"{title} (bars: ours, black ticks: paper)", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    ax1.set_ylim(0, 1)
    ax1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        velocities = [float(v) for v in args.velocities.split(",") if v.strip()]
    except ValueError:
        print(f"error: --velocities {args.velocities!r}", file=sys.stderr)
        return 2
    if not velocities or any(v <= 0 for v in velocities) or args.num_tasks < 1:
        print("error: need positive velocities and --num_tasks >= 1", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        setup = C.Setup.from_args(args)
        tasks = C.make_tasks(setup.scenario, args.num_tasks, 1, args.seed, STUDY,
                            env_indices=[args.env_index])
        disjoint = C.check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in tasks},
                                            args.train_data)
        store = C.ResultStore(args.out, setup.identity(STUDY, env_index=args.env_index,
                                                       R=args.R))
        runs = [C.RunSpec(m, v, args.R, label(m, v)) for v in velocities for m in METHODS]
        units = C.pending_units(store, tasks, runs, setup.scenario_yaml, setup.checkpoint,
                               setup.checkpoint_sha256)
        setup.run(store, units, STUDY)
    except C.ExperimentError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results = aggregate(store, tasks, velocities)
    env = tasks[0].environment()
    results["settings"] = {"num_tasks": args.num_tasks, "env_index": args.env_index,
                           "env_seed": tasks[0].env_seed, "chairs": len(env.chairs),
                           "seed": args.seed, "R": args.R,
                           "checkpoint_sha256": setup.checkpoint_sha256}
    results["disjointness"] = disjoint
    out = Path(args.out)
    C.write_json(out / "results.json", results)
    plot(results, out / "table1_velocity.png")
    command = C.command_line("experiments.table1_velocity", argv)
    info = C.record_run_info(out, command, time.perf_counter() - start, len(units),
                           setup.run_info())
    total = sum(r["wall_s"] for r in C.read_run_info(out))
    settings = {**results["settings"], "checkpoint": setup.checkpoint_info.get("path"),
                "checkpoint_mtime": setup.checkpoint_info.get("mtime")}
    C.write_text(out / "results.md", markdown(
        results, settings, command, {"this_run_s": info["wall_s"], "units": len(units),
                                     "total_s": total, "workers": args.workers}, disjoint))
    for v in velocities:
        print(f"v={v:g}: " + "  ".join(
            f"{m} {results['by_method'][m][f'{v:g}']['completion_rate']:.2f}/"
            f"{results['by_method'][m][f'{v:g}']['mean_time_s']:.1f}s" for m in METHODS))
    print(f"wrote {out / 'results.json'} ({info['wall_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
