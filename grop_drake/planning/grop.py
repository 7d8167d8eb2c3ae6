"""GROP (Zhang et al., Algorithm 1): rank satisficing task plans by U(p) = R F(p) - C(p).

Line by line (``Grop.plan``)::

    3   P^t <- Plnr^t(T)                      TaskPlanner.plan(task)
    4   for p^t in P^t:
    5     X^seq <- [x^init]; tmp_f, tmp_c <- 0
    7     for <a^n_{l,l'}, a^m_{o,l'}> in p^t:
    8       IM <- image of l' (target y)         evaluator.heatmap(y) renders IM^y ...
    9       h <- Psi(IM)                        ... and runs the FCN (cached per target)
    10      tmp_f += Fea^t (Eq. 4)              fea_t(h, region(l'), n_samples, rng)
    11      x' <- Smp(l', h); X^seq += x'       smp(h, region(l'), 1, rng)  (or random)
    12      tmp_c += Cst(a^n) + Cst(a^m)        CostModel: geodesic(x_prev, x')/v + arm time
    14-17 p^m <- Plnr^m(x_i, x_{i+1})          plan_motions(): for p* only (see below)
    19-20 F, C, U                               scoring.score_plan(...)
    22    p* <- argmax U                        scoring.rank_plans(...)
    3-21  with config.search="optimize" (or "clingo"): computed without enumeration, the exact
          solver (or clingo) optimises the same per-pair terms (planning/optimize.py);
          4-21 then score its improving plans

Eq. 1 and the ranking live in :mod:`~grop_drake.planning.scoring`, the value objects this
planner returns (``PairScore``, ``ScoredPlan``, ``TaskMotionPlan``, ``GropResult``) in
:mod:`~grop_drake.planning.plans`.

Design decisions (also in BUILD-notes.md):

* Loads at the loading table count as pairs of feasibility ``load_feasibility`` (1.0: the
  paper assumes no manipulation noise and its tables only evaluate unloading), with the
  constant load cost of the CostModel. Every plan has the same loads, so neither changes a
  ranking.
* ``feasibility_combination="sum"`` (default; Algorithm 1's ``tmp_f += Fea^t``): with loads
  at 1, ``F = #loads + sum of unload Fea^t`` is the expected number of successful pairs, so
  ``R F`` rewards every expected completed seat with R. ``"product"`` makes F the probability
  that *all* pairs succeed (all-or-nothing). The experiments use ``"sum"``.
* Fea^t, the goal x' and the manipulation cost depend only on ``(target, side)`` and the
  navigation cost only on consecutive goals, so they are computed once per call and shared
  by all plans: 48 three-object plans cost three heatmaps (one per target), six Fea^t, six
  goal samples, six nominal unload motions and a few distance fields.
* Lines 14-17 (motion plans) do not change U (the navigation cost is the geodesic length the
  path planner realises), so base paths and arm trajectories are planned for p* only;
  :func:`plan_motions` computes them for any other scored plan on demand. The arm motions
  are the nominal unloads the costs already planned; the base paths are planned on first
  use of :attr:`TaskMotionPlan.base_paths` (an evaluation that only executes p* never
  needs them: each drive is planned again from where the robot really is).
* ``config.calibrated_fea`` (``grop_calibrated``): every unload's Fea^t goes through the
  Psi's task-level calibration ``g`` (:mod:`~grop_drake.feasibility.calibration`, fitted on
  calibration seeds for this checkpoint, world and goal rule) before it enters F and U; the
  goals do not change (``g`` is monotone and applied after the goal is chosen).
* Everything random comes from ``seed`` and ids: Fea^t's samples and the goal of
  ``near(t, side)`` use ``SeedSequence((seed, tag, *target_key(t), crc32(side)))``.
* Baselines are this class with another :class:`~grop_drake.planning.config.PlannerConfig`
  (the presets are :data:`grop_drake.evaluation.methods.METHODS`): ``objective``
  (``utility``: U; ``cost``: -C; ``feasibility``: F; ``none``: 0), ``goals``
  (:class:`~grop_drake.planning.config.HeatmapGoals`: Smp, the paper's ``power=1`` or a
  sharper one; :class:`~grop_drake.planning.config.RandomCloseGoals`: a random obstacle-free
  pose close to the target) and ``tie_break`` (``first`` or a seeded ``random`` permutation).
  With random goals, Fea^t stays the paper's Eq. 4 with Smp proportional to h (FCN-Planning
  "is the same as GROP except that the heatmap is not used for selecting goals").
"""

from __future__ import annotations

import math
import time
import zlib
from types import MappingProxyType

import numpy as np

from grop_drake.feasibility.calibration import FeaCalibration, FeaCalibrationError
from grop_drake.feasibility.heatmap import Heatmap, fea_t, smp
from grop_drake.planning.config import (
    HeatmapGoals,
    PlannerConfig,
    StandoffGoals,
    goal_rule_key,
)
from grop_drake.planning.costs import CostModel, NominalUnloads, pose_key
from grop_drake.planning.evaluators import FeasibilityEvaluator
from grop_drake.planning.goals.refine import refine_goal
from grop_drake.planning.goals.standoff import standoff_goal
from grop_drake.planning.locations import LocationGeometry, Region
from grop_drake.planning.optimize import optimized_plans
from grop_drake.planning.plans import GropResult, PairScore, ScoredPlan, TaskMotionPlan
from grop_drake.planning.scoring import objective_value, rank_plans, score_plan
from grop_drake.planning.targets import target_key
from grop_drake.task_planning import (
    ActionPair,
    Load,
    Location,
    TaskDescription,
    TaskDescriptionError,
    TaskPlan,
    TaskPlanner,
)
from grop_drake.task_planning.optimizer import OptimizingTaskPlanner
from grop_drake.trials.trial import facing_heading

__all__ = ["Grop", "plan_motions"]

_FEA_TAG = 0xFEA7
_GOAL_TAG = 0x60A1
#: At most this many random close candidates get the exact-footprint check.
_MAX_FOOTPRINT_CHECKS = 64


# ---------------------------------------------------------------------------------- planner
class Grop:
    """The GROP planner and, with another configuration, its baselines.

    Args:
        evaluator: Psi (a :class:`~grop_drake.planning.evaluators.FeasibilityEvaluator`);
            None when every :meth:`plan` call brings its own (e.g. heatmaps arriving on a
            Drake input port).
        cost_model: Cst (default ``CostModel()``; use ``CostModel.from_scenario``).
        config: Objective, goal rule, R, N, ... (default: GROP as in the paper).
        seed: Seeds Fea^t's samples, the goals and random tie breaks.
        task_planner: Plnr^t (default ``TaskPlanner()``).
    """

    def __init__(self, evaluator: FeasibilityEvaluator | None = None,
                 cost_model: CostModel | None = None, config: PlannerConfig | None = None,
                 seed: int = 0, task_planner: TaskPlanner | None = None):
        config = config if config is not None else PlannerConfig()
        if not isinstance(config, PlannerConfig):
            raise TypeError(f"config must be a PlannerConfig, got {type(config).__name__}")
        self.config = config
        self.task_planner = task_planner if task_planner is not None else TaskPlanner()
        self.evaluator = evaluator
        self.cost_model = cost_model if cost_model is not None else CostModel()
        self.seed = int(seed)
        self._nominal: dict[int, NominalUnloads] = {}

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def R(self) -> float:
        return self.config.R

    def __repr__(self) -> str:
        c = self.config
        return (f"Grop({c.name}: objective={c.objective}, goals={c.goals}, "
                f"F={c.feasibility_combination}, R={c.R:g}, N={c.n_samples}, "
                f"seed={self.seed})")

    def _task_plans(self, task: TaskDescription) -> list[TaskPlan]:
        """Algorithm 1 line 3, bounded by ``config.max_plans``.

        Raises:
            TaskDescriptionError: the task has more satisficing plans than the bound.
        """
        limit = self.config.max_plans
        plans = list(self.task_planner.first_plans(task, limit + 1))
        if len(plans) > limit:
            raise TaskDescriptionError(
                f"the task has more than {limit} satisficing plans ({len(task.objects)} "
                f"objects: n! 2^n plans); plan fewer objects at once or raise max_plans")
        return sorted(plans, key=TaskPlan.sort_key)

    def _optimizer(self) -> OptimizingTaskPlanner:
        """Plnr^t as an optimiser, with the same pruning options as the enumerating one."""
        tp = self.task_planner
        return OptimizingTaskPlanner(self.config.plan_time_limit,
                                     canonical_visit_order=tp.canonical_visit_order,
                                     greedy_loading=tp.greedy_loading,
                                     exact=self.config.search == "optimize")

    def nominal_unloads(self, geometry: LocationGeometry) -> NominalUnloads:
        """The (cached) noise-free unload planner of the geometry's world."""
        key = id(geometry.world)
        hit = self._nominal.get(key)
        if hit is None or hit.source is not geometry.world:
            hit = self._nominal[key] = NominalUnloads(geometry.world)
        return hit

    def plan(self, task: TaskDescription, geometry: LocationGeometry,
             x_init: np.ndarray | None = None,
             evaluator: FeasibilityEvaluator | None = None) -> GropResult:
        """Algorithm 1: all satisficing plans, scored and ranked, and p*'s motion plan.

        Args:
            task: The task description T (target names must be keys of
                ``geometry.targets``).
            geometry: The location binding of the environment.
            x_init: The robot's initial pose (default ``geometry.x_init``).
            evaluator: Psi for this call (default: the planner's).

        Returns:
            The :class:`GropResult`.

        Raises:
            ValueError: no evaluator (neither here nor at construction).
            TaskDescriptionError: more than ``config.max_plans`` task plans.
        """
        t0 = time.perf_counter()
        evaluator = evaluator if evaluator is not None else self.evaluator
        if evaluator is None:
            raise ValueError("Grop.plan needs a feasibility evaluator (Psi)")
        if x_init is not None:
            geometry = geometry.with_start(x_init)
        feas0 = float(getattr(evaluator, "seconds", 0.0))
        search = None
        if self.config.search != "enumerate":
            # Lines 3-21 computed without enumeration: clingo optimises the sum of the same
            # per-pair terms (planning/optimize.py); lines 4-21 below then score only the
            # improving plans it found, so U, F and C are exact, not the integer weights.
            session = _Session(self, geometry, evaluator)
            plans, search = optimized_plans(task, session, self._optimizer(), geometry.x_init)
            tp_seconds = search.search_s
        else:
            plans = self._task_plans(task)  # line 3 (refuses too many plans before any work)
            tp_seconds = time.perf_counter() - t0
            session = _Session(self, geometry, evaluator)
        pair_scores = []
        for p in plans:  # line 4
            x_prev = geometry.x_init  # line 5: X^seq = [x^init]
            scores = []
            for pair in p.pairs:  # line 7
                ps = session.evaluate(pair, x_prev)  # lines 8-12
                scores.append(ps)
                if ps.goal is not None:
                    x_prev = ps.goal
            pair_scores.append(tuple(scores))
        t_eval = time.perf_counter()
        c = self.config
        totals = [score_plan([s.feasibility for s in ps], [s.cost for s in ps], c.R,
                             c.feasibility_combination) for ps in pair_scores]  # 19-20
        scored = [ScoredPlan(i, p, ps, sc, objective_value(sc, c.objective))
                  for i, (p, ps, sc) in enumerate(zip(plans, pair_scores, totals, strict=True))]
        order = rank_plans(totals, c.objective, c.tie_break, self.seed)  # line 22
        ranked = tuple(scored[i] for i in order)
        t_score = time.perf_counter()
        best = plan_motions(geometry, ranked[0], self.nominal_unloads(geometry))  # 14-17 for p*
        t_end = time.perf_counter()
        feasibility = float(getattr(evaluator, "seconds", 0.0)) - feas0
        total = t_end - t0
        timings = {"task_planning": tp_seconds, "feasibility": feasibility,
                   "evaluation": t_eval - t0 - tp_seconds - feasibility,
                   "scoring": t_score - t_eval,
                   "motion": t_end - t_score, "total": total,
                   "total_excl_feasibility": total - feasibility}
        return GropResult(self.name, ranked, best, MappingProxyType(dict(session.heatmaps)),
                          MappingProxyType(dict(session.regions)),
                          MappingProxyType(dict(session.fea)),
                          MappingProxyType(dict(session.goals)), MappingProxyType(timings),
                          search)


def plan_motions(geometry: LocationGeometry, scored: ScoredPlan,
               nominal: NominalUnloads | None = None) -> TaskMotionPlan:
    """Algorithm 1, lines 14-17: arm motion per unload, base paths between consecutive goals
    (planned when :attr:`TaskMotionPlan.base_paths` is first read).

    Args:
        geometry: The location binding (its navigator plans the base paths).
        scored: The scored plan (its goals).
        nominal: The noise-free unload planner (default: a new one for the world).
    """
    nominal = nominal if nominal is not None else NominalUnloads(geometry.world)
    arms = tuple(nominal(ps.target, ps.goal) if ps.is_unload and ps.goal is not None else None
                 for ps in scored.pairs)
    return TaskMotionPlan(scored, arms, geometry.navigator, np.array(geometry.x_init))


class _Session:
    """Per-call caches: heatmaps per target, regions/Fea^t/goals/costs per (target, side),
    distances per (source, goal)."""

    def __init__(self, grop: Grop, geometry: LocationGeometry, evaluator: FeasibilityEvaluator):
        self.grop = grop
        self.geometry = geometry
        self.evaluator = evaluator
        self.heatmaps: dict[str, Heatmap] = {}
        self.regions: dict[tuple[str, str], Region] = {}
        self.fea: dict[tuple[str, str], float] = {}
        self.goals: dict[tuple[str, str], np.ndarray | None] = {}
        self.goal_fea: dict[tuple[str, str], float] = {}
        self.manip: dict[tuple[str, str], float] = {}
        self._dist: dict[tuple, float] = {}
        self._nominal = grop.nominal_unloads(geometry) if grop.cost_model.plans_unloads \
            else None
        #: g of ``config.calibrated_fea`` (None: Fea^t as Psi gives it).
        self.calibration = (_fea_calibration(grop.config, evaluator)
                            if grop.config.calibrated_fea else None)

    def _rng(self, tag: int, target: np.ndarray, side: str) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(
            (self.grop.seed, tag, *target_key(target), zlib.crc32(side.encode()))))

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        key = (pose_key(a)[:2], pose_key(b)[:2])
        hit = self._dist.get(key)
        if hit is None:
            hit = self._dist[key] = self.geometry.distance(a, b)
        return hit

    def nav_cost(self, pair: ActionPair, x_prev: np.ndarray, goal: np.ndarray | None) -> float:
        if pair.navigate.is_stay:
            return 0.0
        if goal is None:
            return math.inf
        return self.grop.cost_model.navigation_cost(self.distance(x_prev, goal))

    def evaluate(self, pair: ActionPair, x_prev: np.ndarray) -> PairScore:
        manipulation = pair.manipulate
        if isinstance(manipulation, Load):
            goal = self.geometry.region(pair.location).poses[0]
            return PairScore(pair, self.grop.config.load_feasibility, goal,
                             self.nav_cost(pair, x_prev, goal), self.grop.cost_model.load_cost())
        key = (manipulation.target, pair.location.side)
        if key not in self.fea:
            self._evaluate_side(pair.location, key)
        goal = self.goals[key]
        return PairScore(pair, self.fea[key], goal, self.nav_cost(pair, x_prev, goal),
                         self.manip[key], self.goal_fea[key],
                         self.geometry.target_position(manipulation.target))

    def _evaluate_side(self, location: Location, key: tuple[str, str]) -> None:
        grop, geometry = self.grop, self.geometry
        name, side = key
        target = geometry.target_position(name)
        region = self.regions[key] = geometry.region(location)
        if name not in self.heatmaps:
            self.heatmaps[name] = self.evaluator.heatmap(target)  # lines 8-9
        h = self.heatmaps[name]
        if region.is_empty:
            self.fea[key], self.goals[key], self.goal_fea[key] = 0.0, None, 0.0
            self.manip[key] = grop.cost_model.unload_cost(None)
            return
        goals = grop.config.goals
        if isinstance(goals, StandoffGoals) or (isinstance(goals, HeatmapGoals)
                                                and goals.refines):
            # One deterministic goal off the grid: Fea^t is Psi's value there (the expected
            # success of the goal actually chosen, as for every selector).
            goal, fea = _off_grid_goal(h, geometry, location, goals)
            self.fea[key] = self._calibrated(fea)
            self._finish_side(key, target, h, goal)
            return
        # Eq. 4 with the sampler that picks the goal (the paper's Smp when goals are random).
        sampler = goals if isinstance(goals, HeatmapGoals) else HeatmapGoals()
        self.fea[key] = self._calibrated(fea_t(
            h, region.xy, grop.config.n_samples, self._rng(_FEA_TAG, target, side),
            power=sampler.power, smooth_sigma=sampler.smooth_sigma))  # line 10 (Eq. 4)
        rng = self._rng(_GOAL_TAG, target, side)
        if isinstance(goals, HeatmapGoals):  # line 11: x' = Smp(l', h)
            xy = smp(h, region.xy, 1, rng, power=goals.power,
                     smooth_sigma=goals.smooth_sigma)[0]
            goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
        else:
            radius = (goals.reach_radius if goals.reach_radius is not None
                      else geometry.scenario.baselines.reach_radius)
            goal = _random_close_goal(geometry, location, radius, rng)
        self._finish_side(key, target, h, goal)

    def _calibrated(self, fea: float) -> float:
        """Fea^t as U uses it: ``g(Fea^t)`` when the configuration calibrates, else itself."""
        return fea if self.calibration is None else self.calibration(fea)

    def _finish_side(self, key: tuple[str, str], target: np.ndarray, h: Heatmap,
                     goal: np.ndarray) -> None:
        self.goals[key] = goal
        self.goal_fea[key] = float(h.fea_m(goal[:2]))
        nominal = self._nominal(target, goal) if self._nominal is not None else None
        self.manip[key] = self.grop.cost_model.unload_cost(nominal)


def _fea_calibration(config: PlannerConfig, evaluator: FeasibilityEvaluator) -> FeaCalibration:
    """The calibration ``config.calibrated_fea`` asks for: the evaluator's, for the goal rule.

    Raises:
        FeaCalibrationError: the evaluator has none (only a checkpoint's FCN evaluator can),
            or none for this goal rule and world.
    """
    lookup = getattr(evaluator, "fea_calibration", None)
    if lookup is None:
        raise FeaCalibrationError(
            f"{config.name} plans with calibrated Fea^t (calibrated_fea=True), but its Psi "
            f"({type(evaluator).__name__}) has no task-level calibration: only an FCN "
            f"evaluator of a checkpoint with a calibration file has")
    return lookup(goal_rule_key(config.goals))


def _off_grid_goal(h: Heatmap, geometry: LocationGeometry, location: Location,
                   goals: HeatmapGoals | StandoffGoals) -> tuple[np.ndarray, float]:
    """The goal of a standoff or refined-argmax rule for a non-empty region, and its Fea^t."""
    if isinstance(goals, StandoffGoals):
        goal = standoff_goal(geometry, location, goals)
        return goal, float(h.fea_m(goal[:2]))
    return refine_goal(h, geometry, location, goals)


def _random_close_goal(geometry: LocationGeometry, location: Location, reach_radius: float,
                       rng: np.random.Generator) -> np.ndarray:
    """The baselines' goal: a random obstacle-free pose of ``near(t, side)`` close to ``t``.

    "Close": base centre within ``reach_radius`` of the target; "obstacle-free": a cell of the
    region (free in the un-inflated map) whose exact base footprint (arm in carry) is
    collision-free.
    Candidates within the radius are tried in a seeded random order; if none passes, the
    remaining candidates are tried nearest first; if still none, the nearest candidate.
    """
    region = geometry.region(location)
    d = np.linalg.norm(region.xy - region.target[:2], axis=1)
    close = np.flatnonzero(d <= reach_radius)
    rest = np.setdiff1d(np.argsort(d, kind="stable"), close, assume_unique=True)
    rest = rest[np.argsort(d[rest], kind="stable")]
    order = np.concatenate([rng.permutation(close), rest]).astype(int)
    for k in order[:_MAX_FOOTPRINT_CHECKS]:
        if geometry.pose_free(region.poses[k]):
            return np.array(region.poses[k])
    return np.array(region.poses[int(np.argmin(d))])
