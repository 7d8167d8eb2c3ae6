"""Markdown helpers shared by the experiment reports (``experiments/``) and the report's
computed text (:mod:`grop_drake.evaluation.report`)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

__all__ = ["ci", "disjointness_line", "fmt", "markdown_table", "yes_no"]


def markdown_table(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A GitHub markdown table."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(str(c) for c in row) + " |")
    return "\n".join(lines)


def fmt(x, nd: int = 2) -> str:
    """A number for tables (``-`` for None/nan)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def ci(d: dict | None, nd: int = 3) -> str:
    """``+0.012 [-0.010, +0.034]`` of a paired difference ``{"mean", "ci95"}``."""
    if not d or d.get("mean") is None:
        return "-"
    lo, hi = d["ci95"]
    return f"{d['mean']:+.{nd}f} [{lo:+.{nd}f}, {hi:+.{nd}f}]"


def disjointness_line(d: dict) -> str:
    """The results' train/evaluation disjointness check, as one sentence."""
    return (f"Evaluation vs. training environments: disjoint = {d['disjoint']}; "
            f"{d['namespace']}; checked {d['eval_seeds']} evaluation seeds: {d['method']}.")


def yes_no(ok: bool) -> str:
    """A check's answer in a table: ``yes`` or a bold ``no``."""
    return "yes" if ok else "**no**"
