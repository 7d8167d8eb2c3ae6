"""Goals off the grid: the argmax cell of a heatmap, refined on a finer lattice around it.

The label grid's cells are 0.25 m x 0.125 m apart, and none lies straight in front of a
target (the nearest are +-0.0625 m or +-0.125 m along the edge), but Psi is a continuous map:
the FCN is fully convolutional and its dense output has one value per image pixel (0.0625 m),
the IRM is dense too, and :meth:`Heatmap.fea_m` interpolates bilinearly. Refinement (a
:class:`~grop_drake.planning.config.HeatmapGoals` with ``refine_radius > 0``, ``power=inf``)
takes the best cell of the region as the grid argmax would, then scores every point of a
square lattice of pitch ``refine_step`` within ``refine_radius`` of it that lies in the side's
half, by the (``smooth_sigma``-smoothed) map, and returns the best one whose pose (facing the
target) passes the trial's own goal check (exact footprint free, reachable from the start);
the cell itself is always a candidate. The value at the returned goal is its Fea^t.
"""

from __future__ import annotations

import math

import numpy as np

from grop_drake.feasibility.heatmap import Heatmap, noise_aware, selection_probabilities
from grop_drake.planning.config import HeatmapGoals
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location
from grop_drake.trials.trial import facing_heading

__all__ = ["MAX_REFINE_CHECKS", "refine_goal", "refine_lattice"]

#: At most this many refined candidates (best first) get the goal check before the cell
#: itself is returned.
MAX_REFINE_CHECKS = 48


def refine_lattice(radius: float, step: float) -> np.ndarray:
    """Offsets (K, 2) of the square lattice of pitch ``step`` within ``radius`` (0 first)."""
    n = int(math.floor(radius / step + 1e-9))
    k = np.arange(-n, n + 1) * step
    off = np.stack(np.meshgrid(k, k, indexing="ij"), -1).reshape(-1, 2)
    off = off[np.linalg.norm(off, axis=1) <= radius + 1e-9]
    order = np.argsort(np.linalg.norm(off, axis=1), kind="stable")
    return off[order]


def refine_goal(h: Heatmap, geometry: LocationGeometry, location: Location,
                goals: HeatmapGoals) -> tuple[np.ndarray, float]:
    """The refined argmax goal [x, y, theta] of ``near(t, side)`` and its value.

    Raises:
        ValueError: an empty region, or a rule that does not refine.
    """
    if not goals.refines:
        raise ValueError(f"{goals!r} does not refine (refine_radius = 0)")
    region = geometry.region(location)
    target = geometry.target_position(location.target)
    source = h if goals.smooth_sigma <= 0 else noise_aware(h, goals.smooth_sigma)
    pts, p = selection_probabilities(h, region.xy, math.inf, goals.smooth_sigma)
    best = int(np.argmax(p))
    cell = np.array(region.poses[best])
    xy = pts[best] + refine_lattice(goals.refine_radius, goals.refine_step)
    split = geometry.table.center[1]
    keep = xy[:, 1] < split if location.side == "south" else xy[:, 1] >= split
    keep &= geometry.world.occupancy.grid.inside(xy)
    keep[0] = True  # the cell itself (a region pose: in its half and free)
    xy = xy[keep]
    values = source.fea_m(xy)
    cell_value = float(values[0])
    order = np.argsort(-values, kind="stable")  # ties: nearer the cell first
    world = geometry.world
    for i in order[:MAX_REFINE_CHECKS]:
        if values[i] <= cell_value and i != 0:
            break  # nothing better than the cell remains
        if i == 0:
            return cell, cell_value
        pose = np.array([xy[i, 0], xy[i, 1], facing_heading(xy[i], target)])
        free, distance = world.goal_check(world.start, pose)
        if free and math.isfinite(distance):
            return pose, float(values[i])
    return cell, cell_value
