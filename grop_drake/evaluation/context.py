"""What one worker process needs for the tasks of one environment, built once and cached.

Work units travel as plain data (the scenario as YAML, the environment as JSON, a
:class:`~grop_drake.learning.checkpoint.CheckpointRef`); :meth:`Context.get` rebuilds the
TrialWorld and the renderer through :mod:`grop_drake.trials.cache` (per process) and loads
the FCN once per process (cached by path and digest).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from grop_drake.learning.checkpoint import CheckpointError, CheckpointRef
from grop_drake.learning.fea_calibration import CheckpointCalibrations, truth_of
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.reachability import IrmEvaluator
from grop_drake.trials.cache import cached_renderer, cached_scenario, cached_trial_world
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment

__all__ = ["Context"]


@dataclass
class Context:
    """The world of one environment in this process.

    Attributes:
        scenario: The scenario.
        environment: The chair configuration.
        world: Its :class:`~grop_drake.trials.trial.TrialWorld` (from the per-process cache).
        checkpoint: The FCN checkpoint (None: no FCN; FCN methods then fail).
        scenario_yaml: The scenario's YAML (the cache key).
        environment_json: The environment's JSON (the cache key).
        cache_dir: The study's cache folder (the IRM's lattice nodes on disk,
            :func:`~grop_drake.planning.reachability.irm_node`); None: no disk cache.
        judge: Who decides every attempt in this world (executions and ground truth).
    """

    scenario: Scenario
    environment: Environment
    world: TrialWorld
    checkpoint: CheckpointRef | None
    scenario_yaml: str
    environment_json: str
    cache_dir: Path | None = None
    judge: Judge = KINEMATIC

    @classmethod
    def get(cls, scenario_yaml: str, environment_json: str,
            checkpoint: CheckpointRef | None, cache_dir: Path | None = None,
            judge: Judge = KINEMATIC) -> Context:
        """This process's context (world and renderer come from grop_drake.trials.cache)."""
        world = cached_trial_world(scenario_yaml, environment_json)
        return cls(cached_scenario(scenario_yaml), world.environment, world, checkpoint,
                   scenario_yaml, environment_json, cache_dir, judge)

    def fcn_evaluator(self) -> FcnEvaluator:
        """A fresh FCN evaluator (empty heatmap cache) sharing this process's model and the
        environment's renderer.

        Raises:
            CheckpointError: no checkpoint, a changed file, or one trained for another image
                geometry than the scenario renders.
        """

        if self.checkpoint is None:
            raise CheckpointError("this method needs an FCN checkpoint")
        model, meta = self.checkpoint.load_for(self.scenario)
        renderer = cached_renderer(self.scenario_yaml, self.environment_json)
        return FcnEvaluator(model, renderer, meta["image_geometry"], num_threads=1,
                            calibrations=CheckpointCalibrations(
                                self.checkpoint, self.scenario, truth_of(self.judge.name)))

    def irm_evaluator(self) -> IrmEvaluator:
        """A fresh inverse-reachability evaluator of this environment (the map's nodes are
        shared by the process, and kept in :attr:`cache_dir` when it is set)."""

        return IrmEvaluator(self.world, cache_dir=self.cache_dir)

    def uniform_evaluator(self) -> UniformEvaluator:
        """Feasibility 1 everywhere (the baselines without Psi)."""
        return UniformEvaluator.from_scenario(1.0, self.scenario)
