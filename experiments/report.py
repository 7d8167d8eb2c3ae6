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
from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.paper import PAPER_FIG5, PAPER_FIG5_DECISION, PAPER_FIG5_UTILITY
from grop_drake.evaluation.store import StudyError, read_run_info, write_text
from grop_drake.fileio import write_atomic
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME

from .markdown import ci, fmt, markdown_table
from .report_claims import claims_section, family
from .report_studies import (
    CALIBRATION,
    SCALE,
    SENSITIVITY,
    calibration_section,
    scale_section,
    sensitivity_section,
)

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
    data = json.loads(path.read_text())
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


def _check(ok: bool) -> str:
    return "yes" if ok else "**no**"


def fig3_section(d: dict) -> list[str]:
    """Section lines."""
    bm, groups = d["by_method"], d["groups"]
    methods = d["methods"]
    lines = []
    header = ["method", *(f"{g} ({groups[g]['tasks']})" for g in GROUPS), "all",
              "GT Fea^m at goals", "GT Fea^t of sides"]
    rows = []
    for m in methods:
        rows.append([METHODS[m].label] + [
            f"{bm[m][g]['completion_rate']:.3f} / {bm[m][g]['mean_time_s']:.1f} s"
            for g in (*GROUPS, "all")] + [fmt(bm[m]["all"].get("gt_goal_fea"), 3),
                                            fmt(bm[m]["all"].get("gt_side_fea"), 3)])
    lines += ["Completion rate / mean execution time per difficulty group (ours; the paper "
              "gives Fig. 3 as a plot only, no numbers):", "",
              markdown_table(header, rows), "",
              "Groups by ground-truth feasible area (m^2): " + ", ".join(
                  f"{g} {groups[g]['area_m2_min']:.3f}-{groups[g]['area_m2_max']:.3f}"
                  for g in GROUPS) + "."]
    paper_methods = [m for m in ("satisficing", "petlon", "dvh", "fcn_planning")
                     if m in methods]
    if "grop" in methods and paper_methods:
        rows = []
        for g in (*GROUPS, "all"):
            cr = {m: bm[m][g]["completion_rate"] for m in ("grop", *paper_methods)}
            t = {m: bm[m][g]["mean_time_s"] for m in ("grop", *paper_methods)}
            best = max(cr[m] for m in paper_methods)
            top = max(cr, key=lambda m: (cr[m], m == "grop"))
            row = [g, _check(cr["grop"] > best) + f" (best: {METHODS[top].label})"]
            row.append(_check(t["grop"] <= t["dvh"]) if "dvh" in t else "-")
            row.append(_check(t["grop"] <= 1.1 * t["petlon"]) + f" ({t['grop'] / t['petlon']:.2f}x)"
                       if "petlon" in t else "-")
            rows.append(row)
        lines += ["", "The paper's claims, checked on our numbers (GROP vs. the paper's four "
                  "baselines):", "",
                  markdown_table(["group", "GROP highest completion", "GROP time <= DVH",
                                   "GROP time within 10% of PETLON"], rows)]
        paired = d.get("paired_vs_grop", {})
        if paired:
            rows = []
            for m, v in paired.items():
                c = v["all"]["completion_rate"]
                rows.append([METHODS[m].label, f"{c['mean']:+.3f}",
                             f"[{c['ci95'][0]:+.3f}, {c['ci95'][1]:+.3f}]",
                             f"{v['all']['time_s']['mean']:+.1f} s"])
            lines += ["", "Paired differences over the same tasks and landing noise, GROP "
                      "minus method (all tasks):", "",
                      markdown_table(["method", "d completion", "95% CI", "d time"], rows)]
    lines += no_learning_lines(d)
    diag = d.get("diagnostics", {})
    if "fcn_fea_t_vs_gt" in diag:
        f = diag["fcn_fea_t_vs_gt"]
        lines += ["", f"Psi on the evaluation tasks: FCN Fea^t vs. ground truth over "
                  f"{f['pairs']} (target, side) pairs: MAE {f['mae']:.3f}, bias "
                  f"{f['bias']:+.3f}, correlation {fmt(f['corr'], 3)}; the FCN picks the "
                  f"ground truth's better side for {fmt(f['side_choice_agreement'], 3)} of "
                  f"the targets with a clear preference. Mean ground-truth Fea^t of each "
                  f"target's better side: {diag['gt_best_side_fea_mean']:.3f}; tasks with zero "
                  f"feasible area: {diag['area_m2']['zero_area_tasks']} of {d['tasks']['count']}."]
    return lines


def no_learning_lines(d: dict) -> list[str]:
    """Issue 20: the learned GROP variants minus every no-learning rival (and the best rival
    of each group), completion rate, paired over the same tasks and landing noise."""
    paired = d.get("paired_vs_no_learning", {})
    if not paired:
        return []
    rows = []
    for v, entry in paired.items():
        for r, per in entry.items():
            label = "best no-learning" if r == "best_no_learning" else METHODS[r].label
            rows.append([METHODS[v].label, label] + [
                ci(per[g]["completion_rate"]) + (f" ({METHODS[per[g]['method']].label})"
                                                 if r == "best_no_learning" else "")
                for g in (*GROUPS, "all")] + [f"{per['all']['time_s']['mean']:+.1f} s"])
    return ["", "Does the learning pay? Learned GROP minus each no-learning method, completion "
            "rate (mean [95% CI]) over the same tasks and landing noise:", "",
            markdown_table(["learned", "vs", *(f"{g} dCR" for g in (*GROUPS, "all")),
                            "all d time"], rows)]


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
                     _check(d["grop_highest_completion"][key])])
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


def _max_r(ts: dict) -> str:
    """GROP at the largest R vs. DVH at the fastest velocity of the sweep."""
    v = f"{ts['velocities'][-1]:g}"
    entry = ts["by_velocity"][v]
    g = entry["grop"][f"{max(ts['R']):g}"]["completion_rate"]
    d = entry["baselines"]["dvh"]["completion_rate"]
    return f" At v = {v} m/s the largest R gives {g:.3f} vs. DVH's {d:.3f}."


def _reach(d: dict) -> str:
    w = d.get("world")
    return f"{w['reach_radius']:g} m" if w else "the reach radius"


def _world_text(d: dict) -> str:
    """One sentence on the world the run used (from its ``results.json``)."""
    w = d.get("world")
    if not w:
        return ""
    where = ("place settings {:g}-{:g} m in from a long edge".format(*w["edge_offset_range"])
             if w["placement"] == "seats" else "uniform on the 4.8 x 0.9 m table top")
    return (f"World: targets at {where}, {w['chairs'][0]}-{w['chairs'][1]} chairs, landing "
            f"noise sigma_xy = {w['sigma_xy']:g} m, the baselines' reach {w['reach_radius']:g} m "
            f"(calibrated on PETLON and DVH, BUILD-notes.md). The arm reaches a target only "
            f"from a band of base positions about 0.6-1.0 m away, and chairs fill that band.")


def _resolved(ci) -> str:
    if ci is None:
        return "unresolved"
    lo, hi = ci
    return "resolved" if lo > 0 or hi < 0 else "not resolved (95% CI includes 0)"


def discussion(runs: dict[str, dict]) -> list[str]:
    """The discussion of differences from the paper, computed from the results."""
    out = []
    f3 = runs.get("fig3")
    if f3:
        bm = f3["by_method"]
        diag = f3.get("diagnostics", {})
        paper = [m for m in ("grop", "satisficing", "petlon", "dvh", "fcn_planning") if m in bm]
        if "grop" in bm:
            a = bm["grop"]["all"]["completion_rate"]
            level = ("far below" if a < 0.5 else "below" if a < 0.6 else "comparable to")
            order = sorted(paper, key=lambda m: -bm[m]["all"]["completion_rate"])
            out.append(
                "- **Ranking.** Over all Fig. 3 tasks the completion order is " + " > ".join(
                    f"{METHODS[m].label} {bm[m]['all']['completion_rate']:.3f}"
                    for m in order) + ". Paired GROP differences: " + "; ".join(
                    f"vs. {METHODS[m].label} "
                    f"{f3['paired_vs_grop'][m]['all']['completion_rate']['mean']:+.3f} "
                    f"({_resolved(f3['paired_vs_grop'][m]['all']['completion_rate']['ci95'])})"
                    for m in order if m != "grop" and m in f3.get("paired_vs_grop", {})) +
                ". The paper reports GROP first in every group; where our order differs, the "
                "items below say why.")
            out.append(f"- **Absolute level.** Our completion rates (GROP {a:.3f} over all "
                       f"tasks) are {level} the paper's 0.6-0.9. " + _world_text(f3) +
                       f" Picking each target's better side and sampling the goal from the "
                       f"*true* heatmap as Eq. 4 does would complete "
                       f"{diag.get('gt_best_side_fea_mean', float('nan')):.3f} of the seats on "
                       f"average; {diag.get('area_m2', {}).get('zero_area_tasks', 0)} of "
                       f"{f3['tasks']['count']} tasks have no feasible cell at all.")
        if "fcn_planning" in bm and "grop" in bm:
            g, fp = bm["grop"]["all"], bm["fcn_planning"]["all"]
            o = bm.get("grop_oracle", {}).get("all")
            d = f3.get("paired_vs_grop", {}).get("fcn_planning", {}).get("all", {})
            text = (f"- **Goal sampling Smp(l', h).** GROP and FCN-Planning differ only in the "
                    f"navigation goal: GROP samples it from the FCN heatmap over the side's "
                    f"obstacle-free label cells (exact base footprint; probability "
                    f"proportional to h, Algorithm 1 line 11), FCN-Planning (like every "
                    f"baseline) draws a uniformly random one of the obstacle-free cells within "
                    f"{_reach(f3)} of the target (the baselines' reach radius). Completion: GROP "
                    f"{g['completion_rate']:.3f}, FCN-Planning "
                    f"{fp['completion_rate']:.3f} (paired difference "
                    f"{fmt(d.get('completion_rate', {}).get('mean'), 3)}, "
                    f"{_resolved(d.get('completion_rate', {}).get('ci95'))}); ground-truth "
                    f"success probability at the commanded goals: GROP "
                    f"{fmt(g.get('gt_goal_fea'), 3)}, FCN-Planning "
                    f"{fmt(fp.get('gt_goal_fea'), 3)}.")
            q = diag.get("goal_quality")
            if q:
                text += (f" Per side (the {q['sides']} sides with any feasible cell), one goal "
                         f"drawn by Smp from the FCN heatmap succeeds with probability "
                         f"{fmt(q['fcn_smp_gt'], 3)}, one drawn uniformly from the cells "
                         f"within {_reach(f3)} with {fmt(q['close_uniform_gt'], 3)}, and one drawn "
                         f"by the baselines' rule (those cells with a collision-free footprint) "
                         f"with {fmt(q['close_free_uniform_gt'], 3)}; the FCN leaves "
                         f"{fmt(q['fcn_infeasible_mass'], 3)} of its probability mass on cells "
                         f"where no ground-truth trial succeeded (small but non-zero values over "
                         f"many cells add up under proportional sampling).")
            if o:
                trials = f3["settings"]["trials"]
                text += (f" With the Monte-Carlo heatmaps as Psi (oracle, {trials}"
                         f" trials per cell) GROP completes {o['completion_rate']:.3f} (its "
                         f"ground-truth value at the goals, {fmt(o.get('gt_goal_fea'), 3)}, is "
                         f"measured on the same estimate it planned with and therefore "
                         f"optimistic).")
            if g.get("gt_side_fea") is not None and fp.get("gt_side_fea") is not None:
                text += (f" Both pick sides of the same ground-truth quality (mean GT Fea^t "
                         f"of the chosen sides {g['gt_side_fea']:.3f} vs. "
                         f"{fp['gt_side_fea']:.3f}), so the difference is the goal within a "
                         f"side.")
            if fp["completion_rate"] >= g["completion_rate"]:
                text += (" So in our reproduction the heatmap-weighted goal does not beat the "
                         "baselines' geometric goal rule; GROP's advantage has to come from its "
                         "side choice, which it shares with FCN-Planning.")
            out.append(text)
        fd = diag.get("fcn_fea_t_vs_gt")
        if fd:
            under = fd["bias"] < 0
            out.append(f"- **FCN accuracy.** On the evaluation tasks the FCN's Fea^t has MAE "
                       f"{fd['mae']:.3f} and bias {fd['bias']:+.3f} against the Monte-Carlo "
                       f"ground truth and ranks the sides right for "
                       f"{fmt(fd['side_choice_agreement'], 3)} of the targets with a clear "
                       f"preference. Side choice is therefore mostly right, but a biased F "
                       f"shifts U = R F - C: an {'under' if under else 'over'}estimate makes "
                       f"feasibility worth {'less' if under else 'more'} than R = 40 intends, "
                       f"pushing GROP towards {'PETLON' if under else 'DVH'}.")
        if all(m in bm for m in ("petlon", "dvh", "grop")):
            times = sorted(paper, key=lambda m: bm[m]["all"]["mean_time_s"])
            g, p, dv = (bm[m]["all"] for m in ("grop", "petlon", "dvh"))
            out.append("- **Efficiency.** Mean execution time: " + ", ".join(
                f"{METHODS[m].label} {bm[m]['all']['mean_time_s']:.1f} s" for m in times) +
                f". GROP is {g['mean_time_s'] / p['mean_time_s']:.2f}x PETLON's time and "
                f"{g['mean_time_s'] / dv['mean_time_s']:.2f}x DVH's (paper: comparable to "
                f"PETLON, clearly below DVH). The extra time over PETLON is the detours to the "
                f"far side that F justifies (far-side fractions GROP "
                f"{fmt(g.get('north_fraction'), 2)}, PETLON "
                f"{fmt(p.get('north_fraction'), 2)} north-side unloads).")
        if "grop_replan" in bm and "grop" in bm:
            r, g = bm["grop_replan"]["all"], bm["grop"]["all"]
            out.append(f"- **Closed loop (ours).** Re-planning after every attempt with one "
                       f"retry per failed object changes GROP's completion from "
                       f"{g['completion_rate']:.3f} to {r['completion_rate']:.3f} for "
                       f"{r['mean_time_s'] - g['mean_time_s']:+.1f} s on average: many failures "
                       f"are landing-noise failures that a second, freshly sampled attempt "
                       f"from the robot's actual pose fixes.")
    t1 = runs.get("table1")
    if t1:
        wins = t1["grop_highest_completion"]
        far = [t1["by_method"]["grop"][f"{v:g}"].get("far_side_fraction")
               for v in t1["velocities"]]
        pfar = [t1["by_method"]["petlon"][f"{v:g}"].get("far_side_fraction")
                for v in t1["velocities"]]
        ratios = [t1["by_method"][m][f"{v:g}"]["mean_time_s"] /
                  t1["paper"][m][f"{v:g}"]["mean_time_s"]
                  for m in t1["methods"] for v in t1["velocities"]
                  if t1["paper"][m].get(f"{v:g}")]
        ratio = sum(ratios) / len(ratios) if ratios else float("nan")
        rising = all(x is not None and y is not None and x <= y
                     for x, y in zip(far, far[1:], strict=False)) and far[-1] > far[0]
        out.append(f"- **Velocity (Table I).** GROP has the highest completion at "
                   f"{sum(wins.values())} of {len(wins)} velocities in the Table I environment "
                   f"(paper: all three). GROP's far-side fraction "
                   f"{'rises' if rising else 'does not rise monotonically'} with velocity "
                   f"({', '.join(fmt(x, 2) for x in far)}; PETLON "
                   f"{', '.join(fmt(x, 2) for x in pfar)}): C scales as 1/v, so the same R "
                   f"buys more feasibility at high speed -- the paper's adaptivity "
                   f"mechanism. Our execution times are {ratio:.2f}x the paper's on average "
                   f"(one 4.8 m table with the loading table next to it; the paper's "
                   f"distances are unknown), and scale with 1/v like the paper's.")
    ts = runs.get("tradeoff")
    if ts:
        dom = {v: ts["by_velocity"][f"{v:g}"]["grop_R_dominating"] for v in ts["velocities"]}
        out.append("- **Trade-off sweep (ours).** Settings of R where GROP beats PETLON and DVH "
                   "in completion at no more than DVH's time: " + "; ".join(
                       f"v = {v:g}: {', '.join('R=' + r for r in d) or 'none'}"
                       for v, d in dom.items()) + ". Larger R moves GROP along a "
                   "completion-vs-time curve towards DVH; R = 40 is one point of it." +
                   _max_r(ts) +
                   " Where GROP stays below DVH even when F dominates U, the gap is the goal "
                   "sampler, not the trade-off.")
    ld = runs.get("loading_demo")
    if ld:
        dec = ld["decisions"]
        fcn = {t: r["estimators"].get("fcn", {}).get("decision") for t, r in
               ld["trials"].items()}
        out.append(f"- **Loading demo.** With the {ld['decide']} heatmaps GROP decides T1 "
                   f"{dec.get('T1')} and T2 {dec.get('T2')} (paper: east, south); the FCN, "
                   f"never trained on this scene (a small table, walls, a box: out of "
                   f"distribution), decides T1 {fcn.get('T1')} and T2 {fcn.get('T2')}. The "
                   f"published arithmetic is reproduced by `score_plan` (`--paper_values`).")
    w = next((r["world"] for r in runs.values() if "world" in r), None)
    noise = (f"sigma_xy = {w['sigma_xy']:g} m, sigma_theta = {w['sigma_theta']:g} rad"
             if w else "see BUILD-notes.md")
    out.append(f"- **Simulator, noise and sampling.** Landing noise is Gaussian ({noise}, "
               "BUILD-notes.md), navigation a grid planner without dynamics (the paper: Gazebo "
               "and move_base), so our failures are landing collisions and unreachable "
               "placements only. All comparisons are paired (same tasks, same landing noise "
               "per pair index), and the intervals above say which differences the number of "
               "tasks resolves.")
    return out


def main(argv: list[str] | None = None) -> int:
    """Writes the report; returns the exit status."""
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    out = claim_output(args.out, args, folder=False)
    figures = out.parent / "figures"
    if figures.is_symlink() or (figures.exists() and not figures.is_dir()):
        raise StudyError(f"{figures} (where the report's figures go) is a symlink or a file; "
                         f"move it or choose another --out")
    # Experiment name -> its runs, in the order given (e.g. Table I in one and in K
    # environments); the discussion reads the first of each.
    by_experiment: dict[str, list[dict]] = {}
    for r in args.runs:
        try:
            data = _load(Path(r))
        except (json.JSONDecodeError, KeyError) as e:
            raise StudyError(f"{r}: unreadable results.json ({e})") from e
        by_experiment.setdefault(data["experiment"], []).append(data)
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
