"""Tests of grop_drake.feasibility.heatmap (GROP Eqs. 2-4) on hand-made heatmaps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from grop_drake.feasibility.heatmap import (
    Heatmap,
    cell_candidates,
    fea_t,
    fea_t_expected,
    noise_aware,
    side_candidates,
    smp,
)
from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry

GEOM = TopDownImageGeometry()
GRID = LabelGrid()
TARGET = np.array([0.7, -0.3, 0.75])


def _ramp() -> np.ndarray:
    v, u = np.mgrid[0:GEOM.height, 0:GEOM.width]
    return (u + 100 * v) / (GEOM.width + 100 * GEOM.height)


def test_eq2_lookup_at_pixel_centres_and_outside():
    values = _ramp()
    h = Heatmap(values, GEOM, TARGET)
    for u, v in [(0, 0), (5, 7), (63, 31), (32, 16)]:
        x = GEOM.pixel_to_world(np.array([u + 0.5, v + 0.5]), TARGET)
        assert h.fea_m(x) == pytest.approx(values[v, u])
    # Bilinear between two pixel centres along u.
    x = GEOM.pixel_to_world(np.array([6.0, 7.5]), TARGET)
    assert h.fea_m(x) == pytest.approx((values[7, 5] + values[7, 6]) / 2)
    # Outside the image: 0; the batch shape is kept; a 3D point works.
    far = np.array([[TARGET[0] + 5.0, TARGET[1]], [TARGET[0], TARGET[1] - 2.1]])
    np.testing.assert_array_equal(h.fea_m(far), [0.0, 0.0])
    assert h.fea_m(np.zeros((2, 3, 2))).shape == (2, 3)
    assert h.fea_m(TARGET) == pytest.approx(h.fea_m(TARGET[:2]))


def test_grid_heatmap_lookups():
    rng = np.random.default_rng(0)
    label = rng.uniform(size=GRID.shape)
    h = Heatmap.from_label_grid(label, GRID, GEOM, TARGET)
    cells = GRID.cell_positions(TARGET)
    np.testing.assert_allclose(h.fea_m(cells), label)
    mid = (cells[2, 3] + cells[2, 4]) / 2
    assert h.fea_m(mid) == pytest.approx((label[2, 3] + label[2, 4]) / 2)
    # Between the outermost centre and the grid edge the border value is held; beyond: 0.
    edge = cells[0, 0] - np.array([GRID.pitch_along * 0.4, 0.0])
    assert h.fea_m(edge) == pytest.approx(label[0, 0])
    assert h.fea_m(cells[0, 0] - np.array([GRID.pitch_along * 0.6, 0.0])) == 0.0
    assert h.is_grid and "grid 8x24" in repr(h)


def test_uniform_and_validation():
    h = Heatmap.uniform(0.3, GEOM, TARGET[:2])
    assert h.fea_m(TARGET) == pytest.approx(0.3)
    assert h.target.shape == (3,) and h.target[2] == 0.0
    assert len(repr(h)) < 100
    with pytest.raises(ValueError, match="shape"):
        Heatmap(np.zeros((3, 3)), GEOM, TARGET)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        Heatmap(np.full((GEOM.height, GEOM.width), 1.5), GEOM, TARGET)
    with pytest.raises(ValueError, match="target"):
        Heatmap.uniform(0.1, GEOM, [np.nan, 0])
    values = np.zeros((GEOM.height, GEOM.width))
    h = Heatmap(values, GEOM, TARGET)
    values[0, 0] = 1.0  # the heatmap holds a read-only copy
    assert h.values[0, 0] == 0.0 and not h.values.flags.writeable


def test_fea_t_expected_hand_made():
    label = np.zeros(GRID.shape)
    label[1, 2], label[1, 3], label[1, 4] = 0.2, 0.8, 0.0
    h = Heatmap.from_label_grid(label, GRID, GEOM, TARGET)
    cands = GRID.cell_positions(TARGET)[1, 2:5]
    assert fea_t_expected(h, cands) == pytest.approx((0.04 + 0.64) / 1.0)
    # A uniform heatmap: Fea^t is its value.
    assert fea_t_expected(Heatmap.uniform(0.37, GEOM, TARGET), cands) == pytest.approx(0.37)
    # All zero -> 0.
    assert fea_t_expected(Heatmap.uniform(0.0, GEOM, TARGET), cands) == 0.0


def test_smp_frequencies_match_weights():
    weights = np.array([0.1, 0.2, 0.3, 0.4, 0.0])
    label = np.zeros(GRID.shape)
    label[4, :5] = weights
    h = Heatmap.from_label_grid(label, GRID, GEOM, TARGET)
    cands = GRID.cell_positions(TARGET)[4, :5]
    n = 20000
    draws = smp(h, cands, n, np.random.default_rng(1))
    assert draws.shape == (n, 2)
    idx = np.argmin(np.linalg.norm(draws[:, None] - cands[None], axis=-1), axis=1)
    counts = np.bincount(idx, minlength=5)
    assert counts[4] == 0  # zero weight is never drawn
    p = weights[:4] / weights.sum()
    assert stats.chisquare(counts[:4], p * n).pvalue > 1e-3
    # Eq. 4 estimate converges to the expectation.
    est = fea_t(h, cands, n, np.random.default_rng(2))
    assert est == pytest.approx(fea_t_expected(h, cands), abs=0.01)
    assert fea_t_expected(h, cands) == pytest.approx((weights ** 2).sum() / weights.sum())


def test_smp_zero_weights_fall_back_to_uniform_and_masks():
    h = Heatmap.uniform(0.0, GEOM, TARGET)
    cands = GRID.cell_positions(TARGET)[0, :4]
    draws = smp(h, cands, 4000, np.random.default_rng(0))
    idx = np.argmin(np.linalg.norm(draws[:, None] - cands[None], axis=-1), axis=1)
    assert stats.chisquare(np.bincount(idx, minlength=4)).pvalue > 1e-3
    assert fea_t(h, cands, 10, np.random.default_rng(0)) == 0.0
    # A boolean region mask over the dense map selects pixel centres.
    values = np.zeros((GEOM.height, GEOM.width))
    values[3, 5] = 1.0
    mask = np.zeros_like(values, dtype=bool)
    mask[3, 4:7] = True
    hd = Heatmap(values, GEOM, TARGET)
    draws = smp(hd, mask, 50, np.random.default_rng(0))
    expected = GEOM.pixel_to_world(np.array([5.5, 3.5]), TARGET)
    np.testing.assert_allclose(draws, np.broadcast_to(expected, draws.shape))
    assert fea_t_expected(hd, mask) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no candidate"):
        smp(hd, np.zeros((0, 2)), 3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="mask shape"):
        smp(hd, np.ones((2, 2), bool), 3, np.random.default_rng(0))


def test_sampling_is_seeded():
    h = Heatmap(np.random.default_rng(3).uniform(size=(GEOM.height, GEOM.width)), GEOM, TARGET)
    cands = cell_candidates(GRID, TARGET)
    a = smp(h, cands, 32, np.random.default_rng(7))
    b = smp(h, cands, 32, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


def test_candidates_split_by_side():
    cells = GRID.cell_positions(np.array([0.0, 0.2]))
    south = side_candidates(cells, "south", 0.0)
    north = side_candidates(cells, "north", 0.0)
    assert len(south) + len(north) == GRID.rows * GRID.cols
    assert (south[:, 1] < 0).all() and (north[:, 1] >= 0).all()
    with pytest.raises(ValueError):
        side_candidates(cells, "east")
    mask = np.zeros(GRID.shape, bool)
    mask[0, 0] = True
    np.testing.assert_allclose(cell_candidates(GRID, TARGET, mask), [cells[0, 0] + [0.7, -0.5]])


def _sampled_gaussian(sigma: float, radius: int) -> np.ndarray:
    """The discrete Gaussian kernel written out: exp(-k^2 / (2 sigma^2)) for |k| <= radius,
    normalised to sum 1."""
    k = np.arange(-radius, radius + 1)
    g = np.exp(-k * k / (2.0 * sigma * sigma))
    return g / g.sum()


def test_noise_aware_blurs_a_delta_into_the_gaussian_kernel():
    values = np.zeros((GEOM.height, GEOM.width))
    values[16, 32] = 1.0
    h = Heatmap(values, GEOM, TARGET)
    sigma = 0.1
    blurred = noise_aware(h, sigma).values
    s = sigma / GEOM.meters_per_pixel  # 1.6 px
    assert s == pytest.approx(1.6)
    # The kernel over 4 sigma (7 px each way); the tail beyond it is < 1e-3 of the mass.
    g = _sampled_gaussian(s, 7)
    for dv, du in [(0, 0), (1, 0), (0, 2), (-3, 2), (2, -1), (5, 5)]:
        expected = g[7 + dv] * g[7 + du]
        assert blurred[16 + dv, 32 + du] == pytest.approx(expected, rel=2e-3, abs=1e-9), (dv, du)
    # Numbers: the centre is 1 / (2 pi s^2) to 1 %, the profile falls as exp(-k^2 / 2 s^2).
    assert blurred[16, 32] == pytest.approx(1 / (2 * np.pi * s * s), rel=0.01)
    assert blurred[16, 34] / blurred[16, 32] == pytest.approx(np.exp(-4 / (2 * s * s)), rel=1e-3)
    assert blurred.sum() == pytest.approx(1.0, rel=1e-6)  # interior mass kept
    assert np.array_equal(np.argwhere(blurred == blurred.max()), [[16, 32]])
    np.testing.assert_array_equal(noise_aware(h, 0.0).values, values)
    # Grid maps: per-axis sigmas in cells, 0.25 m -> 1 cell along, 2 cells across.
    label = np.zeros(GRID.shape)
    label[4, 12] = 1.0
    grid = noise_aware(Heatmap.from_label_grid(label, GRID, GEOM, TARGET), 0.25)
    assert grid.is_grid
    ga, gc = _sampled_gaussian(1.0, 4), _sampled_gaussian(2.0, 8)
    for dr, dc in [(0, 0), (1, 0), (0, 3), (-2, -2), (3, 1)]:
        assert grid.values[4 + dr, 12 + dc] == pytest.approx(ga[4 + dr] * gc[8 + dc], rel=2e-3)
    with pytest.raises(ValueError):
        noise_aware(h, -1.0)


def test_noise_aware_is_the_expected_success_under_landing_noise():
    """E[h(x + e)], e ~ N(0, sigma^2 I), in closed form for h quadratic along the map's u
    axis: E[c (u + e_u - u0)^2] = c ((u - u0)^2 + s^2) with s = sigma in pixels (away from
    the border, where the map's zero surroundings do not count), and by Monte Carlo."""
    _, u = np.mgrid[0:GEOM.height, 0:GEOM.width]
    u0, c = 31.5, 1.0 / 32.0 ** 2
    values = c * (u - u0) ** 2  # in [0, 1]
    h = Heatmap(values, GEOM, TARGET)
    sigma = 0.1
    s = sigma / GEOM.meters_per_pixel
    blurred = noise_aware(h, sigma).values
    inner = (slice(8, 24), slice(8, 56))  # >= 5 s from every border
    np.testing.assert_allclose(blurred[inner], values[inner] + c * s * s, rtol=0, atol=2e-4)
    # The same at a few world points by Monte Carlo over the landing noise (bilinear Eq. 2).
    rng = np.random.default_rng(0)
    for du, dv in [(10.5, 12.5), (20.5, 16.5), (45.5, 10.5)]:
        x = GEOM.pixel_to_world(np.array([du, dv]), TARGET)
        e = rng.normal(0.0, sigma, size=(200_000, 2))
        mc = h.fea_m(x + e).mean()
        assert noise_aware(h, sigma).fea_m(x) == pytest.approx(mc, abs=3e-3)
