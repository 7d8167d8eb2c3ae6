"""Feasibility from heatmaps (GROP Eqs. 2-4) and the label grid they are read on; numpy only.

* :mod:`~grop_drake.feasibility.image_geometry`: the top-down image and the 24 x 8 label grid
  around a target, in world coordinates (:class:`TopDownImageGeometry`, :class:`LabelGrid`);
* :mod:`~grop_drake.feasibility.heatmap`: :class:`Heatmap` (Eq. 3's ``h^y``), ``Fea^m``
  (Eq. 2), Smp and ``Fea^t`` (Eq. 4).
"""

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

__all__ = ["Heatmap", "LabelGrid", "TopDownImageGeometry", "bilinear_sample", "cell_candidates",
           "fea_t", "fea_t_expected", "geometry_from_scenario", "noise_aware",
           "selection_probabilities", "side_candidates", "smp"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["heatmap", "image_geometry"]
