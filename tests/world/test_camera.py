"""Top-down camera: pixel <-> world maps (property-tested) and the rendered image."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry, bilinear_sample
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import ChairPose, Environment
from grop_drake.world.tables import table_geometry

finite = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(finite, finite, finite, finite)
def test_pixel_world_round_trip(x, y, cx, cy):
    g = TopDownImageGeometry()
    p = np.array([x, y])
    c = np.array([cx, cy])
    assert np.allclose(g.pixel_to_world(g.world_to_pixel(p, c), c), p, atol=1e-9)


def test_image_axes_and_resolution():
    g = TopDownImageGeometry(64, 32, 0.0625)
    c = np.array([1.0, 2.0])
    assert np.allclose(g.world_to_pixel(c, c), [32, 16])
    # +y (across the table) moves right by one pixel per 0.0625 m, +x moves down.
    assert np.allclose(g.world_to_pixel(c + [0, 0.0625], c), [33, 16])
    assert np.allclose(g.world_to_pixel(c + [0.0625, 0], c), [32, 17])
    assert g.extent == (2.0, 4.0)


def test_label_grid_cells_lie_inside_the_image():
    g, grid = TopDownImageGeometry(), LabelGrid()
    uv = grid.cell_uv(g)
    assert uv.shape == (8, 24, 2)
    assert np.all(g.contains(uv))
    # Cell centres are symmetric about the image centre.
    assert np.allclose(uv.mean(axis=(0, 1)), [32, 16])
    t = np.array([0.3, -0.2])
    pos = grid.cell_positions(t)
    for r, c in [(0, 0), (3, 11), (7, 23)]:
        assert grid.cell_index(pos[r, c], t) == (r, c)


def test_bilinear_sample_hits_pixel_centres():
    img = np.arange(12.0).reshape(3, 4)
    v, u = np.mgrid[0:3, 0:4] + 0.5
    assert np.allclose(bilinear_sample(img, np.stack([u, v], -1)), img)
    assert np.isclose(bilinear_sample(img, np.array([1.0, 0.5])), 0.5)


def _centroid_of_change(a, b):
    changed = np.any(a.astype(int) != b.astype(int), axis=2)
    v, u = np.nonzero(changed)
    return np.array([u.mean() + 0.5, v.mean() + 0.5]), changed.sum()


def test_rendered_object_lands_at_its_mapped_pixel():
    """A symmetric object (a person-less chair seen from above is not symmetric, so we use
    the difference of two renders with and without a chair turned 4 ways)."""
    from grop_drake.world.camera import TopDownRenderer

    s = LoadScenario()
    target = np.array([0.4, -0.3, 0.75])
    p = np.array([0.9, -1.2])
    bare = Environment(seed=0, chairs=(), table=table_geometry(s))
    empty = TopDownRenderer(s, bare).render(target)
    assert empty.shape == (32, 64, 3) and empty.dtype == np.uint8
    g = TopDownImageGeometry()
    expected = g.world_to_pixel(p, target)
    centroids = []
    for yaw in (0.0, np.pi / 2, np.pi, -np.pi / 2):
        env = Environment(seed=0, chairs=(ChairPose(p[0], p[1], yaw),), table=table_geometry(s))
        c, n = _centroid_of_change(TopDownRenderer(s, env).render(target), empty)
        # A 0.45 m chair covers about (0.45 / 0.0625)^2 = 52 pixels.
        assert 30 < n < 90
        centroids.append(c)
    # Averaging the 4 orientations cancels the backrest's offset.
    assert np.linalg.norm(np.mean(centroids, axis=0) - expected) < 0.3


def test_table_renders_where_the_geometry_says():
    from grop_drake.world.camera import TopDownRenderer

    s = LoadScenario()
    target = np.array([0.0, 0.0, 0.75])
    bare = Environment(seed=0, chairs=(), table=table_geometry(s))
    img = TopDownRenderer(s, bare).render(target)
    g = TopDownImageGeometry()
    # Column of pixel centres across the table at the image's middle row.
    u = np.arange(64) + 0.5
    y = g.pixel_to_world(np.stack([u, np.full(64, 16.5)], -1), target)[:, 1]
    floor = img[16, 0].astype(int)
    on_table = np.any(np.abs(img[16].astype(int) - floor) > 20, axis=1)
    inside = np.abs(y) < 0.45 - 0.04
    outside = np.abs(y) > 0.45 + 0.04
    assert on_table[inside].all() and not on_table[outside].any()
