"""GROP vs. the baselines across world settings, one scenario parameter at a time.

* :mod:`~.axes`: the axes, their settings, per-setting tasks and Psi, the run;
* :mod:`~.results`: paired differences against the best baseline, verdicts.
"""

from grop_drake.studies.sensitivity.axes import (
    Axis,
    Setting,
    make_axes,
    run_sensitivity,
)
from grop_drake.studies.sensitivity.results import VERDICTS, sensitivity_results, verdict

__all__ = ["VERDICTS", "Axis", "Setting", "make_axes", "run_sensitivity", "sensitivity_results",
           "verdict"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["axes", "results"]
