"""Executes a task-motion plan with the trial machinery (noisy base landings, real unloads).

For each action pair, in order:

* **Load** (at the loading table): the robot drives from its current pose to the loading
  pose and lands there exactly; the load itself is assumed to succeed (the paper evaluates
  unloading only; the loading table's arm is not simulated). It takes the plan's load cost.
* **Unload**: :func:`~grop_drake.trials.trial.run_trial` from the current pose (``start`` = the
  previous landing) to the planned goal x' with the scenario's Gaussian landing noise, then
  IK + collision-free arm motion. The seat is set iff the trial succeeds (object released
  within ``unload_tolerance`` of the target). A failed unload leaves the object unplaced and
  the robot carries on with the next pair. Where the robot is afterwards:
  ``navigation_blocked`` (goal pose in collision or unreachable) -> it did not move;
  ``base_collision`` (landing pose in collision) -> it aborts at the commanded goal;
  otherwise at the landed pose x'.

A plan whose cost is not finite (some pair has no reachable goal, so U = -inf) is never run:
every action is reported ``not_executed`` and no seat is set.

Who decides an unload is a judge (:mod:`grop_drake.trials.judge`): the kinematic model by
default, or physics (:class:`grop_drake.station.physics.PhysicsJudge`: each unload simulated
from the pose the previous pair left the robot at; objects placed earlier are not in that
simulation -- the whole plan in one episode is :mod:`grop_drake.station`'s executor).

Trial ``i`` (the i-th pair) is seeded ``(seed, i)``. Total execution time = sum of driven
distances / velocity + sum of arm durations (loads: the plan's load cost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grop_drake.planning.plans import GropResult, PairScore, ScoredPlan, TaskMotionPlan
from grop_drake.task_planning import ActionPair, Load
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import FailureReason, TrialWorld
from grop_drake.world.navigation import NavigationError

__all__ = ["ExecutedAction", "ExecutionResult", "execute_load", "execute_plan", "execute_unload"]


@dataclass(frozen=True, eq=False)
class ExecutedAction:
    """One executed action pair: what was predicted and what happened.

    Attributes:
        index: Position in the plan.
        pair: The task-level pair.
        target_name: The unloading target's name (None for loads).
        target: Its world position (None for loads).
        predicted_feasibility: Fea^t the planner used (1 for loads).
        goal_feasibility: Fea^m at the planned goal.
        predicted_cost: Planned Cst(a^n) + Cst(a^m) (s).
        goal: The commanded base pose (None when the region was empty).
        start: Pose the robot started the pair from.
        landed: Where the base landed (the noisy x'; ``start`` when it did not move).
        end_pose: Where the robot is after the pair (see the module docstring).
        success: Navigation and manipulation succeeded (loads: assumed).
        reason: ``ok``, ``assumed`` (loads), ``no_goal`` or a FailureReason name in lower case.
        nav_distance: Driven distance (m).
        arm_duration: Arm time (s).
        base_path: (k, 2) driven waypoints (None when not recorded or not driven).
        arm_times: Arm trajectory times (None unless an unload succeeded).
        arm_waypoints: (k, 6) arm trajectory (None unless an unload succeeded).
        placed: Where the object was released (None unless an unload succeeded).
        kinematic_success: The kinematic verdict of the same attempt when the judge reports
            it (``both``); None otherwise.
    """

    index: int
    pair: ActionPair
    target_name: str | None
    target: np.ndarray | None
    predicted_feasibility: float
    goal_feasibility: float
    predicted_cost: float
    goal: np.ndarray | None
    start: np.ndarray
    landed: np.ndarray
    end_pose: np.ndarray
    success: bool
    reason: str
    nav_distance: float
    arm_duration: float
    base_path: np.ndarray | None = None
    arm_times: np.ndarray | None = None
    arm_waypoints: np.ndarray | None = None
    placed: np.ndarray | None = None
    kinematic_success: bool | None = None

    @property
    def is_unload(self) -> bool:
        return self.target_name is not None

    def duration(self, velocity: float) -> float:
        """Execution time of this pair (s)."""
        return self.nav_distance / velocity + self.arm_duration

    def __repr__(self) -> str:
        x = self.landed
        return (f"[{self.index}] {self.pair.manipulate!r} {self.reason} "
                f"(Fea={self.predicted_feasibility:.2f}, x'=({x[0]:.2f},{x[1]:.2f}), "
                f"{self.nav_distance:.1f} m, arm {self.arm_duration:.1f} s)")


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """The outcome of executing one plan.

    Attributes:
        method: The planner that made the plan.
        actions: Every executed pair.
        velocity: Base speed used for the execution time (m/s).
    """

    method: str
    actions: tuple[ExecutedAction, ...]
    velocity: float

    @property
    def unloads(self) -> tuple[ExecutedAction, ...]:
        return tuple(a for a in self.actions if a.is_unload)

    @property
    def seats(self) -> dict[str, bool]:
        """Target name -> whether its seat is set."""
        return {a.target_name: a.success for a in self.unloads}

    @property
    def completion_rate(self) -> float:
        """Fraction of seats set (1.0 for a plan without unloads)."""
        u = self.unloads
        return sum(a.success for a in u) / len(u) if u else 1.0

    @property
    def nav_distance(self) -> float:
        return float(sum(a.nav_distance for a in self.actions))

    @property
    def arm_time(self) -> float:
        return float(sum(a.arm_duration for a in self.actions))

    @property
    def total_time(self) -> float:
        """Sum of nav distance / velocity + sum of arm durations (s)."""
        return self.nav_distance / self.velocity + self.arm_time

    def __repr__(self) -> str:
        done = sum(a.success for a in self.unloads)
        return (f"ExecutionResult({self.method}: {done}/{len(self.unloads)} seats, "
                f"{self.nav_distance:.1f} m, {self.total_time:.1f} s)")

    def table(self) -> str:
        """One line per action: predicted feasibility and cost vs. the outcome."""
        lines = [f"{'#':>2} {'action':<18} {'Fea^t':>6} {'Fea^m':>6} {'cost s':>6} "
                 f"{'dist m':>6} {'arm s':>5}  outcome"]
        for a in self.actions:
            lines.append(f"{a.index:>2} {a.pair.manipulate!r:<18} {a.predicted_feasibility:6.3f} "
                         f"{a.goal_feasibility:6.3f} {a.predicted_cost:6.1f} "
                         f"{a.nav_distance:6.2f} {a.arm_duration:5.2f}  {a.reason}")
        lines.append(f"completion {self.completion_rate:.2f}, {self.nav_distance:.2f} m, "
                     f"{self.total_time:.1f} s")
        return "\n".join(lines)


def _scored(plan: TaskMotionPlan | GropResult | ScoredPlan) -> tuple[ScoredPlan, str]:
    if isinstance(plan, GropResult):
        return plan.best.scored, plan.method
    if isinstance(plan, TaskMotionPlan):
        return plan.scored, "plan"
    if isinstance(plan, ScoredPlan):
        return plan, "plan"
    raise TypeError(f"expected a GropResult, TaskMotionPlan or ScoredPlan, got "
                    f"{type(plan).__name__}")


def execute_plan(world: TrialWorld, plan: TaskMotionPlan | GropResult | ScoredPlan, seed: int,
                 *, x_init: np.ndarray | None = None, record_paths: bool = True,
                 method: str | None = None, judge: Judge = KINEMATIC) -> ExecutionResult:
    """Runs every action pair of ``plan`` (see the module docstring).

    Args:
        world: The environment's trial world (the true world the plan is executed in).
        plan: A planning result (its p*), a task-motion plan or a scored plan.
        seed: Execution seed; pair ``i`` runs ``run_trial(..., seed=(seed, i))``.
        x_init: The robot's initial pose (default ``world.start``).
        record_paths: Record the driven base paths (for replays).
        method: Name to report (default: the result's method).
        judge: Who decides each unload (default the kinematic model).

    Returns:
        The :class:`ExecutionResult`.
    """
    scored, name = _scored(plan)
    velocity = world.scenario.navigation.velocity
    pose = np.array(world.start if x_init is None else world.occupancy.check_pose(x_init),
                    dtype=float)
    if not math.isfinite(scored.C):
        # Some pair has no reachable goal: the plan has no motion plan and is never run.
        return ExecutionResult(method or name, tuple(_not_executed(scored, pose)), velocity)
    actions = []
    for i, ps in enumerate(scored.pairs):
        if isinstance(ps.pair.manipulate, Load):
            action, pose = execute_load(world, ps, pose, i, record_paths)
        else:
            action, pose = execute_unload(world, ps, pose, (int(seed), i), i, record_paths,
                                          judge)
        actions.append(action)
    return ExecutionResult(method or name, tuple(actions), velocity)


def _not_executed(scored: ScoredPlan, pose: np.ndarray) -> list[ExecutedAction]:
    """The actions of a plan that is not run: nothing moves, no seat is set."""
    out = []
    for i, ps in enumerate(scored.pairs):
        unload = not isinstance(ps.pair.manipulate, Load)
        out.append(ExecutedAction(
            index=i, pair=ps.pair, target_name=ps.pair.manipulate.target if unload else None,
            target=ps.target, predicted_feasibility=ps.feasibility,
            goal_feasibility=ps.goal_feasibility, predicted_cost=ps.cost, goal=ps.goal,
            start=pose.copy(), landed=pose.copy(), end_pose=pose.copy(), success=False,
            reason="not_executed", nav_distance=0.0, arm_duration=0.0))
    return out


def execute_load(world: TrialWorld, ps: PairScore, pose: np.ndarray, index: int,
                 record_paths: bool) -> tuple[ExecutedAction, np.ndarray]:
    """One load: drive to the loading pose, land there exactly, assume success.

    Returns:
        The executed action and the robot's pose afterwards.
    """
    start = pose.copy()
    distance, path = 0.0, None
    if not ps.pair.navigate.is_stay:
        distance = world.navigator.distance(start, ps.goal)
        if record_paths:
            p = world.navigator.plan(start, ps.goal)
            path = None if p is None else p.waypoints
        pose = np.array(ps.goal, dtype=float)
    action = ExecutedAction(index=index, pair=ps.pair, target_name=None, target=None,
                            predicted_feasibility=ps.feasibility,
                            goal_feasibility=ps.goal_feasibility, predicted_cost=ps.cost,
                            goal=ps.goal, start=start, landed=pose.copy(),
                            end_pose=pose.copy(), success=True, reason="assumed",
                            nav_distance=float(distance), arm_duration=ps.manip_cost,
                            base_path=path)
    return action, pose


def execute_unload(world: TrialWorld, ps: PairScore, pose: np.ndarray, seed: tuple[int, int],
                   index: int, record_paths: bool, judge: Judge = KINEMATIC
                   ) -> tuple[ExecutedAction, np.ndarray]:
    """One unload attempt: a noisy-landing trial from ``pose`` to the planned goal, decided
    by ``judge``.

    Where the robot ends up follows the module docstring's rules.

    Returns:
        The executed action and the robot's pose afterwards.
    """
    start = pose.copy()
    common = dict(index=index, pair=ps.pair, target_name=ps.pair.manipulate.target,
                  target=ps.target, predicted_feasibility=ps.feasibility,
                  goal_feasibility=ps.goal_feasibility, predicted_cost=ps.cost, goal=ps.goal,
                  start=start)
    if ps.goal is None:
        return ExecutedAction(**common, landed=start.copy(), end_pose=start.copy(),
                              success=False, reason="no_goal", nav_distance=0.0,
                              arm_duration=0.0), pose
    try:
        out = judge.trial(world, ps.target, ps.goal, seed, start=start,
                          record_path=record_paths, memo=True)
    except NavigationError:
        return ExecutedAction(**common, landed=start.copy(), end_pose=start.copy(),
                              success=False, reason="navigation_blocked", nav_distance=0.0,
                              arm_duration=0.0), pose
    if out.reason == FailureReason.NAVIGATION_BLOCKED:
        distance, path, landed = 0.0, None, start.copy()
    else:
        distance, path, landed = out.nav_distance, out.base_path, np.array(out.landed)
        pose = np.array(ps.goal if out.reason == FailureReason.BASE_COLLISION else out.landed,
                        dtype=float)
    action = ExecutedAction(**common, landed=landed, end_pose=pose.copy(), success=out.success,
                            reason="ok" if out.success else out.reason.name.lower(),
                            nav_distance=float(distance), arm_duration=out.arm_duration,
                            base_path=path, arm_times=out.arm_times,
                            arm_waypoints=out.arm_waypoints, placed=out.placed,
                            kinematic_success=out.kinematic_success)
    return action, pose
