"""The results report's text that is computed, not only formatted (the command line, the
figures, the other sections and the document's assembly are ``experiments.report``'s).

* :mod:`~.markdown`: markdown helpers of the reports (tables, numbers, intervals);
* :mod:`~.fig3`: Fig. 3's section, with the paper's claims checked on our numbers;
* :mod:`~.differences`: the discussion of where and why we differ from the paper.

Each takes the runs' ``results.json`` data and returns markdown lines; nothing is tuned here.
"""

from grop_drake.evaluation.report.differences import discussion
from grop_drake.evaluation.report.fig3 import fig3_section, no_learning_lines
from grop_drake.evaluation.report.markdown import (
    ci,
    disjointness_line,
    fmt,
    markdown_table,
    yes_no,
)

__all__ = ["ci", "discussion", "disjointness_line", "fig3_section", "fmt", "markdown_table",
           "no_learning_lines", "yes_no"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["differences", "fig3", "markdown"]
