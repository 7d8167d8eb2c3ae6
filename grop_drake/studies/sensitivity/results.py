"""The sensitivity study's results: per axis and setting, completion and time per method and the
paired difference of every GROP variant against every baseline and the best one, with a
verdict (:func:`verdict`) and one sentence per axis (:func:`describe_axis`).

A function of the records only (:class:`~grop_drake.evaluation.store.ResultStore`), so
``results.json`` can be rebuilt from ``records.jsonl`` at any time. The plan and the records'
keys are :mod:`~.axes`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.records import RunRecord
from grop_drake.evaluation.run import run_key
from grop_drake.evaluation.stats import paired_difference, summarize
from grop_drake.evaluation.store import ResultStore
from grop_drake.studies.sensitivity.axes import Condition, SensitivityPlan, split_methods

__all__ = ["VERDICTS", "describe_axis", "sensitivity_results", "verdict"]

#: What a paired interval of "variant minus best baseline" says (:func:`verdict`).
VERDICTS = ("holds", "unresolved", "reverses")


def verdict(d: Mapping | None) -> str:
    """``holds`` (95% CI above 0), ``reverses`` (below 0) or ``unresolved`` (includes 0, or
    fewer than two tasks)."""
    if not d or d.get("mean") is None or d.get("n", 0) < 2:
        return "unresolved"
    lo, hi = d["ci95"]
    if lo > 0:
        return "holds"
    if hi < 0:
        return "reverses"
    return "unresolved"


def _completion(r: RunRecord) -> float:
    return r.completion_rate


def _time(r: RunRecord) -> float:
    return r.time_s


def _setting_result(store: ResultStore, c: Condition, variants: Sequence[str],
                    baselines: Sequence[str]) -> dict:
    ids = [t.index for t in c.tasks]
    methods = [*variants, *baselines]
    rec = {m: [RunRecord.from_json(store.get(run_key(k, c.run_label(m)))) for k in ids]
           for m in methods}
    by_method = {m: summarize(rec[m]) for m in methods}

    def paired(a: str, b: str) -> dict:
        return {"completion_rate": paired_difference(rec[a], rec[b], _completion),
                "time_s": paired_difference(rec[a], rec[b], _time)}

    top = max(baselines, key=lambda b: (by_method[b]["completion_rate"], -baselines.index(b)))
    out_paired = {}
    for v in variants:
        vs = {b: paired(v, b) for b in baselines}
        out_paired[v] = {"vs": vs, "best_baseline": {"baseline": top, **vs[top]},
                         "verdict": verdict(vs[top]["completion_rate"])}
    chairs = c.chair_counts()
    ck = c.checkpoint
    return {"label": c.label, "override": c.overrides, "base": c.base,
            "scenario_sha256": c.scenario_sha256,
            "checkpoint": None if ck is None else {"path": ck.path.name, "sha256": ck.sha256,
                                                   "own": c.own_checkpoint},
            "record_labels": {m: c.run_label(m) for m in methods},
            "tasks": len(ids), "envs": len(chairs),
            "chairs": {"min": min(chairs), "max": max(chairs),
                       "mean": round(float(np.mean(chairs)), 3)},
            "by_method": by_method, "best_baseline": top, "paired": out_paired}


def sensitivity_results(store: ResultStore, plan: SensitivityPlan) -> dict:
    """results.json's content (a function of the records only; strict JSON)."""
    variants, baselines = split_methods(plan.methods)
    out: dict = {"experiment": plan.name, "methods": list(plan.methods), "variants": variants,
                 "baselines": baselines, "axis_order": [a.name for a in plan.axes], "axes": {}}
    for axis in plan.axes:
        settings = [_setting_result(store, c, variants, baselines)
                    for c in plan.conditions if c.axis == axis.name]
        entry = {"title": axis.title, "parameter": axis.parameter, "note": axis.note,
                 "settings": settings}
        entry["summary"] = {v: describe_axis(entry, v) for v in variants}
        out["axes"][axis.name] = entry
    return out


def _join(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def describe_axis(axis: Mapping, variant: str) -> str:
    """One sentence: at which settings of ``axis`` (a :func:`sensitivity_results` axis entry)
    the variant's advantage over the best baseline holds, is unresolved or reverses."""
    label = METHODS[variant].label
    groups: dict[str, list[str]] = {k: [] for k in VERDICTS}
    for s in axis["settings"]:
        p = s["paired"][variant]
        d = p["best_baseline"]["completion_rate"]
        lo, hi = d["ci95"] if d["ci95"] else (math.nan, math.nan)
        groups[p["verdict"]].append(
            f"{s['label']} ({d['mean']:+.3f} [{lo:+.3f}, {hi:+.3f}] vs "
            f"{METHODS[p['best_baseline']['baseline']].label})")
    phrases = {"holds": "holds (95% CI above 0) at",
               "unresolved": "is unresolved (CI includes 0) at",
               "reverses": "reverses (CI below 0: the best baseline completes more) at"}
    parts = [f"{phrases[k]} {_join(v)}" for k, v in groups.items() if v]
    everywhere = [k for k, v in groups.items() if len(v) == len(axis["settings"])]
    if everywhere:
        parts = [f"{phrases[everywhere[0]].removesuffix(' at')} at every setting: "
                 f"{_join(groups[everywhere[0]])}"]
    return (f"{label} minus the best baseline, completion, along {axis['title']}: the "
            f"advantage " + "; ".join(parts) + ".")
