"""The standoff goal rule (:class:`~grop_drake.planning.config.StandoffGoals`): no learning,
only the table's geometry and the obstacles' collision checks.

A waiter stands a fixed distance clear of the table edge straight in front of the place
setting. For ``near(t, side)`` the rule takes the side's long edge and (``ends``) the two
table ends, nearest first (distance from the edge's foot point to the target), and on each
walks along the edge from the foot point -- 0, +1, -1, +2, ... ``nudge_step`` -- to the first
pose, facing the target, that

* lies in the side's half of the room (the same split as ``near``'s region),
* has a collision-free exact base footprint (arm in carry; :meth:`LocationGeometry.pose_free`),
* is reachable by navigation from the robot's start (a finite geodesic distance), and
* has the target within the arm's measured reach (:data:`~grop_drake.world.robot.MAX_REACH`).

If no edge has such a pose within ``max_nudge``, the rule falls back to the region's free
cell nearest the target (the same fallback as the baselines' rule); an empty region has no
goal. The goal is off the label grid: nothing but the geometry decides it.
"""

from __future__ import annotations

import math

import numpy as np

from grop_drake.planning.config import StandoffGoals
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location
from grop_drake.trials.trial import facing_heading
from grop_drake.world.robot import MAX_REACH

__all__ = ["edge_candidates", "standoff_goal"]

#: How far inside its half a table-end pose must stay off the side split (m): ``near``'s
#: south half is ``y < split``, so a pose exactly on the split would belong to the north.
_SPLIT_MARGIN = 1e-3


def edge_candidates(geometry: LocationGeometry, target: np.ndarray, side: str,
                    rule: StandoffGoals) -> list[tuple[np.ndarray, np.ndarray]]:
    """The side's edges as ``(foot point [x, y], unit direction along the edge)``, nearest to
    the target first (ties: the long edge, then the -x end)."""
    table = geometry.table
    cx, cy = table.center
    hx, hy = table.half
    if side not in ("south", "north"):
        raise ValueError(f"banquet sides are 'south' and 'north', got {side!r}")
    s = -1.0 if side == "south" else 1.0
    tx = float(np.clip(target[0], cx - hx, cx + hx))
    out = [(np.array([tx, cy + s * (hy + rule.standoff)]), np.array([1.0, 0.0]))]
    if rule.ends:
        # At the target's y, kept inside the side's half (a far-side end pose stands at the
        # split line, just inside this side).
        y = float(target[1])
        y = min(y, cy - _SPLIT_MARGIN) if s < 0 else max(y, cy)
        for e in (-1.0, 1.0):
            out.append((np.array([cx + e * (hx + rule.standoff), y]), np.array([0.0, 1.0])))
    d = [float(np.linalg.norm(p - target[:2])) for p, _ in out]
    order = sorted(range(len(out)), key=lambda i: (round(d[i], 9), i))
    return [out[i] for i in order]


def _in_half(geometry: LocationGeometry, xy: np.ndarray, side: str) -> bool:
    split = geometry.table.center[1]
    return bool(xy[1] < split) if side == "south" else bool(xy[1] >= split)


def standoff_goal(geometry: LocationGeometry, location: Location,
                  rule: StandoffGoals) -> np.ndarray | None:
    """The rule's goal [x, y, theta] for ``near(t, side)`` (None: the side has no free pose).

    Raises:
        ValueError: not a ``near`` location.
    """
    if location.kind != "near":
        raise ValueError(f"the standoff rule grounds 'near' locations, got {location!r}")
    target = geometry.target_position(location.target)
    side = location.side
    world = geometry.world
    steps = int(math.floor(rule.max_nudge / rule.nudge_step + 1e-9))
    offsets = [0.0]
    for k in range(1, steps + 1):
        offsets += [k * rule.nudge_step, -k * rule.nudge_step]
    for foot, direction in edge_candidates(geometry, target, side, rule):
        for off in offsets:
            xy = foot + off * direction
            if not _in_half(geometry, xy, side):
                continue
            if float(np.linalg.norm(xy - target[:2])) > MAX_REACH:
                continue
            pose = np.array([xy[0], xy[1], facing_heading(xy, target)])
            if not world.occupancy.grid.inside(xy):
                continue
            # The trial's own first check (cached on the world): footprint free and a finite
            # path from the start.
            free, distance = world.goal_check(world.start, pose)
            if free and math.isfinite(distance):
                return pose
    region = geometry.region(location)
    if region.is_empty:
        return None
    d = np.linalg.norm(region.xy - target[:2], axis=1)
    return np.array(region.poses[int(np.argmin(d))])
