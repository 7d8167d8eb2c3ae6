"""A synthetic feasibility dataset in the collector's shard format, for tests and benchmarks.

The world mimics the banquet scenario: a table along world x centred at the origin, red chairs
at seat slots on both long sides, targets on the table near one edge. The success probability
of a base cell ``x`` is an analytic rule averaged over a fixed set of Gaussian placement-noise
offsets ``e``: success iff ``x + e`` is free (off the table band and clear of every chair by
the robot radius) and ``min_reach <= |x + e - y| <= max_reach``. Labels are Binomial(trials,
p) / trials, so a second call with many trials and another ``label_seed`` yields the dense
"Monte-Carlo" ground truth of the same tasks.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from grop_drake.dataset import store
from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry

__all__ = ["SyntheticConfig", "make_synthetic_dataset", "render_task", "success_probability"]

_FLOOR = np.array([170.0, 170.0, 160.0])
_TABLE = np.array([140.0, 100.0, 60.0])
_CHAIR = np.array([200.0, 40.0, 40.0])


@dataclass(frozen=True)
class SyntheticConfig:
    """Parameters of the synthetic dataset.

    Attributes:
        num_envs: Number of environments (chair layouts).
        tasks_per_env: Targets per environment.
        seed: Seeds the layouts, targets and image noise.
        label_seed: Seeds the Binomial label draws (change it, with more ``trials``, for a
            Monte-Carlo ground truth of the same tasks).
        trials: Trials N per cell.
        geometry: The image geometry.
        grid: The label grid.
        table_half_width: Table half-extent across (world y), m.
        table_half_length: Table half-extent along (world x), m.
        seat_pitch: Seat slot spacing along the table, m.
        chair_radius: Chair footprint radius, m.
        robot_radius: Robot base radius, m.
        min_reach: Minimum base-target distance for success, m.
        max_reach: Maximum base-target distance for success, m.
        sigma_xy: Base-placement noise standard deviation, m.
        noise_samples: Number of fixed noise offsets averaged into the success probability.
        chairs_range: [min, max] number of chairs per environment.
        image_noise: Amplitude of the uniform per-pixel colour noise.
    """

    num_envs: int = 8
    tasks_per_env: int = 4
    seed: int = 0
    label_seed: int = 1
    trials: int = 10
    geometry: TopDownImageGeometry = field(default_factory=TopDownImageGeometry)
    grid: LabelGrid = field(default_factory=LabelGrid)
    table_half_width: float = 0.45
    table_half_length: float = 2.4
    seat_pitch: float = 0.6
    chair_radius: float = 0.22
    robot_radius: float = 0.2
    min_reach: float = 0.45
    max_reach: float = 0.9
    sigma_xy: float = 0.1
    noise_samples: int = 32
    chairs_range: tuple[int, int] = (6, 16)
    image_noise: float = 8.0


def _chairs(cfg: SyntheticConfig, rng: np.random.Generator) -> np.ndarray:
    n_slots = int(np.floor(2 * cfg.table_half_length / cfg.seat_pitch))
    xs = (np.arange(n_slots) - (n_slots - 1) / 2) * cfg.seat_pitch
    slots = np.array([(x, s) for s in (-1.0, 1.0) for x in xs])
    lo, hi = cfg.chairs_range
    n = int(rng.integers(lo, min(hi, len(slots)) + 1))
    pick = slots[rng.choice(len(slots), size=n, replace=False)]
    gap = rng.uniform(0.25, 0.6, size=n)
    x = pick[:, 0] + rng.uniform(-0.06, 0.06, size=n)
    y = pick[:, 1] * (cfg.table_half_width + gap)
    return np.stack([x, y], -1)


def _free(cfg: SyntheticConfig, p: np.ndarray, chairs: np.ndarray) -> np.ndarray:
    r = cfg.robot_radius
    off_table = ((np.abs(p[..., 1]) > cfg.table_half_width + r)
                 | (np.abs(p[..., 0]) > cfg.table_half_length + r))
    if len(chairs):
        d = np.linalg.norm(p[..., None, :] - chairs, axis=-1).min(-1)
        off_table &= d > r + cfg.chair_radius
    return off_table


def success_probability(cfg: SyntheticConfig, cell_xy: np.ndarray, target: np.ndarray,
                        chairs: np.ndarray) -> np.ndarray:
    """The analytic success probability of base positions ``cell_xy`` (..., 2)."""
    offsets = np.random.default_rng(12345).normal(0.0, cfg.sigma_xy, (cfg.noise_samples, 2))
    p = cell_xy[..., None, :] + offsets  # (..., K, 2)
    d = np.linalg.norm(p - np.asarray(target)[:2], axis=-1)
    ok = _free(cfg, p, chairs) & (d >= cfg.min_reach) & (d <= cfg.max_reach)
    return ok.mean(-1)


def render_task(cfg: SyntheticConfig, target: np.ndarray, chairs: np.ndarray,
                rng: np.random.Generator) -> np.ndarray:
    """The top-down uint8 image (H, W, 3) centred on ``target``."""
    xy = cfg.geometry.pixel_centers_world(target)
    img = np.broadcast_to(_FLOOR, xy.shape[:2] + (3,)).copy()
    table = ((np.abs(xy[..., 1]) <= cfg.table_half_width)
             & (np.abs(xy[..., 0]) <= cfg.table_half_length))
    img[table] = _TABLE
    if len(chairs):
        d = np.linalg.norm(xy[..., None, :] - chairs, axis=-1).min(-1)
        img[d <= cfg.chair_radius] = _CHAIR
    img += rng.uniform(-cfg.image_noise, cfg.image_noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def make_synthetic_dataset(out_dir: str | Path, cfg: SyntheticConfig) -> Path:
    """Writes ``cfg.num_envs * cfg.tasks_per_env`` shards and ``manifest.json`` to ``out_dir``,
    in the collector's format (:mod:`grop_drake.dataset.store`), so every reader verifies it
    like a collected dataset.

    The per-trial arrays are consistent with the labels: the first ``successes`` of a cell's
    trials succeed (reason NONE), the others fail as NAVIGATION_BLOCKED; landed poses are the
    commanded cell centres (the synthetic world has no trial simulator).

    Returns:
        The dataset directory.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world_rng = np.random.default_rng(cfg.seed)
    label_rng = np.random.default_rng(cfg.label_seed)
    label_uv = cfg.grid.cell_uv(cfg.geometry).astype(np.float32)
    shards = []
    n = cfg.trials
    for env in range(cfg.num_envs):
        chairs = _chairs(cfg, world_rng)
        environment = {"seed": int(cfg.seed * 100_003 + env), "synthetic": True,
                       "table": {"center": [0.0, 0.0], "top_z": 0.75,
                                 "size": [2 * cfg.table_half_length, 2 * cfg.table_half_width]},
                       "chairs": [[float(x), float(y)] for x, y in chairs]}
        for task in range(cfg.tasks_per_env):
            side = world_rng.choice([-1.0, 1.0])
            target = np.array([world_rng.uniform(-1.8, 1.8),
                               side * world_rng.uniform(0.1, cfg.table_half_width - 0.05), 0.75])
            cell_xy = cfg.grid.cell_positions(target)
            p = success_probability(cfg, cell_xy, target, chairs)
            successes = label_rng.binomial(n, p)
            trial_success = np.arange(n)[None, None, :] < successes[..., None]
            theta = np.arctan2(target[1] - cell_xy[..., 1], target[0] - cell_xy[..., 0])
            landed = np.concatenate([cell_xy, theta[..., None]], -1)
            shards.append(store.write_shard(out, {
                "image": render_task(cfg, target, chairs, world_rng),
                "label": (successes / n).astype(np.float32), "label_uv": label_uv,
                "cell_xy": cell_xy, "target": target, "env_index": env, "task_index": task,
                "trials": n, "successes": successes,
                "trial_success": trial_success,
                "trial_reason": np.where(trial_success, 0, 1),
                "trial_landed": np.repeat(landed[:, :, None, :], n, axis=2),
                "goal_theta": theta, "environment_json": json.dumps(environment, sort_keys=True),
                "seed_key": [cfg.seed, env, task]}))
    params = {"num_envs": cfg.num_envs, "tasks_per_env": cfg.tasks_per_env,
              "grid": {"cols": cfg.grid.cols, "rows": cfg.grid.rows}, "trials": n,
              "seed": int(cfg.seed)}
    description = json.dumps({"synthetic": dataclasses.asdict(cfg)}, sort_keys=True,
                             default=str)
    manifest = store.new_manifest(params, f"# synthetic dataset\n{description}\n",
                                  code_version="synthetic", drake_version="none",
                                  created="synthetic")
    manifest["shards"] = shards
    store.write_manifest(out, manifest)
    return out
