"""GROP task-motion planning (Zhang et al., Algorithm 1), its baselines and plan execution.

Modules, by concern:

* :mod:`~grop_drake.planning.locations`: symbolic locations -> candidate base poses (the
  motion-layer functions of ``GEOMETRY_FUNCTIONS``);
* :mod:`~grop_drake.planning.evaluators`: Psi, target -> heatmap (FCN, ground truth, uniform);
* :mod:`~grop_drake.planning.costs`: Cst, seconds per action (navigation, unload, load);
* :mod:`~grop_drake.planning.grop`: Algorithm 1 (:class:`~grop_drake.planning.grop.Grop`);
* :mod:`~grop_drake.planning.scoring`: Eq. 1 (``score_plan``) and the ranking (line 22);
* :mod:`~grop_drake.planning.plans`: what a planning call returns (``GropResult`` ...);
* :mod:`~grop_drake.planning.config`: ``PlannerConfig`` (objective, goal rule, R, N): GROP and,
  with other values, its baselines (the presets are ``grop_drake.evaluation.METHODS``);
* :mod:`~grop_drake.planning.execution`: runs a plan with noisy landings and real unloads;
* :mod:`~grop_drake.planning.replanning`: closed-loop GROP (re-plan after every attempt);
* no learning: :mod:`~grop_drake.planning.goals.standoff` (the standoff goal rule),
  :mod:`~grop_drake.planning.reachability` (the inverse-reachability Psi) and
  :mod:`~grop_drake.planning.goals.refine` (argmax goals refined off the label grid);
"""
