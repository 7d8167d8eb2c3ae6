"""Fig. 3: GROP vs. the four baselines (and closed-loop GROP) by task difficulty.

    python -m experiments.fig3_methods --out DIR [--num_tasks 420 --num_envs 30 --seed 0
        --workers 2 --trials 3 --methods grop,satisficing,...] [--checkpoint CKPT
        --train_data DATASET] [--executor process|dask|serial --scheduler ADDR]
        [--scenario_file F --scenario_name N --scenario_text YAML]

Every method plans and executes the same tasks with the same execution noise (paired). A
task's *difficulty* is the total area (m^2) around its three targets from which the robot can
navigate to and unload (Monte-Carlo ground truth: a label-grid cell counts when at least one
of its ``--trials`` trials succeeds; cell area = pitch_along x pitch_across). Tasks are sorted
by area (largest = easiest) and split evenly into Easy / Normal / Hard. The figure plots
execution time (x) against completion rate (y), one point per average of 10 tasks (in task
order within a group) and, per method, the mean and the 1-sigma covariance ellipse of those
points, one panel per group.

Also computed, as diagnostics: ``grop_oracle`` (GROP planning with the ground-truth heatmaps
instead of the FCN), the ground-truth feasibility at every method's goals and sides, and the
FCN's Fea^t error on the evaluation tasks.

Writes ``DIR/results.json`` (per method and group: completion_rate, mean_time_s, counts,
stds), ``DIR/results.md``, ``DIR/fig3_methods.png``; ``DIR/records.jsonl`` holds the
per-task records (a rerun skips finished tasks), ``DIR/run_info.json`` the wall times.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from experiments import common as C

#: Methods run by default: the paper's five, closed-loop GROP and the oracle diagnostic.
DEFAULT_METHODS = (*C.FIG3_METHODS, "grop_oracle")
KNOWN_METHODS = (*C.FIG3_METHODS, "grop_oracle")
STUDY = "fig3"


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.fig3_methods",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    C.add_common_arguments(parser)
    parser.add_argument("--num_tasks", type=int, default=420, help="tasks (default 420)")
    parser.add_argument("--num_envs", type=int, default=30,
                        help="evaluation environments (default 30)")
    parser.add_argument("--trials", type=int, default=3,
                        help="ground-truth trials per label cell for the difficulty (default 3)")
    parser.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                        help=f"comma-separated methods (default {','.join(DEFAULT_METHODS)})")
    parser.add_argument("--chunk", type=int, default=10,
                        help="tasks per plotted point (default 10)")
    parser.add_argument("--R", type=float, default=C.PAPER_R, help="success bonus (default 40)")
    return parser


def difficulty_groups(difficulty: dict[int, dict], task_ids: list[int]) -> dict[str, list[int]]:
    """Sorts tasks by feasible area (descending, ties by index) and splits them evenly."""
    order = sorted(task_ids, key=lambda k: (-difficulty[k]["area_m2"], k))
    parts = np.array_split(np.array(order, dtype=int), len(C.GROUPS))
    return {g: sorted(int(k) for k in part) for g, part in zip(C.GROUPS, parts, strict=True)}


def paired(records_a: list[dict], records_b: list[dict], key: str) -> dict:
    """Mean paired difference a - b of ``key`` with its 95% normal interval."""
    d = np.array([a[key] - b[key] for a, b in zip(records_a, records_b, strict=True)])
    if d.size == 0:
        return {"mean": None, "ci95": None}
    se = float(d.std(ddof=1) / np.sqrt(d.size)) if d.size > 1 else 0.0
    m = float(d.mean())
    return {"mean": round(m, 4), "ci95": [round(m - 1.96 * se, 4), round(m + 1.96 * se, 4)]}


def aggregate(store: C.ResultStore, tasks: list, methods: list[str], chunk: int) -> dict:
    """results.json's content (deterministic: a function of the stored records only)."""
    ids = [t.index for t in tasks]
    difficulty = {k: store.get(C.difficulty_key(k)) for k in ids}
    groups = difficulty_groups(difficulty, ids)
    rec = {m: {k: store.get(C.run_key(k, m)) for k in ids} for m in methods}
    out: dict = {"experiment": STUDY, "methods": methods, "groups": {}, "by_method": {},
                 "paired_vs_grop": {}, "diagnostics": {}}
    for g, members in groups.items():
        areas = [difficulty[k]["area_m2"] for k in members]
        out["groups"][g] = {"tasks": len(members), "area_m2_min": min(areas),
                            "area_m2_max": max(areas),
                            "area_m2_mean": round(float(np.mean(areas)), 4)}
    for m in methods:
        out["by_method"][m] = {}
        for g, members in [*groups.items(), ("all", ids)]:
            rs = [rec[m][k] for k in members]
            summary = C.summarize(rs)
            if g != "all":
                pts = C.chunk_means(rs, chunk)
                center, w, h, angle = C.covariance_ellipse(pts)
                summary["points"] = [[round(float(x), 4), round(float(y), 4)] for x, y in pts]
                summary["ellipse"] = {"center": [round(float(v), 4) for v in center],
                                      "width": round(w, 4), "height": round(h, 4),
                                      "angle_deg": round(angle, 3)}
            gg = [r["gt_goal_fea"] for r in rs if r.get("gt_goal_fea") is not None]
            gs = [r["gt_side_fea"] for r in rs if r.get("gt_side_fea") is not None]
            summary["gt_goal_fea"] = round(float(np.mean(gg)), 4) if gg else None
            summary["gt_side_fea"] = round(float(np.mean(gs)), 4) if gs else None
            north = [s == "north" for r in rs for s in r["sides"].values()]
            summary["north_fraction"] = round(float(np.mean(north)), 4) if north else None
            out["by_method"][m][g] = summary
    if "grop" in methods:
        for m in methods:
            if m == "grop":
                continue
            out["paired_vs_grop"][m] = {}
            for g, members in [*groups.items(), ("all", ids)]:
                a = [rec["grop"][k] for k in members]
                b = [rec[m][k] for k in members]
                out["paired_vs_grop"][m][g] = {
                    "completion_rate": paired(a, b, "completion_rate"),
                    "time_s": paired(a, b, "time_s")}
    # Psi on the evaluation tasks: FCN Fea^t vs ground truth, per (target, side).
    g_all, f_all = [], []
    for k in ids:
        d = difficulty[k]
        for t, sides in d.get("fcn_fea", {}).items():
            for s, f in sides.items():
                f_all.append(f)
                g_all.append(d["gt_fea"][t][s])
    if f_all:
        g, f = np.array(g_all), np.array(f_all)
        out["diagnostics"]["fcn_fea_t_vs_gt"] = {
            "pairs": int(g.size), "mae": round(float(np.abs(f - g).mean()), 4),
            "bias": round(float((f - g).mean()), 4),
            "corr": round(float(np.corrcoef(f, g)[0, 1]), 4) if g.std() > 0 and f.std() > 0
            else None,
            "side_choice_agreement": _side_agreement(difficulty, ids)}
    quality = [q for d in difficulty.values() for sides in d.get("goal_quality", {}).values()
               for q in sides.values() if q["any_feasible"]]
    if quality:
        def _mean(key):
            v = [q[key] for q in quality if q.get(key) is not None]
            return round(float(np.mean(v)), 4) if v else None

        g_smp = [d["gt_fea"][t][s] for d in difficulty.values()
                 for t, sides in d.get("goal_quality", {}).items()
                 for s, q in sides.items() if q["any_feasible"]]
        out["diagnostics"]["goal_quality"] = {
            "sides": len(quality), "fcn_smp_gt": _mean("fcn_smp_gt"),
            "gt_smp_gt": round(float(np.mean(g_smp)), 4),
            "close_uniform_gt": _mean("close_uniform_gt"),
            "close_free_uniform_gt": _mean("close_free_uniform_gt"),
            "fcn_infeasible_mass": _mean("fcn_infeasible_mass")}
    best = [max(d["gt_fea"][t].values()) for d in difficulty.values() for t in d["gt_fea"]]
    out["diagnostics"]["gt_best_side_fea_mean"] = round(float(np.mean(best)), 4)
    out["diagnostics"]["area_m2"] = {"min": min(d["area_m2"] for d in difficulty.values()),
                                     "max": max(d["area_m2"] for d in difficulty.values()),
                                     "zero_area_tasks": int(sum(d["area_m2"] == 0
                                                                for d in difficulty.values()))}
    out["tasks"] = {"count": len(ids), "envs": len({t.env_index for t in tasks})}
    return out


def _side_agreement(difficulty: dict, ids: list[int]) -> float | None:
    """Fraction of targets where the FCN's better side is the ground truth's better side
    (targets where the ground truth prefers one side by > 0.05)."""
    hits, n = 0, 0
    for k in ids:
        d = difficulty[k]
        for t, gt in d["gt_fea"].items():
            if t not in d.get("fcn_fea", {}) or abs(gt["south"] - gt["north"]) <= 0.05:
                continue
            fcn = d["fcn_fea"][t]
            n += 1
            hits += (fcn["south"] > fcn["north"]) == (gt["south"] > gt["north"])
    return round(hits / n, 4) if n else None


def plot(results: dict, path) -> None:
    """The three-panel figure of Fig. 3."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    fig = Figure(figsize=(15, 4.8), dpi=110)
    axes = fig.subplots(1, len(C.GROUPS), sharey=True)
    for ax, g in zip(axes, C.GROUPS, strict=True):
        info = results["groups"][g]
        for m in results["methods"]:
            s = results["by_method"][m][g]
            color = C.METHOD_COLORS.get(m, "k")
            pts = np.array(s["points"], dtype=float).reshape(-1, 2)
            diag = m in C.DIAGNOSTIC_METHODS
            label = C.METHOD_LABELS.get(m, m)
            ax.scatter(pts[:, 0], pts[:, 1], s=14, color=color, alpha=0.55,
                       marker="x" if diag else "o")
            e = s["ellipse"]
            ax.add_patch(Ellipse(e["center"], e["width"], e["height"], angle=e["angle_deg"],
                                 fill=False, ec=color, lw=2.0, ls="--" if diag else "-"))
            ax.plot(*e["center"], marker="D", color=color, ms=7, ls="none",
                    label=f"{label}: {s['completion_rate']:.2f} / {s['mean_time_s']:.1f} s")
        ax.set_title(f"{g.capitalize()} ({info['tasks']} tasks, area "
                     f"{info['area_m2_min']:.2f}-{info['area_m2_max']:.2f} m$^2$)", fontsize=10)
        ax.set_xlabel("execution time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("task completion rate")
    axes[0].set_ylim(-0.02, 1.02)
    fig.suptitle("Fig. 3 (reproduction): mean and 1-sigma covariance ellipse of 10-task "
                 "averages; legend: completion / mean time", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def markdown(results: dict, settings: dict, command: str, wall: dict,
             disjoint: dict) -> str:
    """results.md."""
    lines = ["# Fig. 3: GROP vs. baselines by task difficulty", "",
             f"Command: `{command}`", "",
             f"Settings: {settings['num_tasks']} tasks in {settings['num_envs']} evaluation "
             f"environments, seed {settings['seed']}, velocity {settings['velocity']} m/s, "
             f"R = {settings['R']:g}, difficulty from {settings['trials']} Monte-Carlo "
             f"trials per label cell; checkpoint `{settings['checkpoint']}` "
             f"(sha256 {str(settings['checkpoint_sha256'])[:12]}..., modified "
             f"{settings['checkpoint_mtime']}).", "",
             f"Wall time: {wall['this_run_s']:.1f} s this invocation "
             f"({wall['units']} task units computed), {wall['total_s']:.1f} s summed over "
             f"all invocations in this folder, {wall['workers']} worker(s) on "
             f"{wall['cpus']} CPU(s).", "",
             "![Fig. 3](fig3_methods.png)", ""]
    header = ["method"] + [f"{g} CR / time (s)" for g in (*C.GROUPS, "all")] + \
        ["GT Fea^m at goals", "north sides"]
    rows = []
    for m in results["methods"]:
        bm = results["by_method"][m]
        rows.append([C.METHOD_LABELS.get(m, m)] +
                    [f"{bm[g]['completion_rate']:.3f} / {bm[g]['mean_time_s']:.1f}"
                     for g in (*C.GROUPS, "all")] +
                    [C.fmt(bm["all"]["gt_goal_fea"], 3), C.fmt(bm["all"]["north_fraction"], 2)])
    lines += [C.markdown_table(header, rows), ""]
    groups = results["groups"]
    lines.append("groups (feasible area, m^2): " + ", ".join(
        f"{g} {groups[g]['area_m2_min']:.3f}-{groups[g]['area_m2_max']:.3f} "
        f"({groups[g]['tasks']} tasks)" for g in C.GROUPS) + ".")
    lines.append("")
    if results["paired_vs_grop"]:
        lines += ["paired differences GROP - method (mean [95% CI]) over the same tasks:", ""]
        rows = []
        for m, d in results["paired_vs_grop"].items():
            rows.append([C.METHOD_LABELS.get(m, m)] + [
                f"{d[g]['completion_rate']['mean']:+.3f} "
                f"[{d[g]['completion_rate']['ci95'][0]:+.3f}, "
                f"{d[g]['completion_rate']['ci95'][1]:+.3f}]" for g in (*C.GROUPS, "all")] +
                [f"{d['all']['time_s']['mean']:+.1f} s"])
        lines += [C.markdown_table(["vs", *(f"{g} dCR" for g in (*C.GROUPS, "all")),
                                   "all d time"], rows), ""]
    diag = results["diagnostics"]
    if "fcn_fea_t_vs_gt" in diag:
        d = diag["fcn_fea_t_vs_gt"]
        lines += [f"Psi on these tasks: FCN Fea^t vs ground truth over {d['pairs']} (target, "
                  f"side) pairs: MAE {d['mae']:.3f}, bias {d['bias']:+.3f}, correlation "
                  f"{C.fmt(d['corr'], 3)}; the FCN prefers the ground truth's better side for "
                  f"{C.fmt(d['side_choice_agreement'], 3)} of the targets with a clear "
                  f"preference. Mean ground-truth Fea^t of each target's better side: "
                  f"{diag['gt_best_side_fea_mean']:.3f} (the expected completion of one "
                  f"attempt per target on its better side with goals drawn by Smp from the true "
                  f"heatmap).", ""]
    if "goal_quality" in diag:
        q = diag["goal_quality"]
        lines += [f"Goal quality over the {q['sides']} (target, side) pairs with any feasible "
                  f"cell: expected ground-truth success of one goal drawn by Smp from the FCN "
                  f"heatmap {C.fmt(q['fcn_smp_gt'], 3)}, by Smp from the ground-truth heatmap "
                  f"{C.fmt(q['gt_smp_gt'], 3)} (measured on the same estimate: optimistic), "
                  f"uniformly from the cells within the baselines' "
                  f"1.05 m reach {C.fmt(q['close_uniform_gt'], 3)}, and from those whose exact "
                  f"footprint is collision-free (the baselines' rule) "
                  f"{C.fmt(q['close_free_uniform_gt'], 3)}; the FCN puts "
                  f"{C.fmt(q['fcn_infeasible_mass'], 3)} of its mass on cells where no "
                  f"ground-truth trial succeeded.", ""]
    lines += [f"Evaluation vs. training environments: disjoint = {disjoint['disjoint']}; "
              f"{disjoint['namespace']}; checked {disjoint['eval_seeds']} evaluation seeds: "
              f"{disjoint['method']}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    args = build_parser().parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = sorted(set(methods) - set(KNOWN_METHODS))
    if unknown or not methods:
        print(f"error: unknown methods {unknown}; known: {list(KNOWN_METHODS)}",
              file=sys.stderr)
        return 2
    if args.num_tasks < len(C.GROUPS) or args.trials < 1 or args.chunk < 1:
        print("error: need --num_tasks >= 3, --trials >= 1, --chunk >= 1", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        setup = C.Setup.from_args(args)
        velocity = float(setup.scenario.navigation.velocity)
        tasks = C.make_tasks(setup.scenario, args.num_tasks, args.num_envs, args.seed, STUDY)
        disjoint = C.check_eval_train_disjoint(setup.checkpoint, {t.env_seed for t in tasks},
                                            args.train_data)
        store = C.ResultStore(args.out, setup.identity(
            STUDY, num_envs=args.num_envs, trials=args.trials, velocity=velocity, R=args.R))
        runs = [C.RunSpec(m, velocity, args.R) for m in methods]
        units = C.pending_units(store, tasks, runs, setup.scenario_yaml, setup.checkpoint,
                               setup.checkpoint_sha256, gt_trials=args.trials, difficulty=True)
        wall = setup.run(store, units, STUDY)
    except C.ExperimentError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    results = aggregate(store, tasks, methods, args.chunk)
    results["settings"] = {"num_tasks": args.num_tasks, "num_envs": args.num_envs,
                           "seed": args.seed, "trials": args.trials, "velocity": velocity,
                           "R": args.R, "chunk": args.chunk,
                           "checkpoint_sha256": setup.checkpoint_sha256}
    results["disjointness"] = disjoint
    out = Path(args.out)
    C.write_json(out / "results.json", results)
    plot(results, out / "fig3_methods.png")
    command = C.command_line("experiments.fig3_methods", argv)
    info = C.record_run_info(out, command, time.perf_counter() - start, len(units),
                           setup.run_info(task_wall_s=round(wall, 2)))
    total = sum(r["wall_s"] for r in C.read_run_info(out))
    settings = {**results["settings"], "checkpoint": setup.checkpoint_info.get("path"),
                "checkpoint_mtime": setup.checkpoint_info.get("mtime")}
    C.write_text(out / "results.md", markdown(
        results, settings, command,
        {"this_run_s": info["wall_s"], "units": len(units), "total_s": total,
         "workers": args.workers, "cpus": info["cpu_count"]}, disjoint))
    g = results["by_method"]
    for m in methods:
        print(f"{C.METHOD_LABELS.get(m, m):>18}: " + "  ".join(
            f"{grp} {g[m][grp]['completion_rate']:.3f}/{g[m][grp]['mean_time_s']:.1f}s"
            for grp in (*C.GROUPS, "all")))
    print(f"wrote {out / 'results.json'}, results.md, fig3_methods.png "
          f"({info['wall_s']:.1f} s, {len(units)} task units computed)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
