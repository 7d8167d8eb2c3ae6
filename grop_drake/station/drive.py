"""How the base drives a navigation path: the RMP 110 is a differential drive.

:func:`plan_drive` turns a path (the navigator's waypoints) into base pose knots: turn in place
to each leg's direction (driving forward or in reverse, whichever turns less), drive it
straight at ``navigation.velocity``, turn in place to the final heading at :data:`TURN_RATE`;
where the map says the chassis cannot turn where it stands (it faces the table it served), it
first reverses straight, at most :data:`BACK_OFF`. The heading is continuous (each turn is the
shorter one), which is what the base servo tracks.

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

__all__ = ["BACK_OFF", "CHASSIS_HALF_WIDTH", "SWEEP_ANGLE", "SWEEP_STEP", "TURN_RADIUS",
           "TURN_RATE", "BaseDrive", "plan_drive"]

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

    def append(p, duration):
        nonlocal pose
        if duration < 1e-6:
            return
        times.append(times[-1] + duration)
        poses.append(np.asarray(p, dtype=float))
        pose = poses[-1].copy()

    back = _back_off(pose, occupancy)
    if back is not None:
        append(back, float(np.linalg.norm(back[:2] - pose[:2])) / velocity)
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
        append(pose + (0.0, 0.0, turn), abs(turn) / TURN_RATE)
        append(np.array([p[0], p[1], pose[2]]), length / velocity)
    turn = float(wrap_angle(final_pose[2] - pose[2]))
    append(pose + (0.0, 0.0, turn), abs(turn) / TURN_RATE)
    return BaseDrive(np.array(times), np.array(poses))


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
