"""Fig. 3's section of the results report: the completion table, the paper's claims checked on
our numbers (GROP vs. the paper's four baselines), the paired differences, the learned GROP
variants against the no-learning methods and the FCN's diagnostics, from the run's
``results.json``."""

from __future__ import annotations

from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.report.markdown import ci, fmt, markdown_table, yes_no

__all__ = ["fig3_section", "no_learning_lines"]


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
            row = [g, yes_no(cr["grop"] > best) + f" (best: {METHODS[top].label})"]
            row.append(yes_no(t["grop"] <= t["dvh"]) if "dvh" in t else "-")
            row.append(yes_no(t["grop"] <= 1.1 * t["petlon"]) + f" ({t['grop'] / t['petlon']:.2f}x)"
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
    """Does the learning pay: the learned GROP variants minus every no-learning rival (and the
    best rival of each group), completion rate, paired over the same tasks and landing noise."""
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
