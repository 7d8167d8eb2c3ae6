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
node is computed on first use and kept for the process (:func:`irm_node` is memoised on the
scenario's YAML; the environment does not enter). Beyond ``end_cap`` from an end, the end
is out of reach and the map no longer depends on ``d_end``.

**The heatmap of one target (per environment).** :class:`IrmEvaluator` interpolates the
four surrounding nodes bilinearly in ``(d_edge, d_end)`` (mirrored to the target's side and
end) to the reach map ``R0`` on the target's image, multiplies it by the exact-footprint
freedom ``F`` of each pixel's pose in the real world (the chairs and people whose poses the
world knows, checked by its collision checker), and convolves ``R0 F`` with the Gaussian
landing noise (:func:`~grop_drake.feasibility.heatmap.noise_aware`, ``noise.sigma_xy``):
``h(x) = E_e[R0(x + e) F(x + e)]``, the probability that the landed pose is collision-free and
reaches the target. It models the arm and the base against the table and the base against
the obstacles; it does not model the arm against the obstacles, nor the heading noise.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from grop_drake.feasibility.heatmap import Heatmap, noise_aware
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.planning.evaluators import _Cached
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.robot import MAX_REACH
from grop_drake.world.scenario import (
    BaselineParams,
    EnvironmentParams,
    NoiseModel,
    Scenario,
    TargetParams,
    dump_scenario,
    scenario_from_yaml,
)
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry

__all__ = ["IRM_TAG", "IrmEvaluator", "IrmLattice", "irm_node", "irm_reach_map", "map_key"]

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


def map_key(scenario: Scenario) -> str:
    """The scenario as the map reads it: its robot, tables, static world and manipulation,
    with the sections that do not enter a noise-free trial on the empty table (landing
    noise, chairs, targets, the baselines' radius) at their defaults -- so every setting of
    those shares one map."""
    return dump_scenario(dataclasses.replace(
        scenario, noise=NoiseModel(), environment=EnvironmentParams(), targets=TargetParams(),
        baselines=BaselineParams()))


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
def irm_node(scenario_yaml: str, lattice: IrmLattice, i_edge: int, j_end: int) -> np.ndarray:
    """The reach map (H, W) of lattice node ``(i_edge, j_end)``: 1 where a noise-free trial
    from that pixel's pose (facing the target) unloads, in the empty world (read-only).
    ``scenario_yaml``: :func:`map_key` of the scenario."""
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
    return [(i, 1.0 - w), (i + 1, w)]


def irm_reach_map(scenario_yaml: str, lattice: IrmLattice, table, target: np.ndarray
                  ) -> np.ndarray:
    """``R0`` on ``target``'s image (H, W): the nodes around the target's ``(d_edge, d_end)``,
    interpolated and mirrored to its side (columns run along +y) and end (rows along +x)."""
    (cx, cy), (hx, hy) = table.center, table.half
    dy, dx = float(target[1]) - cy, float(target[0]) - cx
    d_edge, d_end = hy - abs(dy), hx - abs(dx)
    out = None
    for i, wi in _lattice_weights(d_edge, lattice.edge_step, hy):
        for j, wj in _lattice_weights(d_end, lattice.end_step, min(lattice.end_cap, hx)):
            m = wi * wj * irm_node(scenario_yaml, lattice, i, j)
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

    :attr:`seconds` counts everything a heatmap costs here, including the nodes this process
    computes on first use; :attr:`node_seconds` is that one-off part alone.
    """

    def __init__(self, world: TrialWorld, lattice: IrmLattice | None = None):
        super().__init__()
        self.world = world
        self.lattice = lattice if lattice is not None else IrmLattice()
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
        out = irm_reach_map(self._yaml, self.lattice, self.world.environment.table, target)
        if irm_node.cache_info().misses != before:
            self.node_seconds += time.perf_counter() - start
        return out

    def _compute(self, target: np.ndarray) -> Heatmap:
        world = self.world
        r0 = self.reach_map(target)
        image = self.image_geometry
        sigma = world.scenario.noise.sigma_xy if world.scenario.noise.kind != "none" else 0.0
        # The footprint check only where some landing could reach (R0 > 0 within 3 sigma).
        halo = max(1, int(math.ceil(_FREE_SIGMAS * sigma / image.meters_per_pixel)))
        near = ndimage.maximum_filter(r0 > 0, size=2 * halo + 1)
        centres = image.pixel_centers_world(target)
        free = np.zeros_like(r0)
        for v, u in np.argwhere(near):
            xy = centres[v, u]
            free[v, u] = world.base_free(np.array([xy[0], xy[1], facing_heading(xy, target)]))
        return noise_aware(Heatmap(r0 * free, image, target), sigma)
