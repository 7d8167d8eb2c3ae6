"""The kinematic trial model checked against physics, and the fast physics mode against the
full one: the same trials three ways.

The procedure (fixed before any number was run):

* environments ``make_environment(scenario, seed + e)``, ``e < num_envs``, ``trials_per_env``
  place-setting targets each (``sample_targets(..., seed=seed)``); the default seed
  (:data:`SEED_BASE`) is a stream no study uses;
* for target j a goal: a base position drawn uniformly in the annulus :data:`GOAL_RADII`
  around the target, facing it, redrawn (at most 50 times) until the goal pose is
  collision-free and reachable from ``robot_start`` -- unreachable goals are failures of
  every judge by construction and would only inflate the agreement;
* the kinematic trial ``run_trial(world, target, goal, seed=(seed, e, j))`` from
  ``robot_start``, the object in the gripper;
* the same trial under physics in both modes (:func:`~grop_drake.station.physics.
  run_physics_trial`): ``full`` (the closed-loop executor drives from the start, observes
  where the base stopped and plans the unload there; every trial simulated, kinematic failures
  included) and ``unload_only`` (the swept drive check, the simulation from the landing;
  kinematic failures skipped).

Reported: the agreement of physics (full) with the kinematic model on its successes and on
its failures (the latter is what justifies skipping them), the agreement of the fast mode
with the full one, CPU and wall seconds per trial in each mode, and the real-time factor.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import asdict, dataclass

import numpy as np

from grop_drake.station.physics import PhysicsTrialWorld, run_physics_trial
from grop_drake.trials.trial import TrialWorld, facing_heading
from grop_drake.world.scene import make_environment, sample_targets

__all__ = ["GOAL_RADII", "SEED_BASE", "TrialComparison", "compare_environment", "summarize"]

#: The bench's default seed stream (environments SEED_BASE + e; trial seeds (SEED_BASE, e, j)).
SEED_BASE = 21_000
#: Goal distances from the target (m): from inside the arm's reach to beyond it.
GOAL_RADII = (0.45, 1.15)


@dataclass(frozen=True)
class TrialComparison:
    """One trial, three ways."""

    env: int
    index: int
    kinematic_success: bool
    kinematic_reason: str
    full_success: bool
    full_status: str
    full_reason: str
    fast_success: bool
    fast_status: str
    error: float
    tilt: float
    contacts: tuple[str, ...]
    full_sim_s: float
    full_cpu_s: float
    full_wall_s: float
    fast_sim_s: float
    fast_cpu_s: float
    fast_wall_s: float

    @property
    def agree(self) -> bool:
        """Physics (full) and the kinematic model give the same verdict."""
        return self.kinematic_success == self.full_success

    @property
    def fast_agrees(self) -> bool:
        return self.fast_success == self.full_success

    @property
    def disagreement(self) -> str | None:
        """Why physics disagreed with the kinematic model (None when it did not)."""
        if self.agree:
            return None
        if not self.kinematic_success:
            return "physics_only"
        if self.contacts:
            return "contact"
        if self.full_status == "not_attempted":
            return f"not_attempted:{self.full_reason}"
        return self.full_status


def _goal(world: TrialWorld, target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    lo, hi = GOAL_RADII
    goal = None
    for _ in range(50):
        r, a = rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)
        xy = target[:2] + r * np.array([math.cos(a), math.sin(a)])
        goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
        if world.occupancy.grid.inside(xy):
            free, distance = world.goal_check(world.start, goal)
            if free and math.isfinite(distance):
                return goal
    return goal


def compare_environment(scenario, e: int, trials_per_env: int, seed: int = SEED_BASE
                        ) -> list[TrialComparison]:
    """The bench's trials of environment ``e``, three ways."""
    env = make_environment(scenario, seed + e)
    pw = PhysicsTrialWorld(scenario, env)
    targets = sample_targets(scenario, env, trials_per_env, seed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, e]))
    out = []
    for j, target in enumerate(targets):
        goal = _goal(pw.world, target, rng)
        trial_seed = (seed, e, j)
        full = run_physics_trial(pw, target, goal, trial_seed, mode="full",
                                 skip_kinematic_failures=False)
        fast = run_physics_trial(pw, target, goal, trial_seed, mode="unload_only")
        k = full.kinematic
        out.append(TrialComparison(
            env=e, index=j, kinematic_success=k.success, kinematic_reason=k.reason.name.lower(),
            full_success=full.success, full_status=full.status, full_reason=full.reason,
            fast_success=fast.success, fast_status=fast.status, error=full.error,
            tilt=full.tilt, contacts=full.contacts, full_sim_s=full.sim_time,
            full_cpu_s=full.cpu_time, full_wall_s=full.wall_time, fast_sim_s=fast.sim_time,
            fast_cpu_s=fast.cpu_time, fast_wall_s=fast.wall_time))
    return out


def _stats(values) -> dict | None:
    values = sorted(float(v) for v in values)
    if not values:
        return None
    return {"mean": statistics.fmean(values), "median": statistics.median(values),
            "p95": values[min(len(values) - 1, int(0.95 * len(values)))], "max": values[-1]}


def _rate(flags) -> float:
    flags = list(flags)
    return sum(flags) / len(flags) if flags else math.nan


def summarize(rows: list[TrialComparison], tolerance: float) -> dict:
    """The bench's figures (plain JSON)."""
    ok = [r for r in rows if r.kinematic_success]
    failed = [r for r in rows if not r.kinematic_success]
    released = [r.error for r in rows if math.isfinite(r.error)]
    def count(keys):
        return {k: keys.count(k) for k in sorted(set(keys))}
    full_cpu = sum(r.full_cpu_s for r in rows)
    return {
        "trials": len(rows),
        "kinematic_successes": len(ok),
        "physics_successes": sum(r.full_success for r in rows),
        "agreement": _rate(r.agree for r in rows),
        "agreement_on_kinematic_successes": _rate(r.agree for r in ok),
        "agreement_on_kinematic_failures": _rate(r.agree for r in failed),
        "agreement_fast_full": _rate(r.fast_agrees for r in rows),
        "kinematic_reasons": count([r.kinematic_reason for r in rows]),
        "disagreements": count([r.disagreement for r in rows if r.disagreement]),
        "fast_full_disagreements": count([f"{r.fast_status}/{r.full_status}" for r in rows
                                          if not r.fast_agrees]),
        "placement_error_m": _stats(released),
        "within_tolerance": _rate(e <= tolerance for e in released),
        "tolerance_m": tolerance,
        "robot_contact_trials": sum(bool(r.contacts) for r in rows),
        "modes": {
            "full": {"cpu_s": _stats(r.full_cpu_s for r in rows),
                     "wall_s": _stats(r.full_wall_s for r in rows),
                     "sim_s": _stats(r.full_sim_s for r in rows)},
            "unload_only": {"cpu_s": _stats(r.fast_cpu_s for r in rows),
                            "wall_s": _stats(r.fast_wall_s for r in rows),
                            "sim_s": _stats(r.fast_sim_s for r in rows)},
            # The fast mode on the trials it simulates (kinematic failures and swept drive
            # contacts cost only the kinematic trial): what a physics label costs.
            "unload_only_simulated": {
                "trials": sum(r.fast_sim_s > 0 for r in rows),
                "cpu_s": _stats(r.fast_cpu_s for r in rows if r.fast_sim_s > 0),
                "wall_s": _stats(r.fast_wall_s for r in rows if r.fast_sim_s > 0),
                "sim_s": _stats(r.fast_sim_s for r in rows if r.fast_sim_s > 0)},
        },
        "realtime_factor": (sum(r.full_sim_s for r in rows) / full_cpu if full_cpu > 0
                            else math.nan),
        "rows": [asdict(r) | {"agree": r.agree, "fast_agrees": r.fast_agrees,
                              "disagreement": r.disagreement, "contacts": list(r.contacts)}
                 for r in rows],
    }
