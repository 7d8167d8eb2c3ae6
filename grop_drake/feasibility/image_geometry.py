"""Pixel <-> world maps of the top-down image IM^y and the label grid around a target y.

Conventions (documented in BUILD-notes.md):

* Continuous pixel coordinates ``(u, v)``: ``u`` is the column (0 at the left edge of the
  image, pixel ``i`` covers ``[i, i+1)``, its centre is ``i + 0.5``), ``v`` the row.
* The image is centred above the target ``y = (y_x, y_y)``; its columns run along world +y
  (across the banquet table), its rows along world +x (along the table). On the floor plane
  ``world_y = y_y + (u - W/2) * s`` and ``world_x = y_x + (v - H/2) * s`` with ``s`` the
  metres per pixel. Image arrays are indexed ``[v, u]`` (rows first), heatmaps likewise.
* The label grid has ``rows x cols`` cells centred on y: cell ``(r, c)`` is the base position
  ``(y_x + (r - (rows-1)/2) * pitch_along, y_y + (c - (cols-1)/2) * pitch_across)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class TopDownImageGeometry:
    """Pixel <-> floor-plane map of an image of ``width x height`` pixels centred on a point."""

    width: int = 64
    height: int = 32
    meters_per_pixel: float = 0.0625

    @property
    def extent(self) -> tuple[float, float]:
        """(along-x, across-y) size of the imaged floor patch in metres."""
        return self.height * self.meters_per_pixel, self.width * self.meters_per_pixel

    def world_to_pixel(self, p_W: np.ndarray, center: np.ndarray) -> np.ndarray:
        """Maps world points ``(..., 2)`` [x, y] to continuous pixel coordinates [u, v]."""
        p_W = np.asarray(p_W, dtype=float)
        d = p_W[..., :2] - np.asarray(center, dtype=float)[:2]
        s = self.meters_per_pixel
        return np.stack([d[..., 1] / s + self.width / 2, d[..., 0] / s + self.height / 2], -1)

    def pixel_to_world(self, uv: np.ndarray, center: np.ndarray) -> np.ndarray:
        """Inverse of world_to_pixel: ``(..., 2)`` [u, v] to world [x, y]."""
        uv = np.asarray(uv, dtype=float)
        s = self.meters_per_pixel
        c = np.asarray(center, dtype=float)[:2]
        return np.stack([c[0] + (uv[..., 1] - self.height / 2) * s,
                         c[1] + (uv[..., 0] - self.width / 2) * s], -1)

    def contains(self, uv: np.ndarray) -> np.ndarray:
        """True where continuous pixel coordinates fall inside the image."""
        uv = np.asarray(uv, dtype=float)
        return ((uv[..., 0] >= 0) & (uv[..., 0] <= self.width)
                & (uv[..., 1] >= 0) & (uv[..., 1] <= self.height))

    def pixel_centers_world(self, center: np.ndarray) -> np.ndarray:
        """World [x, y] of every pixel centre, shape (height, width, 2)."""
        v, u = np.mgrid[0:self.height, 0:self.width] + 0.5
        return self.pixel_to_world(np.stack([u, v], -1), center)


@dataclass(frozen=True)
class LabelGrid:
    """The ``rows x cols`` grid of candidate base positions around a target."""

    rows: int = 8
    cols: int = 24
    pitch_along: float = 0.25
    pitch_across: float = 0.125

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.cols

    def offsets(self) -> np.ndarray:
        """Cell-centre offsets from the target, shape (rows, cols, 2) as [dx, dy]."""
        r = (np.arange(self.rows) - (self.rows - 1) / 2) * self.pitch_along
        c = (np.arange(self.cols) - (self.cols - 1) / 2) * self.pitch_across
        dx, dy = np.meshgrid(r, c, indexing="ij")
        return np.stack([dx, dy], -1)

    def cell_positions(self, target: np.ndarray,
                       shift: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """World [x, y] of every cell centre, shape (rows, cols, 2).

        ``shift`` ([dx, dy], world metres) translates the whole grid: the cells of a dataset
        collected with sub-cell shifts (``CollectParams.subcell_shift``) lie at
        ``cell_positions(target, shift)``.
        """
        return self.offsets() + np.asarray(target, dtype=float)[:2] + _shift(shift)

    def cell_uv(self, image: TopDownImageGeometry,
                shift: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Continuous pixel coordinates of every cell centre in IM^y, shape (rows, cols, 2)
        (of the grid translated by ``shift``, see :meth:`cell_positions`)."""
        return image.world_to_pixel(self.offsets() + _shift(shift), np.zeros(2))

    def cell_index(self, p_W: np.ndarray, target: np.ndarray) -> tuple[int, int] | None:
        """The (row, col) of the cell whose square contains ``p_W``, or None if outside."""
        d = np.asarray(p_W, dtype=float)[:2] - np.asarray(target, dtype=float)[:2]
        r = int(np.floor(d[0] / self.pitch_along + self.rows / 2))
        c = int(np.floor(d[1] / self.pitch_across + self.cols / 2))
        if 0 <= r < self.rows and 0 <= c < self.cols:
            return r, c
        return None


def _shift(shift: Sequence[float] | np.ndarray | None) -> np.ndarray:
    if shift is None:
        return np.zeros(2)
    out = np.asarray(shift, dtype=float).reshape(-1)
    if out.shape != (2,) or not np.all(np.isfinite(out)):
        raise ValueError(f"a grid shift is two finite numbers [dx, dy], got {shift!r}")
    return out


def bilinear_sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Samples a (H, W) map at continuous pixel coordinates (pixel centres at i + 0.5).

    Coordinates outside the image are clamped to the border pixels' centres. This is
    ``scipy.ndimage.map_coordinates`` (linear, ``mode="nearest"``) with the half-pixel shift
    of our pixel convention.
    """
    image = np.asarray(image, dtype=float)
    uv = np.asarray(uv, dtype=float)
    coords = np.stack([uv[..., 1].reshape(-1) - 0.5, uv[..., 0].reshape(-1) - 0.5])
    out = ndimage.map_coordinates(image, coords, order=1, mode="nearest")
    return out.reshape(uv.shape[:-1])


def geometry_from_scenario(scenario) -> tuple[TopDownImageGeometry, LabelGrid]:
    """The image geometry and label grid a Scenario describes."""
    cam, grid = scenario.camera, scenario.label_grid
    return (TopDownImageGeometry(cam.width, cam.height, cam.meters_per_pixel),
            LabelGrid(grid.rows, grid.cols, grid.pitch_along, grid.pitch_across))
