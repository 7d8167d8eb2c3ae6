"""Collects the experiments' results into one markdown report (with the paper's numbers).

    python -m experiments.report --runs DIR [DIR ...] --out docs/results.md

Each ``DIR`` is the ``--out`` folder of one experiment (``fig3_methods``, ``table1_velocity``,
``fig4_illustrative``, ``loading_demo``, ``tradeoff_sweep``, ``sensitivity``,
``calibrate_world``); its ``results.json`` says which.
The report copies every run's PNG figures to ``<folder of --out>/figures/`` (named
``<experiment>_<file>``), lists the commands that made them with their wall times
(``run_info.json``), puts the paper's numbers beside ours, checks the paper's qualitative
claims on our numbers and discusses where and why they differ, using the runs' diagnostics
(the FCN's error on the evaluation tasks, ground-truth feasibility at each method's goals,
the oracle-Psi variant). Nothing is tuned here: the text is computed from the results.
"""

from __future__ import annotations

import json
from pathlib import Path

from grop_drake.cli import ArgumentParser, claim_output, run_main
from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.paper import PAPER_FIG5, PAPER_FIG5_DECISION, PAPER_FIG5_UTILITY
from grop_drake.evaluation.report.differences import discussion
from grop_drake.evaluation.report.fig3 import fig3_section, no_learning_lines
from grop_drake.evaluation.report.markdown import fmt, markdown_table, yes_no
from grop_drake.evaluation.store import StudyError, read_run_info, write_text
from grop_drake.fileio import write_atomic
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME

from .report_claims import claims_section, family
from .report_studies import (
    CALIBRATION,
    SCALE,
    SENSITIVITY,
    calibration_section,
    scale_section,
    sensitivity_section,
)

#: The sections computed in the library (:mod:`grop_drake.evaluation.report`) are re-exported.
__all__ = ["ORDER", "TITLES", "build_parser", "discussion", "fig3_section", "fig4_section",
           "loading_section", "main", "no_learning_lines", "table1_section", "tradeoff_section"]

ORDER = ("fig3", "table1", "fig4", "loading_demo", "tradeoff", SENSITIVITY, SCALE,
         CALIBRATION)
TITLES = {"fig3": "Fig. 3: GROP vs. baselines by difficulty",
          "table1": "Table I: robot velocity", "fig4": "Fig. 4: illustrative trials",
          "loading_demo": "Fig. 5: loading demo (T1, T2) in simulation",
          "tradeoff": "Beyond the paper: R x velocity sweep and closed-loop replanning",
          SENSITIVITY: "Beyond the paper: where GROP's advantage holds (sensitivity)",
          SCALE: "Beyond the paper: the whole table (n objects, capacity K)",
          CALIBRATION: "How the world was calibrated (baselines only)"}


def build_parser() -> ArgumentParser:
    """The command line."""
    parser = ArgumentParser("python -m experiments.report", __doc__)
    parser.add_argument("--runs", nargs="+", required=True, help="experiment output folders")
    parser.add_argument("--out", required=True, help="the markdown file to write, e.g. "
                                                     "docs/results.md")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace --out (and the figures beside it) if it exists")
    return parser


def _load(run: Path) -> dict:
    path = run / "results.json"
    if not path.is_file():
        raise StudyError(f"{run}: no results.json (run the experiment first)")
    def refuse_constant(name: str):
        raise ValueError(f"{name} is not a number of strict JSON")

    data = json.loads(path.read_text(), parse_constant=refuse_constant)
    if not isinstance(data, dict) or data.get("experiment") not in ORDER:
        what = data.get("experiment") if isinstance(data, dict) else type(data).__name__
        raise StudyError(f"{path}: not the results of an experiment this report knows "
                         f"({what!r}; known: {', '.join(ORDER)})")
    data["_dir"] = run
    data["_runs"] = read_run_info(run)
    return data


def _figures(data: dict, figures: Path, rel: str, prefix: str = "") -> list[str]:
    out = []
    for png in sorted(Path(data["_dir"]).glob("*.png")):
        # The studies' figure names are distinct; a second run of one study gets a prefix.
        name = prefix + png.name
        # write_atomic replaces a symlink at the destination instead of writing through it.
        write_atomic(figures / name, png.read_bytes())
        out.append(f"![{name}]({rel}/{name})")
    return out


def _commands(data: dict) -> list[str]:
    runs = data["_runs"]
    if not runs:
        return ["(no run_info.json)"]
    total = sum(r.get("wall_s", 0.0) for r in runs)
    first = runs[0]
    lines = [f"`{first['command']}`", "",
             f"Wall time: {first['wall_s']:.1f} s for the first invocation "
             f"({first.get('units_computed', '?')} task units, "
             f"{first.get('workers', '?')} worker(s), executor {first.get('executor', '?')}, "
             f"{first.get('cpu_count', '?')} CPUs); {len(runs)} invocation(s), "
             f"{total:.1f} s in all."]
    ck = first.get("checkpoint") or {}
    if ck:
        lines.append(f"Checkpoint `{ck.get('path')}`: sha256 {str(ck.get('sha256'))[:16]}..., "
                     f"{ck.get('size')} bytes, modified {ck.get('mtime')}.")
    return lines


def table1_section(d: dict) -> list[str]:
    """Section lines."""
    rows = []
    for v in d["velocities"]:
        key = f"{v:g}"
        row = [f"{v:g} m/s"]
        for m in d["methods"]:
            s, p = d["by_method"][m][key], d["paper"][m][key]
            row.append(f"{s['completion_rate']:.2f} / {s['mean_time_s']:.2f}")
            row.append(f"{p['completion_rate']:.2f} / {p['mean_time_s']:.2f}" if p else "-")
        rows.append(row)
    header = ["velocity"]
    for m in d["methods"]:
        header += [f"{METHODS[m].label} (ours)", f"{METHODS[m].label} (paper)"]
    st = d["settings"]
    if st.get("num_envs", 1) > 1:
        where = (f"{st['num_tasks']} tasks over {st['num_envs']} evaluation environments "
                 f"(the paper used one; task k in environment k mod {st['num_envs']})")
    else:
        where = (f"{st['num_tasks']} tasks in evaluation environment {st['env_index']} (env "
                 f"seed {st['env_seed']}, {st['chairs']} chairs)")
    lines = [f"{where}; completion rate / mean execution time (s):", "",
             markdown_table(header, rows), ""]
    rows = []
    for v in d["velocities"]:
        key = f"{v:g}"
        g = d["by_method"]["grop"][key]
        rows.append([f"{v:g} m/s", fmt(g.get("mean_unload_fea"), 3),
                     fmt(g.get("far_side_fraction"), 3),
                     yes_no(d["grop_highest_completion"][key])])
    lines += ["GROP's adaptivity (paper: \"when the robot moves fast, GROP automatically "
              "weighted feasibility more\"):", "",
              markdown_table(["velocity", "GROP mean predicted unload Fea^t",
                               "GROP far-side fraction", "GROP beats both"], rows)]
    return lines


def fig4_section(d: dict) -> list[str]:
    """Section lines."""
    rows = []
    for m, r in d["methods"].items():
        rows.append([METHODS[m].label, " ".join(f"{t}:{s[0].upper()}" for t, s in
                                                   sorted(r["sides"].items())),
                     f"{sum(r['seats'].values())}/{len(r['seats'])}",
                     f"{r['nav_distance_m']:.1f} m", f"{r['time_s']:.1f} s"])
    return [f"Task {d['task']} of {d['candidates']} candidates, picked by the rule (clause: "
            f"*{d['rule']}*); paper: GROP 3/3, the baselines at most 2/3.", "",
            markdown_table(["method", "sides", "completion", "nav distance", "time"], rows),
            "", "FCN Fea^t per side: " + ", ".join(f"{k} {v:.3f}" for k, v in
                                                 d["side_feasibility"].items()) + "."]


def loading_section(d: dict) -> list[str]:
    """Section lines."""
    from grop_drake.studies.loading import SIDES

    rows = []
    for t, r in d["trials"].items():
        for e, est in r["estimators"].items():
            cells = []
            for s in SIDES:
                v = est["sides"][s]
                cells.append(f"{v['feasibility']:.3f} / {v.get('distance_m', 0):.1f} m / "
                             f"{v['cost']:.1f} / {v['utility']:.1f}")
            ex = est.get("executed") or {}
            rows.append([t, e + (" (decides)" if e == d["decide"] else ""), *cells,
                         est["decision"], fmt(ex.get("success_rate"), 2)])
        rows.append([t, "paper", *(f"{PAPER_FIG5[t][s][0]:.3f} / {PAPER_FIG5[t][s][1]:.1f} m / "
                                   f"{PAPER_FIG5[t][s][1] / 0.6:.1f} / {PAPER_FIG5_UTILITY[t][s]}"
                                   for s in SIDES), PAPER_FIG5_DECISION[t], "1 (1 trial)"])
    paper = d["paper"]
    return ["Per side: Fea^t / drive / C (s) / U:", "",
            markdown_table(["trial", "Psi", *SIDES, "decision", "executed success"], rows), "",
            "The paper's arithmetic through `score_plan`: " + "; ".join(
                f"{t}: " + ", ".join(f"{s} U = {v['sides'][s]['utility']:.2f}" for s in SIDES)
                + f" -> {v['decision']} (paper {v['paper_decision']})"
                for t, v in paper.items()) + "."]


def tradeoff_section(d: dict) -> list[str]:
    """Section lines."""
    lines = []
    for v in d["velocities"]:
        e = d["by_velocity"][f"{v:g}"]
        cells = " ".join(f"R={R:g}: {e['grop'][f'{R:g}']['completion_rate']:.2f}/"
                         f"{e['grop'][f'{R:g}']['mean_time_s']:.0f}s" for R in d["R"])
        base = ", ".join(f"{METHODS[m].label} {s['completion_rate']:.2f}/"
                         f"{s['mean_time_s']:.0f}s" for m, s in e["baselines"].items())
        dom = ", ".join(e["grop_R_dominating"]) or "none"
        lines.append(f"- v = {v:g} m/s: GROP {cells}; {base}; R beating both in completion "
                     f"at time <= DVH: {dom}.")
    return lines


def main(argv: list[str] | None = None) -> int:
    """Writes the report; returns the exit status."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    # Experiment name -> its runs, in the order given (e.g. Table I in one and in K
    # environments); the discussion reads the first of each. Read (and refused) before
    # anything is claimed.
    by_experiment: dict[str, list[dict]] = {}
    for r in args.runs:
        try:
            data = _load(Path(r))
        except (ValueError, KeyError) as e:
            raise StudyError(f"{r}: unreadable results.json ({e})") from e
        by_experiment.setdefault(data["experiment"], []).append(data)
    out = claim_output(args.out, args, folder=False)
    figures = out.parent / "figures"
    if figures.is_symlink() or (figures.exists() and not figures.is_dir()):
        raise StudyError(f"{figures} (where the report's figures go) is a symlink or a file; "
                         f"move it or choose another --out")
    runs = {k: v[0] for k, v in by_experiment.items()}
    figures.mkdir(parents=True, exist_ok=True)
    lines = ["# GROP reproduction: results", "",
             "Generated by `python -m experiments.report --runs " +
             " ".join(str(r) for r in args.runs) + f" --out {args.out}` from the "
             "experiments' `results.json`; do not edit by hand. Paper: Zhang et al., "
             "\"Visually Grounded Task and Motion Planning for Mobile Manipulation\", Sec. V.",
             ""]
    sections = {"fig3": fig3_section, "table1": table1_section, "fig4": fig4_section,
                "loading_demo": loading_section, "tradeoff": tradeoff_section,
                SENSITIVITY: sensitivity_section, CALIBRATION: calibration_section,
                SCALE: scale_section}
    claims = claims_section(runs, by_experiment.get("table1", []), by_experiment.get("fig3", []))
    if claims:
        lines += ["## The paper's claims, answered", "", *claims, ""]
    for key, i, d in ((k, i, d) for k in ORDER for i, d in enumerate(by_experiment.get(k, []))):
        envs = d.get("settings", {}).get("num_envs", 1) if key == "table1" else 1
        title = TITLES[key] + (f" ({envs} environments)" if envs > 1 else "")
        if key == "fig3" and family(d) != DEFAULT_SCENARIO_NAME:
            title += f", world family `{family(d)}`"
        lines += [f"## {title}", "", *_commands(d), ""]
        prefix = f"{Path(d['_dir']).name}_" if i else ""
        lines += [*sections[key](d), "", *_figures(d, figures, "figures", prefix), ""]
        disjoint = d.get("disjointness")
        if disjoint:
            lines += [f"Evaluation vs. training environments: disjoint = "
                      f"{disjoint['disjoint']} ({disjoint['method']}).", ""]
    lines += ["## Where we differ from the paper, and why", "", *discussion(runs), ""]
    write_text(out, "\n".join(lines))
    print(f"wrote {out} and {len(list(figures.glob('*.png')))} figures under {figures}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
