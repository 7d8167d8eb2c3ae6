"""An inverse-reachability Psi (reuleaux-style): no learning, only the robot, the table and the
obstacles' known poses.

**The map (once per robot and table geometry).** For a target at distance ``d_edge`` from
the nearest long edge and ``d_end`` from the nearest table end, :func:`irm_node` runs one
noise-free trial (:func:`~grop_drake.trials.trial.run_trial` with ``noise=False``: the
arm's closed-form IK, its collision checks and its motion planner, exactly as every trial
does) from each pixel centre of the top-down image (0.0625 m) within reach of the target,
facing it, in the *empty* world (the scenario's static world, no chairs): 1 where the unload
succeeds. Targets lie on a lattice (:class:`IrmLattice`) in ``(d_edge, d_end)`` -- the two
numbers that place a target relative to a box table up to its mirror symmetries -- and a
node is computed on first use and kept for the process (:func:`irm_node` is memoised on
:func:`map_key`, the scenario as the map reads it; the environment does not enter). Beyond
``end_cap`` from an end, the end is out of reach and the map no longer depends on ``d_end``.

**On disk (optional).** Given a cache folder, :func:`irm_node` also keeps each node in
``<cache_dir>/irm_nodes/`` (:data:`NODE_FOLDER`): one ``.npz`` per node, written once through
:func:`~grop_drake.fileio.write_atomic` (so a killed run leaves only whole files, and the next
run computes only the missing nodes), named by the sha256 of its key -- the format, the sha256
of :func:`map_key`, the lattice, the node index and the code and Drake versions the dataset
manifests record (:func:`~grop_drake.dataset.collect.code_version`,
:func:`~grop_drake.dataset.collect.drake_version`). A file is used only if it holds that key
and a 0/1 map of the image's shape; anything else (corrupt, truncated, another key) is
recomputed and replaced. Without a cache folder nothing is written (the default).

**The heatmap of one target (per environment).** :class:`IrmEvaluator` interpolates the
four surrounding nodes bilinearly in ``(d_edge, d_end)`` (mirrored to the target's side and
end) to the reach map ``R0`` on the target's image, multiplies it by the exact-footprint
freedom ``F`` of each pixel's pose in the real world (the chairs and people whose poses the
world knows, checked by its collision checker), and convolves ``R0 F`` with the Gaussian
landing noise (:func:`~grop_drake.feasibility.heatmap.noise_aware`, ``noise.sigma_xy``):
``h(x) = E_e[R0(x + e) F(x + e)]``, the probability that the landed pose is collision-free and
reaches the target. It models the arm and the base against the table and the base against
the obstacles; it does not model the arm against the obstacles, nor the heading noise.

**Its engineering parameters** (the scenario's ``baselines``; fitted on training labels by
:mod:`grop_drake.studies.rival_fit`): ``irm_clearance`` -- ``F`` counts a pose free only if it
is also free shifted by that much forward, back and to either side (the base's margin that
physics asks for, e.g. the chassis corners when it turns), and ``irm_noise_scale`` -- the
factor on ``sigma_xy`` of the convolution. The defaults (0, 1) are the model as described.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from grop_drake.dataset.collect import code_version, drake_version
from grop_drake.feasibility.heatmap import Heatmap, noise_aware
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.fileio import OutputWriteError, write_atomic
from grop_drake.planning.evaluators import _Cached
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.robot import MAX_REACH
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import dump_scenario, scenario_from_yaml
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry

__all__ = ["IRM_TAG", "MAP_FIELDS", "NODE_FOLDER", "NODE_FORMAT", "IrmEvaluator", "IrmLattice",
           "irm_node", "irm_reach_map", "map_key", "node_cache_key", "node_cache_path"]

IRM_TAG = 0x1237
#: How many landing-noise sigmas around a reaching pixel get the footprint check.
_FREE_SIGMAS = 3.0


@dataclass(frozen=True)
class IrmLattice:
    """Where the map's nodes lie: target distance to the nearest long edge (``edge_step``)
    and to the nearest end (``end_step``, up to ``end_cap``; farther targets use the cap)."""

    edge_step: float = 0.05
    end_step: float = 0.10
    end_cap: float = MAX_REACH + 0.45

    def __post_init__(self) -> None:
        for name in ("edge_step", "end_step", "end_cap"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"IrmLattice.{name} must be > 0, got {v}")


#: The parts of a :class:`~grop_drake.world.scenario.Scenario` that a noise-free trial on the
#: empty table reads, and the image the map is drawn on: the static world (``directives``,
#: ``package_xmls``, ``banquet_table``: the table's pose and size), the ``room`` and
#: ``navigation`` (the occupancy map the goal check and the path from the start use),
#: ``robot_start`` (the path's start), ``manipulation`` (IK, placement, motion) and
#: ``camera`` (the node's pixels). A whitelist: every other field -- the landing noise, the
#: chairs, the table clutter, the targets, the baselines, the label grid, the simulation,
#: the loading table and poses, and any field added later -- is at its default in
#: :func:`map_key`.
MAP_FIELDS = ("directives", "package_xmls", "banquet_table", "room", "robot_start",
              "navigation", "manipulation", "camera")
#: The folder of a cache folder that holds the nodes (:func:`node_cache_path`).
NODE_FOLDER = "irm_nodes"
#: The format tag of a node file (part of its key).
NODE_FORMAT = "grop_drake.irm_node/1"


def map_key(scenario: Scenario) -> str:
    """The scenario as the map reads it: a default Scenario with the :data:`MAP_FIELDS` of
    ``scenario`` (as YAML), so every setting of the other fields shares one map."""
    return dump_scenario(Scenario(**{name: getattr(scenario, name) for name in MAP_FIELDS}))


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[str, str]:
    """``(code version, Drake version)`` of this process (``git describe`` runs once)."""
    return code_version(), drake_version()


def node_cache_key(scenario_yaml: str, lattice: IrmLattice, i_edge: int, j_end: int) -> str:
    """The key (JSON text) a node's file must hold: the format, the sha256 of
    ``scenario_yaml`` (:func:`map_key`), the lattice, the node and the code's versions."""
    code, drake = _versions()
    return json.dumps({"format": NODE_FORMAT,
                       "map_key_sha256": hashlib.sha256(scenario_yaml.encode()).hexdigest(),
                       "lattice": [lattice.edge_step, lattice.end_step, lattice.end_cap],
                       "node": [int(i_edge), int(j_end)], "code_version": code,
                       "drake_version": drake}, sort_keys=True)


def node_cache_path(cache_dir: str | Path, key: str) -> Path:
    """Where the node of ``key`` (:func:`node_cache_key`) lives under ``cache_dir``."""
    return Path(cache_dir) / NODE_FOLDER / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz"


def _read_node(path: Path, key: str, shape: tuple[int, int]) -> np.ndarray | None:
    """The node stored at ``path`` (read-only floats), or None unless the file holds exactly
    ``key`` and a 0/1 map of ``shape``."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            if sorted(npz.files) != ["key", "reach"] or str(npz["key"]) != key:
                return None
            reach = npz["reach"]
    except FileNotFoundError:
        return None
    except Exception:  # zipfile.BadZipFile, ValueError, ... on truncated or foreign bytes.
        return None
    if reach.dtype != np.uint8 or reach.shape != shape or (reach > 1).any():
        return None
    out = reach.astype(float)
    out.setflags(write=False)
    return out


def _write_node(path: Path, key: str, reach: np.ndarray) -> None:
    """Writes a node's file atomically (creating its folder).

    Raises:
        OutputWriteError: the cache folder cannot be written (one line for the user).
    """
    buffer = io.BytesIO()
    np.savez(buffer, key=np.asarray(key), reach=reach.astype(np.uint8))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputWriteError(e.errno, f"cannot write {path}: {e.strerror}") from e
    write_atomic(path, buffer.getvalue())


@functools.lru_cache(maxsize=4)
def _node_shape(scenario_yaml: str) -> tuple[int, int]:
    """``(H, W)`` of a node of the scenario (its image), without building its world."""
    image = geometry_from_scenario(scenario_from_yaml(scenario_yaml))[0]
    return image.height, image.width


@functools.lru_cache(maxsize=4)
def _empty_world(scenario_yaml: str) -> TrialWorld:
    scenario = scenario_from_yaml(scenario_yaml)
    return TrialWorld(scenario, Environment(seed=0, chairs=(), table=table_geometry(scenario)))


def _node_target(world: TrialWorld, d_edge: float, d_end: float) -> np.ndarray:
    """The node's target: south side, +x end (the other three are its mirror images)."""
    table = world.environment.table
    (cx, cy), (hx, hy) = table.center, table.half
    return np.array([cx + hx - min(d_end, hx), cy - hy + min(d_edge, hy), table.top_z])


@functools.lru_cache(maxsize=1024)
def irm_node(scenario_yaml: str, lattice: IrmLattice, i_edge: int, j_end: int,
             cache_dir: Path | None = None) -> np.ndarray:
    """The reach map (H, W) of lattice node ``(i_edge, j_end)``: 1 where a noise-free trial
    from that pixel's pose (facing the target) unloads, in the empty world (read-only).
    ``scenario_yaml``: :func:`map_key` of the scenario. ``cache_dir``: also keep the node on
    disk there (see the module docstring; None: in this process only)."""
    if cache_dir is not None:
        key = node_cache_key(scenario_yaml, lattice, i_edge, j_end)
        path = node_cache_path(cache_dir, key)
        hit = _read_node(path, key, _node_shape(scenario_yaml))
        if hit is not None:
            return hit
    out = _build_node(scenario_yaml, lattice, i_edge, j_end)
    if cache_dir is not None:
        _write_node(path, key, out)
    return out


def _build_node(scenario_yaml: str, lattice: IrmLattice, i_edge: int, j_end: int
                ) -> np.ndarray:
    world = _empty_world(scenario_yaml)
    image = geometry_from_scenario(world.scenario)[0]
    target = _node_target(world, i_edge * lattice.edge_step,
                          min(j_end * lattice.end_step, lattice.end_cap))
    centres = image.pixel_centers_world(target)  # (H, W, 2)
    reach = MAX_REACH + world.scenario.manipulation.unload_tolerance
    out = np.zeros(centres.shape[:2])
    inside = world.occupancy.grid.inside(centres)
    close = np.linalg.norm(centres - target[:2], axis=-1) <= reach
    for v, u in np.argwhere(close & inside):
        xy = centres[v, u]
        pose = np.array([xy[0], xy[1], facing_heading(xy, target)])
        out[v, u] = run_trial(world, target, pose, (IRM_TAG, i_edge, j_end, int(v), int(u)),
                              noise=False).success
    out.setflags(write=False)
    return out


def _lattice_weights(value: float, step: float, top: float) -> list[tuple[int, float]]:
    """Node indices and bilinear weights of ``value`` on ``0, step, ..., top``."""
    value = min(max(value, 0.0), top)
    n_top = int(math.ceil(top / step - 1e-9))
    x = value / step
    i = min(int(math.floor(x)), max(n_top - 1, 0))
    w = x - i
    if n_top == 0 or w <= 1e-9:
        return [(i, 1.0)]
    if w >= 1.0 - 1e-9:  # at the top node: its neighbour would weigh 0 (and cost a node)
        return [(i + 1, 1.0)]
    return [(i, 1.0 - w), (i + 1, w)]


def irm_reach_map(scenario_yaml: str, lattice: IrmLattice, table, target: np.ndarray,
                  cache_dir: Path | None = None) -> np.ndarray:
    """``R0`` on ``target``'s image (H, W): the nodes around the target's ``(d_edge, d_end)``,
    interpolated and mirrored to its side (columns run along +y) and end (rows along +x).
    ``cache_dir``: :func:`irm_node`'s."""
    (cx, cy), (hx, hy) = table.center, table.half
    dy, dx = float(target[1]) - cy, float(target[0]) - cx
    d_edge, d_end = hy - abs(dy), hx - abs(dx)
    out = None
    for i, wi in _lattice_weights(d_edge, lattice.edge_step, hy):
        for j, wj in _lattice_weights(d_end, lattice.end_step, min(lattice.end_cap, hx)):
            m = wi * wj * irm_node(scenario_yaml, lattice, i, j, cache_dir)
            out = m if out is None else out + m
    if dy >= 0:  # north: mirror across the long axis
        out = out[:, ::-1]
    if dx < 0:  # -x end: mirror across the short axis
        out = out[::-1, :]
    return np.ascontiguousarray(out)


class IrmEvaluator(_Cached):
    """Psi from the inverse-reachability map and the environment's known obstacles.

    Args:
        world: The environment's trial world (its collision checker knows the obstacles).
        lattice: The map's nodes.
        cache_dir: A folder that keeps the nodes on disk across processes and runs
            (:func:`irm_node`; None: this process only).

    :attr:`seconds` counts everything a heatmap costs here, including the nodes this process
    computes on first use; :attr:`node_seconds` is that one-off part alone.
    """

    def __init__(self, world: TrialWorld, lattice: IrmLattice | None = None,
                 cache_dir: str | Path | None = None):
        super().__init__()
        self.world = world
        self.lattice = lattice if lattice is not None else IrmLattice()
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.image_geometry = geometry_from_scenario(world.scenario)[0]
        self._yaml = map_key(world.scenario)
        #: Seconds spent computing lattice nodes (the map's one-off build, part of seconds).
        self.node_seconds = 0.0

    def __repr__(self) -> str:
        return f"IrmEvaluator({self.lattice}, {len(self._cache)} cached)"

    def reach_map(self, target: np.ndarray) -> np.ndarray:
        """``R0`` on the target's image (computing missing nodes, timed)."""
        before = irm_node.cache_info().misses
        start = time.perf_counter()
        out = irm_reach_map(self._yaml, self.lattice, self.world.environment.table, target,
                            self.cache_dir)
        if irm_node.cache_info().misses != before:
            self.node_seconds += time.perf_counter() - start
        return out

    def _compute(self, target: np.ndarray) -> Heatmap:
        r0 = self.reach_map(target)
        image = self.image_geometry
        return noise_aware(Heatmap(r0 * self.freedom(target, r0), image, target),
                           self.sigma)

    @property
    def sigma(self) -> float:
        """The landing noise it convolves with (``noise.sigma_xy`` x ``irm_noise_scale``)."""
        s = self.world.scenario
        return (s.noise.sigma_xy if s.noise.kind != "none" else 0.0) * \
            s.baselines.irm_noise_scale

    def freedom(self, target: np.ndarray, r0: np.ndarray,
                clearance: float | None = None) -> np.ndarray:
        """``F`` on the target's image: 1 where the base, facing the target, is free with
        ``clearance`` (default the scenario's ``irm_clearance``) to spare; computed only
        where some landing could reach (``R0 > 0`` within 3 sigma)."""
        world, image = self.world, self.image_geometry
        if clearance is None:
            clearance = world.scenario.baselines.irm_clearance
        halo = max(1, int(math.ceil(_FREE_SIGMAS * self.sigma / image.meters_per_pixel)))
        near = ndimage.maximum_filter(r0 > 0, size=2 * halo + 1)
        centres = image.pixel_centers_world(target)
        free = np.zeros_like(r0)
        for v, u in np.argwhere(near):
            xy = centres[v, u]
            theta = facing_heading(xy, target)
            free[v, u] = all(world.base_free(np.array([xy[0] + dx, xy[1] + dy, theta]))
                             for dx, dy in _shifts(theta, clearance))
        return free


def _shifts(theta: float, clearance: float) -> list[tuple[float, float]]:
    """The pose itself, and (with a clearance) shifted forward, back, left and right."""
    if clearance <= 0:
        return [(0.0, 0.0)]
    c, s = math.cos(theta) * clearance, math.sin(theta) * clearance
    return [(0.0, 0.0), (c, s), (-c, -s), (-s, c), (s, -c)]
