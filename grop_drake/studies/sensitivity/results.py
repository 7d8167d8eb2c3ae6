"""The sensitivity study's results: per axis and setting, completion and time per method and the
paired difference of every GROP variant against every baseline and the best one, with a
verdict (:func:`verdict`) and one sentence per axis (:func:`describe_axis`); with no-learning
rivals among the methods, also against every rival and the best one (``paired_vs_no_learning``,
the same intervals and verdicts).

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
from grop_drake.studies.sensitivity.axes import (
    Condition,
    MethodGroups,
    SensitivityPlan,
    split_methods,
)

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


def _best(group: Sequence[str], by_method: Mapping[str, dict]) -> str:
    """The method of ``group`` with the highest mean completion (ties: the first listed)."""
    return max(group, key=lambda m: (by_method[m]["completion_rate"], -group.index(m)))


def _setting_result(store: ResultStore, c: Condition, groups: MethodGroups) -> dict:
    variants, baselines, rivals = groups.variants, groups.baselines, groups.no_learning
    ids = [t.index for t in c.tasks]
    methods = [*variants, *baselines, *rivals]
    rec = {m: [RunRecord.from_json(store.get(run_key(k, c.run_label(m)))) for k in ids]
           for m in methods}
    by_method = {m: summarize(rec[m]) for m in methods}

    def paired(a: str, b: str) -> dict:
        return {"completion_rate": paired_difference(rec[a], rec[b], _completion),
                "time_s": paired_difference(rec[a], rec[b], _time)}

    def against(group: Sequence[str], best_key: str, name_key: str) -> tuple[str, dict]:
        """The best of ``group`` and every variant minus each of ``group`` and that best."""
        top = _best(group, by_method)
        out = {}
        for v in variants:
            vs = {b: paired(v, b) for b in group}
            out[v] = {"vs": vs, best_key: {name_key: top, **vs[top]},
                      "verdict": verdict(vs[top]["completion_rate"])}
        return top, out

    top, out_paired = against(baselines, "best_baseline", "baseline")
    top_rival, vs_rivals = against(rivals, "best_no_learning", "method") if rivals \
        else (None, {})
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
            "by_method": by_method, "best_baseline": top, "paired": out_paired,
            "best_no_learning": top_rival, "paired_vs_no_learning": vs_rivals}


def sensitivity_results(store: ResultStore, plan: SensitivityPlan) -> dict:
    """results.json's content (a function of the records only; strict JSON)."""
    groups = split_methods(plan.methods)
    out: dict = {"experiment": plan.name, "methods": list(plan.methods),
                 "variants": list(groups.variants), "baselines": list(groups.baselines),
                 "no_learning": list(groups.no_learning),
                 "axis_order": [a.name for a in plan.axes], "axes": {}}
    for axis in plan.axes:
        settings = [_setting_result(store, c, groups)
                    for c in plan.conditions if c.axis == axis.name]
        entry = {"title": axis.title, "parameter": axis.parameter, "note": axis.note,
                 "settings": settings}
        entry["summary"] = {v: describe_axis(entry, v) for v in groups.variants}
        entry["summary_no_learning"] = {v: describe_axis(entry, v, "no_learning")
                                        for v in groups.variants} if groups.no_learning else {}
        out["axes"][axis.name] = entry
    return out


def _join(items: Sequence[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


#: What :func:`describe_axis` compares with: the setting entry's key, the best's entry and
#: name keys, and its words.
_VERSUS = {"baselines": ("paired", "best_baseline", "baseline", "baseline"),
           "no_learning": ("paired_vs_no_learning", "best_no_learning", "method",
                           "no-learning rival")}


def describe_axis(axis: Mapping, variant: str, versus: str = "baselines") -> str:
    """One sentence: at which settings of ``axis`` (a :func:`sensitivity_results` axis entry)
    the variant's advantage over the best baseline (``versus="no_learning"``: the best
    no-learning rival) holds, is unresolved or reverses."""
    entry_key, best_key, name_key, words = _VERSUS[versus]
    label = METHODS[variant].label
    groups: dict[str, list[str]] = {k: [] for k in VERDICTS}
    for s in axis["settings"]:
        p = s[entry_key][variant]
        d = p[best_key]["completion_rate"]
        lo, hi = d["ci95"] if d["ci95"] else (math.nan, math.nan)
        groups[p["verdict"]].append(
            f"{s['label']} ({d['mean']:+.3f} [{lo:+.3f}, {hi:+.3f}] vs "
            f"{METHODS[p[best_key][name_key]].label})")
    phrases = {"holds": "holds (95% CI above 0) at",
               "unresolved": "is unresolved (CI includes 0) at",
               "reverses": f"reverses (CI below 0: the best {words} completes more) at"}
    parts = [f"{phrases[k]} {_join(v)}" for k, v in groups.items() if v]
    everywhere = [k for k, v in groups.items() if len(v) == len(axis["settings"])]
    if everywhere:
        parts = [f"{phrases[everywhere[0]].removesuffix(' at')} at every setting: "
                 f"{_join(groups[everywhere[0]])}"]
    return (f"{label} minus the best {words}, completion, along {axis['title']}: the "
            f"advantage " + "; ".join(parts) + ".")
