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

:class:`PhysicsJudge` is this trial as a :class:`~grop_drake.trials.judge.Judge`: every
scoring path (dataset labels, Monte-Carlo ground truth, plan execution) takes it in place of
the kinematic model; :func:`make_judge` picks a judge by the name a command line gives.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from grop_drake.station.drive import drive_to
from grop_drake.station.episode import MakeExecutionDiagram, simulate_episode
from grop_drake.station.judge import Placement
from grop_drake.station.program import ExecutionProgram
from grop_drake.trials.judge import JUDGE_NAMES, KINEMATIC, Judge
from grop_drake.trials.trial import (
    FailureReason,
    TrialOutcome,
    TrialWorld,
    attempt_key,
    run_trial,
)

__all__ = ["PHYSICS_MODES", "PhysicsJudge", "PhysicsOutcome", "PhysicsTrialWorld", "make_judge",
           "run_physics_trial"]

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
        #: :class:`PhysicsJudge`'s memo of outcomes, keyed by the attempt's arguments.
        self.memo: dict = {}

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
                      skip_kinematic_failures: bool = True, start=None,
                      kinematic: TrialOutcome | None = None) -> PhysicsOutcome:
    """One trial under physics (see the module docstring).

    Args:
        pw: The environment's physics world.
        target, goal, seed: As :func:`~grop_drake.trials.trial.run_trial`.
        mode: ``full`` or ``unload_only``.
        skip_kinematic_failures: ``unload_only``: do not simulate a kinematic failure.
        start: Where the robot starts (default ``pw.start``); plan execution passes the
            pose the previous pair left it at.
        kinematic: The kinematic outcome of this very attempt, if the caller has it (same
            target, goal, seed and start); computed here otherwise.
    """
    if mode not in PHYSICS_MODES:
        raise ValueError(f"mode: expected one of {PHYSICS_MODES}, got {mode!r}")
    wall, cpu = time.perf_counter(), time.process_time()
    target = np.asarray(target, dtype=float)
    goal = np.asarray(goal, dtype=float)
    start = pw.start if start is None else np.asarray(start, dtype=float)
    if kinematic is None:
        kinematic = run_trial(pw.world, target, goal, seed, start=start)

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
        drive = drive_to(pw.world, start, kinematic.landed, pw.scenario.navigation.velocity)
        if not drive.swept_free(pw.world):
            return outcome(False, "drive_contact", "drive_contact")
        program = ExecutionProgram.single_unload(target, goal, seed, drive=False)
        episode = simulate_episode(pw.execution, program, base_pose=kinematic.landed)
    else:
        program = ExecutionProgram.single_unload(target, goal, seed, drive=True)
        episode = simulate_episode(pw.execution, program, base_pose=start)
    (placement,) = episode.placements
    return outcome(placement.success, placement.status, placement.reason, placement,
                   episode.contacts, episode.sim_time)


@dataclass(frozen=True)
class PhysicsJudge:
    """Physics as the judge of every attempt (:class:`~grop_drake.trials.judge.Judge`).

    Each attempt is :func:`run_physics_trial` in a one-object station built once per world
    (kept in :attr:`~grop_drake.trials.trial.TrialWorld.companions`). The kinematic trial of
    the same attempt is run first on the caller's world -- it is what the executor would
    plan, and ``unload_only`` skips the simulation of its failures -- so the outcome keeps
    its draw (``landed``, ``nav_distance``, the arm path) and replaces ``success`` and
    ``reason`` with physics' verdict: a kinematic failure keeps its reason, a contact of the
    robot with the world is ``ROBOT_CONTACT``, an object not at rest upright on its target
    ``PLACEMENT``.

    Attributes:
        name: ``physics``, or ``both`` (outcomes then carry ``kinematic_success``).
        mode: :data:`PHYSICS_MODES` (``unload_only``: the fast mode, the drive checked by the
            swept footprint of the commanded drive; ``full``: the drive simulated too).
    """

    name: str = "physics"
    mode: str = "unload_only"

    def __post_init__(self) -> None:
        if self.name not in ("physics", "both"):
            raise ValueError(f"name: expected physics or both, got {self.name!r}")
        if self.mode not in PHYSICS_MODES:
            raise ValueError(f"mode: expected one of {PHYSICS_MODES}, got {self.mode!r}")

    @property
    def reports_kinematic(self) -> bool:
        return self.name == "both"

    def manifest(self) -> dict:
        return {"judge": self.name, "physics_mode": self.mode}

    def physics_world(self, world: TrialWorld) -> PhysicsTrialWorld:
        """The station of ``world``'s environment (built on first use, then reused)."""
        pw = world.companions.get("physics")
        if pw is None:
            pw = PhysicsTrialWorld(world.scenario, world.environment, world.start)
            world.companions["physics"] = pw
        return pw

    def trial(self, world: TrialWorld, target, goal, seed, *, start=None,
              record_path: bool = False, memo: bool = False) -> TrialOutcome:
        kinematic = KINEMATIC.trial(world, target, goal, seed, start=start,
                                    record_path=record_path, memo=memo)
        pw = self.physics_world(world)
        key = None
        if memo:
            key = (self.mode, *attempt_key(target, goal, seed, start))
            hit = pw.memo.get(key)
            if hit is not None:
                return dataclasses.replace(hit, base_path=kinematic.base_path)
        po = run_physics_trial(pw, target, goal, seed, mode=self.mode, start=start,
                               kinematic=kinematic)
        out = dataclasses.replace(
            kinematic, success=po.success, reason=_physics_reason(po),
            placed=None if not po.success else np.asarray(po.placement.position, dtype=float),
            kinematic_success=bool(kinematic.success) if self.reports_kinematic else None)
        if key is not None:
            pw.memo[key] = out
        return out


def _physics_reason(po: PhysicsOutcome) -> FailureReason:
    """The stored reason of a physics verdict (see :class:`PhysicsJudge`)."""
    if po.success:
        return FailureReason.NONE
    if po.status == "skipped":
        return po.kinematic.reason
    if po.status == "drive_contact" or po.contacts:
        return FailureReason.ROBOT_CONTACT
    if po.status == "not_attempted":
        name = po.reason.upper()
        return FailureReason[name] if name in FailureReason.__members__ else po.kinematic.reason
    return FailureReason.PLACEMENT


def make_judge(name: str) -> Judge:
    """The judge a command line names (:data:`~grop_drake.trials.judge.JUDGE_NAMES`).

    Raises:
        ValueError: an unknown name (naming the known ones).
    """
    if name == "kinematic":
        return KINEMATIC
    if name in JUDGE_NAMES:
        return PhysicsJudge(name)
    raise ValueError(f"judge: expected one of {', '.join(JUDGE_NAMES)}, got {name!r}")
