"""Feasibility datasets: the on-disk format (:mod:`.store`, numpy only) and collection
(:mod:`.collect`, Drake).

Importing this package imports only the numpy-only store, so :mod:`grop_drake.learning` can
read datasets without loading Drake; the collection names (``collect_dataset``,
``CollectParams``, ...: those of ``_COLLECT``, documented in :mod:`.collect`) are resolved on
first use and so are not in ``__all__``, whose entries pdoc resolves in the namespace.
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

_COLLECT = ("CollectParams", "CollectSummary", "CollectionError", "CollectionPlan",
            "collect_dataset", "dataset_environment", "dataset_target", "environment_seed",
            "prepare_collection", "run_collection", "target_seed", "task_seed_key")

__all__ = ["FORMAT", "MANIFEST", "SHARD_KEYS", "TRAINING_KEYS", "Dataset", "DatasetError",
           "load_dataset", "read_shard", "shard_name"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["collect", "store"]


def __getattr__(name: str):
    if name in _COLLECT:
        from grop_drake.dataset import collect

        return getattr(collect, name)
    raise AttributeError(f"module 'grop_drake.dataset' has no attribute {name!r}")
