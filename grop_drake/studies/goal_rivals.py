"""Goal rivals: the one goal each selector picks, scored with fresh trials.

For every (target, side) of a task, each selector -- a Psi and a goal rule, run through the
real planner (:class:`~grop_drake.planning.grop.Grop` on the one-target task, so its goal
and its Fea^t are exactly what GROP would use) -- picks one goal; each distinct goal gets
``trials`` fresh noisy trials seeded ``(RIVALS_TAG, *task.seed_key, j, side, k)`` -- the same
draws for every selector (common random numbers). Per selector the study reports its mean
true success per (target, side) class (:func:`side_class`: own-side interior, far side, end
seat), its paired difference to ``standoff`` with task-clustered 95 % intervals, the error
of its own expectation ``Fea^t - truth`` (item 4), and its time per target (the Psi's
heatmap and the goal selection of both sides; the speed-quality frontier).

Three modes. ``calibrate`` (calibration seeds only, :data:`~grop_drake.evaluation.tasks.
MIN_ROOT_SEED` and up, the world calibration's environment namespace) scores the candidate
parameters of the standoff rule (:data:`STANDOFF_CANDIDATES`) and of the refinement
(:data:`REFINE_RADII`); :func:`decide` picks, per rule, the candidate with the highest mean
truth over all (target, side) pairs (ties: the first in candidate order). ``calibrate_fea``
(the same seeds) scores only the FCN's goal rules (:data:`FEA_SELECTORS`), the data the
task-level Fea^t calibration of the checkpoint is fitted on (:func:`fit_from_records`, item
4). ``evaluate`` scores the decided rules and every other selector (:func:`evaluate_selectors`)
on evaluation seeds -- and, where the checkpoint has a calibration for the world, the FCN
rules again with calibrated Fea^t through the planner (``<selector>_cal``: the F that
``grop_calibrated``'s U uses; same goals, so same trials).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.methods import REFINED_GOALS, SHARP_GOALS
from grop_drake.evaluation.tasks import MIN_ROOT_SEED, TaskSpec, seed_of
from grop_drake.feasibility.calibration import (
    FeaCalibration,
    FeaCalibrationError,
    fit_fea_calibration,
    fit_knots,
    mean_abs_error,
)
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import (
    GoalRule,
    HeatmapGoals,
    PlannerConfig,
    RandomCloseGoals,
    StandoffGoals,
    goal_rule_key,
)
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import GroundTruthEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.world.navigation import NavigationError

__all__ = ["BEST_NO_LEARNING", "CALIBRATED_SUFFIX", "CALIBRATION_MODES", "CLASSES",
           "END_SEAT_DISTANCE", "FEA_SELECTORS", "MC_TRIALS", "MODES", "REFINE_RADII",
           "REFINE_STEP", "RIVALS_TAG",
           "STANDOFF_CANDIDATES", "Decision", "RivalsUnit", "Selector", "calibrated_fea_errors",
           "calibrated_selectors", "calibration_selectors", "clustered_mean", "decide",
           "evaluate_selectors", "fea_diagnostics", "fit_calibrations", "fit_from_records",
           "rivals_key", "run_rivals_unit", "side_class", "standoff_name"]

RIVALS_TAG = 0x41FA15
MC_TAG = 0x3C0A1
MODES = ("calibrate", "calibrate_fea", "evaluate")
#: The modes that run on calibration seeds.
CALIBRATION_MODES = ("calibrate", "calibrate_fea")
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
#: The no-learning selector the learned and simulated ones are also compared with (fixed with
#: the procedure: the refined IRM, GROP-IRM's goal rule).
BEST_NO_LEARNING = "irm_refined"
#: The FCN's goal rules whose Fea^t gets a task-level calibration (item 4): Smp (``grop``),
#: the argmax (``grop_sharp``, ``grop_calibrated``) and the refined argmax (``grop_refined``).
FEA_SELECTORS = {"fcn_smp": HeatmapGoals(), "fcn_argmax": SHARP_GOALS,
                 "fcn_refined": REFINED_GOALS}
#: ``<selector><suffix>``: the same rule planned with calibrated Fea^t (evaluate mode).
CALIBRATED_SUFFIX = "_cal"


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
class Selector:
    """One goal selector: a Psi, a goal rule, and whether its Fea^t is calibrated."""

    name: str
    psi: str
    goals: GoalRule
    calibrated: bool = False

    def config(self) -> PlannerConfig:
        return PlannerConfig(name=self.name, goals=self.goals, calibrated_fea=self.calibrated)


@dataclass(frozen=True)
class RivalsUnit:
    """Plain-data work unit: one task's selectors and their scoring.

    ``calibrated``: the :data:`FEA_SELECTORS` to plan again with calibrated Fea^t (evaluate
    mode; the checkpoint must have a calibration for each in the world)."""

    scenario_yaml: str
    checkpoint: CheckpointRef
    task: TaskSpec
    trials: int
    mode: str
    decision: Decision | None = None
    calibrated: tuple[str, ...] = ()
    judge: Judge = KINEMATIC

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mode == "evaluate" and self.decision is None:
            raise ValueError("evaluate needs the calibrated Decision")
        unknown = set(self.calibrated) - set(FEA_SELECTORS)
        if unknown or (self.calibrated and self.mode != "evaluate"):
            raise ValueError(f"calibrated: evaluate mode, names of {sorted(FEA_SELECTORS)}; "
                             f"got {self.calibrated} in {self.mode}")


def rivals_key(task_index: int) -> str:
    return f"rivals/{int(task_index)}"


def side_class(table, target: np.ndarray, side: str) -> str:
    """``end_seat`` (within :data:`END_SEAT_DISTANCE` of a table end), else ``own_interior``
    (the side of the target's nearest long edge) or ``far_side``."""
    if table.half[0] - abs(float(target[0]) - table.center[0]) < END_SEAT_DISTANCE:
        return "end_seat"
    return "own_interior" if table.side_of(target) == side else "far_side"


def _selectors(mode: str, decision: Decision | None, calibrated: Sequence[str] = ()
               ) -> list[Selector]:
    """The mode's selectors."""
    if mode == "calibrate":
        out = [Selector(standoff_name(r), "uniform", r) for r in STANDOFF_CANDIDATES]
        for psi in ("fcn", "irm"):
            out += [Selector(f"{psi}_refine_{r:.4f}", psi, _refined(r)) for r in REFINE_RADII]
        return out
    if mode == "calibrate_fea":
        return [Selector(name, "fcn", rule) for name, rule in FEA_SELECTORS.items()]
    out = [Selector("uniform_close", "uniform", RandomCloseGoals()),
           Selector("standoff", "uniform", decision.standoff),
           Selector("fcn_smp", "fcn", HeatmapGoals()),
           Selector("fcn_argmax", "fcn", HeatmapGoals(math.inf)),
           Selector("fcn_refined", "fcn", _refined(decision.fcn_refine)),
           Selector("irm_argmax", "irm", HeatmapGoals(math.inf)),
           Selector("irm_refined", "irm", _refined(decision.irm_refine))]
    out += [Selector(f"mc{k}_argmax", f"mc{k}", HeatmapGoals(math.inf)) for k in MC_TRIALS]
    rules = {sel.name: sel.goals for sel in out}
    out += [Selector(name + CALIBRATED_SUFFIX, "fcn", rules[name], calibrated=True)
            for name in calibrated]
    return out


def _evaluator(psi: str, context: Context, task: TaskSpec, judge: Judge):
    if psi == "fcn":
        return context.fcn_evaluator()
    if psi == "irm":
        return context.irm_evaluator()
    if psi == "uniform":
        return context.uniform_evaluator()
    k = int(psi[2:])
    return GroundTruthEvaluator(context.world, k, seed_of(MC_TAG, *task.seed_key), judge)


def run_rivals_unit(unit: RivalsUnit) -> list[tuple[str, dict]]:
    """Worker entry point: per (target, side), every selector's goal, Fea^t and true success;
    per target, every Psi's and selector's seconds."""
    t0 = time.perf_counter()
    task = unit.task
    context = Context.get(unit.scenario_yaml, task.environment_json, unit.checkpoint,
                          judge=unit.judge)
    world = context.world
    table = world.environment.table
    cost = CostModel.from_scenario(context.scenario)
    selectors = _selectors(unit.mode, unit.decision, unit.calibrated)
    sides_out, targets_out = [], []
    for j, (name, target) in enumerate(task.target_map().items()):
        geometry = LocationGeometry(world, {name: target})
        description = TaskDescription.for_targets((name,))
        psi_s: dict[str, float] = {}
        node_s = 0.0
        evaluators = {}
        for psi in dict.fromkeys(sel.psi for sel in selectors):
            ev = evaluators[psi] = _evaluator(psi, context, task, unit.judge)
            start = time.perf_counter()
            ev.heatmap(target)
            psi_s[psi] = time.perf_counter() - start
            node_s += float(getattr(ev, "node_seconds", 0.0))
        picks, select_s = {}, {}
        for sel in selectors:
            planner = Grop(evaluators[sel.psi], cost, sel.config(), task.plan_seed)
            start = time.perf_counter()
            result = planner.plan(description, geometry)
            select_s[sel.name] = time.perf_counter() - start
            picks[sel.name] = result
        targets_out.append({"target": name, "psi_s": {k: round(v, 5) for k, v in psi_s.items()},
                            "irm_node_s": round(node_s, 4),
                            "select_s": {k: round(v, 5) for k, v in select_s.items()}})
        for s, side in enumerate(SIDES):
            if geometry.region(Location.near(name, side)).is_empty:
                continue
            memo: dict[bytes, dict[str, int]] = {}
            rows = {}
            for sel in (s.name for s in selectors):
                goal = picks[sel].side_goals[(name, side)]
                key = goal.tobytes()
                if key not in memo:
                    memo[key] = _score_goal(unit, world, target, goal, (j, s))
                rows[sel] = {"goal": np.round(goal, 4).tolist(),
                             "fea": round(float(picks[sel].side_feasibility[(name, side)]), 6),
                             **memo[key]}
            sides_out.append({"target": name, "side": side,
                              "class": side_class(table, target, side), "selectors": rows})
    return [(rivals_key(task.index), {"task": task.index, "env_index": task.env_index,
                                      "root_seed": task.seed_key[1],
                                      "mode": unit.mode, "trials": unit.trials,
                                      "judge": unit.judge.name,
                                      "sides": sides_out, "targets": targets_out,
                                      "unit_s": round(time.perf_counter() - t0, 3)})]


def _score_goal(unit: RivalsUnit, world, target, goal, index: tuple[int, int]) -> dict:
    """``wins`` of ``unit.trials`` fresh trials at one goal, decided by the unit's judge
    (and ``kinematic_wins`` on the same draws when the judge reports it)."""
    wins = kinematic = 0
    for k in range(unit.trials):
        with contextlib.suppress(NavigationError):  # off the map: a failure
            out = unit.judge.trial(world, target, goal,
                                   (RIVALS_TAG, *unit.task.seed_key, *index, k))
            wins += bool(out.success)
            kinematic += bool(out.kinematic_success)
    return {"wins": wins, **({"kinematic_wins": kinematic} if unit.judge.reports_kinematic
                             else {})}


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


def psi_of_selectors(mode: str, decision: Decision | None, calibrated: Sequence[str] = ()
                     ) -> dict[str, str]:
    """Selector name -> its Psi's name."""
    return {sel.name: sel.psi for sel in _selectors(mode, decision, calibrated)}


def calibrated_selectors(decision: Decision, find: Callable[[str], FeaCalibration | None]
                         ) -> tuple[str, ...]:
    """The :data:`FEA_SELECTORS` whose evaluation rule has a calibration (``find``: goal-rule
    key -> the checkpoint's entry in this world, or None): those the evaluation also plans
    with calibrated Fea^t."""
    rules = {sel.name: sel.goals for sel in _selectors("evaluate", decision)}
    return tuple(n for n in FEA_SELECTORS if find(goal_rule_key(rules[n])) is not None)


def calibration_selectors(decision: Decision) -> dict[str, Selector]:
    """Evaluation selector -> the calibrate mode's selector that is the same rule."""
    out = {}
    for psi, radius in (("fcn", decision.fcn_refine), ("irm", decision.irm_refine)):
        out[f"{psi}_argmax"] = Selector(f"{psi}_refine_0.0000", psi, HeatmapGoals(math.inf))
        out[f"{psi}_refined"] = Selector(f"{psi}_refine_{radius:.4f}", psi, _refined(radius))
    return out


def fit_calibrations(records: Sequence[Mapping[str, Any]], mode: str,
                     decision: Decision | None, world_sha256: str) -> dict[str, FeaCalibration]:
    """Per evaluation selector, its Fea^t calibration fitted on a calibration run's records
    (``calibrate``: the FCN's and the IRM's argmax and refined rules, reported by the
    study; ``calibrate_fea``: :data:`FEA_SELECTORS`, the entries of the checkpoint's file)."""
    if mode == "calibrate_fea":
        pairs = {name: (name, rule) for name, rule in FEA_SELECTORS.items()}
    elif mode == "calibrate":
        pairs = {name: (sel.name, sel.goals)
                 for name, sel in calibration_selectors(decision).items()}
    else:
        raise FeaCalibrationError(f"a calibration is fitted on calibration records, not on a "
                                  f"{mode!r} run")
    return {name: fit_from_records(records, sel, goals, world_sha256)
            for name, (sel, goals) in pairs.items()}


def _calibration_pairs(records: Sequence[Mapping[str, Any]], selector: str
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(raw Fea^t, truth, task) of ``selector`` over calibration records only.

    Raises:
        FeaCalibrationError: a record of an evaluation run (its mode or its root seed): a
            calibration is never fitted on evaluation seeds.
    """
    fea, truth, task = [], [], []
    for rec in records:
        seed = rec.get("root_seed")
        if rec.get("mode") not in CALIBRATION_MODES or seed is None or seed < MIN_ROOT_SEED:
            raise FeaCalibrationError(
                f"task {rec.get('task')}: a {rec.get('mode')!r} record with root seed {seed}; "
                f"a Fea^t calibration is fitted on calibration records only (modes "
                f"{CALIBRATION_MODES}, root seeds >= {MIN_ROOT_SEED})")
        for side in rec["sides"]:
            row = side["selectors"].get(selector)
            if row is not None:
                fea.append(row["fea"])
                truth.append(row["wins"] / rec["trials"])
                task.append(rec["task"])
    return np.asarray(fea, dtype=float), np.asarray(truth, dtype=float), np.asarray(task)


def fit_from_records(records: Sequence[Mapping[str, Any]], selector: str, goals: GoalRule,
                     world_sha256: str) -> FeaCalibration:
    """The task-level calibration of ``selector``'s Fea^t (goal rule ``goals``), fitted on
    calibration records by :func:`~grop_drake.feasibility.calibration.fit_fea_calibration`
    (the procedure of BUILD-notes.md, "An F that U can trust").

    Raises:
        FeaCalibrationError: an evaluation record among ``records``, or no pairs.
    """
    fea, truth, task = _calibration_pairs(records, selector)
    trials = sorted({int(r["trials"]) for r in records})
    seeds = sorted({int(r["root_seed"]) for r in records})
    return fit_fea_calibration(fea, truth, task, goal_rule=goal_rule_key(goals),
                               world_sha256=world_sha256, trials=trials[0] if trials else 0,
                               root_seed=seeds[0] if seeds else MIN_ROOT_SEED,
                               source=f"goal_rivals/{records[0]['mode'] if records else '-'}/"
                                      f"{selector}")


def calibrated_fea_errors(records: Sequence[Mapping[str, Any]],
                          calibrations: Mapping[str, FeaCalibration]
                          ) -> dict[str, dict[str, float]]:
    """Per selector with a calibration: mean |g(Fea^t) - truth| and its bias on ``records``
    (``g`` applied to the recorded raw Fea^t, as the planner applies it)."""
    out = {}
    for sel, calibration in calibrations.items():
        pairs = [(side["selectors"][sel]["fea"], side["selectors"][sel]["wins"] / rec["trials"])
                 for rec in records for side in rec["sides"] if sel in side["selectors"]]
        if pairs:
            mae, bias = mean_abs_error(calibration, *zip(*pairs, strict=True))
            out[sel] = {"fea_abs_err": round(mae, 4), "fea_bias": round(bias, 4),
                        "n": len(pairs)}
    return out


def _binomial_mean_abs_dev(p: np.ndarray, n: int) -> np.ndarray:
    """E|Bin(n, p)/n - p| for every p."""
    k = np.arange(n + 1)
    pmf = stats.binom.pmf(k[None, :], n, p[:, None])
    return (pmf * np.abs(k[None, :] / n - p[:, None])).sum(axis=1)


def fea_diagnostics(records: Sequence[Mapping[str, Any]], selectors: Sequence[str]
                    ) -> dict[str, dict[str, float]]:
    """Why a selector's Fea^t error is what it is, per selector:

    * ``noise_floor``: the mean |truth - Fea^t| that a *perfect* Fea^t would still show,
      because the truth is a rate of ``trials`` trials (E|Bin(n, p)/n - p| at p = Fea^t);
    * ``isotonic_in_sample``: the mean error of the best monotone map of this Fea^t fitted
      on these very records (optimistic: the floor of any ``g(Fea^t)``, i.e. what the Psi's
      ranking of the goals allows, whatever the calibration data).
    """
    out = {}
    for sel in selectors:
        rows = [(side["selectors"][sel]["fea"], side["selectors"][sel]["wins"], rec["trials"])
                for rec in records for side in rec["sides"] if sel in side["selectors"]]
        if not rows:
            continue
        fea = np.clip(np.array([r[0] for r in rows], dtype=float), 0.0, 1.0)
        truth = np.array([r[1] / r[2] for r in rows])
        floor = np.concatenate([_binomial_mean_abs_dev(fea[[i for i, r in enumerate(rows)
                                                            if r[2] == n]], n)
                                for n in sorted({r[2] for r in rows})])
        x, y = fit_knots(fea, truth, "isotonic_step")
        out[sel] = {"noise_floor": round(float(floor.mean()), 4),
                    "isotonic_in_sample": round(float(np.abs(np.interp(fea, x, y)
                                                             - truth).mean()), 4),
                    "n": len(rows)}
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
