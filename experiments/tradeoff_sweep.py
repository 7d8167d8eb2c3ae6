"""Beyond the paper: GROP's success bonus R x robot velocity against the fixed baselines.

    python -m experiments.tradeoff_sweep --out DIR [--num_tasks 60 --num_envs 10 --seed 0
        --R 5,10,20,40,80,160 --velocities 0.2,0.4,0.8 --workers 2] [--checkpoint CKPT
        --train_data DATASET] [--executor ...] [--scenario_file F --scenario_name N ...]

U = R F - C trades expected completed seats (F, in seats) against execution time (C, in s):
R is the number of seconds one expected seat is worth. Sweeping R traces GROP's
completion-vs-time curve at each velocity; PETLON (ignores F) and DVH (ignores C) do not
depend on R and appear as single points. Same tasks and landing noise for every
configuration (the harness's paired seeds).

Writes ``DIR/results.json`` (per velocity: GROP per R, PETLON, DVH: completion_rate,
mean_time_s, ...), ``DIR/results.md`` and ``DIR/tradeoff_sweep.png``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from experiments import common as C

STUDY = "tradeoff"
BASELINES = ("petlon", "dvh")


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.tradeoff_sweep",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    C.add_common_arguments(parser)
    parser.add_argument("--num_tasks", type=int, default=60, help="tasks (default 60)")
    parser.add_argument("--num_envs", type=int, default=10,
                        help="evaluation environments (default 10)")
    parser.add_argument("--R", default="5,10,20,40,80,160",
                        help="comma-separated success bonuses (default 5,10,20,40,80,160)")
    parser.add_argument("--velocities", default="0.2,0.4,0.8",
                        help="comma-separated velocities, m/s (default 0.2,0.4,0.8)")
    return parser


def label(method: str, velocity: float, R: float | None = None) -> str:
    """Record label."""
    return f"{method}@v{velocity:g}" + (f"@R{R:g}" if R is not None else "")


def _floats(text: str) -> list[float]:
    values = [float(v) for v in text.split(",") if v.strip()]
    if not values or any(v <= 0 for v in values):
        raise ValueError(text)
    return values


def aggregate(store: C.ResultStore, tasks: list, Rs: list[float],
              velocities: list[float]) -> dict:
    """results.json's content."""
    ids = [t.index for t in tasks]
    out: dict = {"experiment": STUDY, "R": Rs, "velocities": velocities, "by_velocity": {}}
    for v in velocities:
        entry: dict = {"grop": {}, "baselines": {}}
        for R in Rs:
            rs = [store.get(C.run_key(k, label("grop", v, R))) for k in ids]
            s = C.summarize(rs)
            fea = [f for r in rs for f in r["unload_fea"].values() if f is not None]
            s["mean_unload_fea"] = round(float(np.mean(fea)), 4) if fea else None
            n = sum(len(r["sides"]) for r in rs)
            s["far_side_fraction"] = round(sum(r["far_sides"] for r in rs) / n, 4) if n else None
            entry["grop"][f"{R:g}"] = s
        for m in BASELINES:
            rs = [store.get(C.run_key(k, label(m, v))) for k in ids]
            entry["baselines"][m] = C.summarize(rs)
        # GROP settings that beat both baselines in completion without exceeding DVH's time.
        dvh = entry["baselines"]["dvh"]
        best = max(b["completion_rate"] for b in entry["baselines"].values())
        entry["grop_R_dominating"] = [f"{R:g}" for R in Rs
                                      if entry["grop"][f"{R:g}"]["completion_rate"] > best
                                      and entry["grop"][f"{R:g}"]["mean_time_s"]
                                      <= dvh["mean_time_s"]]
        out["by_velocity"][f"{v:g}"] = entry
    return out


def plot(results: dict, path) -> None:
    """One panel per velocity: GROP's R curve and the baselines' points."""
    from matplotlib.figure import Figure

    vs = results["velocities"]
    fig = Figure(figsize=(5 * len(vs), 4.3), dpi=110)
    axes = np.atleast_1d(fig.subplots(1, len(vs), sharey=True))
    for ax, v in zip(axes, vs, strict=True):
        e = results["by_velocity"][f"{v:g}"]
        pts = [(e["grop"][f"{R:g}"]["mean_time_s"], e["grop"][f"{R:g}"]["completion_rate"])
               for R in results["R"]]
        xs, ys = zip(*pts, strict=True)
        ax.plot(xs, ys, "-o", color=C.METHOD_COLORS["grop"], label="GROP (R sweep)")
        for (x, y), R in zip(pts, results["R"], strict=True):
            ax.annotate(f"R={R:g}", (x, y), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
        for m, s in e["baselines"].items():
            ax.plot(s["mean_time_s"], s["completion_rate"], "s", ms=9,
                    color=C.METHOD_COLORS[m], label=C.METHOD_LABELS[m])
        ax.set_title(f"v = {v:g} m/s", fontsize=10)
        ax.set_xlabel("mean execution time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_ylabel("completion rate")
    fig.tight_layout()
    fig.savefig(path)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the sweep; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        Rs, velocities = _floats(args.R), _floats(args.velocities)
    except ValueError as e:
        print(f"error: bad number list {e}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        setup = C.Setup.from_args(args)
        tasks = C.make_tasks(setup.scenario, args.num_tasks, args.num_envs, args.seed, STUDY)
        disjoint = C.check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in tasks},
                                            args.train_data)
        store = C.ResultStore(args.out, setup.identity(STUDY, num_envs=args.num_envs))
        runs = [C.RunSpec("grop", v, R, label("grop", v, R)) for v in velocities for R in Rs]
        runs += [C.RunSpec(m, v, C.PAPER_R, label(m, v)) for v in velocities
                 for m in BASELINES]
        units = C.pending_units(store, tasks, runs, setup.scenario_yaml, setup.checkpoint,
                               setup.checkpoint_sha256)
        setup.run(store, units, STUDY)
    except C.ExperimentError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results = aggregate(store, tasks, Rs, velocities)
    results["settings"] = {"num_tasks": args.num_tasks, "num_envs": args.num_envs,
                           "seed": args.seed, "checkpoint_sha256": setup.checkpoint_sha256}
    results["disjointness"] = disjoint
    out = Path(args.out)
    C.write_json(out / "results.json", results)
    plot(results, out / "tradeoff_sweep.png")
    command = C.command_line("experiments.tradeoff_sweep", argv)
    info = C.record_run_info(out, command, time.perf_counter() - start, len(units),
                           setup.run_info())
    lines = ["# Trade-off sweep: GROP's R x velocity vs. PETLON and DVH", "",
             f"Command: `{command}`", "",
             f"{args.num_tasks} tasks in {args.num_envs} evaluation environments (study "
             f"`{STUDY}`), seed {args.seed}; wall time {info['wall_s']:.1f} s this invocation "
             f"({len(units)} task units).", "", "![trade-off](tradeoff_sweep.png)", ""]
    for v in velocities:
        e = results["by_velocity"][f"{v:g}"]
        rows = [[f"GROP R={R:g}", f"{e['grop'][f'{R:g}']['completion_rate']:.3f}",
                 f"{e['grop'][f'{R:g}']['mean_time_s']:.1f}",
                 C.fmt(e["grop"][f"{R:g}"]["mean_unload_fea"], 3),
                 C.fmt(e["grop"][f"{R:g}"]["far_side_fraction"], 3)] for R in Rs]
        rows += [[C.METHOD_LABELS[m], f"{s['completion_rate']:.3f}", f"{s['mean_time_s']:.1f}",
                  "-", "-"] for m, s in e["baselines"].items()]
        lines += [f"## v = {v:g} m/s", "",
                  C.markdown_table(["method", "completion", "time (s)", "mean predicted Fea^t",
                                   "far-side fraction"], rows), "",
                  "GROP settings with higher completion than both baselines and time <= "
                  f"DVH's: {', '.join('R=' + r for r in e['grop_R_dominating']) or 'none'}.",
                  ""]
    lines += [f"Evaluation vs. training environments: disjoint = {disjoint['disjoint']}; "
              f"{disjoint['method']}.", ""]
    C.write_text(out / "results.md", "\n".join(lines))
    for v in velocities:
        e = results["by_velocity"][f"{v:g}"]
        print(f"v={v:g}: " + " ".join(
            f"R{R:g}={e['grop'][f'{R:g}']['completion_rate']:.2f}/"
            f"{e['grop'][f'{R:g}']['mean_time_s']:.0f}s" for R in Rs) + " | " + " ".join(
            f"{m}={s['completion_rate']:.2f}/{s['mean_time_s']:.0f}s"
            for m, s in e["baselines"].items()))
    print(f"wrote {out / 'results.json'} ({info['wall_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
