"""Markdown helpers shared by the experiment reports: they live in
:mod:`grop_drake.evaluation.report.markdown` (the report's computed text uses them too);
re-exported here for code that imports them from ``experiments.markdown``."""

from __future__ import annotations

from grop_drake.evaluation.report.markdown import ci, disjointness_line, fmt, markdown_table

__all__ = ["ci", "disjointness_line", "fmt", "markdown_table"]
