"""The world calibration on the paper's baselines (never on GROP).

* :mod:`~.candidates`: candidate worlds, the score against the paper's Table I, branch and
  bound, the incumbent decision;
* :mod:`~.oracle`: DVH's oracle Psi (region ground truth) and the work unit of one task;
* :mod:`~.procedure`: the resumable procedure (:func:`calibrate`).
"""

from grop_drake.studies.calibration.candidates import (
    INCUMBENT,
    MIN_ROOT_SEED,
    CandidateWorld,
    Decision,
    decide,
)
from grop_drake.studies.calibration.procedure import (
    CalibrationResult,
    CalibrationSettings,
    calibrate,
    rerun_fcn,
)

__all__ = ["INCUMBENT", "MIN_ROOT_SEED", "CalibrationResult", "CalibrationSettings",
           "CandidateWorld", "Decision", "calibrate", "decide", "rerun_fcn"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["candidates", "oracle", "procedure"]
