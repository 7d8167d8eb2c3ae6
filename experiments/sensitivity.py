"""Where GROP's advantage lives: each GROP variant minus the best baseline across world settings.

    python -m experiments.sensitivity --out DIR [--axes noise,chairs,reach --num_tasks 180
        --num_envs 30 --seed 0 --workers 2 --methods grop,grop_sharp,satisficing,petlon,dvh,
        fcn_planning[,grop_irm,petlon_standoff]] [--noise_sigmas 0.05,0.10,0.15
        --noise_checkpoints CK1,CK2,CK3]
        [--chair_ranges 1-5,3-10,6-14 --reach_radii 0.65,0.85,1.05] [--checkpoint CKPT
        --train_data DATASET] [--executor process|dask|serial] [--resume | --overwrite]
        [--scenario_file F --scenario_name N --scenario_text YAML]

One scenario parameter varies at a time, the others stay the study's scenario (default the
calibrated ``banquet`` world: sigma_xy 0.05 m, 3-10 chairs, reach 0.85 m):

* ``noise``: landing noise sigma_xy 0.05 / 0.10 / 0.15 m. Psi should be retrained per sigma
  (its labels are trials under that noise): ``--noise_checkpoints`` gives one checkpoint per
  sigma; without it every sigma uses ``--checkpoint`` (results.md says which Psi each setting
  used; the shipped ``fcn_small.pt`` was trained in the calibrated world, 0.05 m);
* ``chairs``: chairs per environment, low 1-5 / calibrated 3-10 / high 6-14 (the table has 18
  seat slots; "high" leaves at least 4 free; a range past the slots is refused);
* ``reach``: the baselines' "close" radius 0.65 / 0.85 / 1.05 m (GROP does not read it).

Every setting runs the same tasks (same seeds; along ``chairs`` the environments are redrawn
with that setting's chair counts) with every method; no ground truth is computed. Within a
setting the comparison is paired (same tasks, same landing noise): the paired t interval of
"variant minus baseline" in completion rate, against every baseline and against the setting's
best baseline (highest mean completion there). Choosing the best after the fact biases that
difference *downwards* (the maximum of noisy means is optimistic for the baseline side): the
interval is conservative for "the advantage holds" and slightly liberal for "it vanishes".
The calibrated setting, shared by the three axes, is computed once (records are keyed by the
setting's effective scenario and checkpoint; see grop_drake/studies/sensitivity/axes.py).

Cost: 7 distinct configurations x --num_tasks task units of 6 methods (4 in the two
non-calibrated reach settings, where GROP's records are shared), i.e. 1,260 units with the
defaults. Measured with 1 worker on a shared 2-core machine (load ~5): 4.3 s per unit, world
builds included (about 2.2 s of CPU); so the defaults take about 1.5 h with 1 worker on such a
machine and about 25 min with --workers 2 on two free cores.

The no-learning rivals run only when ``--methods`` names them (the default list is
the paper's comparison): ``grop_irm`` (GROP with the inverse-reachability Psi) and
``petlon_standoff``. Each variant is then also compared, per setting, with the best rival (the
same paired interval, the best chosen after the fact in the same way). GROP-IRM builds its
reach map's lattice nodes (~50, 1-3 s each) once per worker process; ``--cache_dir DIR`` keeps
them in ``DIR/irm_nodes`` for every later process and run.

Writes ``DIR/results.json`` (per axis and setting: completion / time per method, each variant's
paired differences vs every baseline and vs the best one, the verdict, and with rivals the same
against them), ``DIR/results.md`` (table and one sentence per axis and variant) and
``DIR/sensitivity.png``.
"""

from __future__ import annotations

import argparse

import numpy as np

from grop_drake.cli import UserError, float_list, name_list, non_negative_float, positive_int
from grop_drake.cli.study import Study, study_main
from grop_drake.evaluation import METHODS
from grop_drake.evaluation.report.markdown import ci, disjointness_line, markdown_table
from grop_drake.fileio import save_figure
from grop_drake.planning.config import PAPER_R
from grop_drake.studies.sensitivity.axes import (
    AXIS_NAMES,
    NOISE_SIGMAS,
    REACH_RADII,
    make_axes,
    plan_sensitivity,
    run_sensitivity,
    split_methods,
)
from grop_drake.studies.sensitivity.results import sensitivity_results

#: The paper's methods, GROP-sharp and the no-learning rivals (in every study).
DEFAULT_METHODS = ("grop", "grop_sharp", "satisficing", "petlon", "dvh", "fcn_planning",
                   "grop_irm", "petlon_standoff")
#: What a verdict means in the table.
VERDICT_TEXT = {"holds": "holds", "unresolved": "unresolved (CI includes 0)",
                "reverses": "reverses"}


def chair_ranges(text: str) -> list[tuple[int, int]]:
    """argparse type: comma-separated ``MIN-MAX`` chair ranges (``1-5,3-10,6-14``)."""
    out = []
    for part in (p.strip() for p in text.split(",") if p.strip()):
        lo, sep, hi = part.partition("-")
        try:
            pair = (int(lo), int(hi))
        except ValueError:
            pair = None
        if not sep or pair is None or not 0 <= pair[0] <= pair[1]:
            raise argparse.ArgumentTypeError(f"expected MIN-MAX chair ranges with 0 <= MIN <= "
                                             f"MAX, got {part!r}")
        out.append(pair)
    if not out:
        raise argparse.ArgumentTypeError(f"expected comma-separated MIN-MAX ranges, got {text!r}")
    return out


def path_list(text: str) -> list[str]:
    """argparse type: comma-separated paths."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated paths, got {text!r}")
    return parts


class Sensitivity(Study):
    name = "sensitivity"
    module = "experiments.sensitivity"
    figure = "sensitivity.png"
    description = __doc__

    def add_arguments(self, parser) -> None:
        parser.add_argument("--axes", type=name_list(AXIS_NAMES), default=list(AXIS_NAMES),
                            help="comma-separated axes")
        parser.add_argument("--num_tasks", type=positive_int, default=180,
                            help="tasks per setting")
        parser.add_argument("--num_envs", type=positive_int, default=30,
                            help="evaluation environments per setting")
        parser.add_argument("--methods", type=name_list(list(METHODS)),
                            default=list(DEFAULT_METHODS),
                            help="comma-separated methods: GROP variants, baselines and, "
                                 "optionally, the no-learning rivals (grop_irm, "
                                 "petlon_standoff)")
        parser.add_argument("--noise_sigmas", type=float_list, default=list(NOISE_SIGMAS),
                            help="the noise axis' sigma_xy values (m)")
        parser.add_argument("--noise_checkpoints", type=path_list, default=None,
                            help="one FCN checkpoint per --noise_sigmas value, trained on that "
                                 "landing noise (default: --checkpoint for every sigma)")
        parser.add_argument("--chair_ranges", type=chair_ranges, default=None,
                            help="the chairs axis' MIN-MAX ranges (default: low 1-5, "
                                 "calibrated 3-10, high 6-14)")
        parser.add_argument("--reach_radii", type=float_list, default=list(REACH_RADII),
                            help="the reach axis' baselines.reach_radius values (m)")
        parser.add_argument("--R", type=non_negative_float, default=PAPER_R,
                            help="success bonus")

    def plan(self, setup, args):
        if args.noise_checkpoints is not None:
            if "noise" not in args.axes:
                raise UserError("--noise_checkpoints needs the noise axis (--axes noise,...)")
            if len(args.noise_checkpoints) != len(args.noise_sigmas):
                raise UserError(f"--noise_checkpoints: need one checkpoint per --noise_sigmas "
                                f"value ({len(args.noise_sigmas)}), got "
                                f"{len(args.noise_checkpoints)}")
        try:
            axes = make_axes(args.axes, noise_sigmas=args.noise_sigmas,
                             noise_checkpoints=args.noise_checkpoints,
                             chair_ranges=args.chair_ranges, reach_radii=args.reach_radii)
        except ValueError as e:  # e.g. a value listed twice
            raise UserError(str(e)) from e
        try:
            split_methods(args.methods)
        except ValueError as e:
            raise UserError(f"--methods: {e}") from e
        return plan_sensitivity(setup, axes, args.methods, args.num_tasks, args.num_envs,
                                R=args.R, name=self.name)

    def run(self, setup, plan):
        return run_sensitivity(setup, plan)

    def results(self, run, args) -> dict:
        results = sensitivity_results(run.store, run.plan)
        results["settings"] = {"num_tasks": args.num_tasks, "num_envs": args.num_envs,
                               "seed": run.setup.seed, "R": args.R,
                               "checkpoint_sha256": run.setup.checkpoint.sha256}
        return results

    def plot(self, results, path) -> None:
        plot(results, path)

    def markdown(self, results, run, info) -> str:
        return markdown(results, run, info)

    def summary(self, results) -> list[str]:
        out = []
        for name in results["axis_order"]:
            for s in results["axes"][name]["settings"]:
                out.append(f"{name} {s['label']:>16}: " + "  ".join(
                    f"{METHODS[v].label} - best {ci(p['best_baseline']['completion_rate'])}"
                    for v, p in s["paired"].items()))
                if s["paired_vs_no_learning"]:
                    out.append(f"{'':>{len(name) + 19}}" + "  ".join(
                        f"{METHODS[v].label} - best no-learning "
                        f"{ci(p['best_no_learning']['completion_rate'])}"
                        for v, p in s["paired_vs_no_learning"].items()))
        return out


def plot(results: dict, path) -> None:
    """One panel per axis: each variant minus the best baseline (completion), 95% CIs."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    names = results["axis_order"]
    variants = results["variants"]
    fig = Figure(figsize=(max(6.0, 4.6 * len(names)), 4.4), dpi=110)
    axes = np.atleast_1d(fig.subplots(1, len(names), sharey=True))
    width = 0.5 / max(1, len(variants))
    for ax, name in zip(axes, names, strict=True):
        entry = results["axes"][name]
        settings = entry["settings"]
        xs = np.arange(len(settings), dtype=float)
        for i, v in enumerate(variants):
            offset = (i - (len(variants) - 1) / 2) * width
            for x, s in zip(xs, settings, strict=True):
                best = s["paired"][v]["best_baseline"]
                d = best["completion_rate"]
                if d["mean"] is None:
                    continue
                lo, hi = d["ci95"]
                holds = s["paired"][v]["verdict"] != "unresolved"
                ax.errorbar(x + offset, d["mean"], yerr=[[d["mean"] - lo], [hi - d["mean"]]],
                            fmt="o", color=METHODS[v].color, capsize=4, ms=7,
                            mfc=METHODS[v].color if holds else "white")
                ax.annotate(METHODS[best["baseline"]].label, (x + offset, hi),
                            textcoords="offset points", xytext=(0, 4), ha="center",
                            fontsize=6, color="0.35")
        ax.axhline(0.0, color="black", lw=1)
        ax.set_xticks(xs, [s["label"] + (" *" if s["base"] else "") for s in settings])
        ax.set_xlim(-0.6, len(settings) - 0.4)
        ax.set_xlabel(entry["title"])
        ax.set_title(f"{name} ({entry['parameter']})", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("completion: variant - best baseline")
    axes[0].legend(handles=[Line2D([], [], color=METHODS[v].color, marker="o", ls="none",
                                   label=METHODS[v].label) for v in variants],
                   fontsize=8, loc="best")
    fig.suptitle("GROP variants minus the best baseline of each setting (paired 95% CI)\n"
                 "open marker: CI includes 0; * the study's scenario; label: the best baseline",
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def _psi(s: dict) -> str:
    ck = s["checkpoint"]
    if ck is None:
        return "-"
    source = "own" if ck["own"] else "--checkpoint"
    return f"`{ck['path']}` {ck['sha256'][:12]} ({source})"


def _no_learning_lines(results: dict, entry: dict) -> list[str]:
    """An axis' comparison with the no-learning rivals: per setting the best rival and each
    variant minus it, then against every rival."""
    variants, rivals = results["variants"], results["no_learning"]
    rows = [[s["label"], f"{METHODS[s['best_no_learning']].label} "
             f"({s['by_method'][s['best_no_learning']]['completion_rate']:.3f})",
             *(f"{ci(s['paired_vs_no_learning'][v]['best_no_learning']['completion_rate'])} "
               f"{VERDICT_TEXT[s['paired_vs_no_learning'][v]['verdict']]}" for v in variants)]
            for s in entry["settings"]]
    every = [[s["label"], METHODS[v].label] +
             [ci(s["paired_vs_no_learning"][v]["vs"][r]["completion_rate"]) for r in rivals]
             for s in entry["settings"] for v in variants]
    return ["Does the learning pay? Each variant minus the best no-learning rival of the "
            "setting (completion, mean [95% CI]; the best rival chosen after the fact, as the "
            "best baseline):", "",
            markdown_table(["setting", "best no-learning (CR)",
                            *(f"{METHODS[v].label} - best no-learning" for v in variants)],
                           rows), "",
            *(line for v in variants for line in (entry["summary_no_learning"][v], "")),
            "Against every no-learning rival (completion, variant minus rival):", "",
            markdown_table(["setting", "variant", *(METHODS[r].label for r in rivals)],
                           every), ""]


def markdown(results: dict, run, info: dict) -> str:
    """results.md."""
    st = results["settings"]
    variants, baselines = results["variants"], results["baselines"]
    lines = ["# Sensitivity: where GROP's advantage over the best baseline holds", "",
             f"Command: `{run.setup.command}`", "",
             f"{st['num_tasks']} tasks per setting in {st['num_envs']} evaluation environments, "
             f"seed {st['seed']}, R = {st['R']:g}; methods: "
             + ", ".join(METHODS[m].label for m in results["methods"]) + ".", "",
             f"Wall time: {info['wall_s']:.1f} s this invocation ({run.units} task units "
             f"computed), {info['total_s']:.1f} s summed over all invocations in this folder, "
             f"{run.setup.executor.workers} worker(s) on {info['cpu_count']} CPU(s).", "",
             "![sensitivity](sensitivity.png)", ""]
    for name in results["axis_order"]:
        entry = results["axes"][name]
        lines += [f"## {name}: {entry['title']} (`{entry['parameter']}`)", "",
                  f"Note: {entry['note'].rstrip('.')}.", ""]
        header = ["setting", "chairs (mean)", "Psi",
                  *(f"{METHODS[m].label} CR / time (s)" for m in results["methods"]),
                  "best baseline",
                  *(f"{METHODS[v].label} - best: dCR [95% CI]" for v in variants)]
        rows = []
        for s in entry["settings"]:
            bm = s["by_method"]
            rows.append([s["label"] + (" (study's scenario)" if s["base"] else ""),
                         f"{s['chairs']['mean']:.1f}", _psi(s),
                         *(f"{bm[m]['completion_rate']:.3f} / {bm[m]['mean_time_s']:.1f}"
                           for m in results["methods"]),
                         METHODS[s["best_baseline"]].label,
                         *(f"{ci(s['paired'][v]['best_baseline']['completion_rate'])} "
                           f"{VERDICT_TEXT[s['paired'][v]['verdict']]}" for v in variants)])
        lines += [markdown_table(header, rows), ""]
        for v in variants:
            lines += [entry["summary"][v], ""]
        rows = [[s["label"], METHODS[v].label] +
                [ci(s["paired"][v]["vs"][b]["completion_rate"]) for b in baselines]
                for s in entry["settings"] for v in variants]
        lines += ["Against every baseline (completion, variant minus baseline, mean [95% CI]):",
                  "", markdown_table(["setting", "variant", *(METHODS[b].label
                                                            for b in baselines)], rows), ""]
        if results["no_learning"]:
            lines += _no_learning_lines(results, entry)
    lines += ["How to read it: within a setting every method runs the same tasks with the same "
              "landing noise, so differences are paired (paired t interval over the setting's "
              "tasks). The best baseline is the one with the highest mean completion in that "
              "setting, chosen after the fact; the maximum of noisy means is biased upwards, so "
              "'variant minus best baseline' is biased downwards: conservative for 'the "
              "advantage holds', slightly liberal for 'it vanishes or reverses'. No correction "
              "for the number of settings. Settings with the same effective scenario and "
              "checkpoint share their records (the calibrated world is computed once).", ""]
    lines += [disjointness_line(results["disjointness"]), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the study; returns the exit status."""
    return study_main(Sensitivity(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
