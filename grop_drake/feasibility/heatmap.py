"""Motion- and task-level feasibility from heatmaps (GROP Eqs. 2-4), pure numpy.

* Eq. 3, ``h^y = Psi(IM^y)``: a :class:`Heatmap` is the dense map a network predicts for the
  image centred above the unloading target ``y`` (or a ground-truth label grid, see
  :meth:`Heatmap.from_label_grid`).
* Eq. 2, ``Fea^m(x, y) = h^y[x]``: :meth:`Heatmap.fea_m` looks the map up at world base
  positions ``x``.
* Eq. 4, ``Fea^t(a^n_{l,l'}, a^m_{o,l'}) = 1/N sum_i Fea^m(Smp_i(l', h), y)``: :func:`smp`
  draws base positions from the candidates of location ``l'`` with probability proportional to
  ``h``, :func:`fea_t` averages their ``Fea^m``; :func:`fea_t_expected` is the exact expectation
  of that estimator, ``sum h^2 / sum h`` over the candidates.

:func:`noise_aware` blurs a heatmap with the Gaussian base-placement kernel, turning an
exact-placement success map into the expected success under placement noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry, bilinear_sample

__all__ = [
    "Heatmap",
    "cell_candidates",
    "fea_t",
    "fea_t_expected",
    "noise_aware",
    "selection_probabilities",
    "side_candidates",
    "smp",
]


def _as_target(target: np.ndarray) -> np.ndarray:
    t = np.asarray(target, dtype=float).reshape(-1)
    if t.size not in (2, 3) or not np.all(np.isfinite(t)):
        raise ValueError(f"target must be 2 or 3 finite numbers, got {target!r}")
    out = np.zeros(3)
    out[: t.size] = t
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Heatmap:
    """A feasibility heatmap ``h^y`` around a target ``y``, with its pixel <-> world map.

    Two layouts share one lookup API:

    * **dense** (``grid is None``): ``values`` is ``(H, W)`` over the image IM^y, indexed
      ``[v, u]`` like the image; :meth:`fea_m` samples it bilinearly at continuous pixel
      coordinates (pixel centres at ``i + 0.5``, border-clamped inside the image) and returns 0
      outside the image.
    * **grid** (``grid`` set, see :meth:`from_label_grid`): ``values`` is ``(rows, cols)`` over
      the label grid's cells; :meth:`fea_m` interpolates bilinearly *in grid space* between
      cell centres (so a cell centre returns exactly its label; between the outermost centre
      and the grid edge the border value is held) and returns 0 outside the grid's cells.

    Attributes:
        values: The map, float in [0, 1], read-only.
        geometry: The image geometry (pixel <-> world map of IM^y).
        target: The world target ``y`` [x, y, z] the image is centred on (z is 0 if given 2D).
        grid: The label grid when ``values`` are per-cell, else None.
    """

    values: np.ndarray
    geometry: TopDownImageGeometry
    target: np.ndarray
    grid: LabelGrid | None = None

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=float)  # a copy: callers keep theirs
        expected = self.grid.shape if self.grid is not None else (
            self.geometry.height, self.geometry.width)
        if values.shape != tuple(expected):
            kind = "label grid (rows, cols)" if self.grid is not None else "image (H, W)"
            raise ValueError(f"heatmap values have shape {values.shape}, the {kind} is "
                             f"{tuple(expected)}")
        if not np.all(np.isfinite(values)):
            raise ValueError("heatmap values must be finite")
        if values.size and (values.min() < -1e-6 or values.max() > 1 + 1e-6):
            raise ValueError(f"heatmap values must lie in [0, 1], got range "
                             f"[{values.min():.3g}, {values.max():.3g}]")
        values = np.clip(values, 0.0, 1.0)
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "target", _as_target(self.target))

    # ----------------------------------------------------------------------------- builders
    @classmethod
    def from_label_grid(cls, label: np.ndarray, grid: LabelGrid,
                        image_geometry: TopDownImageGeometry, target: np.ndarray) -> Heatmap:
        """Wraps a ``(rows, cols)`` label grid (e.g. ground-truth success rates) as a Heatmap.

        Lookups interpolate bilinearly in grid space (see the class docstring).
        """
        return cls(np.asarray(label, dtype=float), image_geometry, target, grid)

    @classmethod
    def uniform(cls, value: float, image_geometry: TopDownImageGeometry,
                target: np.ndarray) -> Heatmap:
        """A dense heatmap equal to ``value`` everywhere in the image (a baseline)."""
        return cls(np.full((image_geometry.height, image_geometry.width), float(value)),
                   image_geometry, target)

    # ------------------------------------------------------------------------------ queries
    @property
    def is_grid(self) -> bool:
        """True when the values are per label-grid cell."""
        return self.grid is not None

    def fea_m(self, x_W: np.ndarray) -> np.ndarray:
        """Eq. 2: the feasibility ``h^y[x]`` at world base positions ``x_W`` (..., 2 or 3).

        Returns:
            An array of shape ``x_W.shape[:-1]`` in [0, 1]; 0 outside the map.
        """
        x_W = np.asarray(x_W, dtype=float)
        if x_W.shape[-1] not in (2, 3):
            raise ValueError(f"x_W must end in 2 (or 3) coordinates, got shape {x_W.shape}")
        if self.grid is None:
            uv = self.geometry.world_to_pixel(x_W[..., :2], self.target)
            out = bilinear_sample(self.values, uv)
            return np.where(self.geometry.contains(uv), out, 0.0)
        return self._grid_lookup(x_W[..., :2])

    def _grid_lookup(self, x_W: np.ndarray) -> np.ndarray:
        g = self.grid
        d = x_W - self.target[:2]
        # Continuous grid coordinates with cell (r, c) covering [r, r+1) x [c, c+1).
        r = d[..., 0] / g.pitch_along + g.rows / 2
        c = d[..., 1] / g.pitch_across + g.cols / 2
        inside = (r >= 0) & (r <= g.rows) & (c >= 0) & (c <= g.cols)
        # bilinear_sample works in "pixel" units with centres at i + 0.5: the grid is a tiny
        # image whose pixels are cells.
        out = bilinear_sample(self.values, np.stack([c, r], -1))
        return np.where(inside, out, 0.0)

    def world_points(self) -> np.ndarray:
        """World [x, y] of every element of ``values`` (pixel or cell centres), (..., 2)."""
        if self.grid is None:
            return self.geometry.pixel_centers_world(self.target)
        return self.grid.cell_positions(self.target)

    def __repr__(self) -> str:
        v = self.values
        layout = f"grid {v.shape[0]}x{v.shape[1]}" if self.grid else f"{v.shape[0]}x{v.shape[1]}"
        t = ", ".join(f"{x:.3g}" for x in self.target)
        return f"Heatmap({layout}, target=[{t}], mean={v.mean():.3f}, max={v.max():.3f})"


# ------------------------------------------------------------------------------ candidates
def cell_candidates(grid: LabelGrid, target: np.ndarray,
                    mask: np.ndarray | None = None) -> np.ndarray:
    """World [x, y] of the label-grid cells (optionally only where ``mask`` is True), (M, 2)."""
    xy = grid.cell_positions(target)
    if mask is None:
        return xy.reshape(-1, 2)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != grid.shape:
        raise ValueError(f"mask shape {mask.shape} != grid shape {grid.shape}")
    return xy[mask]


def side_candidates(cell_xy: np.ndarray, side: str, split_y: float = 0.0) -> np.ndarray:
    """The cells on one side of the table's long axis (location ``l'``), (M, 2).

    Args:
        cell_xy: World [x, y] of the cells, shape (..., 2).
        side: ``"south"`` (world y < ``split_y``) or ``"north"`` (y >= ``split_y``).
        split_y: World y of the table's long axis.
    """
    xy = np.asarray(cell_xy, dtype=float).reshape(-1, 2)
    if side == "south":
        return xy[xy[:, 1] < split_y]
    if side == "north":
        return xy[xy[:, 1] >= split_y]
    raise ValueError(f"side must be 'south' or 'north', got {side!r}")


def _candidate_points(heatmap: Heatmap, candidates: np.ndarray) -> np.ndarray:
    candidates = np.asarray(candidates)
    if candidates.dtype == bool:
        if candidates.shape != heatmap.values.shape:
            raise ValueError(f"region mask shape {candidates.shape} != heatmap shape "
                             f"{heatmap.values.shape}")
        return heatmap.world_points()[candidates]
    pts = np.asarray(candidates, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"candidates must be (M, 2) world points or a boolean mask, got "
                         f"shape {pts.shape}")
    return pts[:, :2]


# ------------------------------------------------------------------------------ Eqs. 2-4
def selection_probabilities(heatmap: Heatmap, candidates: np.ndarray, power: float = 1.0,
                            smooth_sigma: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The candidates of location ``l'`` and the probability Smp gives each one.

    ``p_j`` is proportional to ``w_j ** power`` with ``w = h`` (or, with ``smooth_sigma > 0``,
    ``h`` convolved with a Gaussian of that standard deviation, :func:`noise_aware`);
    ``power = 1`` is the paper's Smp, ``power = inf`` puts all mass on the first maximum.
    When every weight is 0 (no feasible candidate) the probabilities are uniform, so
    :func:`fea_t` then returns 0 -- the correct value.

    Returns:
        ``(points (M, 2), probabilities (M,))``.

    Raises:
        ValueError: If there are no candidates.
    """
    pts = _candidate_points(heatmap, candidates)
    if len(pts) == 0:
        raise ValueError("location l' has no candidate base positions")
    source = heatmap if smooth_sigma <= 0 else noise_aware(heatmap, smooth_sigma)
    w = source.fea_m(pts)
    if np.isinf(power):
        p = np.zeros(len(pts))
        if w.max() > 0:
            p[int(np.argmax(w))] = 1.0
        else:
            p[:] = 1.0 / len(pts)
        return pts, p
    if power != 1.0:
        w = w ** power
    total = w.sum()
    p = w / total if total > 0 else np.full(len(pts), 1.0 / len(pts))
    return pts, p


def smp(heatmap: Heatmap, candidates: np.ndarray, n: int, rng: np.random.Generator, *,
        power: float = 1.0, smooth_sigma: float = 0.0) -> np.ndarray:
    """Smp_i(l', h): draws ``n`` base positions from location ``l'`` weighted by ``h``.

    Each draw picks candidate ``j`` with probability ``h(c_j) / sum_k h(c_k)`` (with
    replacement), or the sharper distribution of :func:`selection_probabilities` when
    ``power`` / ``smooth_sigma`` are given. When every weight is 0 (no feasible candidate) the
    draws fall back to uniform over the candidates, so :func:`fea_t` then returns 0.

    Args:
        heatmap: The heatmap h^y.
        candidates: Location ``l'``: either (M, 2) world points (e.g. the free cells on one side
            of the table) or a boolean mask of ``heatmap.values``' shape selecting pixels/cells.
        n: Number of samples N.
        rng: The random generator (seed it for reproducibility).
        power: Exponent of the weights (1: the paper's Smp; inf: argmax).
        smooth_sigma: Gaussian smoothing of the weights (m); 0: none.

    Returns:
        (n, 2) world [x, y] base positions.

    Raises:
        ValueError: If there are no candidates or ``n < 1``.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    pts, p = selection_probabilities(heatmap, candidates, power, smooth_sigma)
    if power == 1.0 and smooth_sigma <= 0:
        # The paper's sampler, drawn exactly as before (p=None when all weights are 0).
        w = heatmap.fea_m(pts)
        total = w.sum()
        return pts[rng.choice(len(pts), size=int(n), replace=True,
                              p=w / total if total > 0 else None)]
    return pts[rng.choice(len(pts), size=int(n), replace=True, p=p)]


def fea_t(heatmap: Heatmap, candidates: np.ndarray, n: int, rng: np.random.Generator, *,
          power: float = 1.0, smooth_sigma: float = 0.0) -> float:
    """Eq. 4: task-level feasibility, the mean Fea^m of ``n`` samples of :func:`smp` (with the
    same selector that chooses the goal, so F is the expected success of that goal)."""
    return float(heatmap.fea_m(smp(heatmap, candidates, n, rng, power=power,
                                   smooth_sigma=smooth_sigma)).mean())


def fea_t_expected(heatmap: Heatmap, candidates: np.ndarray, power: float = 1.0,
                   smooth_sigma: float = 0.0) -> float:
    """The exact expectation of :func:`fea_t`: ``sum_j p_j h(c_j)`` (``sum h^2 / sum h`` for
    the paper's Smp). Zero when every candidate has ``h = 0``."""
    pts, p = selection_probabilities(heatmap, candidates, power, smooth_sigma)
    h = heatmap.fea_m(pts)
    return float((p * h).sum()) if h.sum() > 0 else 0.0


def noise_aware(heatmap: Heatmap, sigma_xy: float) -> Heatmap:
    """The heatmap convolved with the Gaussian base-placement kernel N(0, sigma_xy^2 I).

    If ``h`` is the success probability of an *exactly placed* base, the base lands at
    ``x + e`` with ``e ~ N(0, sigma_xy^2 I)`` and the success probability of aiming at ``x``
    is ``E[h(x + e)] = (h * G_sigma)(x)``. Implemented with ``scipy.ndimage.gaussian_filter``
    in element units (``sigma_xy / meters_per_pixel`` on dense maps, ``sigma_xy / pitch`` per
    axis on grid maps), ``mode="constant"`` with 0 outside -- consistent with Eq. 2's 0 outside
    the map, i.e. the unseen surroundings are treated as infeasible (pessimistic at the border).
    Do not apply it to labels that already include placement noise (the dataset's labels do).

    Args:
        heatmap: The exact-placement heatmap.
        sigma_xy: Standard deviation of the base-placement error (m), >= 0.

    Returns:
        A new Heatmap of the same layout; ``sigma_xy = 0`` returns an equal copy.
    """
    if sigma_xy < 0:
        raise ValueError(f"sigma_xy must be >= 0, got {sigma_xy}")
    if sigma_xy == 0:
        return Heatmap(heatmap.values, heatmap.geometry, heatmap.target, heatmap.grid)
    if heatmap.grid is None:
        s = heatmap.geometry.meters_per_pixel
        sigma = (sigma_xy / s, sigma_xy / s)
    else:
        sigma = (sigma_xy / heatmap.grid.pitch_along, sigma_xy / heatmap.grid.pitch_across)
    blurred = ndimage.gaussian_filter(np.asarray(heatmap.values, dtype=float), sigma,
                                      mode="constant", cval=0.0)
    return Heatmap(np.clip(blurred, 0.0, 1.0), heatmap.geometry, heatmap.target, heatmap.grid)
