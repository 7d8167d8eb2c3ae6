"""Eq. 1 and Algorithm 1's line 22: a plan's F, C and U, and the ranking of plans.

``U(p) = R F(p) - C(p)`` over a plan's action pairs (:func:`score_plan`); what each planner
maximises (:func:`objective_value`: U for GROP, -C for PETLON, F for DVH, nothing for
Satisficing); ``p* = argmax`` with a reproducible tie break (:func:`rank_plans`). The planner
that computes the per-pair terms is :class:`~grop_drake.planning.grop.Grop`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from grop_drake.planning.config import FEASIBILITY_COMBINATIONS, OBJECTIVES, TIE_BREAKS

__all__ = ["PlanScore", "objective_value", "rank_plans", "score_plan"]

_TIE_TAG = 0x71E5


@dataclass(frozen=True)
class PlanScore:
    """F(p), C(p) and U(p) = R F(p) - C(p)."""

    F: float
    C: float
    U: float

    def __repr__(self) -> str:
        return f"PlanScore(F={self.F:.3f}, C={self.C:.2f}, U={self.U:.2f})"


def score_plan(pair_feasibilities: Sequence[float], pair_costs: Sequence[float],
               R: float, combination: str = "sum") -> PlanScore:
    """Eq. 1 over a plan's action pairs (Algorithm 1, lines 10, 12, 19-20).

    Args:
        pair_feasibilities: Fea^t of every pair.
        pair_costs: Cst(a^n) + Cst(a^m) of every pair (seconds).
        R: Success bonus.
        combination: ``sum`` (Algorithm 1: tmp_f += Fea^t) or ``product`` (probability that
            every pair succeeds).

    Returns:
        The plan's F, C and U; C (and so -U) is inf when any pair is unreachable.
    """
    f = [float(v) for v in pair_feasibilities]
    c = [float(v) for v in pair_costs]
    # Correctly rounded sums (and a product in a fixed order): a plan's F and C do not depend
    # on the order of its pairs. With plain left-to-right sums, two orders of the same pairs
    # differ in the last bit, so "ties" (DVH maximises F alone: every order of the best side
    # assignment ties) were decided by rounding, i.e. by the last bits of Psi, which differ
    # between CPUs; the seeded random tie break then chose among whichever orders happened to
    # round alike.
    if combination == "sum":
        F = math.fsum(f)
    elif combination == "product":
        F = float(math.prod(sorted(f)))
    else:
        raise ValueError(f"combination must be one of {FEASIBILITY_COMBINATIONS}, got "
                         f"{combination!r}")
    C = math.fsum(c)  # inf if any pair is unreachable (costs are >= 0)
    U = R * F - C if math.isfinite(C) else -math.inf
    return PlanScore(F, C, U)


def objective_value(score: PlanScore, objective: str) -> float:
    """What a planner maximises: U (GROP), -C (PETLON), F (DVH) or nothing (Satisficing).

    A plan with infinite cost (some pair has no reachable goal: it has no motion plan) is not
    a task-motion plan at all, so it ranks last (-inf) for every objective.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
    if not math.isfinite(score.C):
        return -math.inf
    if objective == "utility":
        return score.U
    if objective == "cost":
        return -score.C
    if objective == "feasibility":
        return score.F
    return 0.0  # "none": every satisficing plan is as good as any other


def rank_plans(scores: Sequence[PlanScore], objective: str = "utility",
               tie_break: str = "first", seed: int = 0) -> list[int]:
    """Indices of ``scores`` best first (Algorithm 1, line 22: p* = argmax).

    Ties (equal objective values) keep the planner's order (``first``) or follow a
    permutation seeded by ``seed`` (``random``: an arbitrary but reproducible choice).
    """
    if tie_break == "first":
        order = np.arange(len(scores))
    elif tie_break == "random":
        order = np.random.default_rng(np.random.SeedSequence((_TIE_TAG, int(seed)))) \
            .permutation(len(scores))
    else:
        raise ValueError(f"tie_break must be one of {TIE_BREAKS}, got {tie_break!r}")
    rank_of = np.empty(len(scores), dtype=int)
    rank_of[order] = np.arange(len(scores))
    values = [objective_value(s, objective) for s in scores]
    return sorted(range(len(scores)), key=lambda i: (-values[i], rank_of[i]))
