"""GROP (Algorithm 1): locations, evaluators, scoring, goal sampling, ranking, determinism."""

import math
import time

import numpy as np
import pytest

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.learning.checkpoint import CheckpointError
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel, NominalUnloads
from grop_drake.planning.evaluators import (
    FcnEvaluator,
    FeasibilityEvaluator,
    FixedEvaluator,
    GroundTruthEvaluator,
    UniformEvaluator,
)
from grop_drake.planning.grop import Grop, plan_motions
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.scoring import rank_plans, score_plan
from grop_drake.task_planning import GEOMETRY_FUNCTIONS, Location, TaskDescription
from grop_drake.trials.trial import TrialWorld, facing_heading
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment
from tests.helpers import red_channel_heatmap, red_channel_model

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


@pytest.fixture(scope="module")
def env(scenario):
    return make_environment(scenario, 5)


@pytest.fixture(scope="module")
def world(scenario, env):
    return TrialWorld(scenario, env)


@pytest.fixture(scope="module")
def geometry(world):
    return LocationGeometry(world, TARGETS)


@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    return tiny_checkpoint


@pytest.fixture(scope="module")
def fcn(checkpoint, scenario, env):
    return FcnEvaluator.from_checkpoint(checkpoint, scenario, env)


@pytest.fixture(scope="module")
def task():
    return TaskDescription.for_targets(tuple(TARGETS))


def _grop(evaluator, scenario, seed=0, **config):
    return Grop(evaluator, CostModel.from_scenario(scenario), PlannerConfig(**config), seed)


# ------------------------------------------------------------------------------ locations
def test_geometry_functions_are_the_binding_methods(geometry, world, scenario):
    for name in GEOMETRY_FUNCTIONS.values():
        assert callable(getattr(geometry, name))
    start = geometry.region(Location.start())
    assert np.allclose(start.poses, [world.start])
    loading = geometry.region(Location.loading("south"))
    assert np.allclose(loading.poses, [scenario.loading_poses["south"]])
    with pytest.raises(KeyError, match="east"):
        geometry.region(Location.loading("east"))
    with pytest.raises(KeyError, match="t9"):
        geometry.region(Location.near("t9", "south"))


@pytest.mark.parametrize("side", ["south", "north"])
def test_near_region_is_the_obstacle_free_cells_on_that_side_facing_the_target(geometry, world,
                                                                        scenario, side):
    _, grid = geometry_from_scenario(scenario)
    for name in TARGETS:
        region = geometry.region(Location.near(name, side))
        assert len(region) > 0
        t = geometry.target_position(name)
        cells = grid.cell_positions(t)
        assert np.allclose(region.xy, cells[region.cells[:, 0], region.cells[:, 1]])
        ys = region.xy[:, 1]
        assert np.all(ys < 0) if side == "south" else np.all(ys >= 0)
        # Obstacle-free poses: the exact footprint (arm in carry) facing the target.
        assert all(world.base_free(p) for p in region.poses)
        assert np.allclose(region.poses[:, 2], [facing_heading(p, t) for p in region.xy])
        # Every obstacle-free cell of that side is a candidate (none dropped).
        side_cells = cells.reshape(-1, 2)
        side_cells = side_cells[(side_cells[:, 1] < 0) == (side == "south")]
        n_free = sum(world.base_free(np.array([p[0], p[1], facing_heading(p, t)]))
                     for p in side_cells if world.occupancy.grid.inside(p))
        assert len(region) == n_free


# ----------------------------------------------------------------------------- evaluators
def test_fcn_evaluator_renders_runs_the_network_and_caches(fcn, geometry):
    """With a network known in closed form (heatmap = sigmoid(gain * red + bias) per pixel),
    the evaluator's heatmap is that function of the image rendered above the target."""
    assert isinstance(fcn, FeasibilityEvaluator)
    image_geometry = geometry.image_geometry
    ev = FcnEvaluator(red_channel_model(2.0, -0.5), fcn.renderer, image_geometry)
    t = geometry.target_position("t2")
    h = ev.heatmap(t)
    image = fcn.renderer.render(t)
    expected = red_channel_heatmap(image, 2.0, -0.5)
    assert expected.std() > 0.05  # the scene's colours differ: the check is not constant
    assert h.values.shape == (32, 64) and np.allclose(h.target, t)
    np.testing.assert_allclose(h.values, expected, atol=1e-5)
    # Eq. 2 at a pixel centre reads that pixel.
    uv = np.array([40.5, 10.5])
    assert h.fea_m(image_geometry.pixel_to_world(uv, t)) == pytest.approx(expected[10, 40],
                                                                          abs=1e-5)
    assert ev.heatmap(t.copy()) is h and ev.computed == 1
    other = ev.heatmap(geometry.target_position("t1"))
    assert other is not h and ev.computed == 2 and ev.seconds > 0
    assert not np.allclose(other.values, h.values)  # another image, another map
    # The trained tiny checkpoint goes through the same path.
    fcn.clear()
    assert fcn.heatmap(t).values.shape == (32, 64) and fcn.computed == 1


def test_fcn_evaluator_rejects_bad_checkpoints(tmp_path, scenario, env, checkpoint):
    with pytest.raises(CheckpointError, match="not found"):
        FcnEvaluator.from_checkpoint(tmp_path / "missing.pt", scenario, env)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError):
        FcnEvaluator.from_checkpoint(bad, scenario, env)
    coarse = LoadScenario(scenario_text="{camera: {meters_per_pixel: 0.05}}")
    with pytest.raises(CheckpointError, match="trained on images"):
        FcnEvaluator.from_checkpoint(checkpoint, coarse, env)


def test_ground_truth_evaluator_is_compute_heatmap(world, geometry, scenario):
    from grop_drake.planning.targets import target_key
    from grop_drake.trials.monte_carlo import compute_heatmap

    gt = GroundTruthEvaluator(world, trials=1, seed=3)
    t = geometry.target_position("t1")
    h = gt.heatmap(t)
    _, grid = geometry_from_scenario(scenario)
    ref = compute_heatmap(world, t, grid, 1, (3, *target_key(t)))
    assert h.is_grid and np.array_equal(h.values, ref.label)
    assert h.values.max() > 0  # t1 is reachable from the south in environment 5


def test_uniform_evaluator(scenario, geometry):
    h = UniformEvaluator.from_scenario(0.25, scenario).heatmap(geometry.target_position("t3"))
    assert np.allclose(h.values, 0.25)
    with pytest.raises(ValueError):
        UniformEvaluator.from_scenario(1.5, scenario)


# -------------------------------------------------------------------------------- scoring
def test_score_plan_sum_and_product():
    s = score_plan([1.0, 0.5, 0.25], [2.0, 3.0, 5.0], R=40, combination="sum")
    assert pytest.approx((1.75, 10.0, 60.0)) == (s.F, s.C, s.U)
    p = score_plan([1.0, 0.5, 0.25], [2.0, 3.0, 5.0], R=40, combination="product")
    assert pytest.approx((0.125, -5.0)) == (p.F, p.U)
    assert -math.inf == score_plan([1.0], [math.inf], R=40.0).U
    with pytest.raises(ValueError, match="combination"):
        score_plan([1.0], [1.0], R=40.0, combination="max")


def test_plan_totals_do_not_depend_on_the_order_of_the_pairs():
    """Every order of the same pairs scores bit-identically, so they tie exactly (DVH's F)."""
    import itertools

    fea, cost = [0.1, 0.2, 0.3, 0.7], [1.1, 2.2, 3.3, 0.4]
    assert 0.1 + 0.2 + 0.3 != 0.3 + 0.2 + 0.1  # plain sums round differently
    scores = {score_plan([fea[i] for i in p], [cost[i] for i in p], R=40.0, combination=comb)
              for p in itertools.permutations(range(4)) for comb in ("sum",)}
    assert len({(s.F, s.C, s.U) for s in scores}) == 1
    products = {score_plan([fea[i] for i in p], [1.0] * 4, R=40.0, combination="product").F
                for p in itertools.permutations(range(4))}
    assert len(products) == 1
    # ... so the feasibility objective's random tie break picks among all of them.
    ties = [score_plan([fea[i] for i in p], [1.0] * 4, R=40.0)
            for p in itertools.permutations(range(4))]
    firsts = {rank_plans(ties, "feasibility", "random", seed)[0] for seed in range(60)}
    assert len(firsts) > 12


def test_rank_plans_orders_by_objective_and_breaks_ties():
    scores = [score_plan([f], [c], R=40.0)
              for f, c in ((0.5, 1.0), (0.9, 30.0), (0.5, 1.0), (0.1, 0.0))]
    assert rank_plans(scores, "utility") == [0, 2, 1, 3]  # U: 19, 6, 19, 4
    assert rank_plans(scores, "cost")[0] == 3
    assert rank_plans(scores, "feasibility")[0] == 1
    assert rank_plans(scores, "none") == [0, 1, 2, 3]
    picks = {rank_plans(scores, "none", "random", seed)[0] for seed in range(20)}
    assert len(picks) > 1  # arbitrary, but reproducible:
    assert rank_plans(scores, "none", "random", 7) == rank_plans(scores, "none", "random", 7)


# --------------------------------------------------------------------------------- GROP
def test_grop_scores_every_plan_and_returns_the_argmax(fcn, geometry, scenario, task):
    grop = _grop(fcn, scenario, seed=0)
    result = grop.plan(task, geometry)
    assert len(result.ranked) == 48
    us = [s.U for s in result.ranked]
    assert us == sorted(us, reverse=True)
    assert result.best.scored is result.ranked[0]
    assert max(us) == result.ranked[0].U
    assert sorted(s.index for s in result.ranked) == list(range(48))
    for s in result.ranked:
        again = score_plan([p.feasibility for p in s.pairs], [p.cost for p in s.pairs], 40.0)
        assert pytest.approx((again.F, again.C, again.U)) == (s.F, s.C, s.U)
        # Loads count with feasibility 1; F = 3 + the unloads' Fea^t.
        loads = [p for p in s.pairs if not p.is_unload]
        assert len(loads) == 3 and all(p.feasibility == 1.0 for p in loads)
        for p in s.pairs:
            if p.is_unload:
                key = (p.pair.manipulate.target, p.pair.location.side)
                assert p.feasibility == result.side_feasibility[key]
                assert np.array_equal(p.goal, result.side_goals[key])
    # Fea^t is Eq. 4 over Smp samples of the side's region with the heatmap.
    assert all(0.0 <= f <= 1.0 for f in result.side_feasibility.values())
    assert "48 task plans" in result.table(5) and repr(result).startswith("GropResult(grop")


def test_goals_are_drawn_from_the_heatmap_and_feasibility_drives_the_side(world, geometry,
                                                                          scenario, task):
    image_geometry, grid = geometry_from_scenario(scenario)
    # One feasible cell per target, all on the north side (farther from the start).
    maps, chosen = [], {}
    for name in TARGETS:
        t = geometry.target_position(name)
        region = geometry.region(Location.near(name, "north"))
        r, c = region.cells[len(region) // 2]
        label = np.zeros(grid.shape)
        label[r, c] = 1.0
        chosen[name] = region.poses[len(region) // 2]
        maps.append(Heatmap.from_label_grid(label, grid, image_geometry, t))
    result = _grop(FixedEvaluator(maps), scenario).plan(task, geometry)
    best = result.best_plan
    assert all(side == "north" for _, side in best.unload_sides)
    for name in TARGETS:
        assert np.allclose(result.side_goals[(name, "north")], chosen[name])
        assert result.side_feasibility[(name, "north")] == pytest.approx(1.0)
        assert result.side_feasibility[(name, "south")] == 0.0
    # With a tiny bonus the cheaper south side wins instead: U trades F against C.
    cheap = _grop(FixedEvaluator(maps), scenario, R=0.01).plan(task, geometry).best_plan
    assert all(side == "south" for _, side in cheap.unload_sides)
    assert cheap.C < best.C


def test_grop_is_deterministic_for_a_seed(fcn, geometry, scenario, task):
    a = _grop(fcn, scenario, seed=4).plan(task, geometry)
    b = _grop(fcn, scenario, seed=4).plan(task, geometry)
    assert [s.index for s in a.ranked] == [s.index for s in b.ranked]
    assert [s.U for s in a.ranked] == [s.U for s in b.ranked]
    for key, goal in a.side_goals.items():
        assert np.array_equal(goal, b.side_goals[key])
    c = _grop(fcn, scenario, seed=5).plan(task, geometry)
    assert any(not np.array_equal(g, c.side_goals[k]) for k, g in a.side_goals.items())


def test_fea_t_uses_n_samples(fcn, geometry, scenario, task):
    one = _grop(fcn, scenario, n_samples=1).plan(task, geometry)
    h = one.heatmaps["t1"]
    region = one.regions[("t1", "south")]
    # N=1: Fea^t is h at the single sample, i.e. one of the candidates' values.
    assert np.isclose(h.fea_m(region.xy), one.side_feasibility[("t1", "south")]).any()
    many = _grop(fcn, scenario, n_samples=4000).plan(task, geometry)
    w = h.fea_m(region.xy)
    assert many.side_feasibility[("t1", "south")] == pytest.approx(
        (w * w).sum() / w.sum(), abs=0.02)  # Eq. 4's expectation


def test_product_combination(fcn, geometry, scenario, task):
    result = _grop(fcn, scenario, feasibility_combination="product").plan(task, geometry)
    for s in result.ranked[:5]:
        assert pytest.approx(np.prod([p.feasibility for p in s.pairs])) == s.F


def test_motion_plan_connects_consecutive_goals(fcn, geometry, scenario, task, world):
    result = _grop(fcn, scenario).plan(task, geometry)
    best = result.best
    x_prev = geometry.x_init
    for ps, path, arm in zip(best.scored.pairs, best.base_paths, best.arm_motions,
                             strict=True):
        if ps.pair.navigate.is_stay:
            assert path is None
        elif path is not None:
            assert np.allclose(path.waypoints[0], x_prev[:2])
            assert np.allclose(path.waypoints[-1], ps.goal[:2])
            # The cost is the geodesic length / v; the smoothed path is never longer.
            assert path.length <= ps.nav_cost * scenario.navigation.velocity + 1e-6
        if ps.is_unload:
            assert arm is not None and np.allclose(arm.goal, ps.goal)
            # Planned manipulation cost = the nominal unload's arm duration (or the constant).
            expected = arm.arm_duration if arm.success else 1.7
            assert ps.manip_cost == pytest.approx(expected)
        x_prev = ps.goal
    again = plan_motions(geometry, best.scored, NominalUnloads(world))
    assert [p is None for p in again.base_paths] == [p is None for p in best.base_paths]


def test_planning_is_fast(fcn, geometry, scenario, task):
    grop = _grop(fcn, scenario)
    grop.plan(task, geometry)  # heatmaps cached in the evaluator from here on
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        grop.plan(task, geometry)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 1.0  # 0.3 s target; generous bound for shared CI machines


def test_bad_arguments(fcn, scenario):
    with pytest.raises(ValueError, match="evaluator"):
        Grop().plan(TaskDescription.for_targets(("t1",)), None)
    with pytest.raises(ValueError, match="goals"):
        _grop(fcn, scenario, goals="best")
    with pytest.raises(ValueError, match="n_samples"):
        _grop(fcn, scenario, n_samples=0)
    with pytest.raises(ValueError, match="manipulation"):
        CostModel(manipulation="rrt")
