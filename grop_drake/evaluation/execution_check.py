"""The kinematic trial model checked against physics: the same trials both ways.

The procedure (fixed before any number was run; BUILD-notes.md, "Issue 21"):

* environments ``make_environment(scenario, SEED_BASE + e)``, ``e < num_envs`` (a seed stream
  no study uses), ``trials_per_env`` place-setting targets each
  (``sample_targets(..., seed=SEED_BASE)``);
* for target j a goal: a base position drawn uniformly in the annulus
  ``GOAL_RADII`` around the target, facing it, redrawn (at most 50 times) until the goal
  pose is collision-free and reachable from ``robot_start`` -- unreachable goals are failures
  of both models by construction and would only inflate the agreement;
* the kinematic trial ``run_trial(world, target, goal, seed=(SEED_BASE, e, j))`` from
  ``robot_start``, the object in the gripper;
* the same trial simulated: :func:`~grop_drake.systems.plan_executor.MakeExecutionSchedule`
  of it (the same goal, the same landing-noise draw, the same arm path) played by the
  station, and judged by :func:`~grop_drake.systems.simulation.simulate_schedule`.

A trial agrees when both say success or both say failure. Kinematic failures never move the
arm, so they are failures in simulation too; the informative figure is the agreement on the
kinematic successes, reported separately.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass

import numpy as np

from grop_drake.planning.execution import ExecutedAction, ExecutionResult
from grop_drake.systems.plan_executor import MakeExecutionSchedule
from grop_drake.systems.simulation import MAX_TILT, MakeExecutionDiagram, simulate_schedule
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.scene import make_environment, sample_targets

__all__ = ["GOAL_RADII", "SEED_BASE", "TrialComparison", "compare_environment", "summarize"]

#: The bench's seed stream (environments SEED_BASE + e; trial seeds (SEED_BASE, e, j)).
SEED_BASE = 21_000
#: Goal distances from the target (m): from inside the arm's reach to beyond it.
GOAL_RADII = (0.45, 1.15)


@dataclass(frozen=True)
class TrialComparison:
    """One trial, both ways."""

    env: int
    index: int
    kinematic_success: bool
    kinematic_reason: str
    simulated_success: bool
    error: float
    tilt: float
    contacts: tuple[str, ...]
    kinematic_cost: float
    simulated_release_time: float
    sim_time: float
    wall_time: float

    @property
    def robot_contact(self) -> bool:
        return bool(self.contacts)

    @property
    def agree(self) -> bool:
        return self.kinematic_success == self.simulated_success

    @property
    def disagreement(self) -> str | None:
        """Why physics disagreed (None when it did not)."""
        if self.agree:
            return None
        if not self.kinematic_success:
            return "simulated_only"
        if self.robot_contact:
            return "contact"
        if not math.isfinite(self.error):
            return "not_released"
        if self.tilt > MAX_TILT:
            return "tipped"
        return "tolerance"


def _goal(world: TrialWorld, target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    lo, hi = GOAL_RADII
    goal = None
    for _ in range(50):
        r, a = rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)
        xy = target[:2] + r * np.array([math.cos(a), math.sin(a)])
        goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
        if world.occupancy.grid.inside(xy) and world.goal_check(world.start, goal)[0] and \
                math.isfinite(world.goal_check(world.start, goal)[1]):
            return goal
    return goal


def compare_environment(scenario, e: int, trials_per_env: int) -> list[TrialComparison]:
    """The bench's trials of environment ``e``, both ways."""
    env = make_environment(scenario, SEED_BASE + e)
    world = TrialWorld(scenario, env)
    ed = MakeExecutionDiagram(scenario, env, 1)
    targets = sample_targets(scenario, env, trials_per_env, SEED_BASE)
    rng = np.random.default_rng(np.random.SeedSequence([SEED_BASE, e]))
    velocity = scenario.navigation.velocity
    out = []
    for j, target in enumerate(targets):
        goal = _goal(world, target, rng)
        trial = run_trial(world, target, goal, (SEED_BASE, e, j), record_path=True)
        action = _as_action(trial, target, world.start, j)
        schedule = MakeExecutionSchedule(ExecutionResult("bench", (action,), velocity),
                                         scenario, 1, held_at_start=0, start=world.start,
                                         occupancy=world.occupancy)
        sim = simulate_schedule(ed, schedule)
        u, s = sim.unloads[0], schedule.unloads[0]
        out.append(TrialComparison(
            env=e, index=j, kinematic_success=trial.success,
            kinematic_reason=trial.reason.name.lower(), simulated_success=u.success,
            error=u.error, tilt=u.tilt, contacts=sim.contacts,
            kinematic_cost=trial.nav_distance / velocity + trial.arm_duration,
            simulated_release_time=math.nan if s.release_time is None else s.release_time,
            sim_time=sim.sim_time, wall_time=sim.wall_time))
    return out


def _as_action(trial, target, start, index: int) -> ExecutedAction:
    """The trial as the one unload of an execution (what MakeExecutionSchedule reads)."""
    blocked = trial.reason.name == "NAVIGATION_BLOCKED"
    return ExecutedAction(
        index=index, pair=None, target_name=f"y{index}", target=np.asarray(target),
        predicted_feasibility=math.nan, goal_feasibility=math.nan, predicted_cost=math.nan,
        goal=trial.goal, start=np.asarray(start), landed=trial.landed,
        end_pose=trial.landed, success=trial.success,
        reason="ok" if trial.success else trial.reason.name.lower(),
        nav_distance=0.0 if blocked else trial.nav_distance, arm_duration=trial.arm_duration,
        base_path=trial.base_path, arm_times=trial.arm_times,
        arm_waypoints=trial.arm_waypoints, placed=trial.placed)


def summarize(rows: list[TrialComparison], tolerance: float) -> dict:
    """The bench's figures (plain JSON)."""
    n = len(rows)
    ok = [r for r in rows if r.kinematic_success]
    released = [r.error for r in rows if math.isfinite(r.error)]
    classes: dict[str, int] = {}
    for r in rows:
        if r.disagreement is not None:
            classes[r.disagreement] = classes.get(r.disagreement, 0) + 1
    reasons: dict[str, int] = {}
    for r in rows:
        reasons[r.kinematic_reason] = reasons.get(r.kinematic_reason, 0) + 1

    def stats(values):
        values = sorted(values)
        if not values:
            return None
        return {"mean": statistics.fmean(values), "median": statistics.median(values),
                "p95": values[min(len(values) - 1, int(0.95 * len(values)))],
                "max": values[-1]}

    return {
        "trials": n,
        "agreement": sum(r.agree for r in rows) / n if n else math.nan,
        "kinematic_successes": len(ok),
        "agreement_on_kinematic_successes": (sum(r.agree for r in ok) / len(ok) if ok
                                             else math.nan),
        "simulated_successes": sum(r.simulated_success for r in rows),
        "kinematic_reasons": reasons,
        "disagreements": classes,
        "placement_error_m": stats(released),
        "within_tolerance": (sum(e <= tolerance for e in released) / len(released)
                             if released else math.nan),
        "tolerance_m": tolerance,
        "robot_contact_trials": sum(r.robot_contact for r in rows),
        "robot_contact_trials_kinematic_success": sum(r.robot_contact for r in ok),
        "kinematic_cost_s": stats([r.kinematic_cost for r in ok]),
        "simulated_release_time_s": stats([r.simulated_release_time for r in ok]),
        "sim_time_s": sum(r.sim_time for r in rows),
        "wall_time_s": sum(r.wall_time for r in rows),
        "rows": [asdict(r) | {"agree": r.agree, "disagreement": r.disagreement,
                              "contacts": list(r.contacts)}
                 for r in rows],
    }
