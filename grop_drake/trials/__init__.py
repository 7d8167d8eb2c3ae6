"""Trials: one navigation-and-unload attempt as a pure function, and many of them.

* :mod:`~grop_drake.trials.trial`: ``(world, y, x, seed) -> TrialOutcome``
  (:class:`TrialWorld`, :func:`run_trial`), the kinematic model of one trial;
* :mod:`~grop_drake.trials.judge`: who decides an attempt (:class:`Judge`; the kinematic
  one, :data:`KINEMATIC`, here; the physics one in :mod:`grop_drake.station.physics`);
* :mod:`~grop_drake.trials.cache`: the per-process cache of worlds that workers rebuild from
  plain data;
* :mod:`~grop_drake.trials.monte_carlo`: Monte-Carlo heatmaps (N trials at every label
  cell), the building block of the dataset and of every ground truth.
"""

from grop_drake.trials.cache import (
    cached_renderer,
    cached_scenario,
    cached_trial_world,
    warm_worlds,
)
from grop_drake.trials.judge import JUDGE_NAMES, KINEMATIC, Judge, KinematicJudge
from grop_drake.trials.monte_carlo import (
    TrialHeatmap,
    compute_heatmap,
    ground_truth_heatmap,
    scenario_label_grid,
)
from grop_drake.trials.trial import (
    FailureReason,
    TrialOutcome,
    TrialWorld,
    UnloadMotion,
    X_WBase,
    cached_trial,
    check_scenario_world,
    facing_heading,
    noisy_landing,
    plan_reach,
    plan_unload,
    run_trial,
    trial_rng,
)

__all__ = ["JUDGE_NAMES", "KINEMATIC", "FailureReason", "Judge", "KinematicJudge", "TrialHeatmap",
           "TrialOutcome", "TrialWorld", "UnloadMotion", "X_WBase", "cached_renderer",
           "cached_scenario", "cached_trial", "cached_trial_world", "check_scenario_world",
           "compute_heatmap", "facing_heading", "ground_truth_heatmap", "noisy_landing",
           "plan_reach", "plan_unload", "run_trial", "scenario_label_grid", "trial_rng",
           "warm_worlds"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["cache", "judge", "monte_carlo", "trial"]
