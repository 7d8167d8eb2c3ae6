"""Beyond the paper: GROP's success bonus R x robot velocity against the fixed baselines.

    python -m experiments.tradeoff_sweep --out DIR [--num_tasks 60 --num_envs 10 --seed 0
        --R 5,10,20,40,80,160 --velocities 0.2,0.4,0.8 --variants grop,grop_sharp --workers 2]
        [--checkpoint CKPT --train_data DATASET] [--executor ...] [--resume | --overwrite]
        [--scenario_file F --scenario_name N ...]

U = R F - C trades expected completed seats (F, in seats) against execution time (C, in s):
R is the number of seconds one expected seat is worth. Sweeping R traces each GROP variant's
completion-vs-time curve at each velocity; PETLON (ignores F) and DVH (ignores C) do not
depend on R and appear as single points. Same tasks and landing noise for every
configuration (the harness's paired seeds).

Writes ``DIR/results.json`` (per velocity: each variant per R, PETLON, DVH: completion_rate,
mean_time_s, ...), ``DIR/results.md`` and ``DIR/tradeoff_sweep.png``.
"""

from __future__ import annotations

import numpy as np

from grop_drake.cli import float_list, name_list, positive_int
from grop_drake.cli.study import Study, study_main
from grop_drake.evaluation import METHODS, RunSpec, StudyPlan, make_tasks
from grop_drake.evaluation.aggregate import tradeoff_label, tradeoff_results
from grop_drake.evaluation.report.markdown import fmt, markdown_table
from grop_drake.fileio import save_figure

BASELINES = ("petlon", "dvh")
VARIANTS = [n for n, m in METHODS.items() if m.grop_variant and not m.closed_loop]
#: The default variants (not ``grop_calibrated``: it needs a checkpoint calibrated for the
#: world; ``--variants`` adds it).
DEFAULT_VARIANTS = [n for n in VARIANTS if not METHODS[n].planner.calibrated_fea]


class Tradeoff(Study):
    name = "tradeoff"
    module = "experiments.tradeoff_sweep"
    figure = "tradeoff_sweep.png"
    description = __doc__

    def add_arguments(self, parser) -> None:
        parser.add_argument("--num_tasks", type=positive_int, default=60, help="tasks")
        parser.add_argument("--num_envs", type=positive_int, default=10,
                            help="evaluation environments")
        parser.add_argument("--R", type=float_list, default=[5.0, 10.0, 20.0, 40.0, 80.0, 160.0],
                            help="comma-separated success bonuses")
        parser.add_argument("--velocities", type=float_list, default=[0.2, 0.4, 0.8],
                            help="comma-separated velocities, m/s")
        parser.add_argument("--variants", type=name_list(VARIANTS), default=list(DEFAULT_VARIANTS),
                            help="GROP variants whose R is swept")

    def plan(self, setup, args) -> StudyPlan:
        tasks = make_tasks(setup.scenario, args.num_tasks, args.num_envs, setup.seed, self.name)
        runs = [RunSpec.with_success_bonus(m, v, R, tradeoff_label(m, v, R))
                for v in args.velocities
                for m in args.variants for R in args.R]
        runs += [RunSpec(b, v, label=tradeoff_label(b, v)) for v in args.velocities
                 for b in BASELINES]
        return StudyPlan(self.name, tasks, runs, {"num_envs": args.num_envs})

    def results(self, run, args) -> dict:
        results = tradeoff_results(run.store, run.plan.tasks, args.variants, BASELINES, args.R,
                                   args.velocities)
        results["settings"] = {"num_tasks": args.num_tasks, "num_envs": args.num_envs,
                               "seed": run.setup.seed,
                               "checkpoint_sha256": run.setup.checkpoint.sha256}
        return results

    def plot(self, results, path) -> None:
        plot(results, path)

    def markdown(self, results, run, info) -> str:
        lines = ["# Trade-off sweep: GROP's R x velocity vs. PETLON and DVH", "",
                 f"Command: `{run.setup.command}`", "",
                 f"{results['settings']['num_tasks']} tasks in "
                 f"{results['settings']['num_envs']} evaluation environments (study "
                 f"`{self.name}`), seed {run.setup.seed}; wall time {info['wall_s']:.1f} s this "
                 f"invocation ({run.units} task units).", "", "![trade-off](tradeoff_sweep.png)",
                 ""]
        for v in results["velocities"]:
            e = results["by_velocity"][f"{v:g}"]
            rows = [[f"{METHODS[m].label} R={R:g}", f"{s['completion_rate']:.3f}",
                     f"{s['mean_time_s']:.1f}", fmt(s["mean_unload_fea"], 3),
                     fmt(s["far_side_fraction"], 3)]
                    for m, per_r in e["variants"].items()
                    for R, s in ((float(k), val) for k, val in per_r.items())]
            rows += [[METHODS[b].label, f"{s['completion_rate']:.3f}", f"{s['mean_time_s']:.1f}",
                      "-", "-"] for b, s in e["baselines"].items()]
            dom = "; ".join(f"{METHODS[m].label}: " + (", ".join("R=" + r for r in rs) or "none")
                            for m, rs in e["dominating"].items())
            lines += [f"## v = {v:g} m/s", "",
                      markdown_table(["method", "completion", "time (s)", "mean predicted "
                                      "Fea^t", "far-side fraction"], rows), "",
                      f"Settings with higher completion than both baselines and time <= DVH's: "
                      f"{dom}.", ""]
        lines += [f"Evaluation vs. training environments: disjoint = "
                  f"{results['disjointness']['disjoint']}; {results['disjointness']['method']}.",
                  ""]
        return "\n".join(lines)

    def summary(self, results) -> list[str]:
        out = []
        for v in results["velocities"]:
            e = results["by_velocity"][f"{v:g}"]
            out.append(f"v={v:g}: " + " ".join(
                f"{m}@R{R}={s['completion_rate']:.2f}/{s['mean_time_s']:.0f}s"
                for m, per_r in e["variants"].items() for R, s in per_r.items()) + " | " +
                " ".join(f"{b}={s['completion_rate']:.2f}/{s['mean_time_s']:.0f}s"
                         for b, s in e["baselines"].items()))
        return out


def plot(results: dict, path) -> None:
    """One panel per velocity: each variant's R curve and the baselines' points."""
    from matplotlib.figure import Figure

    vs = results["velocities"]
    fig = Figure(figsize=(5 * len(vs), 4.3), dpi=110)
    axes = np.atleast_1d(fig.subplots(1, len(vs), sharey=True))
    for ax, v in zip(axes, vs, strict=True):
        e = results["by_velocity"][f"{v:g}"]
        for m, per_r in e["variants"].items():
            pts = [(s["mean_time_s"], s["completion_rate"]) for s in per_r.values()]
            xs, ys = zip(*pts, strict=True)
            ax.plot(xs, ys, "-o", color=METHODS[m].color, label=f"{METHODS[m].label} (R sweep)")
            for (x, y), R in zip(pts, per_r, strict=True):
                ax.annotate(f"R={R}", (x, y), textcoords="offset points", xytext=(4, 4),
                            fontsize=7)
        for b, s in e["baselines"].items():
            ax.plot(s["mean_time_s"], s["completion_rate"], "s", ms=9,
                    color=METHODS[b].color, label=METHODS[b].label)
        ax.set_title(f"v = {v:g} m/s", fontsize=10)
        ax.set_xlabel("mean execution time (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_ylabel("completion rate")
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the sweep; returns the exit status."""
    return study_main(Tradeoff(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
