"""The results report's discussion: where and why our results differ from the paper's, computed
from the runs' ``results.json`` (ranking, absolute level, goal sampling, the FCN's accuracy,
efficiency, closed loop, velocity, the trade-off sweep, the loading demo, the simulator)."""

from __future__ import annotations

from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.report.markdown import fmt

__all__ = ["discussion"]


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
