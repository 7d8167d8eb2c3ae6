"""The report's sections for the studies beyond the paper: the sensitivity study and the world
calibration (``python -m experiments.sensitivity``, ``python -m experiments.calibrate_world``).

Each takes that run's ``results.json`` and returns markdown lines; the text is computed from the
results (the verdicts are :func:`grop_drake.studies.sensitivity.results.verdict`'s).
"""

from __future__ import annotations

from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.report.markdown import ci, fmt, markdown_table

__all__ = ["calibration_section", "decision_text", "scale_section", "sensitivity_section"]

#: The experiment names (``results.json["experiment"]``) these sections render.
SENSITIVITY = "sensitivity"
CALIBRATION = "calibrate_world"
SCALE = "scale_study"


def _label(method: str) -> str:
    return METHODS[method].label if method in METHODS else method


def sensitivity_section(d: dict) -> list[str]:
    """Per axis: each GROP variant minus the best baseline of each setting, and the verdict."""
    st = d.get("settings", {})
    variants = d["variants"]
    lines = [f"{st.get('num_tasks', '?')} tasks per setting in {st.get('num_envs', '?')} "
             f"evaluation environments (seed {st.get('seed', '?')}, R = {st.get('R', '?')}); "
             "one scenario parameter varied at a time, the others at the calibrated world. "
             "Within a setting the methods are paired (same tasks, same landing noise); the best "
             "baseline is picked after the fact, which biases 'variant minus best' downwards.",
             ""]
    for name in d["axis_order"]:
        entry = d["axes"][name]
        header = ["setting", "Psi", "best baseline (CR)",
                  *(f"{_label(v)} CR" for v in variants),
                  *(f"{_label(v)} - best [95% CI]" for v in variants)]
        rows = []
        for s in entry["settings"]:
            bm, top = s["by_method"], s["best_baseline"]
            ck = s.get("checkpoint")
            psi = "-" if not ck else (("own " if ck["own"] else "") + ck["sha256"][:8])
            rows.append([s["label"] + (" *" if s["base"] else ""), psi,
                         f"{_label(top)} ({fmt(bm[top]['completion_rate'], 3)})",
                         *(fmt(bm[v]["completion_rate"], 3) for v in variants),
                         *(f"{ci(s['paired'][v]['best_baseline']['completion_rate'])} "
                           f"{s['paired'][v]['verdict']}" for v in variants)])
        lines += [f"**{name}** ({entry['title']}, `{entry['parameter']}`; * = calibrated "
                  "world)", "", markdown_table(header, rows), ""]
        lines += [entry["summary"][v] for v in variants if v in entry.get("summary", {})]
        lines.append("")
    return lines


def calibration_section(d: dict) -> list[str]:
    """The candidate worlds, their PETLON/DVH completion and score, and the chosen one."""
    targets = d.get("paper_targets", {})
    st = d.get("settings", {})
    lines = [f"Baselines' completion measured on {st.get('num_envs', '?')} x "
             f"{st.get('tasks_per_env', '?')} calibration tasks (seed {st.get('seed', '?')}, "
             "disjoint from the evaluation seeds) against the paper's "
             + ", ".join(f"{k} {v}" for k, v in targets.items())
             + "; score = distance to the paper's baseline numbers, branch and bound over the "
             "candidate worlds (GROP is never run here: the world is not tuned to make it win).",
             ""]
    rows = []
    by_id = {c["id"]: c for c in d["candidates"]}
    for cid in d["ranked"]:
        c = by_id[cid]
        s = c["summary"]
        dvh = s.get("dvh") or {}
        rows.append([("**" + cid + "**") if cid == d.get("best") else cid, c["label"],
                     f"{c['radius']:.2f}", fmt(s["petlon"]["mean"], 3),
                     fmt(dvh.get("mean"), 3), fmt(s.get("score"), 3), c["status"]])
    lines += [markdown_table(["candidate", "world", "reach (m)", "PETLON", "DVH", "score",
                              "status"], rows), ""]
    best = by_id.get(d.get("best"))
    decision = d.get("decision")
    if best and decision is None:
        lines += [f"Chosen: `{best['id']}` = `--scenario_name {best['scenario_name']} "
                  f"--scenario_text \"{best['scenario_text']}\"`.", ""]
    elif best:
        lines += [f"Best candidate: `{best['id']}` = `--scenario_name {best['scenario_name']} "
                  f"--scenario_text \"{best['scenario_text']}\"`.", "",
                  decision_text(decision), ""]
    return lines


def decision_text(decision: dict, incumbent_score: float | None = None) -> str:
    """The calibration's decision about the shipped world (the incumbent), in one line, from
    ``results.json``'s ``decision`` (``Decision.to_json()``)."""
    from grop_drake.studies.calibration.candidates import REPLACE_Z

    inc, best = decision.get("incumbent"), decision.get("best")
    shown = f"the shipped world `{inc}`" + (f" (score {incumbent_score:.3f})"
                                              if incumbent_score is not None else "")
    if best is None:
        return f"Decision: keep {shown}: no candidate was scored."
    if best == inc:
        return f"Decision: keep {shown}: it is the best candidate."
    if decision.get("difference") is None:
        return f"Decision: replace {shown} by `{best}`."
    verb = "replace" if decision["replace"] else "keep"
    how = "more" if decision["replace"] else "less"
    return (f"Decision: {verb} {shown}: `{best}` scores {decision['difference']:+.3f} better "
            f"(± {decision['se']:.3f} s.e.), {how} than {REPLACE_Z:g} standard errors.")


def scale_section(d: dict) -> list[str]:
    """The scale study (``python -m experiments.scale_study``): every method per n and K, and
    GROP's planning time enumerating vs. optimising."""
    from .scale_study import markdown

    st = d.get("settings", {})
    return [f"`{d.get('command', 'python -m experiments.scale_study')}`", "",
            f"{st.get('tasks', '?')} whole-table tasks (nested in n), budget "
            f"{st.get('plan_time_limit', '?')} s, {d.get('workers', '?')} worker(s), "
            f"{d.get('wall_s', 0.0) / 60:.1f} min. Every method plans with "
            "`search=\"optimize\"` and executes p* with the same landing noise.", "",
            markdown(d["rows"])]
