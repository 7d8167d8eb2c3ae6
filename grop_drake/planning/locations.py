"""The motion-layer side of the symbol-geometry table (``GEOMETRY_FUNCTIONS``).

:class:`LocationGeometry` is the one binding object GROP uses to turn a symbolic
:class:`~grop_drake.task_planning.planner.Location` into a :class:`Region`, a finite set of
candidate base poses:

* ``start`` -> :meth:`LocationGeometry.start_pose`: the robot's initial pose ``x^init``;
* ``loading(side)`` -> :meth:`LocationGeometry.loading_side_region`: the scenario's loading pose
  of that side (``Scenario.loading_poses``);
* ``near(t, side)`` -> :meth:`LocationGeometry.banquet_side_region`: the label-grid cells around
  target ``t`` on that side of the banquet table (south: world y below the table's centre
  line) whose pose, facing ``t`` (:func:`~grop_drake.trials.trial.facing_heading`), is obstacle-free
  for the exact base footprint with the arm in its carry pose — the paper's "a location is a
  set of obstacle-free 2D poses". The baselines' random goals pass the same check, so every
  method samples from the same set.

Regions are cached per location, so every plan that visits a location shares one region, and
``near`` regions (which depend only on the environment and the target, not on where the robot
starts) are also cached on the world, so every method and every replanning round of a task
share them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from grop_drake.feasibility.image_geometry import (
    LabelGrid,
    TopDownImageGeometry,
    geometry_from_scenario,
)
from grop_drake.planning.targets import target_key
from grop_drake.task_planning import Location, geometry_function_name
from grop_drake.trials.trial import TrialWorld, facing_heading
from grop_drake.world.navigation import Navigator

__all__ = ["LocationGeometry", "Region"]

#: At most this many ``near`` regions are kept per world (they do not depend on the start).
_MAX_CACHED_REGIONS = 4096


@dataclass(frozen=True, eq=False)
class Region:
    """The candidate base poses of one symbolic location.

    Attributes:
        location: The symbolic location.
        poses: (M, 3) candidate base poses [x, y, theta] (M may be 0 for a blocked side).
        target: World target [x, y, z] for ``near`` locations, else None.
        cells: (M, 2) label-grid (row, col) of each pose for ``near`` locations, else None.
    """

    location: Location
    poses: np.ndarray
    target: np.ndarray | None = None
    cells: np.ndarray | None = None

    def __post_init__(self) -> None:
        poses = np.array(self.poses, dtype=float).reshape(-1, 3)
        poses.setflags(write=False)
        object.__setattr__(self, "poses", poses)

    @property
    def xy(self) -> np.ndarray:
        """(M, 2) candidate base positions."""
        return self.poses[:, :2]

    @property
    def is_empty(self) -> bool:
        return len(self.poses) == 0

    def __len__(self) -> int:
        return len(self.poses)

    def __repr__(self) -> str:
        return f"Region({self.location!r}, {len(self.poses)} poses)"


class LocationGeometry:
    """Binds the task planner's locations to base poses in one environment.

    The method names are the values of ``GEOMETRY_FUNCTIONS``; :meth:`region` dispatches on
    them, so the table stays the single place where symbols meet geometry.

    Args:
        world: The environment's trial world (occupancy map, collision checker, start pose).
        targets: Target name -> world position [x, y(, z)] on the banquet table.
        navigator: The navigator for path costs (default ``world.navigator``); pass a fresh
            ``Navigator(world.occupancy)`` to time planning without cached distance fields.
        x_init: The robot's initial pose (default ``world.start``).
    """

    def __init__(self, world: TrialWorld, targets: Mapping[str, np.ndarray],
                 navigator: Navigator | None = None, x_init: np.ndarray | None = None):
        self.world = world
        self.scenario = world.scenario
        self.table = world.environment.table
        self.navigator = world.navigator if navigator is None else navigator
        self.image_geometry: TopDownImageGeometry
        self.label_grid: LabelGrid
        self.image_geometry, self.label_grid = geometry_from_scenario(world.scenario)
        self.targets: dict[str, np.ndarray] = {}
        for name, p in targets.items():
            t = np.asarray(p, dtype=float).reshape(-1)
            if t.shape == (2,):
                t = np.append(t, self.table.top_z)
            if t.shape != (3,) or not np.all(np.isfinite(t)):
                raise ValueError(f"target {name!r} must be 2 or 3 finite numbers, got {p!r}")
            t.setflags(write=False)
            self.targets[str(name)] = t
        x0 = world.start if x_init is None else world.occupancy.check_pose(x_init)
        if x0.shape != (3,):
            raise ValueError(f"x_init must be [x, y, theta], got {x0}")
        self.x_init = np.array(x0, dtype=float)
        self._regions: dict[Location, Region] = {}

    def __repr__(self) -> str:
        return (f"LocationGeometry({self.world.environment!r}, targets="
                f"{sorted(self.targets)})")

    def with_start(self, x_init: np.ndarray) -> LocationGeometry:
        """A copy whose ``start`` is ``x_init`` (same world, navigator and targets)."""
        return LocationGeometry(self.world, self.targets, self.navigator, x_init)

    # ------------------------------------------------------------------ the table's functions
    def region(self, location: Location) -> Region:
        """The region of any location, through ``GEOMETRY_FUNCTIONS`` (cached)."""
        hit = self._regions.get(location)
        if hit is None:
            hit = getattr(self, geometry_function_name(location))(location)
            self._regions[location] = hit
        return hit

    def start_pose(self, location: Location) -> Region:
        """``start``: the single pose ``x^init``."""
        _expect(location, "start")
        return Region(location, self.x_init[None, :])

    def loading_side_region(self, location: Location) -> Region:
        """``loading(side)``: the scenario's loading pose of that side."""
        _expect(location, "loading")
        poses = self.scenario.loading_poses
        if location.side not in poses:
            raise KeyError(f"no loading pose for side {location.side!r}; the scenario has "
                           f"{sorted(poses)}")
        return Region(location, np.asarray(poses[location.side], dtype=float)[None, :])

    def banquet_side_region(self, location: Location) -> Region:
        """``near(t, side)``: free label-grid cells around ``t`` on that side, facing ``t``."""
        _expect(location, "near")
        target = self.target_position(location.target)
        cache = self.world.region_cache
        key = ("near", target_key(target), location.side)
        hit = cache.get(key)
        if hit is not None:
            return Region(location, hit.poses, target=target, cells=hit.cells)
        region = self._near_region(location, target)
        if len(cache) >= _MAX_CACHED_REGIONS:
            cache.clear()
        cache[key] = region
        return region

    def _near_region(self, location: Location, target: np.ndarray) -> Region:
        cells = self.label_grid.cell_positions(target)  # (rows, cols, 2)
        rc = np.argwhere(np.ones(self.label_grid.shape, dtype=bool))
        xy = cells.reshape(-1, 2)
        split = self.table.center[1]
        if location.side == "south":
            keep = xy[:, 1] < split
        elif location.side == "north":
            keep = xy[:, 1] >= split
        else:
            raise ValueError(f"banquet sides are 'south' and 'north', got {location.side!r}")
        occ = self.world.occupancy
        inside = occ.grid.inside(xy)
        ij = np.clip(occ.grid.to_index(xy), 0, [occ.grid.nx - 1, occ.grid.ny - 1])
        # The inflated map is a cheap pre-screen; the exact footprint decides.
        keep &= inside & ~occ.occupied[ij[:, 0], ij[:, 1]]
        xy, rc = xy[keep], rc[keep]
        theta = np.array([facing_heading(p, target) for p in xy]).reshape(-1, 1)
        poses = np.hstack([xy, theta])
        free = np.array([self.pose_free(p) for p in poses], dtype=bool)
        return Region(location, poses[free].reshape(-1, 3), target=target, cells=rc[free])

    # ----------------------------------------------------------------------------- helpers
    def target_position(self, name: str) -> np.ndarray:
        """World [x, y, z] of target ``name``."""
        try:
            return self.targets[name]
        except KeyError:
            raise KeyError(f"unknown target {name!r}; known: {sorted(self.targets)}") from None

    def pose_free(self, pose: np.ndarray) -> bool:
        """Exact-footprint check of a base pose (arm in carry)."""
        return self.world.base_free(np.asarray(pose, dtype=float))

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Geodesic base distance (m) from ``a`` to ``b``; inf when unreachable."""
        if a is None or b is None:
            return math.inf
        return self.navigator.distance(a, b)


def _expect(location: Location, kind: str) -> None:
    if location.kind != kind:
        raise ValueError(f"expected a {kind!r} location, got {location!r}")
