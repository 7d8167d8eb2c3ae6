"""The particular studies built on the evaluation harness (:mod:`grop_drake.evaluation`).

* :mod:`~grop_drake.studies.calibration`: the world calibration on the paper's baselines;
* :mod:`~grop_drake.studies.sensitivity`: GROP vs. the baselines across world settings;
* :mod:`~grop_drake.studies.selector_probe`: which goal per (target, side) a selector should
  aim at;
* :mod:`~grop_drake.studies.loading`: the paper's real-robot loading demonstration, simulated;
* :mod:`~grop_drake.studies.goal_rivals` and :mod:`~grop_drake.studies.rival_pairs`: the
  no-learning rivals' goals scored, and two such runs paired;
* :mod:`~grop_drake.studies.judges`: where physics and the kinematic model disagree (a
  dataset labelled by the judge ``both``);
* :mod:`~grop_drake.studies.rival_fit`: the inverse-reachability rival fitted on training
  labels;
* :mod:`~grop_drake.studies.fig3_pairs`: two Fig. 3 runs compared task by task.

Fig. 3, Table I, Fig. 4 and the trade-off sweep need nothing beyond the harness: they are
:class:`~grop_drake.cli.study.Study` subclasses in ``experiments/``.
"""
