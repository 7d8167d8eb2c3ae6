"""Goal-selector probe: which one goal per (target, side) should a planner aim at?

For every (target, side) of calibration tasks in one world, each selector turns the FCN
heatmap h (Psi) over the side's candidate cells -- the exact-footprint-free label cells of
``near(t, side)`` (``LocationGeometry.region``), the same set for every selector -- into a
distribution p over cells. The probe reports its mean *true* success ``sum p_i truth_i``
(Monte-Carlo ground truth, ``trials`` per cell, seeds of their own: ``(PROBE_GT_TAG,
*task.seed_key, j, r, c, k)``) and the error of its own expectation under Psi,
``|Fea^t - truth|`` with ``Fea^t = sum p_i h_i`` (Eq. 4 with that selector: the number a
planner would put into F).

Selectors (:func:`selectors`): uniform over the cells within the baselines' reach radius
(their rule; the nearest cell when none is that close); Smp proportional to h (the paper);
to h^k, k in :data:`POWERS`; uniform over the top-k cells by h, k in :data:`TOPK`; argmax h;
argmax of h convolved with the Gaussian landing kernel, sigma in :data:`BLURS`
(``feasibility.noise_aware`` on the dense FCN map); Smp and argmax of the no-learning
inverse-reachability Psi (:mod:`grop_drake.planning.reachability`; its Fea^t is its
own map's expectation); and the best cell by ground truth, chosen on one half of the trials
and scored on the other, both ways (so it is not inflated by its own noise; the in-sample
value is reported too). Goals off the grid (the standoff rule, refined argmax goals) have no
cell truth: ``experiments.goal_rivals`` scores them with trials of their own. Tasks are the
world calibration's (:mod:`~.calibration`: its environment namespace, study name and root
seeds), so they are disjoint from the FCN's training data. A measurement only: GROP is not
run and not changed.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.tasks import TaskSpec
from grop_drake.feasibility.heatmap import noise_aware
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location
from grop_drake.trials.trial import run_trial
from grop_drake.world.navigation import NavigationError

__all__ = ["BLURS", "MIN_TRIALS", "POWERS", "PROBE_GT_TAG", "TOPK", "ProbeUnit",
           "evaluate_selectors", "irm_selectors", "probe_key", "run_probe_unit", "selectors"]

PROBE_GT_TAG = 0x5E1EC7
POWERS = (2, 4, 8)
TOPK = (3, 5)
BLURS = (0.05, 0.10)
#: The truth needs this many trials per cell (halves of >= 10 for the cross-fit).
MIN_TRIALS = 20
SIDES = ("south", "north")


@dataclass(frozen=True)
class ProbeUnit:
    """Plain-data work unit: one task's (target, side) cells, their h and their truth."""

    scenario_yaml: str
    checkpoint: CheckpointRef
    task: TaskSpec
    trials: int


def probe_key(task_index: int) -> str:
    return f"probe/{int(task_index)}"


def run_probe_unit(unit: ProbeUnit) -> list[tuple[str, dict]]:
    """Worker entry point: per (target, side) with candidates: the cells' distances to the
    target, h, the blurred h and the truth (all trials, and each half)."""
    t0 = time.perf_counter()
    task = unit.task
    context = Context.get(unit.scenario_yaml, task.environment_json, unit.checkpoint)
    geometry = LocationGeometry(context.world, task.target_map())
    evaluator = context.fcn_evaluator()
    irm = context.irm_evaluator()
    sides = []
    for j, (name, target) in enumerate(task.target_map().items()):
        h = evaluator.heatmap(target)
        h_irm = irm.heatmap(target)
        blurred = {s: noise_aware(h, s) for s in BLURS}
        for side in SIDES:
            region = geometry.region(Location.near(name, side))
            if region.is_empty:
                continue
            wins = np.zeros((len(region), unit.trials), dtype=bool)
            for i, (pose, (r, c)) in enumerate(zip(region.poses, region.cells, strict=True)):
                for k in range(unit.trials):
                    with contextlib.suppress(NavigationError):  # off the map: a failure
                        wins[i, k] = run_trial(context.world, target, pose,
                                               (PROBE_GT_TAG, *task.seed_key, j, int(r),
                                                int(c), k)).success
            half = unit.trials // 2
            sides.append({
                "target": name, "side": side,
                "d": np.round(np.linalg.norm(region.xy - target[:2], axis=1), 4).tolist(),
                "h": np.round(h.fea_m(region.xy), 6).tolist(),
                "h_irm": np.round(h_irm.fea_m(region.xy), 6).tolist(),
                **{f"h_blur{s:.2f}": np.round(b.fea_m(region.xy), 6).tolist()
                   for s, b in blurred.items()},
                "truth": np.round(wins.mean(1), 6).tolist(),
                "truth_a": np.round(wins[:, :half].mean(1), 6).tolist(),
                "truth_b": np.round(wins[:, half:].mean(1), 6).tolist()})
    return [(probe_key(task.index), {"task": task.index, "env_index": task.env_index,
                                     "sides": sides,
                                     "unit_s": round(time.perf_counter() - t0, 3)})]


# ------------------------------------------------------------------------------ selectors
def _uniform(mask: np.ndarray) -> np.ndarray:
    p = mask.astype(float)
    return p / p.sum()


def _one_hot(n: int, i: int) -> np.ndarray:
    p = np.zeros(n)
    p[int(i)] = 1.0
    return p


def selectors(side: Mapping[str, Any], reach_radius: float) -> dict[str, np.ndarray]:
    """Selector name -> distribution over the side's cells (module docstring)."""
    h = np.asarray(side["h"], dtype=float)
    d = np.asarray(side["d"], dtype=float)
    n = len(h)
    out = {}
    close = d <= reach_radius
    out[f"uniform_disc_{reach_radius:.2f}"] = (_uniform(close) if close.any()
                                               else _one_hot(n, int(np.argmin(d))))
    for k in (1, *POWERS):
        w = h ** k
        out["smp_h" if k == 1 else f"smp_h^{k}"] = (w / w.sum() if w.sum() > 0
                                                   else np.full(n, 1.0 / n))
    order = np.argsort(-h, kind="stable")
    for k in TOPK:
        m = np.zeros(n, dtype=bool)
        m[order[:k]] = True
        out[f"top{k}_uniform"] = _uniform(m)
    out["argmax_h"] = _one_hot(n, int(np.argmax(h)))
    for s in BLURS:
        out[f"argmax_h*G{s:.2f}"] = _one_hot(n, int(np.argmax(side[f"h_blur{s:.2f}"])))
    return out


def irm_selectors(side: Mapping[str, Any]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Selector name -> (distribution, its Psi's values) of the IRM selectors (records from
    before the IRM have none)."""
    if "h_irm" not in side:
        return {}
    h = np.asarray(side["h_irm"], dtype=float)
    n = len(h)
    smp = h / h.sum() if h.sum() > 0 else np.full(n, 1.0 / n)
    return {"irm_smp_h": (smp, h), "irm_argmax_h": (_one_hot(n, int(np.argmax(h))), h)}


def _mean(v: Sequence[float]) -> float | None:
    return float(np.mean(v)) if v else None


def _se(v: Sequence[float]) -> float | None:
    return float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else None


def evaluate_selectors(records: Sequence[Mapping[str, Any]], reach_radius: float
                       ) -> dict[str, Any]:
    """Per selector: mean truth and mean |Fea^t - truth|, over all sides and over the sides
    with any ground-truth success (None where there are none)."""
    rows: dict[str, dict[str, list]] = {}

    def add(name, positive, truth, fea):
        r = rows.setdefault(name, {"all_truth": [], "all_err": [], "pos_truth": [],
                                   "pos_err": []})
        r["all_truth"].append(truth)
        r["all_err"].append(abs(fea - truth))
        if positive:
            r["pos_truth"].append(truth)
            r["pos_err"].append(abs(fea - truth))

    n_sides = n_pos = 0
    for rec in records:
        for side in rec["sides"]:
            h = np.asarray(side["h"], dtype=float)
            truth = np.asarray(side["truth"], dtype=float)
            ta, tb = (np.asarray(side[k], dtype=float) for k in ("truth_a", "truth_b"))
            positive = bool(truth.max() > 0)
            n_sides += 1
            n_pos += positive
            for name, p in selectors(side, reach_radius).items():
                add(name, positive, float(p @ truth), float(p @ h))
            for name, (p, h_own) in irm_selectors(side).items():
                add(name, positive, float(p @ truth), float(p @ h_own))
            # The best cell by ground truth, cross-fitted over the two halves.
            ia, ib = int(np.argmax(ta)), int(np.argmax(tb))
            add("best_cell_gt (cross-fit)", positive, float(0.5 * (tb[ia] + ta[ib])),
                float(0.5 * (h[ia] + h[ib])))
            i = int(np.argmax(truth))
            add("best_cell_gt (in-sample)", positive, float(truth[i]), float(h[i]))
    table = {name: {"truth_all": _mean(r["all_truth"]), "truth_all_se": _se(r["all_truth"]),
                    "abs_err_all": _mean(r["all_err"]), "truth_pos": _mean(r["pos_truth"]),
                    "truth_pos_se": _se(r["pos_truth"]), "abs_err_pos": _mean(r["pos_err"])}
             for name, r in rows.items()}
    return {"sides": n_sides, "sides_with_success": n_pos, "selectors": table}
