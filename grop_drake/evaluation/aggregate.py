"""The aggregates of the paper's studies: functions of the stored records only.

* :func:`fig3_results`: completion / time per method and difficulty group, Fig. 3's chunk means
  and ellipses, paired differences of every GROP variant against every baseline (and against
  the best baseline of each group), of every learned GROP variant against every no-learning
  rival (:func:`no_learning_rivals`, and the best of them per group), and Psi / goal-quality
  diagnostics;
* :func:`table1_results`: per method and velocity, beside the paper's Table I;
* :func:`tradeoff_results`: GROP's R sweep against the R-independent baselines.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.paper import PAPER_TABLE1
from grop_drake.evaluation.records import DifficultyRecord, RunRecord
from grop_drake.evaluation.run import difficulty_key, run_key
from grop_drake.evaluation.stats import (
    chunk_means,
    covariance_ellipse,
    mean_or_none,
    paired_difference,
    summarize,
)
from grop_drake.evaluation.store import ResultStore
from grop_drake.evaluation.tasks import TaskSpec

__all__ = ["GROUPS", "difficulty_groups", "fig3_results", "learned_variants",
           "no_learning_rivals", "table1_results", "tradeoff_results", "velocity_label",
           "tradeoff_label"]

#: Difficulty groups, easiest first (largest feasible area first).
GROUPS = ("easy", "normal", "hard")


def _records(store: ResultStore, ids: Sequence[int], label: str) -> list[RunRecord]:
    return [RunRecord.from_json(store.get(run_key(k, label))) for k in ids]


def difficulty_groups(difficulty: dict[int, DifficultyRecord],
                      task_ids: Sequence[int]) -> dict[str, list[int]]:
    """Sorts tasks by feasible area (descending, ties by index) and splits them evenly."""
    order = sorted(task_ids, key=lambda k: (-difficulty[k].area_m2, k))
    parts = np.array_split(np.array(order, dtype=int), len(GROUPS))
    return {g: sorted(int(k) for k in part) for g, part in zip(GROUPS, parts, strict=True)}


def _completion(r: RunRecord) -> float:
    return r.completion_rate


def _time(r: RunRecord) -> float:
    return r.time_s


def no_learning_rivals(methods: Sequence[str]) -> list[str]:
    """The methods that would be deployed without a learned Psi and are not the paper's
    baselines (e.g. GROP on an inverse-reachability map, PETLON with standoff goals): what
    "does the learning pay?" compares the learned GROP variants with."""
    return [m for m in methods if METHODS[m].no_learning]


def learned_variants(methods: Sequence[str]) -> list[str]:
    """The GROP variants whose Psi is the learned FCN."""
    return [m for m in methods if METHODS[m].grop_variant and METHODS[m].uses_fcn]


def fig3_results(store: ResultStore, tasks: Sequence[TaskSpec], methods: Sequence[str],
                 chunk: int) -> dict:
    """results.json's content of Fig. 3 (deterministic: a function of the records only)."""
    ids = [t.index for t in tasks]
    difficulty = {k: DifficultyRecord.from_json(store.get(difficulty_key(k))) for k in ids}
    groups = difficulty_groups(difficulty, ids)
    rec = {m: dict(zip(ids, _records(store, ids, m), strict=True)) for m in methods}
    out: dict = {"experiment": "fig3", "methods": list(methods), "groups": {}, "by_method": {},
                 "paired_vs_grop": {}, "paired_vs_baselines": {}, "diagnostics": {}}
    segments = [*groups.items(), ("all", ids)]
    for g, members in groups.items():
        areas = [difficulty[k].area_m2 for k in members]
        out["groups"][g] = {"tasks": len(members), "area_m2_min": min(areas),
                            "area_m2_max": max(areas),
                            "area_m2_mean": round(float(np.mean(areas)), 4)}
    for m in methods:
        out["by_method"][m] = {}
        for g, members in segments:
            rs = [rec[m][k] for k in members]
            summary = summarize(rs)
            if g != "all":
                pts = chunk_means(rs, chunk)
                center, w, h, angle = covariance_ellipse(pts)
                summary["points"] = [[round(float(x), 4), round(float(y), 4)] for x, y in pts]
                summary["ellipse"] = {"center": [round(float(v), 4) for v in center],
                                      "width": round(w, 4), "height": round(h, 4),
                                      "angle_deg": round(angle, 3)}
            summary["gt_goal_fea"] = mean_or_none([r.gt_goal_fea for r in rs])
            summary["gt_side_fea"] = mean_or_none([r.gt_side_fea for r in rs])
            north = [s == "north" for r in rs for s in r.sides.values()]
            summary["north_fraction"] = round(float(np.mean(north)), 4) if north else None
            out["by_method"][m][g] = summary

    def paired(a: str, b: str, members) -> dict:
        ra, rb = [rec[a][k] for k in members], [rec[b][k] for k in members]
        return {"completion_rate": paired_difference(ra, rb, _completion),
                "time_s": paired_difference(ra, rb, _time)}

    if "grop" in methods:
        for m in methods:
            if m != "grop":
                out["paired_vs_grop"][m] = {g: paired("grop", m, members)
                                            for g, members in segments}
    baselines = [m for m in methods if METHODS[m].baseline]
    for v in (m for m in methods if METHODS[m].grop_variant):
        if not baselines:
            break
        entry: dict = {b: {g: paired(v, b, members) for g, members in segments}
                       for b in baselines}
        best = {}
        for g, members in segments:
            top = max(baselines, key=lambda b: (out["by_method"][b][g]["completion_rate"],
                                                -baselines.index(b)))
            best[g] = {"baseline": top, **paired(v, top, members)}
        entry["best_baseline"] = best
        out["paired_vs_baselines"][v] = entry
    out["paired_vs_no_learning"] = {}
    rivals = no_learning_rivals(methods)
    for v in learned_variants(methods) if rivals else ():
        entry = {r: {g: paired(v, r, members) for g, members in segments} for r in rivals}
        # The best rival of each group, picked after seeing its mean (favours the rival).
        entry["best_no_learning"] = {g: {"method": (top := max(rivals, key=lambda r, g=g: (
            out["by_method"][r][g]["completion_rate"], -rivals.index(r)))),
            **paired(v, top, members)} for g, members in segments}
        out["paired_vs_no_learning"][v] = entry
    _psi_diagnostics(out, difficulty, ids)
    out["tasks"] = {"count": len(ids), "envs": len({t.env_index for t in tasks})}
    return out


def _psi_diagnostics(out: dict, difficulty: dict[int, DifficultyRecord],
                     ids: Sequence[int]) -> None:
    """Psi on the evaluation tasks: FCN Fea^t vs ground truth, goal quality per selector."""
    g_all, f_all = [], []
    for k in ids:
        d = difficulty[k]
        for t, sides in d.fcn_fea.items():
            for s, f in sides.items():
                f_all.append(f)
                g_all.append(d.gt_fea[t][s])
    diag = out["diagnostics"]
    if f_all:
        g, f = np.array(g_all), np.array(f_all)
        diag["fcn_fea_t_vs_gt"] = {
            "pairs": int(g.size), "mae": round(float(np.abs(f - g).mean()), 4),
            "bias": round(float((f - g).mean()), 4),
            "corr": round(float(np.corrcoef(f, g)[0, 1]), 4) if g.std() > 0 and f.std() > 0
            else None,
            "side_choice_agreement": _side_agreement(difficulty, ids)}
    quality = [q for d in difficulty.values() for sides in d.goal_quality.values()
               for q in sides.values() if q["any_feasible"]]
    if quality:
        g_smp = [d.gt_fea[t][s] for d in difficulty.values()
                 for t, sides in d.goal_quality.items()
                 for s, q in sides.items() if q["any_feasible"]]
        diag["goal_quality"] = {
            "sides": len(quality),
            "fcn_smp_gt": mean_or_none([q.get("fcn_smp_gt") for q in quality]),
            "gt_smp_gt": round(float(np.mean(g_smp)), 4),
            "close_uniform_gt": mean_or_none([q.get("close_uniform_gt") for q in quality]),
            "close_free_uniform_gt": mean_or_none([q.get("close_free_uniform_gt")
                                                   for q in quality]),
            "fcn_infeasible_mass": mean_or_none([q.get("fcn_infeasible_mass")
                                                 for q in quality])}
        selectors = sorted({m for q in quality for m in q.get("fcn_selector_gt", {})})
        if selectors:
            diag["goal_quality"]["fcn_selector_gt"] = {
                m: mean_or_none([q["fcn_selector_gt"].get(m) for q in quality
                                 if "fcn_selector_gt" in q]) for m in selectors}
    best = [max(d.gt_fea[t].values()) for d in difficulty.values() for t in d.gt_fea]
    diag["gt_best_side_fea_mean"] = round(float(np.mean(best)), 4)
    areas = [d.area_m2 for d in difficulty.values()]
    diag["area_m2"] = {"min": min(areas), "max": max(areas),
                       "zero_area_tasks": int(sum(a == 0 for a in areas))}


def _side_agreement(difficulty: dict[int, DifficultyRecord], ids: Sequence[int]) -> float | None:
    """Fraction of targets where the FCN's better side is the ground truth's better side
    (targets where the ground truth prefers one side by > 0.05)."""
    hits, n = 0, 0
    for k in ids:
        d = difficulty[k]
        for t, gt in d.gt_fea.items():
            if t not in d.fcn_fea or abs(gt["south"] - gt["north"]) <= 0.05:
                continue
            fcn = d.fcn_fea[t]
            n += 1
            hits += (fcn["south"] > fcn["north"]) == (gt["south"] > gt["north"])
    return round(hits / n, 4) if n else None


# ------------------------------------------------------------------------------ Table I
def velocity_label(method: str, velocity: float) -> str:
    """Record label of a (method, velocity) run."""
    return f"{method}@v{velocity:g}"


def _choice_stats(rs: Sequence[RunRecord]) -> dict:
    fea = [f for r in rs for f in r.unload_fea.values() if f is not None]
    n_sides = sum(len(r.sides) for r in rs)
    north = [side == "north" for r in rs for side in r.sides.values()]
    return {"mean_unload_fea": round(float(np.mean(fea)), 4) if fea else None,
            "far_side_fraction": round(sum(r.far_sides for r in rs) / n_sides, 4)
            if n_sides else None,
            "north_fraction": round(float(np.mean(north)), 4) if north else None}


def table1_results(store: ResultStore, tasks: Sequence[TaskSpec], methods: Sequence[str],
                   velocities: Sequence[float]) -> dict:
    """results.json's content of Table I (per method and velocity, the paper's beside)."""
    ids = [t.index for t in tasks]
    out: dict = {"experiment": "table1", "methods": list(methods),
                 "velocities": list(velocities), "by_method": {}, "paper": {},
                 "per_env": {}, "paired_vs_baselines": {}}
    rec = {(m, v): _records(store, ids, velocity_label(m, v))
           for m in methods for v in velocities}
    envs = sorted({t.env_index for t in tasks})
    for m in methods:
        out["by_method"][m], out["paper"][m], out["per_env"][m] = {}, {}, {}
        for v in velocities:
            rs = rec[(m, v)]
            out["by_method"][m][f"{v:g}"] = {**summarize(rs), **_choice_stats(rs)}
            out["per_env"][m][f"{v:g}"] = {
                str(e): summarize([r for r in rs if r.env_index == e])["completion_rate"]
                for e in envs}
            paper = PAPER_TABLE1.get(m, {}).get(round(v, 3))
            out["paper"][m][f"{v:g}"] = (None if paper is None else
                                         {"completion_rate": paper[0], "mean_time_s": paper[1]})
    baselines = [m for m in methods if METHODS[m].baseline]
    wins = {}
    for v in velocities:
        key = f"{v:g}"
        for g in (m for m in methods if METHODS[m].grop_variant):
            out["paired_vs_baselines"].setdefault(g, {})[key] = {
                b: {"completion_rate": paired_difference(rec[(g, v)], rec[(b, v)], _completion),
                    "time_s": paired_difference(rec[(g, v)], rec[(b, v)], _time)}
                for b in baselines}
        if "grop" in methods:
            g = out["by_method"]["grop"][key]["completion_rate"]
            wins[key] = bool(all(g > out["by_method"][b][key]["completion_rate"]
                                 for b in baselines))
    out["grop_highest_completion"] = wins
    out["envs"] = envs
    return out


# ------------------------------------------------------------------------------ trade-off
def tradeoff_label(method: str, velocity: float, R: float | None = None) -> str:
    """Record label of a trade-off run."""
    return velocity_label(method, velocity) + (f"@R{R:g}" if R is not None else "")


def tradeoff_results(store: ResultStore, tasks: Sequence[TaskSpec], variants: Sequence[str],
                     baselines: Sequence[str], Rs: Sequence[float],
                     velocities: Sequence[float]) -> dict:
    """results.json's content of the R x velocity sweep."""
    ids = [t.index for t in tasks]
    out: dict = {"experiment": "tradeoff", "R": list(Rs), "velocities": list(velocities),
                 "variants": list(variants), "by_velocity": {}}
    for v in velocities:
        entry: dict = {"grop": {}, "variants": {}, "baselines": {}}
        for m in variants:
            entry["variants"][m] = {}
            for R in Rs:
                rs = _records(store, ids, tradeoff_label(m, v, R))
                entry["variants"][m][f"{R:g}"] = {**summarize(rs), **_choice_stats(rs)}
        entry["grop"] = entry["variants"].get("grop", {})
        for b in baselines:
            entry["baselines"][b] = summarize(_records(store, ids, tradeoff_label(b, v)))
        # Settings that beat every baseline in completion without exceeding DVH's time.
        best = max(s["completion_rate"] for s in entry["baselines"].values())
        dvh_time = entry["baselines"].get("dvh", {}).get("mean_time_s")
        entry["dominating"] = {
            m: [f"{R:g}" for R in Rs
                if entry["variants"][m][f"{R:g}"]["completion_rate"] > best
                and (dvh_time is None or entry["variants"][m][f"{R:g}"]["mean_time_s"]
                     <= dvh_time)] for m in variants}
        entry["grop_R_dominating"] = entry["dominating"].get("grop", [])
        out["by_velocity"][f"{v:g}"] = entry
    return out
