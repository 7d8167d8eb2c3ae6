"""The inverse-reachability rival fitted on training labels, as Psi is trained on them.

The procedure (fixed before any evaluation number; the candidates below are all it tries):

1. read the tasks of a training dataset (any judge: the labels it holds are the truth the
   fit sees), at most ``max_tasks`` of them in the dataset's order;
2. for every candidate ``(irm_clearance, irm_noise_scale)`` of :data:`CLEARANCES` x
   :data:`NOISE_SCALES` build the IRM's heatmap of each task's target in its environment
   (:class:`~grop_drake.planning.reachability.IrmEvaluator`: the reach map ``R0`` is shared,
   the footprint freedom ``F`` depends on the clearance, the convolution on the scale) and
   read it at the task's label cells;
3. score each candidate by the Brier score (mean squared difference) against the labels over
   every cell of every task; the lowest wins, ties going to the earlier candidate (smaller
   clearance, then the scale order of :data:`NOISE_SCALES`, which starts at 1).

The result names the winner as the scenario override the studies take
(``{baselines: {irm_clearance: .., irm_noise_scale: ..}}``), beside the whole score table.
Only the training dataset's environments are read: evaluation seeds never enter.
"""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np

from grop_drake.dataset.store import Dataset, DatasetError, read_shard
from grop_drake.evaluation.report.markdown import markdown_table
from grop_drake.feasibility.heatmap import Heatmap, noise_aware
from grop_drake.planning.reachability import IrmEvaluator
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import with_overrides
from grop_drake.world.scene import Environment

__all__ = ["CLEARANCES", "NOISE_SCALES", "fit_irm", "markdown"]

#: Candidate base clearances (m) of the footprint check.
CLEARANCES = (0.0, 0.03, 0.06, 0.09, 0.12, 0.15, 0.2)
#: Candidate factors on the landing noise (1 first: it wins ties).
NOISE_SCALES = (1.0, 0.5, 1.5, 2.0)


def fit_irm(dataset: Dataset, scenario: Scenario, *, max_tasks: int | None = None,
            cache_dir=None, progress: Callable[[int, int], None] | None = None) -> dict:
    """The procedure of the module docstring; returns the score table and the winner.

    Args:
        dataset: The training dataset (its scenario must be ``scenario``'s world).
        scenario: The world (its ``baselines.irm_*`` are ignored: every candidate is tried).
        max_tasks: Use the first tasks only (None: all).
        cache_dir: The IRM's node cache folder (:func:`~grop_drake.planning.reachability.
            irm_node`).
        progress: Called with (tasks done, tasks) after each task.

    Raises:
        DatasetError: an empty dataset.
    """
    paths = dataset.shard_paths[:max_tasks] if max_tasks else dataset.shard_paths
    if not paths:
        raise DatasetError(f"{dataset.directory}: no shards to fit on")
    # The widest candidate noise sets where the freedom is checked (the halo around R0 > 0).
    widest = with_overrides(scenario, {"baselines": {"irm_noise_scale": max(NOISE_SCALES),
                                                     "irm_clearance": 0.0}})
    sigma0 = scenario.noise.sigma_xy if scenario.noise.kind != "none" else 0.0
    sse = np.zeros((len(CLEARANCES), len(NOISE_SCALES)))
    cells = 0
    worlds: dict[str, TrialWorld] = {}
    for done, path in enumerate(paths, 1):
        a = read_shard(path)
        env_json = str(a["environment_json"])
        if env_json not in worlds:
            worlds.clear()  # shards are sorted by environment: keep one world
            worlds[env_json] = TrialWorld(widest, Environment.from_dict(json.loads(env_json)))
        evaluator = IrmEvaluator(worlds[env_json], cache_dir=cache_dir)
        target, label = a["target"], a["label"].astype(float)
        xy = a["cell_xy"].astype(float)
        r0 = evaluator.reach_map(target)
        for i, clearance in enumerate(CLEARANCES):
            free = evaluator.freedom(target, r0, clearance)
            exact = Heatmap(r0 * free, evaluator.image_geometry, target)
            for j, scale in enumerate(NOISE_SCALES):
                p = noise_aware(exact, sigma0 * scale).fea_m(xy)
                sse[i, j] += float(np.sum((np.asarray(p, dtype=float) - label) ** 2))
        cells += label.size
        if progress is not None:
            progress(done, len(paths))
    brier = sse / cells
    i, j = np.unravel_index(int(np.argmin(brier)), brier.shape)  # first minimum: ties earlier
    default = brier[CLEARANCES.index(0.0), NOISE_SCALES.index(1.0)]
    return {
        "experiment": "rival_fit", "rival": "grop_irm", "data": str(dataset.directory),
        "judge": dataset.params.get("judge", "kinematic"), "tasks": len(paths),
        "cells": int(cells), "clearances": list(CLEARANCES), "noise_scales": list(NOISE_SCALES),
        "brier": [[round(float(v), 6) for v in row] for row in brier],
        "default_brier": round(float(default), 6),
        "chosen": {"irm_clearance": CLEARANCES[i], "irm_noise_scale": NOISE_SCALES[j],
                   "brier": round(float(brier[i, j]), 6)},
        "scenario_text": (f"{{baselines: {{irm_clearance: {CLEARANCES[i]}, "
                          f"irm_noise_scale: {NOISE_SCALES[j]}}}}}"),
        "uniform_brier": round(_constant_brier(paths), 6),
    }


def markdown(results: dict, command: str) -> str:
    """``results.md`` of a fit: the score table and the chosen override."""
    chosen = results["chosen"]
    table = markdown_table(
        ["clearance \\ noise scale", *(f"{s:g}" for s in results["noise_scales"])],
        ([f"{c:g}", *(f"{v:.5f}" for v in row)]
         for c, row in zip(results["clearances"], results["brier"], strict=True)))
    return "\n".join([
        "# The inverse-reachability rival fitted on training labels", "",
        f"Command: `{command}`", "",
        f"{results['tasks']} tasks, {results['cells']:,} cells, labels of the judge "
        f"`{results['judge']}`. Brier score per (clearance m, noise scale); the best constant "
        f"scores {results['uniform_brier']}, the unfitted model {results['default_brier']}.", "",
        table, "",
        f"Chosen: clearance {chosen['irm_clearance']} m, noise scale "
        f"{chosen['irm_noise_scale']} (Brier {chosen['brier']}); run it with "
        f"`--scenario_text \"{results['scenario_text']}\"`.", ""])


def _constant_brier(paths) -> float:
    """The Brier score of the best constant (the mean label): the floor any Psi should beat."""
    labels = np.concatenate([read_shard(p)["label"].ravel() for p in paths]).astype(float)
    return float(np.mean((labels - labels.mean()) ** 2))
