"""2D navigation: an occupancy map derived from scene geometry, shortest paths, travel time.

The map is computed from the collision geometry of every non-robot body in a Drake plant
(:func:`occupancy_map_from_plant`): each shape whose vertical extent overlaps the band that the
base occupies is projected onto the floor (convex hull of its points) and rasterised. Path
planning treats the base as a disc: obstacles are inflated by
``NavigationParams.inflation_radius`` and geodesic distances come from scikit-image's
minimum-cost-path solver (``MCP_Geometric``). Goal and landing poses are checked separately,
against the exact base footprint, by the collision checker (see :mod:`grop_drake.trials.trial`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull
from skimage.draw import polygon as draw_polygon
from skimage.graph import MCP_Geometric

from grop_drake.world.scenario import Scenario


class NavigationError(ValueError):
    """A navigation query that makes no sense (outside the map, NaN pose)."""


@dataclass(frozen=True)
class GridSpec:
    """A floor grid: lower-left corner (x0, y0), resolution, shape (nx, ny) indexed [ix, iy]."""

    x0: float
    y0: float
    resolution: float
    nx: int
    ny: int

    def to_index(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        return np.floor((xy[..., :2] - (self.x0, self.y0)) / self.resolution).astype(int)

    def to_world(self, ij: np.ndarray) -> np.ndarray:
        ij = np.asarray(ij, dtype=float)
        return (ij + 0.5) * self.resolution + (self.x0, self.y0)

    def inside(self, xy: np.ndarray) -> np.ndarray:
        ij = self.to_index(xy)
        return (ij[..., 0] >= 0) & (ij[..., 0] < self.nx) & (ij[..., 1] >= 0) & (
            ij[..., 1] < self.ny)


@dataclass
class OccupancyMap:
    """Occupied cells (True) of a floor grid, plus the inflated map used for path planning."""

    grid: GridSpec
    occupied: np.ndarray
    inflation_radius: float
    inflated: np.ndarray = field(init=False)
    clearance: np.ndarray = field(init=False)

    def __post_init__(self):
        # Distance (m) from each cell to the nearest occupied cell or the map border.
        free = np.pad(~self.occupied, 1, constant_values=False)
        self.clearance = ndimage.distance_transform_edt(free)[1:-1, 1:-1] * self.grid.resolution
        self.inflated = self.clearance < self.inflation_radius

    def __repr__(self) -> str:
        g = self.grid
        return (f"OccupancyMap({g.nx}x{g.ny} @ {g.resolution} m, "
                f"{self.occupied.mean():.1%} occupied)")

    def check_pose(self, pose: np.ndarray) -> np.ndarray:
        """Validates a pose [x, y(, theta)] (finite, inside the map); returns it as floats.

        Raises:
            NavigationError: for NaN/inf or a position outside the map.
        """
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape[0] not in (2, 3) or not np.all(np.isfinite(p)):
            raise NavigationError(f"pose must be 2 or 3 finite numbers, got {pose!r}")
        if not bool(self.grid.inside(p[:2])):
            g = self.grid
            raise NavigationError(
                f"pose {p[:2]} is outside the map [{g.x0:.2f}, {g.x0 + g.nx * g.resolution:.2f}]"
                f" x [{g.y0:.2f}, {g.y0 + g.ny * g.resolution:.2f}]")
        return p

    def is_free(self, xy: np.ndarray, inflated: bool = True) -> bool:
        """True if the position's cell is free (in the inflated map by default)."""
        i, j = self.grid.to_index(self.check_pose(xy)[:2])
        return not bool((self.inflated if inflated else self.occupied)[i, j])


def _shape_points(shape) -> np.ndarray | None:
    """Points (in the geometry frame) whose convex hull bounds the shape."""
    from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere

    if isinstance(shape, Box):
        h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    if isinstance(shape, Cylinder):
        r, hz = shape.radius(), 0.5 * shape.length()
        return np.vstack([ring * r + (0, 0, -hz), ring * r + (0, 0, hz)])
    if isinstance(shape, Capsule):
        r, hz = shape.radius(), 0.5 * shape.length()
        return np.vstack([ring * r + (0, 0, -hz - r), ring * r + (0, 0, hz + r),
                          ring * r + (0, 0, -hz), ring * r + (0, 0, hz)])
    if isinstance(shape, Sphere):
        r = shape.radius()
        return np.vstack([ring * r, [[0, 0, -r], [0, 0, r]]])
    if isinstance(shape, Ellipsoid):
        a, b, c = shape.a(), shape.b(), shape.c()
        return np.vstack([ring * (a, b, 0), [[0, 0, -c], [0, 0, c]]])
    return None


def occupancy_map_from_plant(plant, plant_context, scene_graph_inspector, query_object,
                          robot_instances, scenario: Scenario) -> OccupancyMap:
    """Rasterises the floor footprint of every non-robot collision geometry.

    Args:
        plant: A finalized MultibodyPlant registered with a SceneGraph.
        plant_context: Its context (for geometry poses).
        scene_graph_inspector: ``query_object.inspector()``.
        query_object: The SceneGraph QueryObject evaluated in the same diagram context.
        robot_instances: Model instances to leave out (the robot).
        scenario: Supplies room bounds and navigation parameters.
    """
    nav = scenario.navigation
    xmin, xmax, ymin, ymax = scenario.room
    res = nav.resolution
    grid = GridSpec(xmin, ymin, res, int(math.ceil((xmax - xmin) / res)),
                    int(math.ceil((ymax - ymin) / res)))
    occupied = np.zeros((grid.nx, grid.ny), dtype=bool)
    zlo, zhi = nav.obstacle_z_range
    robot = set(int(m) for m in robot_instances)
    for gid in scene_graph_inspector.GetAllGeometryIds():
        if scene_graph_inspector.GetProximityProperties(gid) is None:
            continue
        body = plant.GetBodyFromFrameId(scene_graph_inspector.GetFrameId(gid))
        if body is None or int(body.model_instance()) in robot:
            continue
        pts = _shape_points(scene_graph_inspector.GetShape(gid))
        if pts is None:
            continue
        X_WG = query_object.GetPoseInWorld(gid)
        p_W = (X_WG.rotation().matrix() @ pts.T).T + X_WG.translation()
        if p_W[:, 2].max() < zlo or p_W[:, 2].min() > zhi:
            continue
        xy = p_W[:, :2]
        try:
            hull = xy[ConvexHull(xy).vertices]
        except Exception:  # Degenerate (flat) footprint: use the raw points.
            hull = xy
        ij = (hull - (grid.x0, grid.y0)) / res
        rr, cc = draw_polygon(ij[:, 0], ij[:, 1], shape=occupied.shape)
        occupied[rr, cc] = True
        # Cells that the polygon's edges only graze still count (conservative).
        ci = np.clip(np.floor(ij).astype(int), 0, [grid.nx - 1, grid.ny - 1])
        occupied[ci[:, 0], ci[:, 1]] = True
    return OccupancyMap(grid, occupied, nav.inflation_radius)


@dataclass
class Path2D:
    """A collision-free base path (world [x, y] waypoints) and its length."""

    waypoints: np.ndarray
    length: float

    def __repr__(self) -> str:
        return f"Path2D({len(self.waypoints)} pts, {self.length:.2f} m)"

    def duration(self, velocity: float) -> float:
        return self.length / velocity


class Navigator:
    """Shortest collision-free base paths on an inflated occupancy map.

    Distance fields are cached per source cell, so repeated queries from the same start (data
    collection, GROP's cost evaluation) cost one array lookup.
    """

    def __init__(self, occupancy: OccupancyMap, max_cached_sources: int = 64):
        self.map = occupancy
        self._costs = np.where(occupancy.inflated, np.inf, 1.0)
        self._fields: dict[tuple[int, int], tuple[np.ndarray, MCP_Geometric]] = {}
        self._max = max_cached_sources

    def _field(self, start_xy: np.ndarray):
        ij = tuple(int(v) for v in self.map.grid.to_index(start_xy))
        if ij not in self._fields:
            if len(self._fields) >= self._max:
                self._fields.pop(next(iter(self._fields)))
            mcp = MCP_Geometric(self._costs, fully_connected=True)
            cum, _ = mcp.find_costs([ij])
            self._fields[ij] = (cum, mcp)
        return ij, self._fields[ij]

    def _snap_free(self, xy: np.ndarray) -> np.ndarray | None:
        """The nearest free cell centre of the inflated map (for poses that sit in the
        inflation band, e.g. a pose pressed against a table); None inside an obstacle."""
        ij = self.map.grid.to_index(xy)
        if not self.map.inflated[ij[0], ij[1]]:
            return np.asarray(xy, dtype=float)[:2]
        if self.map.occupied[ij[0], ij[1]]:
            return None
        free = np.argwhere(~self.map.inflated)
        if len(free) == 0:
            raise NavigationError("the map has no free cell")
        k = np.argmin(np.sum((free - ij) ** 2, axis=1))
        return self.map.grid.to_world(free[k])

    def distance(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Path length (m) start -> goal; ``inf`` when the goal is not reachable.

        The straight line when it is free on the inflated map; otherwise the geodesic
        distance between the two cells plus the legs from the poses to their cell centres,
        which bounds the length of :meth:`plan`'s path from above. Poses inside the inflation
        band are first moved to the nearest free cell (the base is not a disc; the exact
        footprint is checked elsewhere), and that hop is added.
        """
        s = self.map.check_pose(start)[:2]
        g = self.map.check_pose(goal)[:2]
        s_free, g_free = self._snap_free(s), self._snap_free(g)
        if s_free is None or g_free is None:
            return math.inf
        if _segment_free(s, g, self.map):
            return float(np.linalg.norm(g - s))
        grid = self.map.grid
        hop = float(np.linalg.norm(s - s_free) + np.linalg.norm(g - g_free))
        legs = float(np.linalg.norm(s_free - grid.to_world(grid.to_index(s_free)))
                     + np.linalg.norm(g_free - grid.to_world(grid.to_index(g_free))))
        _, (cum, _) = self._field(s_free)
        gi = grid.to_index(g_free)
        d = float(cum[gi[0], gi[1]]) * grid.resolution
        return d + hop + legs if math.isfinite(d) else math.inf

    def reachable(self, start: np.ndarray, goal: np.ndarray) -> bool:
        return math.isfinite(self.distance(start, goal))

    def plan(self, start: np.ndarray, goal: np.ndarray) -> Path2D | None:
        """The shortest path from start to goal, or None if unreachable."""
        s = self.map.check_pose(start)[:2]
        g = self.map.check_pose(goal)[:2]
        s_free, g_free = self._snap_free(s), self._snap_free(g)
        if s_free is None or g_free is None:
            return None
        _, (cum, mcp) = self._field(s_free)
        gi = self.map.grid.to_index(g_free)
        if not math.isfinite(cum[gi[0], gi[1]]):
            return None
        cells = np.array(mcp.traceback(tuple(int(v) for v in gi)))
        pts = np.vstack([s, self.map.grid.to_world(cells), g])
        pts = _shortcut(pts, self.map)
        length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        return Path2D(pts, length)

    def travel_time(self, start: np.ndarray, goal: np.ndarray, velocity: float) -> float:
        return self.distance(start, goal) / velocity


def _shortcut(pts: np.ndarray, occupancy: OccupancyMap) -> np.ndarray:
    """Greedy line-of-sight smoothing of a grid path (keeps it collision-free)."""
    if len(pts) <= 2:
        return pts
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not _segment_free(pts[i], pts[j], occupancy):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)


def _segment_free(a: np.ndarray, b: np.ndarray, occupancy: OccupancyMap) -> bool:
    n = max(2, int(np.linalg.norm(b - a) / (0.5 * occupancy.grid.resolution)))
    pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
    ij = occupancy.grid.to_index(pts)
    ok = occupancy.grid.inside(pts)
    if not np.all(ok):
        return False
    return not np.any(occupancy.inflated[ij[:, 0], ij[:, 1]])
