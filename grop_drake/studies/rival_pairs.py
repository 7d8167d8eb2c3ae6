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
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from grop_drake.errors import UserError

__all__ = ["RivalRunsError", "pair_runs"]


class RivalRunsError(UserError, ValueError):
    """Two runs cannot be paired; the message says where they differ."""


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
