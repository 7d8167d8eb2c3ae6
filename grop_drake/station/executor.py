"""The closed-loop plan executor: a LeafSystem that reads the plan and the observed robot and
commands the station.

Per action pair (:class:`~grop_drake.station.program.ProgramStep`), at the executor's period:

* **load**: drive to the loading pose (:func:`~grop_drake.station.drive.drive_to` from the
  observed pose along the navigator's path), settle, command the next object ``IN_RACK`` (the
  loading table's arm, not modelled, puts it in its rack slot), wait the plan's load time;
* **unload**: if the gripper is empty, first pick the next racked object (the same IK, checks
  and motion planner as an unload, to its slot; the grasp closes only within
  :data:`~grop_drake.station.holds.HOLD_DISTANCE`, else ``grasp_failed``); drive to the goal
  plus the landing noise (the pair's seeded draw: the noise perturbs the base command), settle,
  **observe** the base pose where the base really stopped, make every released object an
  obstacle where it now stands, plan the unload there
  (:func:`~grop_drake.trials.trial.plan_unload`), execute it, release, settle, retract. An
  unload it cannot plan is ``not_attempted`` with the reason; the object stays in the gripper
  for the next unload.

Physics decides the rest: the ``placements`` output judges each released object where it is
now (:func:`~grop_drake.station.judge.judge_pose`) with the robot's contacts sampled during
its pair. The plan is latched at the first update (a new episode is a new context), so a
planner whose input is the moving base is evaluated once.

The executor's planning world (a :class:`~grop_drake.trials.trial.TrialWorld` with the objects
as obstacles) is the robot's model of the world, not part of the context: before each unload
it is set from the observation only, never from history.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from grop_drake.station.control import unwrap_toward
from grop_drake.station.drive import drive_to
from grop_drake.station.holds import (
    IN_GRIPPER,
    IN_RACK,
    PARKED,
    RACK_SLOTS,
    RELEASED,
    within_hold,
)
from grop_drake.station.judge import Placement, judge_pose
from grop_drake.station.program import ExecutionProgram
from grop_drake.trials.trial import (
    FailureReason,
    TrialWorld,
    noisy_landing,
    plan_reach,
    plan_unload,
    trial_rng,
)
from grop_drake.world.objects import GRASP_DEPTH
from grop_drake.world.robot import BASE_BODY, GRIPPER_BODY, Q_CARRY

__all__ = ["EXECUTOR_PERIOD", "GRASP_TIME", "ExecutorStatus", "PlanExecutor"]

#: The executor's update period (s): it observes, decides and samples contacts this often.
EXECUTOR_PERIOD = 0.05
#: How long a closing or opening grasp is given before the next motion (s).
GRASP_TIME = 0.2


@dataclass(frozen=True)
class ExecutorStatus:
    """Where the executor is: the pair index, the phase, whether the episode is over."""

    step: int
    phase: str
    done: bool


@dataclass(frozen=True, eq=False)
class _Run:
    """The executor's abstract state (replaced, never mutated)."""

    program: ExecutionProgram | None = None
    step: int = -1
    phase: str = "idle"
    until: float = 0.0
    base_t: np.ndarray = field(default_factory=lambda: np.zeros(1))
    base_q: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    arm_t: np.ndarray = field(default_factory=lambda: np.zeros(1))
    arm_q: np.ndarray = field(default_factory=lambda: Q_CARRY.reshape(1, 6).copy())
    grasp: tuple[int, ...] = ()
    gripper: int | None = None
    rack: tuple[int, ...] = ()
    next_object: int = 0
    motion: tuple | None = None
    placements: tuple[Placement, ...] = ()

    def __deepcopy__(self, memo) -> _Run:
        # Drake clones the abstract state for every unrestricted update; a _Run is never
        # mutated (its arrays included), so the clone can be itself (measured: deep copies
        # were ~10 % of an unload-only trial's CPU).
        return self


def _interp(times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """Piecewise-linear command at ``t`` (held before the first and after the last knot)."""
    i = int(np.searchsorted(times, t, side="right"))
    if i <= 0:
        return values[0]
    if i >= len(times):
        return values[-1]
    a = (t - times[i - 1]) / (times[i] - times[i - 1])
    return values[i - 1] + a * (values[i] - values[i - 1])


class PlanExecutor(LeafSystem):
    """Executes a plan in closed loop on the station (see the module docstring).

    .. pydrake_system::

        name: PlanExecutor
        input_ports:
        - plan
        - base_pose
        - body_poses
        - robot_contacts
        output_ports:
        - base_pose_command
        - arm_position_command
        - grasp_command
        - placements
        - status

    Inputs: ``plan`` (abstract: a ``GropResult`` -- e.g. :class:`GropPlanner`'s ``plan`` --,
    ``TaskMotionPlan``, ``ScoredPlan`` or :class:`ExecutionProgram`; latched at the first
    update; unconnected or None: hold still), ``base_pose`` (3, the station's),
    ``body_poses`` and ``robot_contacts`` (the station's). Outputs: ``base_pose_command`` (3,
    continuous heading), ``arm_position_command`` (6), ``grasp_command`` (one per object, for
    the station's input), ``placements`` (abstract tuple of
    :class:`~grop_drake.station.judge.Placement`, one per unload of the plan, judged now) and
    ``status`` (:class:`ExecutorStatus`).

    Args:
        station: The :class:`~grop_drake.station.diagram.GropStation` it drives (its objects,
            gripper and rack; it is not kept).
        world: The robot's planning world (default: a new TrialWorld of the station's
            scenario and environment with the station's objects as obstacles).
        seed: The seed of a plan's pairs (pair ``i``: ``(seed, i)``).
        period: The update period (s).
    """

    def __init__(self, station, world: TrialWorld | None = None, *, seed: int = 0,
                 period: float = EXECUTOR_PERIOD):
        super().__init__()
        n = len(station.objects)
        if world is None:
            world = TrialWorld(station.scenario, station.environment, num_objects=n)
        if world.num_objects != n:
            raise ValueError(f"world: it has {world.num_objects} object obstacles, the station "
                             f"{n} objects")
        self._world, self._n, self._seed = world, n, int(seed)
        self._scenario = world.scenario
        self._table = world.environment.table
        self._objects = [int(b.index()) for b in station.objects]
        plant = station.plant
        self._gripper = int(plant.GetBodyByName(GRIPPER_BODY, station.robot.gripper).index())
        self._base = int(plant.GetBodyByName(BASE_BODY, station.robot.base).index())
        self._X_GO = station.X_GO
        self._X_BR = station.holds.X_BR if station.holds is not None else ()
        self._grasp_depth = GRASP_DEPTH[self._scenario.simulation.object]
        self._period = float(period)
        start = np.asarray(station.start, dtype=float)
        self._default = _Run(base_q=start.reshape(1, 3), grasp=(PARKED,) * n)
        # The model value is any Python object (a Value[object]); newer Drakes hold no None there.
        self._plan = self.DeclareAbstractInputPort("plan", AbstractValue.Make(object()))
        self._pose = self.DeclareVectorInputPort("base_pose", 3)
        self._bodies = self.DeclareAbstractInputPort("body_poses",
                                                     AbstractValue.Make([RigidTransform()]))
        self._contacts = self.DeclareAbstractInputPort("robot_contacts", AbstractValue.Make(()))
        self._state = self.DeclareAbstractState(AbstractValue.Make(self._default))
        # The commands are read at every plant step: they depend on time and the executor's
        # state only (idle, the base holds the pose latched at initialization), so Drake's
        # cache serves every repeat within a step.
        state_ticket = self.abstract_state_ticket(self._state)
        self.DeclareVectorOutputPort(
            "base_pose_command", 3, self._CalcBase,
            prerequisites_of_calc={self.time_ticket(), state_ticket})
        self.DeclareVectorOutputPort(
            "arm_position_command", 6, self._CalcArm,
            prerequisites_of_calc={self.time_ticket(), state_ticket})
        self.DeclareVectorOutputPort("grasp_command", max(n, 1), self._CalcGrasp,
                                     prerequisites_of_calc={state_ticket})
        self.DeclareAbstractOutputPort("placements", lambda: AbstractValue.Make(()),
                                       self._CalcPlacements)
        self.DeclareAbstractOutputPort("status", lambda: AbstractValue.Make(
            ExecutorStatus(-1, "idle", False)), self._CalcStatus)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._latch_pose)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)

    @property
    def num_objects(self) -> int:
        return self._n

    @property
    def seed(self) -> int:
        return self._seed

    @property
    def period(self) -> float:
        return self._period

    @property
    def world(self) -> TrialWorld:
        return self._world

    def run(self, context) -> _Run:
        return context.get_abstract_state(self._state).get_value()

    # ---- outputs (cheap: the base and arm commands are read at every plant step) ----------

    def _CalcBase(self, context, output: BasicVector) -> None:
        r = self.run(context)
        output.SetFromVector(_interp(r.base_t, r.base_q, context.get_time()))

    def _CalcArm(self, context, output: BasicVector) -> None:
        r = self.run(context)
        output.SetFromVector(_interp(r.arm_t, r.arm_q, context.get_time()))

    def _CalcGrasp(self, context, output: BasicVector) -> None:
        g = self.run(context).grasp
        output.SetFromVector(np.asarray(g, dtype=float) if self._n else np.zeros(1))

    def _CalcStatus(self, context, output) -> None:
        r = self.run(context)
        output.set_value(ExecutorStatus(r.step, r.phase, r.phase == "done"))

    def _CalcPlacements(self, context, output) -> None:
        r = self.run(context)
        if not r.placements:
            output.set_value(())
            return
        bodies = self._bodies.Eval(context)
        output.set_value(tuple(self._judged(p, bodies) if p.release_time is not None else p
                               for p in r.placements))

    def _judged(self, p: Placement, bodies) -> Placement:
        """A released object's placement judged where physics has it now."""
        X_WO = bodies[self._objects[p.object_index]]
        status, error, tilt = judge_pose(X_WO, p.target, self._table,
                                         self._scenario.manipulation.unload_tolerance)
        return replace(p, status=status, error=error, tilt=tilt,
                       position=X_WO.translation().copy())

    # ---- the update -----------------------------------------------------------------------

    def _latch_pose(self, context, state) -> None:
        """At initialization: idle, the base holds where it is observed."""
        r = self.run(context)
        if r.phase == "idle":
            pose = np.asarray(self._pose.Eval(context), dtype=float).reshape(1, 3)
            r = replace(r, base_t=np.array([context.get_time()]), base_q=pose.copy())
        state.get_mutable_abstract_state(self._state).set_value(r)

    def _update(self, context, state) -> None:
        r = self.run(context)
        t = context.get_time()
        if r.phase == "idle":
            plan = self._plan.Eval(context) if self._plan.HasValue(context) else None
            if plan is None:
                return
            r = self._start(ExecutionProgram.from_plan(plan, self._seed), t, context)
        if r.phase != "done":
            r = self._record_contacts(r, context)
            # Phases end at their time; a phase that decides may start the next at once.
            while r.phase != "done" and t >= r.until - 1e-9:
                r = self._advance(r, t, context)
        state.get_mutable_abstract_state(self._state).set_value(r)

    def _record_contacts(self, r: _Run, context) -> _Run:
        contacts = self._contacts.Eval(context) if self._contacts.HasValue(context) else ()
        index = self._placement_index(r)
        if not contacts or index is None:
            return r
        p = r.placements[index]
        merged = tuple(sorted(set(p.contacts) | set(contacts)))
        if merged == p.contacts:
            return r
        return replace(r, placements=_set(r.placements, index, replace(p, contacts=merged)))

    def _placement_index(self, r: _Run) -> int | None:
        if r.program is None or not (0 <= r.step < len(r.program.steps)):
            return None
        step = r.program.steps[r.step]
        if not step.is_unload:
            return None
        return sum(s.is_unload for s in r.program.steps[:r.step])

    def _start(self, program: ExecutionProgram, t: float, context) -> _Run:
        placements = tuple(Placement(i, s.target_name, s.target)
                           for i, s in enumerate(program.steps) if s.is_unload)
        grasp = [PARKED] * self._n  # waiting on the loading table
        gripper, next_object = None, 0
        if program.held_at_start is not None:
            gripper = int(program.held_at_start)
            grasp[gripper] = IN_GRIPPER
            next_object = gripper + 1
        pose = np.asarray(self._pose.Eval(context), dtype=float)
        r = replace(self._default, program=program, placements=placements, grasp=tuple(grasp),
                    gripper=gripper, next_object=next_object, base_t=np.array([t]),
                    base_q=pose.reshape(1, 3), phase="next", until=t)
        if not program.executable:
            return replace(r, phase="done", placements=tuple(
                replace(p, status="not_attempted", reason="not_executed") for p in placements))
        return r

    def _advance(self, r: _Run, t: float, context) -> _Run:
        """The end of phase ``r.phase`` at time ``t``: what comes next."""
        step = r.program.steps[r.step] if 0 <= r.step < len(r.program.steps) else None
        settle = self._scenario.simulation.settle_time
        phase = r.phase
        if phase == "next":
            r = self._park_placed(r, context)
            return self._begin(replace(r, step=r.step + 1), t, context)
        if phase == "load_drive":
            grasp, rack, nxt = list(r.grasp), r.rack, r.next_object
            if nxt < self._n:
                if len(rack) >= RACK_SLOTS:
                    raise ValueError(f"more than {RACK_SLOTS} objects in the carry rack")
                grasp[nxt] = IN_RACK
                rack, nxt = (*rack, nxt), nxt + 1
            return replace(r, grasp=tuple(grasp), rack=rack, next_object=nxt, phase="next",
                           until=t + max(step.hold_time, GRASP_TIME))
        if phase == "pick_arm":
            k = r.rack[0]
            return replace(r, grasp=_set(r.grasp, k, IN_GRIPPER), phase="pick_close",
                           until=t + GRASP_TIME)
        if phase == "pick_close":
            k = r.rack[0]
            bodies = self._bodies.Eval(context)
            ok = within_hold(bodies[self._gripper].multiply(self._X_GO), bodies[self._objects[k]])
            waypoints, times = r.motion
            r = self._arm(r, t, waypoints[::-1], times[-1] - times[::-1], "pick_retract", 0.0)
            if ok:
                return replace(r, gripper=k, rack=r.rack[1:])
            # The station refused the grasp: the object stays in its slot.
            return replace(r, grasp=_set(r.grasp, k, IN_RACK), phase="pick_failed")
        if phase == "pick_retract":
            return self._drive_to_unload(r, t, context)
        if phase == "pick_failed":
            return self._not_attempted(r, t, "grasp_failed")
        if phase == "unload_drive":
            return self._plan_unload(r, t, context)
        if phase == "unload_arm":
            p_index = self._placement_index(r)
            p = replace(r.placements[p_index], release_time=t, object_index=r.gripper)
            return replace(r, grasp=_set(r.grasp, r.gripper, RELEASED), gripper=None,
                           placements=_set(r.placements, p_index, p), phase="released",
                           until=t + settle)
        if phase == "released":
            if not r.program.retract:
                return replace(r, phase="next", until=t)
            waypoints, times = r.motion
            return self._arm(r, t, waypoints[::-1], times[-1] - times[::-1], "next", settle)
        if phase == "final":
            return replace(r, phase="done", until=math.inf)
        raise AssertionError(phase)

    def _park_placed(self, r: _Run, context) -> _Run:
        """Parks every released object that is placed, a settle time after its release:
        at rest on the table, it leaves the dynamics (its judgement cannot change)."""
        grasp = list(r.grasp)
        released = [p for p in r.placements if p.release_time is not None
                    and p.object_index is not None and grasp[p.object_index] == RELEASED]
        if released:
            bodies = self._bodies.Eval(context)
            for p in released:
                if self._judged(p, bodies).status == "placed":
                    grasp[p.object_index] = PARKED
        return replace(r, grasp=tuple(grasp))

    def _begin(self, r: _Run, t: float, context) -> _Run:
        program = r.program
        if r.step >= len(program.steps):
            # The last released object has had one settle time; one more to be sure.
            return replace(r, phase="final", until=t + self._scenario.simulation.settle_time)
        step = program.steps[r.step]
        if not step.is_unload:
            if step.stay or step.goal is None:
                return self._advance(replace(r, phase="load_drive"), t, context)
            return self._drive(r, t, context, step.goal, "load_drive")
        if step.goal is None:
            return self._not_attempted(r, t, "no_goal")
        if r.gripper is None:
            if not r.rack:
                return self._not_attempted(r, t, "no_object")
            return self._pick(r, t, context)
        return self._drive_to_unload(r, t, context)

    def _observed(self, r: _Run, context) -> np.ndarray:
        """The observed base pose, its heading continued from the last heading command."""
        pose = np.asarray(self._pose.Eval(context), dtype=float).copy()
        pose[2] = unwrap_toward(pose[2], float(r.base_q[-1][2]))
        return pose

    def _drive(self, r: _Run, t: float, context, goal, then: str) -> _Run:
        drive = drive_to(self._world, self._observed(r, context), goal,
                         self._scenario.navigation.velocity)
        return replace(r, base_t=t + drive.times, base_q=drive.poses, phase=then,
                       until=t + drive.duration + self._scenario.simulation.settle_time)

    def _drive_to_unload(self, r: _Run, t: float, context) -> _Run:
        step = r.program.steps[r.step]
        if not step.drive:  # the base stands at rest where the pair starts
            return replace(r, phase="unload_drive", until=t)
        pose = self._observed(r, context)
        free, distance = self._world.goal_check(pose, step.goal)
        if not free or not math.isfinite(distance):
            return self._not_attempted(r, t, "navigation_blocked")
        landing = self._landing(step)
        return self._drive(r, t, context, landing, "unload_drive")

    def _landing(self, step) -> np.ndarray:
        """The pair's noisy landing x' (its stream's first draw)."""
        rng = trial_rng(step.seed)
        goal = np.asarray(step.goal, dtype=float)
        return noisy_landing(goal, self._scenario, rng) if step.noisy else goal.copy()

    def _see_objects(self, r: _Run, context) -> None:
        """The planning world's object obstacles where physics left the released ones."""
        bodies = self._bodies.Eval(context)
        held = set(r.rack) | ({r.gripper} if r.gripper is not None else set())
        for k in range(self._n):
            released = k < r.next_object and k not in held
            self._world.place_object(k, bodies[self._objects[k]] if released else None)

    def _plan_unload(self, r: _Run, t: float, context) -> _Run:
        step = r.program.steps[r.step]
        pose = self._observed(r, context)
        p_index = self._placement_index(r)
        r = replace(r, placements=_set(r.placements, p_index,
                                       replace(r.placements[p_index], landed=pose.copy())))
        rng = trial_rng(step.seed)
        if step.noisy:
            noisy_landing(np.asarray(step.goal, dtype=float), self._scenario, rng)
        self._see_objects(r, context)
        motion = plan_unload(self._world, step.target, pose, rng)
        if isinstance(motion, FailureReason):
            return self._not_attempted(r, t, motion.name.lower())
        return self._arm(r, t, motion.waypoints, motion.times, "unload_arm",
                         self._scenario.simulation.settle_time)

    def _pick(self, r: _Run, t: float, context) -> _Run:
        """To the first racked object's slot (the same IK, checks and motion stage)."""
        k = r.rack[0]
        pose = self._observed(r, context)
        bodies = self._bodies.Eval(context)
        X_WSlot = bodies[self._base].multiply(self._X_BR[k])
        p_tcp = X_WSlot.translation() + (0.0, 0.0, self._grasp_depth)
        self._see_objects(r, context)
        rng = trial_rng((*r.program.steps[r.step].seed, k, 0x9A))
        motion = plan_reach(self._world, p_tcp, pose, rng)
        if isinstance(motion, FailureReason):
            return self._not_attempted(r, t, "grasp_failed")
        return self._arm(r, t, motion.waypoints, motion.times, "pick_arm", GRASP_TIME)

    def _arm(self, r: _Run, t: float, waypoints, times, then: str, wait: float) -> _Run:
        times = np.asarray(times, dtype=float) - float(times[0])
        waypoints = np.asarray(waypoints, dtype=float)
        return replace(r, arm_t=t + times, arm_q=waypoints, motion=(waypoints, times),
                       phase=then, until=t + float(times[-1]) + wait)

    def _not_attempted(self, r: _Run, t: float, reason: str) -> _Run:
        index = self._placement_index(r)
        p = replace(r.placements[index], status="not_attempted", reason=reason)
        return replace(r, placements=_set(r.placements, index, p), phase="next", until=t)


def _set(values: tuple, i: int, value) -> tuple:
    out = list(values)
    out[i] = value
    return tuple(out)
