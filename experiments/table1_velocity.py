"""Table I: GROP (both goal selectors), PETLON and DVH at three robot velocities.

    python -m experiments.table1_velocity --out DIR [--num_tasks 60 --env_index 0
        --num_envs 1 --seed 0 --velocities 0.2,0.4,0.8 --workers 2] [--checkpoint CKPT
        --train_data DATASET] [--executor process|dask|serial] [--resume | --overwrite]
        [--scenario_file F --scenario_name N --scenario_text Y]

The paper ran this "in one of the environments": with ``--num_envs 1`` (default) every task
lives in evaluation environment ``--env_index`` (default 0, the first evaluation
environment: a fixed rule, not a choice after seeing results). ``--num_envs K`` spreads the
tasks over environments ``env_index .. env_index + K - 1`` and reports the mean over them
beside the paper's single-environment table (and each environment's completion). Each
(method, velocity) plans with the cost model of that velocity (C = distance / v + arm time)
and executes with the same landing noise, so only the velocity differs. To see whether GROP
"weights feasibility more when fast", the table also reports GROP's mean predicted unload
Fea^t and the fraction of its unloads on the far side (the side whose goal is the longer
drive from the loading table) per velocity.

Writes ``DIR/results.json`` (per method and velocity: completion_rate, mean_time_s, paired
differences of the GROP variants against the baselines ...), ``DIR/results.md`` and
``DIR/table1_velocity.png``.
"""

from __future__ import annotations

import numpy as np

from grop_drake.cli import float_list, name_list, non_negative_float, non_negative_int, positive_int
from grop_drake.cli.study import Study, study_main
from grop_drake.evaluation import METHODS, RunSpec, StudyPlan, make_tasks
from grop_drake.evaluation.aggregate import table1_results, velocity_label
from grop_drake.evaluation.paper import PAPER_VELOCITY_NAMES
from grop_drake.evaluation.report.markdown import ci, fmt, markdown_table
from grop_drake.fileio import save_figure
from grop_drake.planning.config import PAPER_R

#: The paper's Table I methods and the no-learning rivals (in every study).
DEFAULT_METHODS = ("grop", "grop_sharp", "petlon", "dvh", "grop_irm", "petlon_standoff")


class Table1(Study):
    name = "table1"
    module = "experiments.table1_velocity"
    figure = "table1_velocity.png"
    description = __doc__

    def add_arguments(self, parser) -> None:
        parser.add_argument("--num_tasks", type=positive_int, default=60, help="tasks")
        parser.add_argument("--env_index", type=non_negative_int, default=0,
                            help="the (first) evaluation environment")
        parser.add_argument("--num_envs", type=positive_int, default=1,
                            help="evaluation environments (the paper: 1)")
        parser.add_argument("--velocities", type=float_list, default=[0.2, 0.4, 0.8],
                            help="comma-separated velocities in m/s")
        parser.add_argument("--methods", type=name_list(list(METHODS)),
                            default=list(DEFAULT_METHODS), help="comma-separated methods")
        parser.add_argument("--R", type=non_negative_float, default=PAPER_R,
                            help="success bonus")

    def plan(self, setup, args) -> StudyPlan:
        envs = list(range(args.env_index, args.env_index + args.num_envs))
        tasks = make_tasks(setup.scenario, args.num_tasks, len(envs), setup.seed, self.name,
                           env_indices=envs)
        runs = [RunSpec.with_success_bonus(m, v, args.R, velocity_label(m, v))
                for v in args.velocities
                for m in args.methods]
        return StudyPlan(self.name, tasks, runs, {"env_index": args.env_index,
                                                  "num_envs": args.num_envs, "R": args.R})

    def results(self, run, args) -> dict:
        results = table1_results(run.store, run.plan.tasks, args.methods, args.velocities)
        env = run.plan.tasks[0].environment()
        results["settings"] = {"num_tasks": args.num_tasks, "env_index": args.env_index,
                               "num_envs": args.num_envs, "env_seed": run.plan.tasks[0].env_seed,
                               "chairs": len(env.chairs), "seed": run.setup.seed, "R": args.R,
                               "checkpoint_sha256": run.setup.checkpoint.sha256}
        return results

    def plot(self, results, path) -> None:
        plot(results, path)

    def markdown(self, results, run, info) -> str:
        return markdown(results, run, info)

    def summary(self, results) -> list[str]:
        return [f"v={v:g}: " + "  ".join(
            f"{m} {results['by_method'][m][f'{v:g}']['completion_rate']:.2f}/"
            f"{results['by_method'][m][f'{v:g}']['mean_time_s']:.1f}s"
            for m in results["methods"]) for v in results["velocities"]]


def markdown(results: dict, run, info: dict) -> str:
    """results.md."""
    st = results["settings"]
    ck = run.setup.checkpoint_info()
    vs, methods = results["velocities"], results["methods"]
    where = (f"all in evaluation environment {st['env_index']} (env seed {st['env_seed']}, "
             f"{st['chairs']} chairs)" if st["num_envs"] == 1 else
             f"in evaluation environments {st['env_index']}.."
             f"{st['env_index'] + st['num_envs'] - 1} (mean over {st['num_envs']} environments; "
             f"the paper used one)")
    lines = ["# Table I: completion rate / average execution time (s) vs. robot velocity", "",
             f"Command: `{run.setup.command}`", "",
             f"Settings: {st['num_tasks']} tasks, {where}, seed {st['seed']}, R = "
             f"{st['R']:g}; checkpoint `{ck.get('path')}` (sha256 "
             f"{str(ck.get('sha256'))[:12]}...).", "",
             f"Wall time: {info['wall_s']:.1f} s this invocation ({run.units} task units), "
             f"{info['total_s']:.1f} s over all invocations, {run.setup.executor.workers} "
             f"worker(s).", "", "Ours (paper in parentheses):", ""]
    rows = []
    for v in vs:
        key = f"{v:g}"
        row = [f"{PAPER_VELOCITY_NAMES.get(round(v, 3), '')} {v:g} m/s"]
        for m in methods:
            s, p = results["by_method"][m][key], results["paper"][m][key]
            cell = f"{s['completion_rate']:.2f} / {s['mean_time_s']:.2f}"
            if p is not None:
                cell += f" ({p['completion_rate']:.2f} / {p['mean_time_s']:.2f})"
            row.append(cell)
        rows.append(row)
    lines += [markdown_table(["velocity", *(METHODS[m].label for m in methods)], rows), ""]
    paired = results["paired_vs_baselines"]
    if paired:
        rows = [[METHODS[g].label, f"{v} m/s", METHODS[b].label,
                 ci(d["completion_rate"]), f"{d['time_s']['mean']:+.1f} s"]
                for g, per_v in paired.items() for v, per_b in per_v.items()
                for b, d in per_b.items()]
        lines += ["Paired differences (same tasks and landing noise), GROP variant minus "
                  "baseline:", "", markdown_table(["variant", "velocity", "vs", "d completion "
                                                   "[95% CI]", "d time"], rows), ""]
    lines += ["Does GROP weight feasibility more when the robot is fast? GROP's chosen plans:",
              ""]
    rows = []
    for v in vs:
        key = f"{v:g}"
        g = results["by_method"]["grop"][key] if "grop" in methods else {}
        p = results["by_method"]["petlon"][key] if "petlon" in methods else {}
        rows.append([f"{v:g} m/s", fmt(g.get("mean_unload_fea"), 3),
                     fmt(g.get("far_side_fraction"), 3), fmt(p.get("far_side_fraction"), 3),
                     "yes" if results["grop_highest_completion"].get(key) else "no"])
    lines += [markdown_table(["velocity", "GROP mean predicted unload Fea^t",
                              "GROP far-side fraction", "PETLON far-side fraction",
                              "GROP highest completion"], rows), "",
              "![Table I](table1_velocity.png)", "",
              f"Evaluation vs. training environments: disjoint = "
              f"{results['disjointness']['disjoint']}; {results['disjointness']['namespace']}; "
              f"{results['disjointness']['method']}.", ""]
    return "\n".join(lines)


def plot(results: dict, path) -> None:
    """Completion and time per velocity, ours (bars) and the paper's (markers)."""
    from matplotlib.figure import Figure

    vs, methods = results["velocities"], results["methods"]
    fig = Figure(figsize=(11, 4), dpi=110)
    ax1, ax2 = fig.subplots(1, 2)
    width = 0.8 / len(methods)
    x = np.arange(len(vs))
    for i, m in enumerate(methods):
        ours = [results["by_method"][m][f"{v:g}"] for v in vs]
        paper = [results["paper"][m][f"{v:g}"] for v in vs]
        xs = x + (i - (len(methods) - 1) / 2) * width
        for ax, k in ((ax1, "completion_rate"), (ax2, "mean_time_s")):
            ax.bar(xs, [s[k] for s in ours], width, color=METHODS[m].color, alpha=0.8,
                   label=METHODS[m].label)
            ax.plot(xs, [p[k] if p else np.nan for p in paper], "k_", ms=14, mew=2)
    for ax, title in ((ax1, "completion rate"), (ax2, "mean execution time (s)")):
        ax.set_xticks(x, [f"{v:g} m/s" for v in vs])
        ax.set_title(f"{title} (bars: ours, black ticks: paper)", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    ax1.set_ylim(0, 1)
    ax1.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    return study_main(Table1(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
