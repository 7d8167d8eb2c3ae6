"""Learning the feasibility network Psi (GROP Eq. 3): IM^y -> dense heatmap h^y.

Modules (import them directly; this package imports nothing heavy):

* :mod:`~grop_drake.learning.config`: ``ModelConfig``, ``TrainConfig`` (typed, dict round-trip).
* :mod:`~grop_drake.learning.models`: the model registry (``fcn_small``, ``fcn_vgg16``).
* :mod:`~grop_drake.learning.data`: ``read_shards``, the environment split, flips, sampling.
* :mod:`~grop_drake.learning.train`: ``train`` (soft-label BCE at the cells, early stopping).
* :mod:`~grop_drake.learning.checkpoint`: ``save_checkpoint`` / ``load_checkpoint``.
* :mod:`~grop_drake.learning.evaluate`: ``evaluate`` (metrics, reliability, Fea^t per side).
* :mod:`~grop_drake.learning.synthetic`: a synthetic dataset in the shard format.
"""
