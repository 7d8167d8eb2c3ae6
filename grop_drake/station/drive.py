"""How the base drives a navigation path: the RMP 110 is a differential drive.

:func:`plan_drive` turns a path (the navigator's waypoints) into base pose knots: turn in place
to each leg's direction (driving forward or in reverse, whichever turns less), drive it
straight at ``navigation.velocity``, turn in place to the final heading at :data:`TURN_RATE`;
where the map says the chassis cannot turn where it stands (it faces the table it served), it
first reverses straight, at most :data:`BACK_OFF`. The heading is continuous (each turn is the
shorter one), which is what the base servo tracks. Every leg and turn starts and stops with a
bounded acceleration (:data:`ACCELERATION`, :data:`ANGULAR_ACCELERATION`; a trapezoidal
speed profile sampled at :data:`RAMP_KNOTS` knots per ramp): a speed that jumps makes the servo
overshoot the corner by ~2 cm, where nothing was checked (measured: 0.5 m/s steps left the
base 2.4 cm off its command, and turns begun there touched the table).
:func:`drive_to` is the one way a drive is planned (the executor's and the fast physics
mode's): the navigator's path from the pose to the goal, then :func:`plan_drive`.

:meth:`BaseDrive.swept_free` checks the whole motion against the planning model at every
:data:`SWEEP_STEP` / :data:`SWEEP_ANGLE`: the unload-only physics trial replaces the simulated
drive by this check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from grop_drake.station.control import wrap_angle

__all__ = ["ACCELERATION", "ANGULAR_ACCELERATION", "BACK_OFF", "CHASSIS_HALF_WIDTH",
           "RAMP_KNOTS", "SWEEP_ANGLE", "SWEEP_STEP", "TURN_RADIUS", "TURN_RATE", "BaseDrive",
           "drive_to", "plan_drive"]

#: Commanded heading rate of the turns in place (rad/s).
TURN_RATE = 1.0
#: Clearance (m) the chassis needs to turn in place: its half-diagonal (0.295 x 0.21 m
#: half extents: 0.362 m) plus a cell of the map.
TURN_RADIUS = 0.41
#: Clearance (m) of a straight reverse: the chassis' half width plus a cell.
CHASSIS_HALF_WIDTH = 0.26
#: Longest straight reverse (m) before a turn in place.
BACK_OFF = 0.3
#: Resolution of the swept check: translation (m) and rotation (rad) between checked poses.
SWEEP_STEP, SWEEP_ANGLE = 0.02, 0.05
#: Acceleration of the commanded speed profile (m/s^2, rad/s^2): the drive's assumption of
#: what the RMP 110's wheel controller allows (not a datasheet figure).
ACCELERATION, ANGULAR_ACCELERATION = 1.0, 2.0
#: Knots per acceleration or braking ramp (the command is piecewise linear between knots).
RAMP_KNOTS = 8


@dataclass(frozen=True, eq=False)
class BaseDrive:
    """Base pose knots [x, y, theta] at times (s, from 0), piecewise linear between them."""

    times: np.ndarray
    poses: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    @property
    def end(self) -> np.ndarray:
        return self.poses[-1].copy()

    def trajectory(self, t0: float = 0.0) -> PiecewisePolynomial:
        """The knots as a first-order hold starting at ``t0``."""
        if len(self.times) == 1:
            return PiecewisePolynomial(self.poses[0].reshape(3, 1))
        return PiecewisePolynomial.FirstOrderHold(t0 + self.times, self.poses.T)

    def swept_poses(self) -> np.ndarray:
        """Poses along the motion, no further apart than SWEEP_STEP / SWEEP_ANGLE."""
        out = [self.poses[0]]
        for a, b in zip(self.poses[:-1], self.poses[1:], strict=True):
            n = max(1, math.ceil(max(np.linalg.norm(b[:2] - a[:2]) / SWEEP_STEP,
                                     abs(b[2] - a[2]) / SWEEP_ANGLE)))
            out.extend(a + (b - a) * s for s in np.arange(1, n + 1) / n)
        return np.array(out)

    def swept_free(self, world) -> bool:
        """True when the robot (arm in carry) is collision-free along the whole motion in
        ``world`` (a TrialWorld)."""
        return all(world.base_free(p) for p in self.swept_poses())


def plan_drive(start, path_xy, final_pose, velocity: float, occupancy=None) -> BaseDrive:
    """The drive from ``start`` along ``path_xy``'s interior points to ``final_pose``.

    Args:
        start: The base pose now (its heading may be any branch; the knots continue it).
        path_xy: (k, 2) navigation waypoints from start to goal, or None (straight).
        final_pose: Where to stop [x, y, theta].
        velocity: Straight-line speed (m/s).
        occupancy: The OccupancyMap; when given, a drive from where the chassis cannot turn
            reverses first (:data:`BACK_OFF`).
    """
    pose = np.asarray(start, dtype=float).copy()
    final_pose = np.asarray(final_pose, dtype=float)
    times, poses = [0.0], [pose.copy()]

    def move(p, speed: float, acceleration: float) -> None:
        """Pose ``pose`` -> ``p`` along a straight line in (x, y, theta) at a trapezoidal speed."""
        nonlocal pose
        p = np.asarray(p, dtype=float)
        delta = p - pose
        length = float(np.linalg.norm(delta[:2])) if np.any(delta[:2]) else abs(float(delta[2]))
        if length < 1e-6:
            return
        for s, dt in _ramp_profile(length, speed, acceleration):
            times.append(times[-1] + dt)
            poses.append(pose + delta * s)
        pose = p.copy()

    back = _back_off(pose, occupancy)
    if back is not None:
        move(back, velocity, ACCELERATION)
    interior = [] if path_xy is None or len(path_xy) < 3 else list(path_xy[1:-1])
    for p in [*interior, final_pose[:2]]:
        leg = np.asarray(p, dtype=float) - pose[:2]
        length = float(np.linalg.norm(leg))
        if length < 1e-6:
            continue
        heading = math.atan2(leg[1], leg[0])
        turn = float(wrap_angle(heading - pose[2]))
        if abs(turn) > math.pi / 2:  # reverse instead
            turn = float(wrap_angle(heading + math.pi - pose[2]))
        move(pose + (0.0, 0.0, turn), TURN_RATE, ANGULAR_ACCELERATION)
        move(np.array([p[0], p[1], pose[2]]), velocity, ACCELERATION)
    turn = float(wrap_angle(final_pose[2] - pose[2]))
    move(pose + (0.0, 0.0, turn), TURN_RATE, ANGULAR_ACCELERATION)
    return BaseDrive(np.array(times), np.array(poses))


def _ramp_profile(length: float, speed: float, acceleration: float):
    """(fraction of ``length`` reached, seconds since the previous knot) of a trapezoidal
    speed profile from rest to rest: ramps of :data:`RAMP_KNOTS` knots, one cruise knot
    (a triangle when the move is too short to reach ``speed``)."""
    t_ramp = speed / acceleration
    d_ramp = 0.5 * acceleration * t_ramp ** 2
    if 2 * d_ramp > length:  # too short to reach the speed: a triangle
        t_ramp = math.sqrt(length / acceleration)
        d_ramp = 0.5 * length
    cruise = max(0.0, length - 2 * d_ramp) / speed
    taus = np.arange(1, RAMP_KNOTS + 1) * (t_ramp / RAMP_KNOTS)
    step = t_ramp / RAMP_KNOTS
    out = [(0.5 * acceleration * tau ** 2 / length, step) for tau in taus]  # accelerate
    if cruise > 1e-9:
        out.append(((length - d_ramp) / length, cruise))
    out += [((length - 0.5 * acceleration * (t_ramp - tau) ** 2) / length, step)  # brake
            for tau in taus]
    return out


def drive_to(world, pose, goal, velocity: float) -> BaseDrive:
    """The drive from ``pose`` to ``goal`` in ``world`` (a TrialWorld): the navigator's
    path, then :func:`plan_drive` (straight when the path has no interior points or none is
    found; a goal at the pose is a drive that only turns)."""
    pose = np.asarray(pose, dtype=float)
    goal = np.asarray(goal, dtype=float)
    path = (world.navigator.plan(pose, goal) if np.linalg.norm(goal[:2] - pose[:2]) > 1e-3
            else None)
    return plan_drive(pose, None if path is None else path.waypoints, goal, velocity,
                      world.occupancy)


def _back_off(pose: np.ndarray, occupancy) -> np.ndarray | None:
    """Where to reverse to (straight, at most BACK_OFF) before turning, or None."""
    if occupancy is None or _clear(occupancy, pose[:2], TURN_RADIUS):
        return None
    back = -np.array([math.cos(pose[2]), math.sin(pose[2])])
    for d in np.arange(0.05, BACK_OFF + 1e-9, 0.05):
        xy = pose[:2] + d * back
        if not _clear(occupancy, xy, CHASSIS_HALF_WIDTH):
            return None
        if _clear(occupancy, xy, TURN_RADIUS):
            return np.array([xy[0], xy[1], pose[2]])
    return None


def _clear(occupancy, xy: np.ndarray, radius: float) -> bool:
    grid = occupancy.grid
    if not bool(grid.inside(xy)):
        return False
    i, j = grid.to_index(xy)
    return bool(occupancy.clearance[i, j] >= radius)
