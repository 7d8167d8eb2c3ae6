"""GROP's plans as station commands: an :class:`ExecutionSchedule` and the :class:`PlanExecutor`.

:func:`MakeExecutionSchedule` turns an executed plan (:func:`~grop_drake.planning.execution.
execute_plan`'s :class:`~grop_drake.planning.execution.ExecutionResult`: the plan's goals, the
landing-noise draws of its trials, their arm paths) into time-indexed commands:

* the base drives each navigation path at ``navigation.velocity``, its last point replaced by
  the noisy landing pose x' (the landing noise is a perturbation of the base command), as a
  differential drive: turn in place, drive straight, turn to the landing heading at
  :data:`TURN_RATE` (first reversing straight where the chassis has no room to turn, e.g.
  facing the table it served); then it waits ``simulation.settle_time``;
* at a load the next object is taken into the base's carry rack (the load itself is not
  modelled, as in the trial model: :class:`~grop_drake.world.station.control.GraspController`
  brings the object from the loading table into the rack during the plan's load time); when
  the base sets off for an unload with an empty gripper, the next racked object moves into
  the gripper on the way;
* at an unload the kinematic trial found feasible, the arm plays the trial's path carry ->
  pre-place -> place at the trial's timing, the object is released, the arm retracts along
  the same path. Unloads the trial model rejected only drive (no arm motion), so the object
  stays in the gripper and serves the next unload.

:class:`PlanExecutor` plays a schedule (an abstract parameter, so one diagram runs many
schedules) on its ports ``base_pose_command`` (3), ``arm_position_command`` (6) and
``grasp_command`` (one per object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from grop_drake.world.robot import Q_CARRY
from grop_drake.world.station.control import wrap_angle

__all__ = ["BACK_OFF", "CHASSIS_HALF_WIDTH", "IN_GRIPPER", "IN_RACK", "TURN_RADIUS",
           "ExecutionSchedule", "MakeExecutionSchedule", "PlanExecutor", "ScheduledUnload",
           "TURN_RATE"]

#: Commanded heading rate of the turns in place (rad/s).
TURN_RATE = 1.0
#: Clearance (m) the chassis needs to turn in place: its half-diagonal (0.295 x 0.21 m
#: half extents: 0.362 m) plus a cell of the map.
TURN_RADIUS = 0.41
#: Clearance (m) of a straight reverse: the chassis' half width plus a cell.
CHASSIS_HALF_WIDTH = 0.26
#: Longest straight reverse (m) before a turn in place.
BACK_OFF = 0.3


@dataclass(frozen=True)
class ScheduledUnload:
    """One unload of a schedule.

    Attributes:
        action_index: The pair's index in the plan.
        target_name: The target's name.
        target: Its world position (3).
        kinematic_success: What the kinematic trial model said.
        kinematic_reason: Its reason (``ok`` or a failure name).
        object_index: The object released here (None when nothing is released).
        release_time: When the grasp opens (None when nothing is released).
        kinematic_placed: Where the trial model released the object (None unless success).
    """

    action_index: int
    target_name: str
    target: np.ndarray
    kinematic_success: bool
    kinematic_reason: str
    object_index: int | None = None
    release_time: float | None = None
    kinematic_placed: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ExecutionSchedule:
    """Time-indexed commands of one executed plan.

    Attributes:
        base: (3) piecewise-linear base pose command [x, y, theta].
        arm: (6) piecewise-linear arm position command.
        grasps: ``(object, t_on, t_off, where)`` hold intervals (``t_off`` inf: held to the
            end; ``where``: :data:`IN_GRIPPER` or :data:`IN_RACK`).
        num_objects: Size of ``grasp_command``.
        unloads: The plan's unloads, in order.
        held_at_start: The object in the gripper at t = 0 (None: all on the loading table).
    """

    base: PiecewisePolynomial
    arm: PiecewisePolynomial
    grasps: tuple[tuple[int, float, float, float], ...]
    num_objects: int
    unloads: tuple[ScheduledUnload, ...] = ()
    held_at_start: int | None = None

    @property
    def duration(self) -> float:
        return float(max(self.base.end_time(), self.arm.end_time()))

    def grasp(self, t: float) -> np.ndarray:
        out = np.zeros(self.num_objects)
        for k, on, off, where in self.grasps:
            if on <= t < off:
                out[k] = where
        return out

    @staticmethod
    def hold(base_pose, num_objects: int = 0, q_arm=Q_CARRY) -> ExecutionSchedule:
        """Hold the robot at ``base_pose`` with the arm at ``q_arm`` (the default)."""
        base = PiecewisePolynomial(np.asarray(base_pose, dtype=float).reshape(3, 1))
        arm = PiecewisePolynomial(np.asarray(q_arm, dtype=float).reshape(6, 1))
        return ExecutionSchedule(base, arm, (), num_objects)


class _Timeline:
    """Accumulates base and arm knots (piecewise-linear commands)."""

    def __init__(self, base_pose: np.ndarray, velocity: float, settle: float,
                 occupancy=None):
        self.t = 0.0
        self.occupancy = occupancy
        self.velocity, self.settle_time = velocity, settle
        self.base_t, self.base_q = [0.0], [np.asarray(base_pose, dtype=float)]
        self.arm_t, self.arm_q = [0.0], [np.asarray(Q_CARRY, dtype=float)]

    @property
    def pose(self) -> np.ndarray:
        return self.base_q[-1]

    def wait(self, duration: float) -> None:
        self.t += max(0.0, float(duration))

    def drive(self, path_xy: np.ndarray | None, final_pose: np.ndarray) -> None:
        """Along ``path_xy``'s interior points to ``final_pose``, from the current pose, as
        the RMP 110 (a differential drive) does: turn in place to each leg's direction
        (driving forward or in reverse, whichever turns less), drive it straight at
        ``velocity``, turn in place to the final heading at ``TURN_RATE``. Straight legs
        sweep the chassis' width (0.42 m), inside the map's inflated clearance."""
        final_pose = np.asarray(final_pose, dtype=float)
        interior = [] if path_xy is None or len(path_xy) < 3 else list(path_xy[1:-1])
        points = np.array([self.pose[:2], *interior, final_pose[:2]])
        moved = self._back_off()
        for p in points[1:]:
            leg = p - self.pose[:2]
            length = float(np.linalg.norm(leg))
            if length < 1e-6:
                continue
            heading = math.atan2(leg[1], leg[0])
            turn = float(wrap_angle(heading - self.pose[2]))
            if abs(turn) > math.pi / 2:  # reverse instead
                turn = float(wrap_angle(heading + math.pi - self.pose[2]))
            self._append(self.pose + (0.0, 0.0, turn), abs(turn) / TURN_RATE)
            self._append(np.array([p[0], p[1], self.pose[2]]), length / self.velocity)
            moved = True
        turn = float(wrap_angle(final_pose[2] - self.pose[2]))
        self._append(self.pose + (0.0, 0.0, turn), abs(turn) / TURN_RATE)
        if moved or abs(turn) > 1e-9:
            self.wait(self.settle_time)

    def _back_off(self) -> bool:
        """Reverses straight (at most ``BACK_OFF``) until the chassis can turn in place
        without touching anything, when the map says it cannot turn where it stands (the
        robot faces the table it served; the map's inflation is less than the chassis'
        half-diagonal)."""
        if self.occupancy is None or self._can_turn(self.pose[:2]):
            return False
        back = -np.array([math.cos(self.pose[2]), math.sin(self.pose[2])])
        for d in np.arange(0.05, BACK_OFF + 1e-9, 0.05):
            xy = self.pose[:2] + d * back
            if not self._clear(xy, CHASSIS_HALF_WIDTH):
                return False
            if self._can_turn(xy):
                self._append(np.array([xy[0], xy[1], self.pose[2]]), d / self.velocity)
                return True
        return False

    def _clear(self, xy: np.ndarray, radius: float) -> bool:
        grid = self.occupancy.grid
        if not bool(grid.inside(xy)):
            return False
        i, j = grid.to_index(xy)
        return bool(self.occupancy.clearance[i, j] >= radius)

    def _can_turn(self, xy: np.ndarray) -> bool:
        return self._clear(xy, TURN_RADIUS)

    def _append(self, pose: np.ndarray, duration: float) -> None:
        if duration < 1e-6:
            return
        self._knot_base(self.t)
        self.t += duration
        self.base_t.append(self.t)
        self.base_q.append(np.asarray(pose, dtype=float))

    def move_arm(self, times: np.ndarray, waypoints: np.ndarray) -> None:
        times = np.asarray(times, dtype=float) - float(times[0])
        self._knot_arm(self.t)
        for dt, q in zip(times[1:], waypoints[1:], strict=True):
            if self.t + dt > self.arm_t[-1] + 1e-6:
                self.arm_t.append(self.t + dt)
                self.arm_q.append(np.asarray(q, dtype=float))
        self.t += float(times[-1])

    def _knot_base(self, t: float) -> None:
        if t > self.base_t[-1] + 1e-6:
            self.base_t.append(t)
            self.base_q.append(self.base_q[-1].copy())

    def _knot_arm(self, t: float) -> None:
        if t > self.arm_t[-1] + 1e-6:
            self.arm_t.append(t)
            self.arm_q.append(self.arm_q[-1].copy())

    def trajectories(self) -> tuple[PiecewisePolynomial, PiecewisePolynomial]:
        self._knot_base(self.t)
        self._knot_arm(self.t)
        return tuple(_foh(t, q) for t, q in ((self.base_t, self.base_q),
                                             (self.arm_t, self.arm_q)))


def _foh(times: list[float], values: list[np.ndarray]) -> PiecewisePolynomial:
    if len(times) == 1:
        return PiecewisePolynomial(values[0].reshape(-1, 1))
    return PiecewisePolynomial.FirstOrderHold(np.asarray(times), np.array(values).T)


#: ``grasp_command`` values (GraspController): in the gripper, in the base's carry rack.
IN_GRIPPER, IN_RACK = 1.0, 2.0


class _Holds:
    """Open/close ``(object, t_on, t_off, where)`` hold intervals."""

    def __init__(self):
        self._open: dict[int, tuple[float, float]] = {}
        self._closed: list[tuple[int, float, float, float]] = []

    def open(self, k: int, t: float, where: float) -> None:
        self._open[k] = (t, where)

    def close(self, k: int, t: float) -> None:
        on, where = self._open.pop(k)
        self._closed.append((k, on, t, where))

    def intervals(self) -> tuple[tuple[int, float, float, float], ...]:
        return tuple(self._closed) + tuple((k, on, math.inf, w)
                                           for k, (on, w) in self._open.items())


#: Reasons of unloads that do not drive (the pair never left its start).
_NO_DRIVE = ("no_goal", "navigation_blocked", "not_executed")


def MakeExecutionSchedule(execution, scenario, num_objects: int, *,
                          held_at_start: int | None = None,
                          start: np.ndarray | None = None,
                          occupancy=None) -> ExecutionSchedule:
    """The commands that replay ``execution`` (an ExecutionResult) on the station.

    Args:
        execution: The kinematic execution: goals, noisy landings and arm paths of its
            trials (recorded with ``record_paths=True`` so the base follows the paths).
        scenario: Supplies ``navigation.velocity`` and ``simulation.settle_time``.
        num_objects: The station's objects (the plan's unloads use them in order).
        held_at_start: An object already in the gripper at t = 0 (e.g. a single trial).
        start: The base's pose at t = 0 (default: the first action's start).
        occupancy: The environment's OccupancyMap; when given, a drive that starts where
            the chassis cannot turn in place first reverses straight (:data:`BACK_OFF`).

    Raises:
        ValueError: more successful unloads than objects.
    """
    actions = execution.actions
    first = actions[0].start if actions else np.asarray(scenario.robot_start, dtype=float)
    line = _Timeline(first if start is None else start, scenario.navigation.velocity,
                     scenario.simulation.settle_time, occupancy)
    settle = scenario.simulation.settle_time
    holds = _Holds()
    gripper, rack = held_at_start, []
    next_object = 0 if held_at_start is None else held_at_start + 1
    if gripper is not None:
        holds.open(gripper, 0.0, IN_GRIPPER)
    unloads = []
    for a in actions:
        if not a.is_unload:
            if not a.pair.navigate.is_stay:
                line.drive(a.base_path, a.end_pose)
            if next_object < num_objects:
                rack.append(next_object)
                holds.open(next_object, line.t, IN_RACK)
                next_object += 1
            line.wait(a.arm_duration)
            continue
        common = dict(action_index=a.index, target_name=a.target_name,
                      target=np.asarray(a.target, dtype=float), kinematic_success=a.success,
                      kinematic_reason=a.reason)
        if a.reason in _NO_DRIVE:
            unloads.append(ScheduledUnload(**common))
            continue
        if gripper is None and rack:
            # The next object moves from the rack into the gripper while the base drives.
            gripper = rack.pop(0)
            holds.close(gripper, line.t)
            holds.open(gripper, line.t, IN_GRIPPER)
        line.drive(a.base_path, a.landed)
        if not a.success or a.arm_waypoints is None:
            unloads.append(ScheduledUnload(**common))
            continue
        if gripper is None:
            raise ValueError(f"unload {a.index} ({a.target_name}) has no object to release: "
                             f"the station has {num_objects} objects")
        line.move_arm(a.arm_times, a.arm_waypoints)
        line.wait(settle)
        holds.close(gripper, line.t)
        unloads.append(ScheduledUnload(**common, object_index=gripper, release_time=line.t,
                                       kinematic_placed=np.asarray(a.placed, dtype=float)))
        gripper = None
        line.wait(settle)
        back = a.arm_times[-1] - a.arm_times[::-1]
        line.move_arm(back, a.arm_waypoints[::-1])
        line.wait(settle)
    line.wait(2.0 * settle)  # the last released object comes to rest
    base, arm = line.trajectories()
    return ExecutionSchedule(base, arm, holds.intervals(), num_objects, tuple(unloads),
                             held_at_start)


class PlanExecutor(LeafSystem):
    """Plays an :class:`ExecutionSchedule` on the station's command inputs.

    .. pydrake_system::

        name: PlanExecutor
        output_ports:
        - base_pose_command
        - arm_position_command
        - grasp_command

    The schedule is an abstract parameter (default: hold ``start`` with the arm in
    ``Q_CARRY``); set it per context with :meth:`set_schedule`.

    Args:
        num_objects: The size of ``grasp_command``.
        start: The base pose the default schedule holds.
    """

    def __init__(self, num_objects: int, start) -> None:
        super().__init__()
        self._n = int(num_objects)
        self._index = self.DeclareAbstractParameter(
            AbstractValue.Make(ExecutionSchedule.hold(start, self._n)))
        self.DeclareVectorOutputPort("base_pose_command", 3, self._CalcBase)
        self.DeclareVectorOutputPort("arm_position_command", 6, self._CalcArm)
        self.DeclareVectorOutputPort("grasp_command", max(self._n, 1), self._CalcGrasp)

    @property
    def num_objects(self) -> int:
        return self._n

    def set_schedule(self, context, schedule: ExecutionSchedule) -> None:
        """Plays ``schedule`` in ``context`` (this system's context)."""
        if schedule.num_objects != self._n:
            raise ValueError(f"schedule for {schedule.num_objects} objects, executor has "
                             f"{self._n}")
        context.get_mutable_abstract_parameter(self._index).set_value(schedule)

    def schedule(self, context) -> ExecutionSchedule:
        return context.get_abstract_parameter(self._index).get_value()

    def _CalcBase(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.schedule(context).base.value(context.get_time()).ravel())

    def _CalcArm(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.schedule(context).arm.value(context.get_time()).ravel())

    def _CalcGrasp(self, context, output: BasicVector) -> None:
        g = self.schedule(context).grasp(context.get_time())
        output.SetFromVector(g if self._n else np.zeros(1))
