"""Feasibility datasets: the on-disk format (:mod:`.store`, numpy only) and collection
(:mod:`.collect`, Drake).

The package re-exports the numpy-only store, so :mod:`grop_drake.learning` reads datasets
without loading Drake (0.14 s against 1.0 s with the collection, which loads Drake, OMPL and
the trial model); import the collection's names from :mod:`grop_drake.dataset.collect`.
"""

from grop_drake.dataset.store import (
    FORMAT,
    MANIFEST,
    SHARD_KEYS,
    TRAINING_KEYS,
    Dataset,
    DatasetError,
    load_dataset,
    read_shard,
    shard_name,
)

__all__ = ["FORMAT", "MANIFEST", "SHARD_KEYS", "TRAINING_KEYS", "Dataset", "DatasetError",
           "load_dataset", "read_shard", "shard_name"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["collect", "store"]
