"""Fig. 3: GROP vs. the four baselines (and our variants) by task difficulty.

    python -m experiments.fig3_methods --out DIR [--num_tasks 420 --num_envs 30 --seed 0
        --workers 2 --trials 3 --methods grop,grop_sharp,satisficing,...] [--checkpoint CKPT
        --train_data DATASET] [--executor process|dask|serial --scheduler ADDR]
        [--resume | --overwrite] [--scenario_file F --scenario_name N --scenario_text YAML]

Every method plans and executes the same tasks with the same execution noise (paired). A
task's *difficulty* is the total area (m^2) around its three targets from which the robot can
navigate to and unload (Monte-Carlo ground truth: a label-grid cell counts when at least one
of its ``--trials`` trials succeeds; cell area = pitch_along x pitch_across). Tasks are sorted
by area (largest = easiest) and split evenly into Easy / Normal / Hard. The figure plots
execution time (x) against completion rate (y), one point per average of 10 tasks (in task
order within a group) and, per method, the mean and the 1-sigma covariance ellipse of those
points, one panel per group.

Also computed, as diagnostics: ``grop_oracle`` (GROP planning with the ground-truth heatmaps),
the ground-truth feasibility at every method's goals and sides, the FCN's Fea^t error on the
evaluation tasks, and the expected true success of the goal each selector would choose.

Writes ``DIR/results.json`` (per method and group: completion_rate, mean_time_s, counts,
stds; paired differences of each GROP variant against each baseline), ``DIR/results.md``,
``DIR/fig3_methods.png``; ``DIR/records.jsonl`` holds the per-task records (``--resume``
computes only what is missing), ``DIR/run_info.json`` the wall times.
"""

from __future__ import annotations

import numpy as np

from grop_drake.cli import UserError, name_list, non_negative_float, positive_int
from grop_drake.cli.study import Study, study_main
from grop_drake.evaluation import METHODS, RunSpec, StudyPlan, make_tasks
from grop_drake.evaluation.aggregate import GROUPS, fig3_results
from grop_drake.evaluation.report.markdown import ci, disjointness_line, fmt, markdown_table
from grop_drake.fileio import save_figure
from grop_drake.planning.config import PAPER_R
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME

#: Methods run by default: the paper's five, our variants, the oracle diagnostic and the
#: no-learning rivals.
DEFAULT_METHODS = ("grop", "grop_sharp", "satisficing", "petlon", "dvh", "fcn_planning",
                   "grop_replan", "grop_oracle", "grop_refined", "grop_irm",
                   "petlon_standoff")


class Fig3(Study):
    name = "fig3"
    module = "experiments.fig3_methods"
    figure = "fig3_methods.png"
    description = __doc__

    def add_arguments(self, parser) -> None:
        parser.add_argument("--num_tasks", type=positive_int, default=420, help="tasks")
        parser.add_argument("--num_envs", type=positive_int, default=30,
                            help="evaluation environments")
        parser.add_argument("--trials", type=positive_int, default=3,
                            help="ground-truth trials per label cell for the difficulty")
        parser.add_argument("--methods", type=name_list(list(METHODS)),
                            default=list(DEFAULT_METHODS), help="comma-separated methods")
        parser.add_argument("--chunk", type=positive_int, default=10,
                            help="tasks per plotted point")
        parser.add_argument("--R", type=non_negative_float, default=PAPER_R, help="success bonus")

    def plan(self, setup, args) -> StudyPlan:
        if args.num_tasks < len(GROUPS):
            raise UserError(f"--num_tasks must be >= {len(GROUPS)} (one per difficulty group)")
        velocity = float(setup.scenario.navigation.velocity)
        tasks = make_tasks(setup.scenario, args.num_tasks, args.num_envs, setup.seed, self.name)
        runs = [RunSpec.with_success_bonus(m, velocity, args.R) for m in args.methods]
        return StudyPlan(self.name, tasks, runs, {"num_envs": args.num_envs,
                                                  "trials": args.trials, "velocity": velocity,
                                                  "R": args.R}, gt_trials=args.trials,
                         difficulty=True)

    def results(self, run, args) -> dict:
        results = fig3_results(run.store, run.plan.tasks, args.methods, args.chunk)
        results["settings"] = {"num_tasks": args.num_tasks, "num_envs": args.num_envs,
                               "seed": run.setup.seed, "trials": args.trials,
                               "velocity": run.plan.runs[0].velocity, "R": args.R,
                               "chunk": args.chunk, "scenario_name": args.scenario_name
                               or DEFAULT_SCENARIO_NAME,
                               "checkpoint_sha256": run.setup.checkpoint.sha256}
        return results

    def plot(self, results, path) -> None:
        plot(results, path)

    def markdown(self, results, run, info) -> str:
        return markdown(results, run, info)

    def summary(self, results) -> list[str]:
        g = results["by_method"]
        return [f"{METHODS[m].label:>18}: " + "  ".join(
            f"{grp} {g[m][grp]['completion_rate']:.3f}/{g[m][grp]['mean_time_s']:.1f}s"
            for grp in (*GROUPS, "all")) for m in results["methods"]]


def plot(results: dict, path) -> None:
    """The three-panel figure of Fig. 3."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    fig = Figure(figsize=(15, 4.8), dpi=110)
    axes = fig.subplots(1, len(GROUPS), sharey=True)
    for ax, g in zip(axes, GROUPS, strict=True):
        info = results["groups"][g]
        for m in results["methods"]:
            method = METHODS[m]
            s = results["by_method"][m][g]
            pts = np.array(s["points"], dtype=float).reshape(-1, 2)
            ax.scatter(pts[:, 0], pts[:, 1], s=14, color=method.color, alpha=0.55,
                       marker="x" if method.diagnostic else "o")
            e = s["ellipse"]
            ax.add_patch(Ellipse(e["center"], e["width"], e["height"], angle=e["angle_deg"],
                                 fill=False, ec=method.color, lw=2.0,
                                 ls="--" if method.diagnostic else "-"))
            ax.plot(*e["center"], marker="D", color=method.color, ms=7, ls="none",
                    label=f"{method.label}: {s['completion_rate']:.2f} / "
                          f"{s['mean_time_s']:.1f} s")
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
    save_figure(fig, path)


def markdown(results: dict, run, info: dict) -> str:
    """results.md."""
    st = results["settings"]
    ck = run.setup.checkpoint_info()
    lines = ["# Fig. 3: GROP vs. baselines by task difficulty", "",
             f"Command: `{run.setup.command}`", "",
             f"Settings: {st['num_tasks']} tasks in {st['num_envs']} evaluation environments, "
             f"seed {st['seed']}, velocity {st['velocity']} m/s, R = {st['R']:g}, difficulty "
             f"from {st['trials']} Monte-Carlo trials per label cell; checkpoint "
             f"`{ck.get('path')}` (sha256 {str(ck.get('sha256'))[:12]}..., modified "
             f"{ck.get('mtime')}).", "",
             f"Wall time: {info['wall_s']:.1f} s this invocation ({run.units} task units "
             f"computed), {info['total_s']:.1f} s summed over all invocations in this folder, "
             f"{run.setup.executor.workers} worker(s) on {info['cpu_count']} CPU(s).", "",
             "![Fig. 3](fig3_methods.png)", ""]
    header = ["method"] + [f"{g} CR / time (s)" for g in (*GROUPS, "all")] + \
        ["GT Fea^m at goals", "north sides"]
    rows = []
    for m in results["methods"]:
        bm = results["by_method"][m]
        rows.append([METHODS[m].label] +
                    [f"{bm[g]['completion_rate']:.3f} / {bm[g]['mean_time_s']:.1f}"
                     for g in (*GROUPS, "all")] +
                    [fmt(bm["all"]["gt_goal_fea"], 3), fmt(bm["all"]["north_fraction"], 2)])
    lines += [markdown_table(header, rows), ""]
    groups = results["groups"]
    lines += ["Groups (feasible area, m^2): " + ", ".join(
        f"{g} {groups[g]['area_m2_min']:.3f}-{groups[g]['area_m2_max']:.3f} "
        f"({groups[g]['tasks']} tasks)" for g in GROUPS) + ".", ""]
    paired = results["paired_vs_baselines"]
    if paired:
        lines += ["Paired differences, GROP variant minus baseline, completion rate (mean "
                  "[95% CI]) over the same tasks and landing noise:", ""]
        rows = []
        for v, entry in paired.items():
            for b, d in entry.items():
                label = "best baseline" if b == "best_baseline" else METHODS[b].label
                rows.append([METHODS[v].label, label] +
                            [ci(d[g]["completion_rate"]) +
                             (f" ({METHODS[d[g]['baseline']].label})" if b == "best_baseline"
                              else "") for g in (*GROUPS, "all")] +
                            [f"{d['all']['time_s']['mean']:+.1f} s"])
        lines += [markdown_table(["variant", "vs", *(f"{g} dCR" for g in (*GROUPS, "all")),
                                  "all d time"], rows), ""]
    diag = results["diagnostics"]
    if "fcn_fea_t_vs_gt" in diag:
        d = diag["fcn_fea_t_vs_gt"]
        lines += [f"Psi on these tasks: FCN Fea^t vs ground truth over {d['pairs']} (target, "
                  f"side) pairs: MAE {d['mae']:.3f}, bias {d['bias']:+.3f}, correlation "
                  f"{fmt(d['corr'], 3)}; the FCN prefers the ground truth's better side for "
                  f"{fmt(d['side_choice_agreement'], 3)} of the targets with a clear "
                  f"preference. Mean ground-truth Fea^t of each target's better side: "
                  f"{diag['gt_best_side_fea_mean']:.3f}.", ""]
    if "goal_quality" in diag:
        q = diag["goal_quality"]
        per = q.get("fcn_selector_gt", {})
        reach = results.get("world", {}).get("reach_radius")
        reach_text = f"{reach:g} m" if reach is not None else "the scenario's"
        lines += [f"Goal quality over the {q['sides']} (target, side) pairs with any feasible "
                  f"cell (expected ground-truth success of one goal): "
                  + ", ".join(f"{METHODS[m].label}'s selector on the FCN heatmap "
                              f"{fmt(v, 3)}" for m, v in per.items())
                  + f"; Smp on the ground-truth heatmap {fmt(q['gt_smp_gt'], 3)} (optimistic: "
                  f"the same estimate), uniform within the baselines' {reach_text} reach "
                  f"{fmt(q['close_uniform_gt'], 3)}, the baselines' rule (footprint-free "
                  f"cells within reach) {fmt(q['close_free_uniform_gt'], 3)}; the FCN puts "
                  f"{fmt(q['fcn_infeasible_mass'], 3)} of its mass on cells where no "
                  f"ground-truth trial succeeded.", ""]
    lines += [disjointness_line(results["disjointness"]), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    return study_main(Fig3(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
