"""The paper's claims, each answered yes/no from the results with its paired 95 % interval.

Used by :mod:`experiments.report`. Every answer is computed from the runs' ``results.json``
(paired differences over the same tasks and landing noise, ``grop_drake.evaluation.stats``);
nothing here knows what the numbers are.

A claim about "more than every baseline" is answered against the *best* baseline of the group
(highest mean completion there): a difference whose whole interval is above 0 is a **yes**,
one whose interval contains 0 is **unresolved** (no), one below 0 is **reversed** (no).
Choosing the best baseline after seeing the means favours the baseline side, so the yes
answers are conservative.
"""

from __future__ import annotations

from collections.abc import Sequence

from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.paper import PAPER_TABLE1
from grop_drake.evaluation.report.markdown import markdown_table
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME

#: The GROP variants the report answers for (the paper's sampler first).
VARIANTS = ("grop", "grop_sharp")
#: How close PETLON and DVH must land to the paper's Table I to call the world calibrated.
CALIBRATION_TOLERANCE = 0.08


def _ci(d: dict | None, nd: int = 3, unit: str = "") -> str:
    if not d or d.get("mean") is None:
        return "-"
    lo, hi = d["ci95"]
    return f"{d['mean']:+.{nd}f}{unit} [{lo:+.{nd}f}, {hi:+.{nd}f}]"


def verdict(d: dict | None, better: str = "above") -> str:
    """``yes`` when the 95 % interval lies entirely on the ``better`` side of 0."""
    if not d or d.get("mean") is None:
        return "n/a"
    lo, hi = d["ci95"]
    good, bad = (lo > 0, hi < 0) if better == "above" else (hi < 0, lo > 0)
    return "yes" if good else "**no** (reversed)" if bad else "**no** (unresolved)"


def _all_yes(answers: list[str]) -> str:
    if not answers or "n/a" in answers:
        return "n/a"
    return "yes" if all(a == "yes" for a in answers) else "**no**"


def fig3_claims(d: dict) -> list[list[str]]:
    """Rows (claim, variant, answer, evidence) of Fig. 3's claims."""
    rows = []
    pv = d.get("paired_vs_baselines", {})
    for v in (x for x in VARIANTS if x in pv):
        best = pv[v]["best_baseline"]
        per = [verdict(best[g]["completion_rate"]) for g in GROUPS]
        ev = "; ".join(f"{g} vs {METHODS[best[g]['baseline']].label} "
                       f"{_ci(best[g]['completion_rate'])}" for g in GROUPS)
        rows.append(["Fig. 3: highest completion in every difficulty group", METHODS[v].label,
                     _all_yes(per), ev])
        rows.append(["Fig. 3: higher completion than the best baseline overall",
                     METHODS[v].label, verdict(best["all"]["completion_rate"]),
                     f"vs {METHODS[best['all']['baseline']].label} "
                     f"{_ci(best['all']['completion_rate'])}"])
        if "dvh" in pv[v]:
            t = pv[v]["dvh"]["all"]["time_s"]
            ok = t.get("mean") is not None and t["mean"] <= 0
            rows.append(["Fig. 3: execution time no longer than DVH's", METHODS[v].label,
                         ("yes" if t["ci95"][1] < 0 else "yes (mean; CI includes 0)")
                         if ok else verdict(t, "below"), f"time vs DVH {_ci(t, 1, ' s')}"])
        if "petlon" in pv[v]:
            t = pv[v]["petlon"]["all"]["time_s"]
            p = d["by_method"]["petlon"]["all"]["mean_time_s"]
            ratio = d["by_method"][v]["all"]["mean_time_s"] / p if p else float("nan")
            rows.append(["Fig. 3: execution time comparable to PETLON's (within 10 %)",
                         METHODS[v].label, "yes" if ratio <= 1.1 else "**no**",
                         f"{ratio:.2f}x PETLON; time vs PETLON {_ci(t, 1, ' s')}"])
    return rows


def family(d: dict) -> str:
    """The named scenario a Fig. 3 run was made in (runs that name none: the default)."""
    return d.get("settings", {}).get("scenario_name") or DEFAULT_SCENARIO_NAME


def no_learning_claims(d: dict) -> list[list[str]]:
    """Rows of the claim "the learning pays": the learned GROP variants beat the best
    no-learning method (``paired_vs_no_learning``: GROP on the IRM, PETLON with standoff
    goals, ...), overall and in each difficulty group, with paired CIs; the best rival is
    picked per group after seeing its mean (favours the rival)."""
    rows = []
    for v, entry in d.get("paired_vs_no_learning", {}).items():
        best = entry["best_no_learning"]
        rivals = [r for r in entry if r != "best_no_learning"]
        ev = [f"vs best ({METHODS[best['all']['method']].label}) "
              f"{_ci(best['all']['completion_rate'])}"]
        ev += [f"vs {METHODS[r].label} {_ci(entry[r]['all']['completion_rate'])}"
               for r in rivals]
        rows.append([f"Learning pays ({family(d)}): learned GROP beats the best no-learning method "
                     f"overall", METHODS[v].label, verdict(best["all"]["completion_rate"]),
                     "; ".join(ev)])
        per = [verdict(best[g]["completion_rate"]) for g in GROUPS]
        rows.append([f"Learning pays ({family(d)}): ... in every difficulty group",
                     METHODS[v].label,
                     _all_yes(per), "; ".join(
                         f"{g} vs {METHODS[best[g]['method']].label} "
                         f"{_ci(best[g]['completion_rate'])}" for g in GROUPS)])
    return rows


def table1_claims(d: dict) -> list[list[str]]:
    """Rows of Table I's claims (GROP highest at every velocity; the baselines' level)."""
    rows = []
    bm, pv = d["by_method"], d.get("paired_vs_baselines", {})
    baselines = [m for m in d["methods"] if METHODS[m].baseline]
    where = (f"{len(d.get('envs', []))} environments" if len(d.get("envs", [])) > 1
             else "one environment")
    for v in (x for x in VARIANTS if x in pv):
        answers, ev = [], []
        for vel in d["velocities"]:
            key = f"{vel:g}"
            top = max(baselines, key=lambda b, k=key: bm[b][k]["completion_rate"])
            diff = pv[v][key][top]["completion_rate"]
            answers.append(verdict(diff))
            ev.append(f"{key} m/s vs {METHODS[top].label} {_ci(diff)}")
        rows.append([f"Table I ({where}): highest completion at every velocity",
                     METHODS[v].label, _all_yes(answers), "; ".join(ev)])
    for b in ("petlon", "dvh"):
        if b not in bm:
            continue
        ours = [bm[b][f"{vel:g}"]["completion_rate"] for vel in d["velocities"]]
        paper = [PAPER_TABLE1[b][round(vel, 3)][0] for vel in d["velocities"]
                 if round(vel, 3) in PAPER_TABLE1[b]]
        if not paper:
            continue
        mean, target = sum(ours) / len(ours), sum(paper) / len(paper)
        rows.append([f"Table I ({where}): {METHODS[b].label} within "
                     f"+-{CALIBRATION_TOLERANCE} of the paper's completion", "(world)",
                     "yes" if abs(mean - target) <= CALIBRATION_TOLERANCE else "**no**",
                     f"{mean:.3f} vs paper {target:.2f} (mean over velocities)"])
    if "grop" in bm:
        far = [bm["grop"][f"{vel:g}"].get("far_side_fraction") for vel in d["velocities"]]
        if all(x is not None for x in far):
            rising = far[-1] > far[0]
            rows.append(["Table I: GROP weights feasibility more when fast (far-side "
                         "unloads rise with velocity)", METHODS["grop"].label,
                         "yes" if rising else "**no**",
                         "far-side fraction " + ", ".join(f"{x:.2f}" for x in far)])
    return rows


def claims_section(runs: dict[str, dict], table1_runs: Sequence[dict] = (),
                   fig3_runs: Sequence[dict] = ()) -> list[str]:
    """The claims table (empty when neither Fig. 3 nor Table I ran); Table I's claims are
    answered on every Table I run given (``table1_runs``, default ``runs["table1"]``), Fig. 3's
    and "the learning pays" on every Fig. 3 run (``fig3_runs``, default ``runs["fig3"]``; one per
    world family, each claim named by its family unless it is the default world)."""
    rows = []
    for f3 in fig3_runs or ([runs["fig3"]] if "fig3" in runs else []):
        name = family(f3)
        for row in fig3_claims(f3):
            if name != DEFAULT_SCENARIO_NAME:
                row[0] = row[0].replace("Fig. 3:", f"Fig. 3 ({name}):", 1)
            rows.append(row)
        rows += no_learning_claims(f3)
    for t1 in table1_runs or ([runs["table1"]] if "table1" in runs else []):
        rows += table1_claims(t1)
    if "fig4" in runs:
        f4 = runs["fig4"]["methods"]
        seats = {m: sum(r["seats"].values()) for m, r in f4.items()}
        n = {m: len(r["seats"]) for m, r in f4.items()}
        g = [m for m in seats if METHODS[m].grop_variant]
        ok = all(seats[m] == n[m] for m in g) and all(
            seats[m] < n[m] for m in seats if METHODS[m].baseline)
        rows.append(["Fig. 4: GROP 3/3 where the baselines set at most 2/3 (one task, by "
                     "rule)", "/".join(METHODS[m].label for m in g), "yes" if ok else "**no**",
                     ", ".join(f"{METHODS[m].label} {seats[m]}/{n[m]}" for m in seats)])
    if "loading_demo" in runs:
        ld = runs["loading_demo"]
        dec = ld["decisions"]
        ok = dec.get("T1") == "east" and dec.get("T2") == "south"
        rows.append(["Fig. 5: loads T1 from the east, T2 from the south", "GROP",
                     "yes" if ok else "**no**", f"T1 {dec.get('T1')}, T2 {dec.get('T2')} "
                                                f"({ld['decide']} heatmaps)"])
    if not rows:
        return []
    return ["Each claim of the paper's Sec. V, answered on our runs. Intervals are paired 95 % "
            "t intervals over the same tasks and landing noise (method minus baseline); "
            "\"more than every baseline\" is tested against the best baseline of the group "
            "(conservative).", "",
            markdown_table(["claim", "method", "answer", "evidence (mean [95% CI])"], rows)]
