"""The particular studies built on the evaluation harness (:mod:`grop_drake.evaluation`).

* :mod:`~grop_drake.studies.calibration`: the world calibration on the paper's baselines;
* :mod:`~grop_drake.studies.sensitivity`: GROP vs. the baselines across world settings;
* :mod:`~grop_drake.studies.selector_probe`: which goal per (target, side) a selector should
  aim at;
* :mod:`~grop_drake.studies.loading`: the paper's real-robot loading demonstration, simulated.

Fig. 3, Table I, Fig. 4 and the trade-off sweep need nothing beyond the harness: they are
:class:`~grop_drake.cli.study.Study` subclasses in ``experiments/``.
"""
