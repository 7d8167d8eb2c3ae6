"""Feasibility evaluators Psi: target y -> heatmap h^y (GROP Eq. 3 and its stand-ins).

* :class:`FcnEvaluator`: renders IM^y with :class:`~grop_drake.world.camera.TopDownRenderer` and
  runs the trained FCN (Eq. 3); the dense heatmap is cached per target.
* :class:`GroundTruthEvaluator`: Monte-Carlo success rates of ``trials`` trials per label-grid
  cell (:func:`grop_drake.trials.monte_carlo.compute_heatmap`), for oracle experiments.
* :class:`UniformEvaluator`: one value everywhere ("all actions share the same feasibility",
  the Satisficing / PETLON baselines).
* :class:`FixedEvaluator`: heatmaps computed elsewhere (e.g. arriving on a Drake input port).

Every evaluator counts its one-off work in :attr:`seconds` (render, network, trials), so
planning times can be reported with and without it.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Protocol, runtime_checkable

import numpy as np

from grop_drake.feasibility.calibration import FeaCalibration, FeaCalibrationError
from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import TopDownImageGeometry, geometry_from_scenario
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.learning.fea_calibration import CheckpointCalibrations
from grop_drake.planning.targets import target_key
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.monte_carlo import compute_heatmap
from grop_drake.world.camera import TopDownRenderer

__all__ = ["FcnEvaluator", "FeasibilityEvaluator", "FixedEvaluator", "GroundTruthEvaluator",
           "UniformEvaluator", "target_key"]


@runtime_checkable
class FeasibilityEvaluator(Protocol):
    """Psi: the feasibility heatmap h^y around an unloading target y."""

    def heatmap(self, target: np.ndarray) -> Heatmap:
        """The heatmap centred on ``target`` ([x, y, z] world)."""
        ...


class _Cached:
    """Per-target cache and one-off-time accounting shared by the evaluators."""

    def __init__(self) -> None:
        self._cache: dict[tuple[int, int], Heatmap] = {}
        #: Seconds spent computing heatmaps (cache misses only).
        self.seconds = 0.0
        #: Number of cache misses.
        self.computed = 0

    def heatmap(self, target: np.ndarray) -> Heatmap:
        """The (cached) heatmap centred on ``target``."""
        key = target_key(target)
        hit = self._cache.get(key)
        if hit is None:
            start = time.perf_counter()
            hit = self._compute(np.asarray(target, dtype=float).reshape(-1))
            self.seconds += time.perf_counter() - start
            self.computed += 1
            self._cache[key] = hit
        return hit

    def heatmaps(self, targets: Iterable[np.ndarray]) -> list[Heatmap]:
        """The (cached) heatmaps of many targets; the uncached ones computed in one batch."""
        targets = [np.asarray(t, dtype=float).reshape(-1) for t in targets]
        missing = {target_key(t): t for t in targets if target_key(t) not in self._cache}
        if missing:
            start = time.perf_counter()
            for key, h in zip(missing, self._compute_batch(list(missing.values())),
                              strict=True):
                self._cache[key] = h
            self.seconds += time.perf_counter() - start
            self.computed += len(missing)
        return [self._cache[target_key(t)] for t in targets]

    def _compute_batch(self, targets: list[np.ndarray]) -> list[Heatmap]:
        return [self._compute(t) for t in targets]

    def clear(self) -> None:
        """Forgets every cached heatmap (and resets the timers)."""
        self._cache.clear()
        self.seconds = 0.0
        self.computed = 0

    def _compute(self, target: np.ndarray) -> Heatmap:  # pragma: no cover
        raise NotImplementedError


class UniformEvaluator(_Cached):
    """Every position has feasibility ``value`` (baselines without a learned Psi).

    Args:
        value: The feasibility in [0, 1].
        image_geometry: Geometry of the (dense) map.
    """

    def __init__(self, value: float, image_geometry: TopDownImageGeometry):
        super().__init__()
        if not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"value must be in [0, 1], got {value}")
        self.value = float(value)
        self.image_geometry = image_geometry

    @classmethod
    def from_scenario(cls, value: float, scenario) -> UniformEvaluator:
        """A uniform evaluator with the scenario's image geometry."""
        return cls(value, geometry_from_scenario(scenario)[0])

    def __repr__(self) -> str:
        return f"UniformEvaluator({self.value:g})"

    def _compute(self, target: np.ndarray) -> Heatmap:
        return Heatmap.uniform(self.value, self.image_geometry, target)


class FixedEvaluator(_Cached):
    """Heatmaps given up front (matched to queries by target position, to the millimetre).

    Args:
        heatmaps: The heatmaps; each one's ``target`` is its key.
    """

    def __init__(self, heatmaps: Iterable[Heatmap]):
        super().__init__()
        for h in heatmaps:
            self._cache[target_key(h.target)] = h

    def __repr__(self) -> str:
        return f"FixedEvaluator({len(self._cache)} heatmaps)"

    def _compute(self, target: np.ndarray) -> Heatmap:
        raise KeyError(f"no heatmap was given for target {np.round(target, 3)}; known: "
                       f"{[np.round(h.target[:2], 3).tolist() for h in self._cache.values()]}")


class FcnEvaluator(_Cached):
    """Eq. 3: ``h^y = Psi(IM^y)`` with a trained FCN and the top-down renderer.

    Args:
        model: A :class:`~grop_drake.learning.models.FeasibilityNet` (eval mode).
        renderer: Anything with ``Render(target) -> (H, W, 3) uint8`` (normally a
            :class:`~grop_drake.world.camera.TopDownRenderer` of the environment).
        image_geometry: The image geometry (must match the model's training geometry).
        num_threads: torch intra-op threads for the forward pass (the caller's setting is
            restored afterwards); None keeps the caller's. Default 1: for this small input a
            single thread is fastest, and with two threads on a busy 2-core machine a
            ``fcn_small`` forward pass took ~220 ms instead of ~2 ms (OpenMP contention).
        calibrations: The checkpoint's task-level Fea^t calibrations in this world
            (:meth:`fea_calibration`; a planner with ``calibrated_fea`` asks for them);
            None: a model without them.
    """

    def __init__(self, model, renderer, image_geometry: TopDownImageGeometry,
                 num_threads: int | None = 1, *,
                 calibrations: CheckpointCalibrations | None = None):
        super().__init__()
        self.model = model
        self.renderer = renderer
        self.image_geometry = image_geometry
        self.num_threads = num_threads
        self.calibrations = calibrations
        #: Seconds spent rendering (part of :attr:`seconds`).
        self.render_seconds = 0.0

    @classmethod
    def from_checkpoint(cls, checkpoint, scenario, environment,
                        num_threads: int | None = 1) -> FcnEvaluator:
        """Loads a checkpoint (``CheckpointRef.resolve``: a ref, a path, or None for the one
        shipped for the scenario) and builds the environment's renderer.

        Raises:
            grop_drake.learning.checkpoint.CheckpointError: missing or corrupt checkpoint, or
                one trained for another image geometry than the scenario renders.
        """

        ref = CheckpointRef.resolve(checkpoint, scenario)
        model, meta = ref.load_for(scenario)
        return cls(model, TopDownRenderer(scenario, environment), meta["image_geometry"],
                   num_threads, calibrations=CheckpointCalibrations(ref, scenario))

    def fea_calibration(self, goal_rule: str) -> FeaCalibration:
        """The task-level calibration of this Psi's Fea^t under ``goal_rule`` in its world.

        Raises:
            FeaCalibrationError: the evaluator has no checkpoint calibrations, or they hold
                none for this goal rule and world.
        """
        if self.calibrations is None:
            raise FeaCalibrationError(
                "this FcnEvaluator was built from a bare model, so it has no Fea^t "
                "calibration; build it with FcnEvaluator.from_checkpoint (or "
                "Context.fcn_evaluator)")
        return self.calibrations.get(goal_rule)

    def __repr__(self) -> str:
        name = getattr(getattr(self.model, "config", None), "name", type(self.model).__name__)
        return f"FcnEvaluator({name}, {len(self._cache)} cached)"

    def image(self, target: np.ndarray) -> np.ndarray:
        """IM^y, the rendered top-down image above ``target``."""
        start = time.perf_counter()
        image = self.renderer.render(np.asarray(target, dtype=float))
        self.render_seconds += time.perf_counter() - start
        return image

    def predict(self, image: np.ndarray) -> np.ndarray:
        """The dense heatmap values Psi(IM) of one image, (H, W) float."""
        return self.model.predict(image, self.num_threads)[0, 0].numpy().astype(float)

    def _compute(self, target: np.ndarray) -> Heatmap:
        return Heatmap(self.predict(self.image(target)), self.image_geometry, target)

    def _compute_batch(self, targets: list[np.ndarray]) -> list[Heatmap]:
        # One forward pass for every target (a whole table: 16 images in one batch). The
        # values equal the one-image passes to ~1e-6 (other kernels), not bit for bit, so
        # Algorithm 1's enumeration keeps its per-target calls (goldens unchanged).
        images = np.stack([self.image(t) for t in targets])
        values = self.model.predict(images, self.num_threads)[:, 0].numpy().astype(float)
        return [Heatmap(v, self.image_geometry, t) for v, t in zip(values, targets,
                                                                   strict=True)]


class GroundTruthEvaluator(_Cached):
    """Monte-Carlo ground truth: ``trials`` RunTrials per label-grid cell.

    Trial ``k`` at cell ``(r, c)`` of the target with key ``(kx, ky)`` (:func:`target_key`) is
    seeded ``(seed, kx, ky, r, c, k)``.

    Args:
        world: The environment's :class:`~grop_drake.trials.trial.TrialWorld`.
        trials: Trials per cell (N).
        seed: Root seed of the trials.
        judge: Who decides the trials (default the kinematic model).
    """

    def __init__(self, world, trials: int = 5, seed: int = 0, judge: Judge = KINEMATIC):
        super().__init__()
        if int(trials) < 1:
            raise ValueError(f"trials must be >= 1, got {trials}")
        self.world = world
        self.trials = int(trials)
        self.seed = int(seed)
        self.judge = judge
        self.image_geometry, self.grid = geometry_from_scenario(world.scenario)

    def __repr__(self) -> str:
        return f"GroundTruthEvaluator(trials={self.trials}, seed={self.seed})"

    def _compute(self, target: np.ndarray) -> Heatmap:

        t = target if target.shape == (3,) else np.append(target[:2],
                                                           self.world.environment.table.top_z)
        result = compute_heatmap(self.world, t, self.grid, self.trials,
                                (self.seed, *target_key(t)), judge=self.judge)
        return Heatmap.from_label_grid(result.label, self.grid, self.image_geometry, t)
