"""What a planning call returns: the evaluated pairs, the scored plans, p*'s task-motion
plan and the whole result (typed, immutable value objects; :class:`~grop_drake.planning.grop.Grop`
builds them, execution, the Drake systems and the studies read them).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.planning.locations import Region
from grop_drake.planning.optimize import SearchSummary
from grop_drake.planning.scoring import PlanScore
from grop_drake.task_planning import ActionPair, TaskPlan, Unload
from grop_drake.trials.trial import TrialOutcome
from grop_drake.world.navigation import Navigator, Path2D

__all__ = ["GropResult", "PairScore", "ScoredPlan", "TaskMotionPlan"]


def _fmt_xy(p: np.ndarray | None) -> str:
    return "-" if p is None else f"({p[0]:.2f},{p[1]:.2f})"


@dataclass(frozen=True, eq=False)
class PairScore:
    """One evaluated action pair <a^n_{l,l'}, a^m_{o,l'}>.

    Attributes:
        pair: The task-level pair.
        feasibility: Fea^t (Eq. 4) for unloads, ``load_feasibility`` for loads.
        goal: The navigation goal x' [x, y, theta] (None: no candidate pose at l').
        nav_cost: Cst(Plnr^m(a^n)) in seconds (0 for ``stay``).
        manip_cost: Cst(Plnr^m(a^m)) in seconds.
        goal_feasibility: Fea^m(x', y) (Eq. 2) at the chosen goal (1 for loads).
        target: The unloading target y (None for loads).
    """

    pair: ActionPair
    feasibility: float
    goal: np.ndarray | None
    nav_cost: float
    manip_cost: float
    goal_feasibility: float = 1.0
    target: np.ndarray | None = None

    @property
    def cost(self) -> float:
        return self.nav_cost + self.manip_cost

    @property
    def is_unload(self) -> bool:
        return isinstance(self.pair.manipulate, Unload)

    def __repr__(self) -> str:
        return (f"{self.pair.manipulate!r}@{self.pair.location!r} Fea={self.feasibility:.3f} "
                f"x'={_fmt_xy(self.goal)} c={self.nav_cost:.1f}+{self.manip_cost:.1f}")


@dataclass(frozen=True, eq=False)
class ScoredPlan:
    """A task plan with its per-pair evaluation and score.

    Attributes:
        index: Position in the task planner's list of plans.
        plan: The task plan p^t.
        pairs: One PairScore per action pair.
        score: F, C, U.
        objective: The value the planner ranked by.
    """

    index: int
    plan: TaskPlan
    pairs: tuple[PairScore, ...]
    score: PlanScore
    objective: float

    @property
    def F(self) -> float:
        return self.score.F

    @property
    def C(self) -> float:
        return self.score.C

    @property
    def U(self) -> float:
        return self.score.U

    @property
    def unload_sides(self) -> tuple[tuple[str, str], ...]:
        """(target, side) of the unloads, in execution order."""
        return tuple((p.manipulate.target, p.location.side) for p in self.plan.unload_pairs)

    def summary(self) -> str:
        """The unload sequence, e.g. ``t2:S t1:N t3:S``."""
        return " ".join(f"{t}:{s[0].upper()}" for t, s in self.unload_sides)

    def __repr__(self) -> str:
        return (f"ScoredPlan(#{self.index} U={self.U:.2f} F={self.F:.3f} C={self.C:.2f} "
                f"[{self.summary()}])")


@dataclass(frozen=True, eq=False)
class TaskMotionPlan:
    """p = <p^t, p^m>: a scored task plan and its motion plan.

    Attributes:
        scored: The scored task plan (goals, costs, feasibilities).
        arm_motions: Per pair, the nominal (noise-free) unload at the goal, whose
            ``arm_waypoints`` / ``arm_times`` are the arm trajectory (None for loads).
        navigator: Plans :attr:`base_paths`.
        x_init: Where the first pair drives from.
    """

    scored: ScoredPlan
    arm_motions: tuple[TrialOutcome | None, ...]
    navigator: Navigator
    x_init: np.ndarray

    @functools.cached_property
    def base_paths(self) -> tuple[Path2D | None, ...]:
        """Per pair, the base path from the previous goal to this goal (None for ``stay`` or
        an unreachable goal). Planned on first use: executing a plan needs only the goals
        (each drive is planned again from where the robot really is), so batch evaluations
        never pay for the paths of plans nobody draws."""
        x_prev, paths = self.x_init, []
        for ps in self.scored.pairs:
            goal = ps.goal
            if goal is None or ps.pair.navigate.is_stay:
                paths.append(None)
            else:
                paths.append(self.navigator.plan(x_prev, goal))
            if goal is not None:
                x_prev = goal
        return tuple(paths)

    @property
    def goals(self) -> tuple[np.ndarray | None, ...]:
        return tuple(p.goal for p in self.scored.pairs)

    def __repr__(self) -> str:
        n = sum(p is not None for p in self.base_paths)
        length = sum(p.length for p in self.base_paths if p is not None)
        arms = sum(a is not None and a.success for a in self.arm_motions)
        return f"TaskMotionPlan({self.scored!r}, {n} paths {length:.1f} m, {arms} arm plans)"


@dataclass(frozen=True, eq=False)
class GropResult:
    """Everything one planning call produced.

    Attributes:
        method: The planner's name (``grop``, ``petlon``, ...).
        ranked: All scored plans, best first.
        best: p*, the best task-motion plan.
        heatmaps: Target name -> h^y.
        regions: (target, side) -> the candidate region of ``near(target, side)``.
        side_feasibility: (target, side) -> Fea^t.
        side_goals: (target, side) -> x' (None: empty region).
        timings: Seconds per phase: ``task_planning``, ``feasibility`` (one-off heatmap
            work: render + network, or trials), ``evaluation`` (Fea^t, goals, costs),
            ``scoring``, ``motion`` (p*'s arm motions; base paths are lazy), ``total``,
            ``total_excl_feasibility``.
        search: How the optimising search ended (``config.search`` not ``enumerate``; its
            ``ranked`` holds only the improving plans the search found), else None.
    """

    method: str
    ranked: tuple[ScoredPlan, ...]
    best: TaskMotionPlan
    heatmaps: Mapping[str, Heatmap]
    regions: Mapping[tuple[str, str], Region]
    side_feasibility: Mapping[tuple[str, str], float]
    side_goals: Mapping[tuple[str, str], np.ndarray | None]
    timings: Mapping[str, float] = field(default_factory=dict)
    search: SearchSummary | None = None

    @property
    def best_plan(self) -> ScoredPlan:
        return self.ranked[0]

    @property
    def is_feasible(self) -> bool:
        """True when p* can be executed (finite cost: every pair has a reachable goal)."""
        return bool(self.ranked) and math.isfinite(self.ranked[0].C)

    def infeasible_pairs(self) -> list[str]:
        """Why p* cannot be executed: its pairs without a reachable goal (empty if it can)."""
        return [repr(ps.pair) for ps in self.ranked[0].pairs if not math.isfinite(ps.cost)]

    def __repr__(self) -> str:
        b = self.ranked[0]
        return (f"GropResult({self.method}, {len(self.ranked)} plans, best #{b.index} "
                f"U={b.U:.2f} [{b.summary()}], {self.timings.get('total', 0.0):.3f} s)")

    def table(self, top: int = 10) -> str:
        """The ranked plans as text: rank, index, F (a probability), C and U (seconds of
        execution time), unload order."""
        n = len(self.ranked)
        lines = [f"{n} task plans ({self.method}); top {min(top, n)}:",
                 f"{'rank':>4} {'plan':>5} {'F':>7} {'C [s]':>8} {'U [s]':>8}  unloads"]
        for r, s in enumerate(self.ranked[:top], 1):
            lines.append(f"{r:>4} {'#' + str(s.index):>5} {s.F:7.3f} {s.C:8.2f} {s.U:8.2f}  "
                         f"{s.summary()}")
        return "\n".join(lines)
