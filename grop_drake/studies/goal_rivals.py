"""Goal rivals (issue 20): the one goal each selector picks, scored with fresh trials.

For every (target, side) of a task, each selector -- a Psi and a goal rule, run through the
real planner (:class:`~grop_drake.planning.grop.Grop` on the one-target task, so its goal
and its Fea^t are exactly what GROP would use) -- picks one goal; each distinct goal gets
``trials`` fresh noisy trials seeded ``(RIVALS_TAG, *task.seed_key, j, side, k)`` -- the same
draws for every selector (common random numbers). Per selector the study reports its mean
true success per (target, side) class (:func:`side_class`: own-side interior, far side, end
seat), its paired difference to ``standoff`` with task-clustered 95 % intervals, the error
of its own expectation ``Fea^t - truth`` (item 4), and its time per target (the Psi's
heatmap and the goal selection of both sides; the speed-quality frontier).

Two modes. ``calibrate`` (calibration seeds only, :data:`~grop_drake.evaluation.tasks.
MIN_ROOT_SEED` and up, the world calibration's environment namespace) scores the candidate
parameters of the standoff rule (:data:`STANDOFF_CANDIDATES`) and of the refinement
(:data:`REFINE_RADII`); :func:`decide` picks, per rule, the candidate with the highest mean
truth over all (target, side) pairs (ties: the first in candidate order). ``evaluate`` scores
the decided rules and every other selector (:func:`evaluate_selectors`) on evaluation seeds.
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
from grop_drake.evaluation.tasks import TaskSpec, seed_of
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import HeatmapGoals, PlannerConfig, RandomCloseGoals, StandoffGoals
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import GroundTruthEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.trial import run_trial
from grop_drake.world.navigation import NavigationError

__all__ = ["CLASSES", "END_SEAT_DISTANCE", "MC_TRIALS", "MODES", "REFINE_RADII", "REFINE_STEP",
           "RIVALS_TAG", "STANDOFF_CANDIDATES", "Decision", "RivalsUnit", "clustered_mean",
           "apply_fea_calibration", "calibrated_fea_errors", "calibration_selectors", "decide",
           "evaluate_selectors", "fit_fea_calibration", "rivals_key", "run_rivals_unit",
           "side_class", "standoff_name"]

RIVALS_TAG = 0x41FA15
MC_TAG = 0x3C0A1
MODES = ("calibrate", "evaluate")
#: Planning-time Monte-Carlo Psi: trials per label cell.
MC_TRIALS = (1, 3, 10)
#: A target this close to a table end (m) is an end seat (the default table's end seat slots
#: are 0.3 m from the ends, the next ones 0.9 m).
END_SEAT_DISTANCE = 0.45
CLASSES = ("own_interior", "far_side", "end_seat")
#: The standoff rule's candidates (standoff distance x nudge step), in order.
STANDOFF_CANDIDATES = tuple(StandoffGoals(standoff=s, nudge_step=n)
                            for s in (0.30, 0.35, 0.40, 0.45, 0.50) for n in (0.05, 0.10))
#: The refinement's candidate radii (m; 0: the grid argmax) and its lattice pitch.
REFINE_RADII = (0.0, 0.0625, 0.125, 0.25)
REFINE_STEP = 0.03125
SIDES = ("south", "north")


def standoff_name(rule: StandoffGoals) -> str:
    return f"standoff_{rule.standoff:.2f}_{rule.nudge_step:.2f}"


def _refined(radius: float) -> HeatmapGoals:
    return HeatmapGoals(math.inf, refine_radius=radius, refine_step=REFINE_STEP) if radius \
        else HeatmapGoals(math.inf)


@dataclass(frozen=True)
class Decision:
    """The calibrated rules: the standoff rule and the refinement radius per Psi."""

    standoff: StandoffGoals
    fcn_refine: float
    irm_refine: float

    def to_json(self) -> dict[str, Any]:
        return {"standoff": self.standoff.standoff, "nudge_step": self.standoff.nudge_step,
                "max_nudge": self.standoff.max_nudge, "fcn_refine": self.fcn_refine,
                "irm_refine": self.irm_refine}


@dataclass(frozen=True)
class RivalsUnit:
    """Plain-data work unit: one task's selectors and their scoring."""

    scenario_yaml: str
    checkpoint: CheckpointRef
    task: TaskSpec
    trials: int
    mode: str
    decision: Decision | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mode == "evaluate" and self.decision is None:
            raise ValueError("evaluate needs the calibrated Decision")


def rivals_key(task_index: int) -> str:
    return f"rivals/{int(task_index)}"


def side_class(table, target: np.ndarray, side: str) -> str:
    """``end_seat`` (within :data:`END_SEAT_DISTANCE` of a table end), else ``own_interior``
    (the side of the target's nearest long edge) or ``far_side``."""
    if table.half[0] - abs(float(target[0]) - table.center[0]) < END_SEAT_DISTANCE:
        return "end_seat"
    return "own_interior" if table.side_of(target) == side else "far_side"


def _selectors(mode: str, decision: Decision | None) -> list[tuple[str, str, Any]]:
    """(name, Psi, goal rule) of the mode's selectors."""
    if mode == "calibrate":
        out = [(standoff_name(r), "uniform", r) for r in STANDOFF_CANDIDATES]
        for psi in ("fcn", "irm"):
            out += [(f"{psi}_refine_{r:.4f}", psi, _refined(r)) for r in REFINE_RADII]
        return out
    out = [("uniform_close", "uniform", RandomCloseGoals()),
           ("standoff", "uniform", decision.standoff),
           ("fcn_smp", "fcn", HeatmapGoals()),
           ("fcn_argmax", "fcn", HeatmapGoals(math.inf)),
           ("fcn_refined", "fcn", _refined(decision.fcn_refine)),
           ("irm_argmax", "irm", HeatmapGoals(math.inf)),
           ("irm_refined", "irm", _refined(decision.irm_refine))]
    out += [(f"mc{k}_argmax", f"mc{k}", HeatmapGoals(math.inf)) for k in MC_TRIALS]
    return out


def _evaluator(psi: str, context: Context, task: TaskSpec):
    if psi == "fcn":
        return context.fcn_evaluator()
    if psi == "irm":
        return context.irm_evaluator()
    if psi == "uniform":
        return context.uniform_evaluator()
    k = int(psi[2:])
    return GroundTruthEvaluator(context.world, k, seed_of(MC_TAG, *task.seed_key))


def run_rivals_unit(unit: RivalsUnit) -> list[tuple[str, dict]]:
    """Worker entry point: per (target, side), every selector's goal, Fea^t and true success;
    per target, every Psi's and selector's seconds."""
    t0 = time.perf_counter()
    task = unit.task
    context = Context.get(unit.scenario_yaml, task.environment_json, unit.checkpoint)
    world = context.world
    table = world.environment.table
    cost = CostModel.from_scenario(context.scenario)
    selectors = _selectors(unit.mode, unit.decision)
    sides_out, targets_out = [], []
    for j, (name, target) in enumerate(task.target_map().items()):
        geometry = LocationGeometry(world, {name: target})
        description = TaskDescription.for_targets((name,))
        psi_s: dict[str, float] = {}
        node_s = 0.0
        evaluators = {}
        for psi in dict.fromkeys(p for _, p, _ in selectors):
            ev = evaluators[psi] = _evaluator(psi, context, task)
            start = time.perf_counter()
            ev.heatmap(target)
            psi_s[psi] = time.perf_counter() - start
            node_s += float(getattr(ev, "node_seconds", 0.0))
        picks, select_s = {}, {}
        for sel, psi, rule in selectors:
            planner = Grop(evaluators[psi], cost, PlannerConfig(name=sel, goals=rule),
                           task.plan_seed)
            start = time.perf_counter()
            result = planner.plan(description, geometry)
            select_s[sel] = time.perf_counter() - start
            picks[sel] = result
        targets_out.append({"target": name, "psi_s": {k: round(v, 5) for k, v in psi_s.items()},
                            "irm_node_s": round(node_s, 4),
                            "select_s": {k: round(v, 5) for k, v in select_s.items()}})
        for s, side in enumerate(SIDES):
            if geometry.region(Location.near(name, side)).is_empty:
                continue
            memo: dict[bytes, int] = {}
            rows = {}
            for sel, _, _ in selectors:
                goal = picks[sel].side_goals[(name, side)]
                key = goal.tobytes()
                if key not in memo:
                    wins = 0
                    for k in range(unit.trials):
                        with contextlib.suppress(NavigationError):  # off the map: a failure
                            wins += run_trial(world, target, goal,
                                              (RIVALS_TAG, *task.seed_key, j, s, k)).success
                    memo[key] = wins
                rows[sel] = {"goal": np.round(goal, 4).tolist(),
                             "fea": round(float(picks[sel].side_feasibility[(name, side)]), 6),
                             "wins": memo[key]}
            sides_out.append({"target": name, "side": side,
                              "class": side_class(table, target, side), "selectors": rows})
    return [(rivals_key(task.index), {"task": task.index, "env_index": task.env_index,
                                      "mode": unit.mode, "trials": unit.trials,
                                      "sides": sides_out, "targets": targets_out,
                                      "unit_s": round(time.perf_counter() - t0, 3)})]


# ------------------------------------------------------------------------------ analysis
def clustered_mean(values: Sequence[float], clusters: Sequence[int]) -> dict[str, Any]:
    """Mean with a cluster-robust (by task) 95 % normal interval."""
    v = np.asarray(values, dtype=float)
    g = np.asarray(clusters)
    if v.size == 0:
        return {"mean": None, "ci95": None, "n": 0}
    m = float(v.mean())
    ids = np.unique(g)
    if len(ids) < 2:
        return {"mean": round(m, 4), "ci95": [round(m, 4), round(m, 4)], "n": int(v.size)}
    sums = np.array([np.sum(v[g == i] - m) for i in ids])
    se = math.sqrt(len(ids) / (len(ids) - 1) * float(np.sum(sums ** 2))) / v.size
    return {"mean": round(m, 4), "ci95": [round(m - 1.96 * se, 4), round(m + 1.96 * se, 4)],
            "n": int(v.size)}


def _truth(row: Mapping[str, Any], trials: int) -> float:
    return row["wins"] / trials


def evaluate_selectors(records: Sequence[Mapping[str, Any]], reference: str | None = None
                       ) -> dict[str, Any]:
    """Per selector and class (and ``all``): mean truth, its paired difference to
    ``reference`` (task-clustered), and ``Fea^t - truth`` (mean absolute error and bias)."""
    per: dict[str, dict[str, list]] = {}
    for rec in records:
        n = rec["trials"]
        for side in rec["sides"]:
            ref = _truth(side["selectors"][reference], n) if reference else None
            for sel, row in side["selectors"].items():
                t = _truth(row, n)
                for cls in (side["class"], "all"):
                    d = per.setdefault(sel, {}).setdefault(cls, {"truth": [], "diff": [],
                                                                 "err": [], "task": []})
                    d["truth"].append(t)
                    d["diff"].append(t - ref if ref is not None else 0.0)
                    d["err"].append(row["fea"] - t)
                    d["task"].append(rec["task"])
    out: dict[str, Any] = {}
    for sel, classes in per.items():
        out[sel] = {}
        for cls, d in classes.items():
            err = np.asarray(d["err"])
            entry = {"truth": clustered_mean(d["truth"], d["task"]),
                     "fea_abs_err": round(float(np.abs(err).mean()), 4),
                     "fea_bias": round(float(err.mean()), 4)}
            if reference:
                entry["minus_" + reference] = clustered_mean(d["diff"], d["task"])
            out[sel][cls] = entry
    return out


def selector_seconds(records: Sequence[Mapping[str, Any]], psi_of: Mapping[str, str]
                     ) -> dict[str, dict[str, float]]:
    """Per selector: mean seconds per target of its Psi's heatmap (``psi_s``, including the
    IRM's one-off node builds, also given alone as ``irm_node_s``), of its goal selection
    (both sides), and ``per_target_s`` = heatmap without node builds + selection."""
    out = {}
    for sel, psi in psi_of.items():
        psi_s = [t["psi_s"][psi] for r in records for t in r["targets"]]
        sel_s = [t["select_s"][sel] for r in records for t in r["targets"]]
        nodes = [t["irm_node_s"] for r in records for t in r["targets"]] if psi == "irm" \
            else [0.0]
        psi_mean, nodes_mean = float(np.mean(psi_s)), float(np.mean(nodes))
        out[sel] = {"psi_s": round(psi_mean, 5), "select_s": round(float(np.mean(sel_s)), 5),
                    "irm_node_s": round(nodes_mean, 5),
                    # What one more target costs once the map is built (the frontier's x).
                    "per_target_s": round(psi_mean - nodes_mean + float(np.mean(sel_s)), 5)}
    return out


def psi_of_selectors(mode: str, decision: Decision | None) -> dict[str, str]:
    """Selector name -> its Psi's name."""
    return {sel: psi for sel, psi, _ in _selectors(mode, decision)}


def calibration_selectors(decision: Decision) -> dict[str, str]:
    """Evaluation selector -> the calibration selector that is the same rule."""
    return {"fcn_argmax": "fcn_refine_0.0000", "irm_argmax": "irm_refine_0.0000",
            "fcn_refined": f"fcn_refine_{decision.fcn_refine:.4f}",
            "irm_refined": f"irm_refine_{decision.irm_refine:.4f}"}


def fit_fea_calibration(records: Sequence[Mapping[str, Any]], decision: Decision
                        ) -> dict[str, dict[str, list[float]]]:
    """Task-level calibration of Fea^t (item 4), fitted on the calibration's records: per
    evaluation selector, the isotonic (non-decreasing) regression of the goal's true success
    on its Fea^t (:func:`scipy.optimize.isotonic_regression`), as knots ``x`` -> ``y``
    (:func:`apply_fea_calibration` interpolates linearly, constant beyond the ends)."""
    from scipy.optimize import isotonic_regression

    out = {}
    for sel, calib in calibration_selectors(decision).items():
        pairs = sorted((row["fea"], row["wins"] / rec["trials"]) for rec in records
                       for side in rec["sides"] for name, row in side["selectors"].items()
                       if name == calib)
        if not pairs:
            continue
        x = np.array([p[0] for p in pairs])
        y = isotonic_regression(np.array([p[1] for p in pairs])).x
        ux = np.unique(x)
        uy = np.array([y[x == v].mean() for v in ux])
        out[sel] = {"x": np.round(ux, 6).tolist(), "y": np.round(uy, 6).tolist()}
    return out


def apply_fea_calibration(fea: float, knots: Mapping[str, Sequence[float]]) -> float:
    return float(np.interp(fea, knots["x"], knots["y"]))


def calibrated_fea_errors(records: Sequence[Mapping[str, Any]],
                          maps: Mapping[str, Mapping[str, Sequence[float]]]
                          ) -> dict[str, dict[str, float]]:
    """Per calibrated selector: mean |g(Fea^t) - truth| and its bias on ``records``."""
    out = {}
    for sel, knots in maps.items():
        err = [apply_fea_calibration(side["selectors"][sel]["fea"], knots)
               - side["selectors"][sel]["wins"] / rec["trials"]
               for rec in records for side in rec["sides"] if sel in side["selectors"]]
        if err:
            e = np.asarray(err)
            out[sel] = {"fea_abs_err": round(float(np.abs(e).mean()), 4),
                        "fea_bias": round(float(e.mean()), 4), "n": int(e.size)}
    return out


def decide(records: Sequence[Mapping[str, Any]]) -> tuple[Decision, dict[str, float]]:
    """The calibration's choice: per rule the candidate with the highest mean truth over all
    (target, side) pairs (ties: the first in candidate order); also every candidate's mean."""
    table = evaluate_selectors(records)
    means = {sel: v["all"]["truth"]["mean"] for sel, v in table.items()}

    def best(names: Sequence[str]) -> int:
        values = [means[n] for n in names]
        return int(np.argmax(values))

    standoff = STANDOFF_CANDIDATES[best([standoff_name(r) for r in STANDOFF_CANDIDATES])]
    radii = {psi: REFINE_RADII[best([f"{psi}_refine_{r:.4f}" for r in REFINE_RADII])]
             for psi in ("fcn", "irm")}
    return Decision(standoff, radii["fcn"], radii["irm"]), means
