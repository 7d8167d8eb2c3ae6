"""The planner's configuration: one typed value carried from a command line to :class:`Grop`.

A :class:`PlannerConfig` says how a planner ranks the satisficing task plans (the objective:
GROP's U = R F - C or a baseline's), how it chooses each navigation goal (:class:`HeatmapGoals`:
Smp over the location's poses weighted by the heatmap, Algorithm 1 line 11; or
:class:`RandomCloseGoals`: the paper baselines' "randomly sampling an obstacle-free position that
is close to the unloading position"), and the constants of Eq. 1 and Eq. 4. The success bonus R
has one default, :data:`PAPER_R`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace

from grop_drake.world.robot import MAX_REACH

__all__ = ["DEFAULT_REACH_RADIUS", "FEASIBILITY_COMBINATIONS", "OBJECTIVES", "PAPER_R",
           "SEARCHES", "TIE_BREAKS", "GoalRule", "HeatmapGoals", "PlannerConfig",
           "RandomCloseGoals", "StandoffGoals", "goal_rule_key"]

#: The paper's success bonus R (Sec. V: "Reward R has a value of 40").
PAPER_R = 40.0
#: The arm's measured maximum reach (:data:`grop_drake.world.robot.MAX_REACH`): the largest
#: "close to the unloading position" that can matter (the scenarios set the baselines' own,
#: ``baselines.reach_radius``).
DEFAULT_REACH_RADIUS = MAX_REACH

FEASIBILITY_COMBINATIONS = ("sum", "product")
OBJECTIVES = ("utility", "cost", "feasibility", "none")
TIE_BREAKS = ("first", "random")
#: How p* is found: score every enumerated plan (Algorithm 1 as written) or let clingo
#: optimise the same sum of per-pair terms (grop_drake.planning.optimize).
SEARCHES = ("enumerate", "optimize", "clingo")


@dataclass(frozen=True)
class HeatmapGoals:
    """Goals drawn from the location's poses with probability proportional to ``h^power``.

    ``power = 1`` is the paper's Smp (Eq. 4's sampler); larger powers concentrate on the
    high-feasibility cells, ``power = inf`` is the argmax. With ``smooth_sigma > 0`` the
    weights come from the heatmap convolved with a Gaussian of that standard deviation (m),
    which guards the argmax against isolated spikes of the learned map (the optimizer's
    curse). Fea^t (Eq. 4) is always the expectation of h under this same distribution, so F
    is the expected success of the goal actually chosen.
    """

    power: float = 1.0
    smooth_sigma: float = 0.0
    #: Goals off the grid (argmax only): after the best cell, search the points of a lattice
    #: of pitch ``refine_step`` within ``refine_radius`` (m) of it (the side's half, exact
    #: footprint free) for the highest value of the (smoothed) map; 0: the cell itself.
    #: Fea^t is then the map's value at the refined goal (:mod:`~grop_drake.planning.goals.refine`).
    refine_radius: float = 0.0
    refine_step: float = 0.03125

    def __post_init__(self) -> None:
        if not (self.power > 0 and not math.isnan(self.power)):
            raise ValueError(f"HeatmapGoals.power must be > 0 (inf: argmax), got {self.power}")
        if not (math.isfinite(self.smooth_sigma) and self.smooth_sigma >= 0):
            raise ValueError(f"HeatmapGoals.smooth_sigma must be >= 0, got {self.smooth_sigma}")
        if not (math.isfinite(self.refine_radius) and self.refine_radius >= 0):
            raise ValueError(f"HeatmapGoals.refine_radius must be >= 0, got "
                             f"{self.refine_radius}")
        if not (math.isfinite(self.refine_step) and self.refine_step > 0):
            raise ValueError(f"HeatmapGoals.refine_step must be > 0, got {self.refine_step}")
        if self.refine_radius > 0 and not math.isinf(self.power):
            raise ValueError("HeatmapGoals.refine_radius > 0 refines the argmax: it needs "
                             "power=inf")

    @property
    def refines(self) -> bool:
        return self.refine_radius > 0


@dataclass(frozen=True)
class RandomCloseGoals:
    """The baselines' goals: a uniformly random pose of the location within ``reach_radius``
    of the target whose exact base footprint is collision-free.

    ``reach_radius=None`` (the presets) reads the scenario's ``baselines.reach_radius``, the
    world's calibrated notion of "close to the unloading position"."""

    reach_radius: float | None = None

    def __post_init__(self) -> None:
        if self.reach_radius is not None and not (math.isfinite(self.reach_radius)
                                                  and self.reach_radius > 0):
            raise ValueError(f"RandomCloseGoals.reach_radius must be > 0, got "
                             f"{self.reach_radius}")


@dataclass(frozen=True)
class StandoffGoals:
    """A no-learning goal rule: stand ``standoff`` clear of the nearest table edge in front of
    the target (:mod:`grop_drake.planning.goals.standoff`).

    The edges of a side are its long edge and, with ``ends``, the two table ends (at the
    target's y, kept in the side's half); the nearest one (foot point to target) is tried
    first. On an edge the foot point is nudged along it by ``nudge_step`` (0, +1, -1, +2, ...
    steps, at most ``max_nudge``) to the first pose, facing the target, whose exact footprint
    is collision-free, that navigation reaches from the start and from which the target is
    within the arm's reach. Fea^t is Psi's value at that goal. The defaults were chosen on
    calibration seeds by a written procedure (BUILD-notes.md, "Goal rules": 0.40 m and
    0.10 m of 5 x 2 candidates, mean true success 0.653 over 178 (target, side) pairs).
    """

    standoff: float = 0.40
    nudge_step: float = 0.10
    max_nudge: float = 0.6
    ends: bool = True

    def __post_init__(self) -> None:
        for name in ("standoff", "nudge_step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"StandoffGoals.{name} must be > 0, got {v}")
        if not (math.isfinite(self.max_nudge) and self.max_nudge >= 0):
            raise ValueError(f"StandoffGoals.max_nudge must be >= 0, got {self.max_nudge}")


#: The goal rules a planner may use.
GoalRule = HeatmapGoals | RandomCloseGoals | StandoffGoals


def _goals_json(g: GoalRule) -> dict:
    """The goal rule as plain JSON (part of :meth:`PlannerConfig.to_json`)."""
    if isinstance(g, HeatmapGoals):
        goals = {"heatmap": {"power": "inf" if math.isinf(g.power) else g.power,
                             "smooth_sigma": g.smooth_sigma}}
        if g.refines:  # only then: older stores' descriptions stay as they were
            goals["heatmap"].update(refine_radius=g.refine_radius, refine_step=g.refine_step)
        return goals
    if isinstance(g, StandoffGoals):
        return {"standoff": {"standoff": g.standoff, "nudge_step": g.nudge_step,
                             "max_nudge": g.max_nudge, "ends": g.ends}}
    return {"random_close": {"reach_radius": g.reach_radius or "scenario"}}


def goal_rule_key(goals: GoalRule) -> str:
    """The goal rule's name in a Fea^t calibration file (its JSON description, keys sorted):
    Fea^t means something else under every rule (Eq. 4's expectation for Smp, ``h`` at the
    goal for the argmax), so a calibration is fitted, and looked up, per rule."""
    return json.dumps(_goals_json(goals), sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class PlannerConfig:
    """How a planner scores, ranks and grounds task plans.

    Attributes:
        name: Reported in results (``grop``, ``petlon``, ...).
        R: Success bonus of Eq. 1 (seconds of execution time one expected success is worth).
        objective: What p* maximises: ``utility`` (U, GROP), ``cost`` (-C, PETLON),
            ``feasibility`` (F, DVH) or ``none`` (an arbitrary satisficing plan).
        goals: How each navigation goal is chosen (:class:`HeatmapGoals`,
            :class:`RandomCloseGoals` or :class:`StandoffGoals`).
        tie_break: Among equal objective values: ``first`` (planner order) or ``random`` (a
            seeded permutation).
        n_samples: N of Eq. 4.
        feasibility_combination: ``sum`` (Algorithm 1: tmp_f += Fea^t) or ``product``.
        load_feasibility: Fea^t of a load pair.
        max_plans: Most satisficing task plans a call may enumerate (n objects have
            n! 2^n plans: 5 give 3,840, 8 about 10 million); more is an error, not a hang.
        search: ``enumerate`` (score every plan; the reference), ``optimize`` (the objective's
            per-pair terms optimised over the same plans: the exact set-partitioning solver
            where it applies, clingo's anytime optimisation elsewhere) or ``clingo`` (clingo's
            anytime optimisation everywhere: the solver beside the exact one in the
            benchmarks). Both optimising searches need the ``sum`` combination, whose F is a
            sum of per-pair terms.
        plan_time_limit: ``optimize``'s anytime budget in seconds (the best plan so far when
            it ends, with a bound); None: until proven optimal.
        calibrated_fea: Fea^t of every unload through the Psi's task-level calibration
            ``g`` (:mod:`~grop_drake.feasibility.calibration`; the evaluator supplies the
            one for this checkpoint, world and goal rule), so F and U = R F - C use the
            calibrated value; False (the paper's methods): the raw Fea^t.
    """

    name: str = "grop"
    R: float = PAPER_R
    objective: str = "utility"
    goals: HeatmapGoals | RandomCloseGoals | StandoffGoals = field(
        default_factory=HeatmapGoals)
    tie_break: str = "first"
    n_samples: int = 100
    feasibility_combination: str = "sum"
    load_feasibility: float = 1.0
    max_plans: int = 100_000
    search: str = "enumerate"
    plan_time_limit: float | None = 2.0
    calibrated_fea: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.calibrated_fea, bool):
            raise ValueError(f"calibrated_fea must be True or False, got "
                             f"{self.calibrated_fea!r}")
        if not (isinstance(self.R, int | float) and math.isfinite(self.R) and self.R >= 0):
            raise ValueError(f"R must be a finite number >= 0, got {self.R!r}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        if not isinstance(self.goals, HeatmapGoals | RandomCloseGoals | StandoffGoals):
            raise ValueError(f"goals must be HeatmapGoals(...), RandomCloseGoals(...) or "
                             f"StandoffGoals(...), got {self.goals!r}")
        if self.tie_break not in TIE_BREAKS:
            raise ValueError(f"tie_break must be one of {TIE_BREAKS}, got {self.tie_break!r}")
        if not (isinstance(self.n_samples, int) and self.n_samples >= 1):
            raise ValueError(f"n_samples must be an integer >= 1, got {self.n_samples!r}")
        if self.feasibility_combination not in FEASIBILITY_COMBINATIONS:
            raise ValueError(f"feasibility_combination must be one of "
                             f"{FEASIBILITY_COMBINATIONS}, got {self.feasibility_combination!r}")
        if not (isinstance(self.max_plans, int) and self.max_plans >= 1):
            raise ValueError(f"max_plans must be an integer >= 1, got {self.max_plans!r}")
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")
        if self.search != "enumerate" and self.feasibility_combination != "sum":
            raise ValueError(f"search={self.search!r} needs feasibility_combination='sum' (a "
                             f"product of feasibilities is not a sum of per-pair terms)")
        if self.plan_time_limit is not None and not (
                isinstance(self.plan_time_limit, int | float)
                and math.isfinite(self.plan_time_limit) and self.plan_time_limit >= 0):
            raise ValueError(f"plan_time_limit must be a number >= 0 or None, got "
                             f"{self.plan_time_limit!r}")
        if not 0.0 <= self.load_feasibility <= 1.0:
            raise ValueError(f"load_feasibility must be in [0, 1], got {self.load_feasibility}")

    def replace(self, **changes) -> PlannerConfig:
        """A copy with ``changes`` (validated)."""
        return replace(self, **changes)

    def to_json(self) -> dict:
        """A plain-JSON description (for result stores and reports)."""
        return {"name": self.name, "R": self.R, "objective": self.objective,
                "goals": _goals_json(self.goals),
                "tie_break": self.tie_break, "n_samples": self.n_samples,
                "feasibility_combination": self.feasibility_combination,
                "load_feasibility": self.load_feasibility, "max_plans": self.max_plans,
                # Only when optimising, so that the enumerating configurations (and the
                # stores keyed by them) describe themselves as before.
                **({"search": self.search, "plan_time_limit": self.plan_time_limit}
                   if self.search != "enumerate" else {}),
                # Only when calibrating (the other methods' descriptions are unchanged).
                **({"calibrated_fea": True} if self.calibrated_fea else {})}
