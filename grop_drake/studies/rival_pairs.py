"""Two goal-rivals runs that differ only in the FCN checkpoint, paired on the same goals' trials.

A goal-rivals evaluation (:mod:`grop_drake.studies.goal_rivals`) seeds each goal's trials by
task, target, side and trial index only, so two runs on the same tasks and seeds score every
shared goal with the same draws. :func:`pair_runs` merges the records of a run with another
checkpoint (``other``) into those of the base run: the selectors that do not read the FCN
(IRM, Monte-Carlo, standoff, uniform: ``psi_of`` other than ``"fcn"``) must be identical in
both -- the check that the two runs really are the same tasks and draws -- and the other run's
FCN selectors are added under ``prefix + name``. :func:`~grop_drake.studies.goal_rivals.
evaluate_selectors` then gives paired, task-clustered differences between the checkpoints and
against every rival.

A checkpoint is one draw of training noise (a seed, and across CPUs the same seed too), so one
pair cannot say whether one *way of training* beats another. :func:`compare_draws` takes
groups of runs (e.g. three seeds of each dataset size), each run's paired difference of one
FCN selector to the best no-learning one, and compares the groups' means with a Welch
interval (``scipy.stats.ttest_ind``, unequal variances): the spread within a group is the
training noise.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy import stats

from grop_drake.errors import UserError

__all__ = ["DrawGroup", "RivalRunsError", "compare_draws", "pair_runs", "read_evaluation"]


class RivalRunsError(UserError, ValueError):
    """Two runs cannot be paired; the message says where they differ."""


def read_evaluation(folder: str | Path) -> dict[str, Any]:
    """The ``results.json`` of a ``goal_rivals --mode evaluate`` run in ``folder``.

    Raises:
        RivalRunsError: no readable result there, or a run of another mode.
    """
    try:
        result = json.loads((Path(folder) / "results.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise RivalRunsError(f"{folder}: no goal_rivals result ({e})") from None
    if not isinstance(result, dict) or result.get("mode") != "evaluate":
        raise RivalRunsError(f"{folder}: not a goal_rivals --mode evaluate run")
    return result


def _pair_key(record: Mapping[str, Any]) -> tuple[int, int]:
    return int(record["env_index"]), int(record["task"])


def pair_runs(base: Sequence[Mapping[str, Any]], other: Sequence[Mapping[str, Any]],
              psi_of: Mapping[str, str], prefix: str) -> list[dict[str, Any]]:
    """The base records with the other run's FCN selectors added as ``prefix + name``.

    Args:
        base: Records of one goal-rivals evaluation (``read_records(dir).values()``).
        other: Records of a run of the same tasks, seeds and trials with another checkpoint.
        psi_of: Selector -> the Psi it reads (``results.json``'s ``psi_of``).
        prefix: Prefix of the other run's FCN selectors (e.g. ``"shift_"``).

    Raises:
        RivalRunsError: the runs hold other tasks, sides or trial counts, or a selector that
            does not read the FCN differs (not the same draws), or a name would collide.
    """
    fcn = sorted(n for n, p in psi_of.items() if p == "fcn")
    if not fcn:
        raise RivalRunsError("psi_of names no FCN selector: nothing to pair")
    others = {_pair_key(r): r for r in other}
    bases = {_pair_key(r): r for r in base}
    if set(others) != set(bases):
        raise RivalRunsError(f"the runs hold other tasks ({len(bases)} vs {len(others)}; "
                             f"{len(set(bases) ^ set(others))} (env, task) pairs in one only)")
    merged = []
    for key in sorted(bases):
        b, o = bases[key], others[key]
        if b["trials"] != o["trials"] or b.get("root_seed") != o.get("root_seed"):
            raise RivalRunsError(f"task {key}: trials or root seed differ")
        if len(b["sides"]) != len(o["sides"]):
            raise RivalRunsError(f"task {key}: {len(b['sides'])} vs {len(o['sides'])} sides")
        sides = []
        for sb, so in zip(b["sides"], o["sides"], strict=True):
            where = f"task {key} target {sb['target']} side {sb['side']}"
            if (sb["target"], sb["side"], sb["class"]) != (so["target"], so["side"], so["class"]):
                raise RivalRunsError(f"{where}: the other run has {so['target']} {so['side']}")
            for name, row in sb["selectors"].items():
                if psi_of.get(name, "fcn") != "fcn" and so["selectors"].get(name) != row:
                    raise RivalRunsError(f"{where}: {name} (reads no FCN) differs between the "
                                         f"runs: not the same tasks and draws")
            selectors = dict(sb["selectors"])
            for name in fcn:
                if name not in so["selectors"]:
                    continue
                if prefix + name in selectors:
                    raise RivalRunsError(f"{prefix}{name} is already a selector of the base run")
                selectors[prefix + name] = so["selectors"][name]
            sides.append({**sb, "selectors": selectors})
        merged.append({**b, "sides": sides})
    return merged


@dataclass(frozen=True)
class DrawGroup:
    """One group of runs (training draws of one way of training) and its statistic.

    Attributes:
        name: The group's label (e.g. ``"1x"``).
        runs: The runs' folders, in the order given.
        values: Per run, the selector's paired mean difference to the reference (all pairs).
    """

    name: str
    runs: tuple[str, ...]
    values: tuple[float, ...]

    @property
    def mean(self) -> float:
        """Mean of :attr:`values`."""
        return float(sum(self.values) / len(self.values))

    @property
    def sd(self) -> float | None:
        """Their sample standard deviation (None for one run): the training noise."""
        return float(stats.tstd(self.values)) if len(self.values) > 1 else None


def _same_draws(results: Mapping[str, Mapping[str, Any]]) -> None:
    """Every run has the same world, tasks, seed and trials, and every selector that reads no
    FCN has identical results: the same draws (a run's records are not needed)."""
    (first, ref), *rest = results.items()
    for folder, r in rest:
        for key in ("world", "tasks", "seed", "trials", "sides"):
            if r.get(key) != ref.get(key):
                raise RivalRunsError(f"{folder}: {key} {r.get(key)!r} differs from {first}'s "
                                     f"{ref.get(key)!r}")
        for name, psi in ref["psi_of"].items():
            if psi != "fcn" and r["selectors"].get(name) != ref["selectors"][name]:
                raise RivalRunsError(f"{folder}: {name} (reads no FCN) differs from {first}'s: "
                                     f"not the same tasks and draws")


def compare_draws(groups: Mapping[str, Sequence[tuple[str, Mapping[str, Any]]]],
                  selector: str = "fcn_refined") -> tuple[list[DrawGroup], dict[str, Any]]:
    """Groups of goal-rivals evaluations (``results.json`` of each), compared by ``selector``'s
    paired difference to the best no-learning selector (``vs_best_no_learning``).

    Args:
        groups: Name -> ``(folder, results)`` of each run; exactly two groups, each with at
            least one run (the Welch interval needs two runs in each).
        selector: The FCN selector compared (``fcn_refined``: GROP-refined's goal rule).

    Returns:
        The two groups, and the comparison: ``reference`` (the no-learning selector),
        ``difference`` (second group's mean minus the first's) and ``ci95`` (Welch; None when
        a group has one run).

    Raises:
        RivalRunsError: not two groups, a run that is not an evaluation, lacks the selector,
            or was not made on the same tasks and draws as the others.
    """
    if len(groups) != 2 or any(not runs for runs in groups.values()):
        raise RivalRunsError(f"compare_draws needs two non-empty groups, got "
                             f"{ {k: len(v) for k, v in groups.items()} }")
    results = {folder: r for runs in groups.values() for folder, r in runs}
    if len(results) != sum(len(runs) for runs in groups.values()):
        raise RivalRunsError("a run is named twice")
    references = set()
    for folder, r in results.items():
        if r.get("mode") != "evaluate":
            raise RivalRunsError(f"{folder}: not a goal_rivals --mode evaluate run")
        if r.get("psi_of", {}).get(selector) != "fcn":
            raise RivalRunsError(f"{folder}: {selector!r} is not one of its FCN selectors")
        references.add(r["vs_best_no_learning"]["reference"])
    if len(references) != 1:
        raise RivalRunsError(f"the runs compare with different references: {sorted(references)}")
    _same_draws(results)
    out = []
    for name, runs in groups.items():
        values = tuple(float(r["vs_best_no_learning"]["selectors"][selector]["all"]["mean"])
                       for _, r in runs)
        out.append(DrawGroup(name, tuple(f for f, _ in runs), values))
    a, b = out
    ci = None
    if len(a.values) > 1 and len(b.values) > 1:
        test = stats.ttest_ind(b.values, a.values, equal_var=False)
        low, high = test.confidence_interval(0.95)
        ci = [float(low), float(high)]
    return out, {"reference": references.pop(), "selector": selector,
                 "difference": b.mean - a.mean, "ci95": ci}
