"""Statistics of run records: summaries, Fig. 3's chunk means and ellipses, paired intervals.

Paired differences (same tasks, same landing noise) use the paired t interval of
``scipy.stats.ttest_rel(a, b).confidence_interval()``; a single pair, or identical pairs,
give a degenerate interval at the mean.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

from grop_drake.evaluation.records import RunRecord, rounded

__all__ = ["chunk_means", "covariance_ellipse", "judge_agreement", "mean_or_none", "mean_std",
           "paired_difference", "summarize"]


def mean_std(values: Sequence[float | None]) -> tuple[float, float]:
    """Mean and (population) standard deviation of the non-None values; (nan, nan) when
    empty."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std())


def mean_or_none(values: Sequence[float | None], nd: int = 4) -> float | None:
    """The rounded mean of the non-None values, None when there are none."""
    v = [x for x in values if x is not None]
    return round(float(np.mean(v)), nd) if v else None


def summarize(records: Sequence[RunRecord]) -> dict:
    """Aggregate of run records: counts, completion and time means/stds, seats; with the
    judge ``both`` (every record has ``kinematic_seats``) also the kinematic judge's
    completion on the same attempts and the judges' agreement (:func:`judge_agreement`)."""
    m_cr, s_cr = mean_std([r.completion_rate for r in records])
    m_t, s_t = mean_std([r.time_s for r in records])
    m_d, _ = mean_std([r.nav_distance_m for r in records])
    out = {"tasks": len(records), "completion_rate": rounded(m_cr, 4),
           "completion_std": rounded(s_cr, 4), "mean_time_s": rounded(m_t, 3),
           "time_std_s": rounded(s_t, 3), "mean_nav_distance_m": rounded(m_d, 3),
           "seats_set": int(sum(r.seats_set for r in records)),
           "seats": int(sum(len(r.seats) for r in records))}
    return {**out, **judge_agreement(records)}


def judge_agreement(records: Sequence[RunRecord]) -> dict:
    """``kinematic_completion_rate`` (mean over tasks of the seats the kinematic judge set on
    the same attempts) and ``judge_agreement`` (the fraction of seats both judges call the
    same way) when every record has both verdicts; else nothing."""
    if not records or any(r.kinematic_seats is None for r in records):
        return {}
    rates = [sum(r.kinematic_seats.values()) / len(r.seats) if r.seats else 0.0
             for r in records]
    same = [bool(r.seats[t]) == bool(r.kinematic_seats.get(t, False))
            for r in records for t in r.seats]
    return {"kinematic_completion_rate": rounded(float(np.mean(rates)), 4),
            "judge_agreement": rounded(float(np.mean(same)), 4) if same else None}


def chunk_means(records: Sequence[RunRecord], size: int = 10) -> np.ndarray:
    """(n, 2) [mean time, mean completion] of consecutive chunks of ``size`` records (a last
    partial chunk is kept when it holds at least half of ``size``)."""
    pts = []
    for i in range(0, len(records), size):
        chunk = records[i:i + size]
        if len(chunk) * 2 < size and pts:
            continue
        pts.append((np.mean([r.time_s for r in chunk]),
                    np.mean([r.completion_rate for r in chunk])))
    return np.array(pts, dtype=float).reshape(-1, 2)


def covariance_ellipse(points: np.ndarray, n_std: float = 1.0):
    """``(center, width, height, angle_deg)`` of the ``n_std`` covariance ellipse of points.

    With fewer than two points, or a singular covariance, the axes degenerate gracefully.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    center = pts.mean(axis=0) if len(pts) else np.zeros(2)
    if len(pts) < 2:
        return center, 0.0, 0.0, 0.0
    cov = np.cov(pts.T)
    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 0.0, None)
    order = np.argsort(vals)[::-1]
    vals, vecs = vals[order], vecs[:, order]
    angle = math.degrees(math.atan2(vecs[1, 0], vecs[0, 0]))
    width, height = 2 * n_std * np.sqrt(vals)
    return center, float(width), float(height), angle


def paired_difference(a: Sequence[RunRecord], b: Sequence[RunRecord],
                      value: Callable[[RunRecord], float], confidence: float = 0.95) -> dict:
    """Mean paired difference ``value(a_i) - value(b_i)`` with its paired t interval.

    Returns:
        ``{"mean", "ci95", "n"}`` (``mean``/``ci95`` None without pairs).
    """
    x = np.array([value(r) for r in a], dtype=float)
    y = np.array([value(r) for r in b], dtype=float)
    if x.shape != y.shape:
        raise ValueError(f"paired samples differ in length: {x.size} vs {y.size}")
    if x.size == 0:
        return {"mean": None, "ci95": None, "n": 0}
    d = x - y
    m = float(d.mean())
    if x.size < 2 or np.allclose(d, d[0]):
        lo = hi = m
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ci = stats.ttest_rel(x, y).confidence_interval(confidence)
        lo, hi = float(ci.low), float(ci.high)
    return {"mean": round(m, 4), "ci95": [round(lo, 4), round(hi, 4)], "n": int(x.size)}
