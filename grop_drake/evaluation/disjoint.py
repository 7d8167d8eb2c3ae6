"""Evaluation environments must not be training environments: the check every study runs.

Evaluation environments come from their own seed namespace
(``SeedSequence((EVAL_ENV_TAG, seed, e))``, :mod:`~grop_drake.evaluation.tasks`); the dataset
collector's are ``SeedSequence((0xE7A1, seed, e))``. With the checkpoint's training dataset
at hand (``--train_data``, verified against the checkpoint's recorded digest) the seeds of its
shards are compared directly; without it, every collector root seed below
:data:`FALLBACK_TRAIN_ROOTS` is checked.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from grop_drake.dataset.collect import environment_seed
from grop_drake.dataset.store import DatasetError, load_dataset
from grop_drake.evaluation.store import StudyError
from grop_drake.evaluation.tasks import EVAL_ENV_TAG
from grop_drake.learning.checkpoint import CheckpointRef

__all__ = ["FALLBACK_TRAIN_ROOTS", "check_eval_train_disjoint"]

#: Training-data seed roots checked when the checkpoint's dataset is not available.
FALLBACK_TRAIN_ROOTS = 256


def _training_environment_seeds(meta: Mapping, train_data: str | Path | None
                                ) -> tuple[set[int] | None, str]:
    """Environment seeds of the checkpoint's training data, and how they were found."""
    recorded = meta.get("dataset_manifest_sha256")
    split = meta.get("split") or {}
    env_ids = sorted({int(e) for v in split.values() for e in v})
    if train_data is not None:
        try:
            dataset = load_dataset(train_data)
        except DatasetError as e:
            raise StudyError(f"--train_data: {e}") from e
        digest = dataset.digest
        if recorded is not None and digest != recorded:
            raise StudyError(f"--train_data {train_data} is not the checkpoint's training "
                             f"data (manifest sha256 {digest[:12]}..., the checkpoint "
                             f"records {str(recorded)[:12]}...)")
        seeds = set()
        for arrays in dataset.tasks():
            seeds.add(int(json.loads(str(arrays["environment_json"]))["seed"]))
        params = dataset.params
        root = params.get("seed")
        if root is not None and params.get("num_envs") is not None:
            seeds |= {environment_seed(int(root), e) for e in range(int(params["num_envs"]))}
        return seeds, (f"read from the training dataset {Path(train_data).name} (manifest "
                       f"sha256 {digest[:12]}..., matching the checkpoint): {len(seeds)} "
                       f"environment seeds (root seed {root})")
    if not env_ids:
        return None, ("the checkpoint records no environment split; checked against "
                      f"collect.environment_seed(root, e) for every root < "
                      f"{FALLBACK_TRAIN_ROOTS} and e < 100")
    hi = max(max(env_ids) + 1, 100)
    seeds = {environment_seed(r, e) for r in range(FALLBACK_TRAIN_ROOTS) for e in range(hi)}
    return seeds, (f"the checkpoint records training environment indices {env_ids[:3]}..."
                   f"{env_ids[-1]} (dataset manifest sha256 {str(recorded)[:12]}...) but not "
                   f"the dataset's root seed: checked against collect.environment_seed(root, "
                   f"e) for every root < {FALLBACK_TRAIN_ROOTS} and e < {hi} "
                   f"({len(seeds)} seeds)")


def check_eval_train_disjoint(checkpoint: CheckpointRef | None, eval_env_seeds: Iterable[int],
                              train_data: str | Path | None = None) -> dict[str, Any]:
    """Verifies that no evaluation environment is a training environment.

    Args:
        checkpoint: The FCN checkpoint (its meta: dataset digest and environment split).
        eval_env_seeds: ``make_environment`` seeds of the evaluation environments.
        train_data: The checkpoint's training dataset folder, when available.

    Returns:
        ``{"disjoint", "method", "overlap", "eval_seeds", "namespace"}``.

    Raises:
        StudyError: an evaluation environment is a training environment, or ``train_data``
            is not the checkpoint's training data.
    """
    eval_seeds = sorted({int(s) for s in eval_env_seeds})
    meta: Mapping = {} if checkpoint is None else checkpoint.load()[1]
    seeds, how = _training_environment_seeds(meta, train_data)
    if seeds is None:
        seeds = {environment_seed(r, e) for r in range(FALLBACK_TRAIN_ROOTS) for e in range(100)}
    overlap = sorted(set(eval_seeds) & seeds)
    out = {"disjoint": not overlap, "method": how, "overlap": overlap,
           "eval_seeds": len(eval_seeds),
           "namespace": f"evaluation environments: SeedSequence(({EVAL_ENV_TAG:#x}, seed, e)); "
                        f"training (collect.py): SeedSequence((0xe7a1, seed, e))"}
    if overlap:
        raise StudyError(f"evaluation environments {overlap} are training environments ({how})")
    return out
