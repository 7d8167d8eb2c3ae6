"""Task-level calibration of Fea^t: ``g(Fea^t)`` estimates the true success
of the goal the planner chose, so that ``U = R F - C`` ranks by an F it can trust.

A :class:`FeaCalibration` is a monotone (non-decreasing) piecewise-linear map ``g`` given by
knots ``x -> y`` in [0, 1] (linear between knots, constant beyond the ends), fitted for one
goal rule (its Fea^t: Eq. 4 for Smp, ``h`` at the goal for the argmax rules) of one Psi in
one world. :func:`fit_fea_calibration` is the one fitting procedure (BUILD-notes.md, "An F
that U can trust"): the candidates of :data:`FIT_METHODS` -- the identity (no calibration),
:func:`scipy.optimize.isotonic_regression` with a knot at every distinct Fea^t
(``isotonic_step``), and the same regression with one knot per pooled block at the block's
mean Fea^t (``isotonic_centred``, "centred isotonic regression": piecewise linear between the
blocks instead of steps) -- are scored by their mean absolute error on held-out tasks
(:data:`CV_FOLDS`-fold cross-validation grouped by task), the best is refitted on every pair.

A :class:`FeaCalibrationFile` holds the calibrations of one checkpoint (its sha256) for any
number of (world, goal rule) pairs; it lives beside the checkpoint
(:attr:`grop_drake.learning.checkpoint.CheckpointRef.fea_calibration_path`) and the planner
applies its entry when ``PlannerConfig.calibrated_fea`` asks for it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import isotonic_regression

from grop_drake.errors import UserError
from grop_drake.fileio import write_json

__all__ = ["CV_FOLDS", "FIT_METHODS", "FORMAT", "CalibrationFit", "FeaCalibration",
           "FeaCalibrationError", "FeaCalibrationFile", "cross_validated_mae",
           "fit_fea_calibration", "fit_knots", "mean_abs_error"]

FORMAT = "grop_drake.fea_calibration/1"
#: The candidate maps, simplest first (ties in cross-validated error go to the earlier one).
FIT_METHODS = ("identity", "isotonic_step", "isotonic_centred")
#: Folds of the task-grouped cross-validation that chooses among :data:`FIT_METHODS`.
CV_FOLDS = 5
#: The largest calibration file read (a real one is a few kB).
MAX_FILE_BYTES = 4 << 20


class FeaCalibrationError(UserError, ValueError):
    """A calibration that is malformed, missing for what a planner asks, or for another
    checkpoint (the message names the file and the fix)."""


@dataclass(frozen=True)
class CalibrationFit:
    """How a calibration was fitted (written with it, so a reader can audit it).

    Attributes:
        method: The chosen candidate of :data:`FIT_METHODS`.
        cv_mae: ``(candidate, cross-validated mean |g(Fea^t) - truth|)`` for every candidate.
        pairs: (target, side) pairs fitted on.
        tasks: Tasks they come from.
        trials: Trials per goal behind each truth.
        root_seed: The calibration's root seed (>= ``MIN_ROOT_SEED``: calibration seeds).
        source: What produced the pairs (study, mode and selector).
    """

    method: str
    cv_mae: tuple[tuple[str, float], ...]
    pairs: int
    tasks: int
    trials: int
    root_seed: int
    source: str

    def to_json(self) -> dict[str, Any]:
        return {"method": self.method, "cv_mae": [[k, v] for k, v in self.cv_mae],
                "pairs": self.pairs, "tasks": self.tasks, "trials": self.trials,
                "root_seed": self.root_seed, "source": self.source}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> CalibrationFit:
        return cls(str(data["method"]),
                   tuple((str(k), float(v)) for k, v in data["cv_mae"]),
                   int(data["pairs"]), int(data["tasks"]), int(data["trials"]),
                   int(data["root_seed"]), str(data["source"]))


@dataclass(frozen=True)
class FeaCalibration:
    """``g``: Fea^t -> calibrated Fea^t, monotone piecewise linear, for one goal rule in one
    world.

    Attributes:
        goal_rule: The goal rule whose Fea^t it maps
            (:func:`grop_drake.planning.config.goal_rule_key`).
        world_sha256: The world it was fitted in
            (:func:`grop_drake.learning.fea_calibration.world_sha256`).
        x: Knots' Fea^t, strictly increasing, in [0, 1].
        y: Knots' calibrated values, non-decreasing, in [0, 1].
        fit: How it was fitted (None: written by hand, e.g. in tests).
    """

    goal_rule: str
    world_sha256: str
    x: tuple[float, ...]
    y: tuple[float, ...]
    fit: CalibrationFit | None = None

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        y = np.asarray(self.y, dtype=float)
        if x.ndim != 1 or x.size < 1 or x.shape != y.shape:
            raise FeaCalibrationError(f"a calibration needs as many x as y knots (>= 1), got "
                                      f"{x.size} and {y.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))
                and x.min() >= 0 and x.max() <= 1 and y.min() >= 0 and y.max() <= 1):
            raise FeaCalibrationError("calibration knots must be finite and in [0, 1]")
        if np.any(np.diff(x) <= 0):
            raise FeaCalibrationError("calibration x knots must be strictly increasing")
        if np.any(np.diff(y) < 0):
            raise FeaCalibrationError("a calibration must be monotone: y knots must not "
                                      "decrease")

    def __call__(self, fea: float) -> float:
        """``g(fea)``: linear between knots, the end values beyond them."""
        return float(np.interp(float(fea), self.x, self.y))

    def apply(self, fea: Sequence[float] | np.ndarray) -> np.ndarray:
        """``g`` of many values."""
        return np.interp(np.asarray(fea, dtype=float), self.x, self.y)

    @property
    def key(self) -> tuple[str, str]:
        return (self.world_sha256, self.goal_rule)

    def to_json(self) -> dict[str, Any]:
        return {"goal_rule": self.goal_rule, "world_sha256": self.world_sha256,
                "x": list(self.x), "y": list(self.y),
                "fit": self.fit.to_json() if self.fit is not None else None}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FeaCalibration:
        fit = data.get("fit")
        return cls(str(data["goal_rule"]), str(data["world_sha256"]),
                   tuple(float(v) for v in data["x"]), tuple(float(v) for v in data["y"]),
                   CalibrationFit.from_json(fit) if fit is not None else None)


@dataclass(frozen=True)
class FeaCalibrationFile:
    """The calibrations of one checkpoint (the file beside it).

    Attributes:
        checkpoint_sha256: The checkpoint whose Psi they calibrate.
        entries: At most one per (world, goal rule).
    """

    checkpoint_sha256: str
    entries: tuple[FeaCalibration, ...] = ()

    def __post_init__(self) -> None:
        keys = [e.key for e in self.entries]
        if len(set(keys)) != len(keys):
            raise FeaCalibrationError("a calibration file has one entry per (world, goal rule)")

    def find(self, world_sha256: str, goal_rule: str) -> FeaCalibration | None:
        """The entry of (world, goal rule), or None."""
        return next((e for e in self.entries if e.key == (world_sha256, goal_rule)), None)

    def with_entries(self, entries: Sequence[FeaCalibration]) -> FeaCalibrationFile:
        """A copy in which ``entries`` replace those of the same (world, goal rule)."""
        new = {e.key for e in entries}
        return FeaCalibrationFile(self.checkpoint_sha256,
                                  tuple(e for e in self.entries if e.key not in new)
                                  + tuple(entries))

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "checkpoint_sha256": self.checkpoint_sha256,
                "entries": [e.to_json() for e in self.entries]}

    @classmethod
    def from_json(cls, data: Any, where: str = "calibration") -> FeaCalibrationFile:
        """Parses :meth:`to_json`'s output.

        Raises:
            FeaCalibrationError: another format or a malformed entry (naming ``where``).
        """
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise FeaCalibrationError(f"{where}: not a {FORMAT} file")
        try:
            return cls(str(data["checkpoint_sha256"]),
                       tuple(FeaCalibration.from_json(e) for e in data["entries"]))
        except (KeyError, TypeError, ValueError) as e:
            if isinstance(e, FeaCalibrationError):
                raise FeaCalibrationError(f"{where}: {e}") from None
            raise FeaCalibrationError(f"{where}: malformed ({type(e).__name__}: {e})") from None

    def save(self, path: str | Path) -> Path:
        """Writes the file atomically (strict JSON; floats round-trip exactly)."""
        return write_json(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> FeaCalibrationFile:
        """Reads a file written by :meth:`save`.

        Raises:
            FeaCalibrationError: missing, too large, not JSON, or malformed.
        """
        path = Path(path)
        try:
            if path.stat().st_size > MAX_FILE_BYTES:
                raise FeaCalibrationError(f"{path}: larger than {MAX_FILE_BYTES} bytes; not a "
                                          f"calibration file")
            data = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            if isinstance(e, FeaCalibrationError):
                raise
            raise FeaCalibrationError(f"cannot read calibration {path}: {e}") from None
        return cls.from_json(data, str(path))


# ------------------------------------------------------------------------------ fitting
def fit_knots(fea: Sequence[float] | np.ndarray, truth: Sequence[float] | np.ndarray,
              method: str) -> tuple[np.ndarray, np.ndarray]:
    """The knots ``(x, y)`` of candidate ``method`` fitted on pairs ``(fea, truth)``.

    ``isotonic_step``: the least-squares non-decreasing fit (pool adjacent violators, every
    pair weighted 1; equal Fea^t pooled first, so they get one value) with a knot at every
    distinct Fea^t.
    ``isotonic_centred``: one knot per pooled block at (its mean Fea^t, its value).
    ``identity``: ``g(f) = f``.
    """
    if method not in FIT_METHODS:
        raise ValueError(f"method must be one of {FIT_METHODS}, got {method!r}")
    if method == "identity":
        return np.array([0.0, 1.0]), np.array([0.0, 1.0])
    f = np.clip(np.asarray(fea, dtype=float), 0.0, 1.0)
    t = np.clip(np.asarray(truth, dtype=float), 0.0, 1.0)
    if f.size == 0 or f.shape != t.shape:
        raise ValueError(f"need as many Fea^t as truths (>= 1), got {f.size} and {t.size}")
    # Equal Fea^t must get one value: pool them first (mean truth, weighted by their count).
    ux, inverse, counts = np.unique(f, return_inverse=True, return_counts=True)
    mean_t = np.bincount(inverse, weights=t) / counts
    fitted = isotonic_regression(mean_t, weights=counts.astype(float))
    if method == "isotonic_step":
        x, y = ux, fitted.x
    else:
        edges = fitted.blocks
        x = np.array([np.average(ux[a:b], weights=counts[a:b])
                      for a, b in zip(edges[:-1], edges[1:], strict=True)])
        y = np.array([fitted.x[a] for a in edges[:-1]])
    return x, np.maximum.accumulate(np.clip(y, 0.0, 1.0))


def _folds(groups: np.ndarray, folds: int) -> np.ndarray:
    """Fold of every pair: its group's rank among the distinct groups, modulo ``folds``."""
    ids = np.unique(groups)
    rank = {g: i for i, g in enumerate(ids)}
    return np.array([rank[g] % folds for g in groups])


def cross_validated_mae(fea: Sequence[float] | np.ndarray, truth: Sequence[float] | np.ndarray,
                        groups: Sequence[int] | np.ndarray, method: str,
                        folds: int = CV_FOLDS) -> float:
    """Mean |g(Fea^t) - truth| of candidate ``method`` over held-out pairs, ``folds`` folds
    grouped by ``groups`` (tasks: a task's pairs share an environment and are never split)."""
    f = np.asarray(fea, dtype=float)
    t = np.asarray(truth, dtype=float)
    g = np.asarray(groups)
    fold = _folds(g, min(folds, len(np.unique(g))))
    errors = np.empty_like(f)
    for k in np.unique(fold):
        held = fold == k
        if held.all():  # one group: no held-out fit possible, score in sample
            x, y = fit_knots(f, t, method)
        else:
            x, y = fit_knots(f[~held], t[~held], method)
        errors[held] = np.abs(np.interp(f[held], x, y) - t[held])
    return float(errors.mean())


def fit_fea_calibration(fea: Sequence[float] | np.ndarray, truth: Sequence[float] | np.ndarray,
                        groups: Sequence[int] | np.ndarray, *, goal_rule: str,
                        world_sha256: str, trials: int, root_seed: int, source: str,
                        methods: Sequence[str] = FIT_METHODS,
                        folds: int = CV_FOLDS) -> FeaCalibration:
    """The procedure: score every candidate of ``methods`` by task-grouped cross-validation,
    refit the best (ties: the earlier) on all pairs.

    Args:
        fea: Raw Fea^t of every (target, side) pair (the goal rule's, uncalibrated).
        truth: The measured success of the goal chosen there (wins / trials).
        groups: The task of every pair (the cross-validation's groups).
        goal_rule, world_sha256: What the calibration is for.
        trials, root_seed, source: Provenance (:class:`CalibrationFit`).
    """
    f = np.asarray(fea, dtype=float)
    t = np.asarray(truth, dtype=float)
    if f.size == 0:
        raise FeaCalibrationError("no (Fea^t, truth) pairs to fit a calibration on")
    scores = tuple((m, round(cross_validated_mae(f, t, groups, m, folds), 6)) for m in methods)
    best = min(range(len(scores)), key=lambda i: (scores[i][1], i))
    method = scores[best][0]
    x, y = fit_knots(f, t, method)
    fit = CalibrationFit(method, scores, int(f.size), len(np.unique(np.asarray(groups))),
                         int(trials), int(root_seed), source)
    return FeaCalibration(goal_rule, world_sha256, tuple(float(v) for v in x),
                          tuple(float(v) for v in y), fit)


def mean_abs_error(calibration: FeaCalibration | None, fea: Sequence[float],
                   truth: Sequence[float]) -> tuple[float, float]:
    """(mean |g(Fea^t) - truth|, mean g(Fea^t) - truth); ``None``: the identity."""
    f = np.asarray(fea, dtype=float)
    g = calibration.apply(f) if calibration is not None else f
    e = g - np.asarray(truth, dtype=float)
    return (float(np.abs(e).mean()), float(e.mean())) if e.size else (math.nan, math.nan)
