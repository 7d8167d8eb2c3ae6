"""Feasibility from heatmaps (GROP Eqs. 2-4) and the label grid they are read on; numpy and
scipy only.

* :mod:`~grop_drake.feasibility.image_geometry`: the top-down image and the 24 x 8 label grid
  around a target, in world coordinates (:class:`TopDownImageGeometry`, :class:`LabelGrid`);
* :mod:`~grop_drake.feasibility.heatmap`: :class:`Heatmap` (Eq. 3's ``h^y``), ``Fea^m``
  (Eq. 2), Smp and ``Fea^t`` (Eq. 4);
* :mod:`~grop_drake.feasibility.calibration`: :class:`FeaCalibration`, the task-level
  calibration ``g(Fea^t)`` of a Psi (monotone, fitted on calibration seeds), and its file.
"""

from grop_drake.feasibility.calibration import (
    FeaCalibration,
    FeaCalibrationError,
    FeaCalibrationFile,
    fit_fea_calibration,
)
from grop_drake.feasibility.heatmap import (
    Heatmap,
    cell_candidates,
    fea_t,
    fea_t_expected,
    noise_aware,
    selection_probabilities,
    side_candidates,
    smp,
)
from grop_drake.feasibility.image_geometry import (
    LabelGrid,
    TopDownImageGeometry,
    bilinear_sample,
    geometry_from_scenario,
)

__all__ = ["FeaCalibration", "FeaCalibrationError", "FeaCalibrationFile", "Heatmap",
           "LabelGrid", "TopDownImageGeometry", "bilinear_sample", "cell_candidates", "fea_t",
           "fea_t_expected", "fit_fea_calibration", "geometry_from_scenario", "noise_aware",
           "selection_probabilities", "side_candidates", "smp"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["calibration", "heatmap", "image_geometry"]
