"""One trial judged by physics: the kinematic trial's attempt run in the simulated station.

:class:`PhysicsTrialWorld` builds, once per environment, the kinematic
:class:`~grop_drake.trials.trial.TrialWorld` and an execution diagram with one object.
:func:`run_physics_trial` runs ``(target, goal, seed)`` -- the same arguments and the same
seeded draws as :func:`~grop_drake.trials.trial.run_trial` -- in one of two modes:

* ``full``: the base starts at the trial's start, the executor drives the navigation path to
  the noisy landing x', observes where the base stopped, plans the unload there, executes and
  releases; physics judges the object and the robot's contacts on the way.
* ``unload_only`` (the fast mode): the drive is checked kinematically instead of simulated --
  the robot, arm in carry, swept along the drive the executor would command
  (:func:`~grop_drake.station.drive.drive_to`,
  :meth:`~grop_drake.station.drive.BaseDrive.swept_free`) -- and the simulation starts with
  the base at rest at x'. With ``skip_kinematic_failures`` a trial the kinematic model failed
  is not simulated: nothing is released in it, whichever the judge (measured on every bench
  run: ``experiments/bench_execution``).

Either way the verdict is :attr:`PhysicsOutcome.success`: the object rests on the table,
upright, within tolerance, and the robot touched nothing of the world.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from grop_drake.station.drive import drive_to
from grop_drake.station.episode import MakeExecutionDiagram, simulate_episode
from grop_drake.station.judge import Placement
from grop_drake.station.program import ExecutionProgram
from grop_drake.trials.trial import TrialOutcome, TrialWorld, run_trial

__all__ = ["PHYSICS_MODES", "PhysicsOutcome", "PhysicsTrialWorld", "run_physics_trial"]

#: The physics trial's modes.
PHYSICS_MODES = ("full", "unload_only")


class PhysicsTrialWorld:
    """The kinematic world and the simulated station of one environment (build once, reuse).

    Args:
        scenario, environment: The world.
        start: The trials' start pose (default ``robot_start``).
    """

    def __init__(self, scenario, environment, start=None):
        self.scenario, self.environment = scenario, environment
        self.world = TrialWorld(scenario, environment, start, num_objects=1)
        self.execution = MakeExecutionDiagram(scenario, environment, 1, world=self.world)

    @property
    def start(self) -> np.ndarray:
        return self.world.start


@dataclass(frozen=True)
class PhysicsOutcome:
    """One trial judged by physics, beside the kinematic verdict.

    Attributes:
        mode: ``full`` or ``unload_only``.
        success: Physics' verdict (see the module docstring).
        status: The placement's status (``not_attempted``, ``placed``, ``off_target``, ...;
            ``drive_contact`` when the swept drive check failed; ``skipped`` when the
            kinematic failure was not simulated).
        reason: Why nothing was released (``ok`` otherwise).
        kinematic: The kinematic trial's outcome (the same seed).
        placement: The placement (None when nothing was simulated).
        contacts: The robot's contacts with the world.
        sim_time / cpu_time / wall_time: Simulated seconds, and the CPU and wall seconds of
            the whole physics trial (the kinematic pre-screen included).
    """

    mode: str
    success: bool
    status: str
    reason: str
    kinematic: TrialOutcome
    placement: Placement | None
    contacts: tuple[str, ...]
    sim_time: float
    cpu_time: float
    wall_time: float

    @property
    def error(self) -> float:
        return math.inf if self.placement is None else self.placement.error

    @property
    def tilt(self) -> float:
        return math.nan if self.placement is None else self.placement.tilt


def run_physics_trial(pw: PhysicsTrialWorld, target, goal, seed, *, mode: str = "unload_only",
                      skip_kinematic_failures: bool = True) -> PhysicsOutcome:
    """One trial under physics (see the module docstring)."""
    if mode not in PHYSICS_MODES:
        raise ValueError(f"mode: expected one of {PHYSICS_MODES}, got {mode!r}")
    wall, cpu = time.perf_counter(), time.process_time()
    target = np.asarray(target, dtype=float)
    goal = np.asarray(goal, dtype=float)
    kinematic = run_trial(pw.world, target, goal, seed, record_path=True)

    def outcome(success, status, reason, placement=None, contacts=(), sim_time=0.0):
        return PhysicsOutcome(mode, bool(success), status, reason, kinematic, placement,
                              tuple(contacts), float(sim_time), time.process_time() - cpu,
                              time.perf_counter() - wall)

    if mode == "unload_only":
        if skip_kinematic_failures and not kinematic.success:
            return outcome(False, "skipped", kinematic.reason.name.lower())
        if kinematic.reason.name == "NAVIGATION_BLOCKED":
            return outcome(False, "not_attempted", "navigation_blocked")
        # The drive the executor would command from the start to the landing.
        drive = drive_to(pw.world, pw.start, kinematic.landed, pw.scenario.navigation.velocity)
        if not drive.swept_free(pw.world):
            return outcome(False, "drive_contact", "drive_contact")
        program = ExecutionProgram.single_unload(target, goal, seed, drive=False)
        episode = simulate_episode(pw.execution, program, base_pose=kinematic.landed)
    else:
        program = ExecutionProgram.single_unload(target, goal, seed, drive=True)
        episode = simulate_episode(pw.execution, program, base_pose=pw.start)
    (placement,) = episode.placements
    return outcome(placement.success, placement.status, placement.reason, placement,
                   episode.contacts, episode.sim_time)
