"""The paper's baselines through GROP's machinery: what each one optimises, and its goals."""

import numpy as np
import pytest

from grop_drake.planning.baselines import METHODS, make_planner
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.locations import DEFAULT_REACH_RADIUS, LocationGeometry
from grop_drake.scenario import LoadScenario
from grop_drake.scene import make_environment
from grop_drake.systems.diagrams import default_task
from grop_drake.trial import TrialWorld, facing_heading

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def setup(tiny_checkpoint):
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    world = TrialWorld(scenario, env)
    geometry = LocationGeometry(world, TARGETS)
    fcn = FcnEvaluator.from_checkpoint(tiny_checkpoint,
                                       scenario, env)
    return scenario, world, geometry, fcn, default_task(tuple(TARGETS))


@pytest.fixture(scope="module")
def results(setup):
    scenario, _, geometry, fcn, task = setup
    cost = CostModel.from_scenario(scenario)
    return {m: make_planner(m, fcn, cost, seed=0).plan(task, geometry) for m in METHODS}


def test_registry():
    assert set(METHODS) == {"grop", "satisficing", "petlon", "dvh", "fcn_planning"}
    with pytest.raises(KeyError, match="known"):
        make_planner("astar")
    for method in ("grop", "dvh", "fcn_planning"):
        with pytest.raises(ValueError, match="evaluator"):
            make_planner(method)
    # Methods without a learned Psi do not need one.
    assert isinstance(make_planner("petlon").evaluator, UniformEvaluator)
    assert isinstance(make_planner("satisficing").evaluator, UniformEvaluator)


def test_each_method_optimises_its_objective(results):
    for method, r in results.items():
        assert r.method == method and len(r.ranked) == 48
    grop = results["grop"]
    assert max(s.U for s in grop.ranked) == grop.ranked[0].U
    dvh = results["dvh"]
    assert max(s.F for s in dvh.ranked) == dvh.ranked[0].F
    petlon = results["petlon"]
    assert min(s.C for s in petlon.ranked) == petlon.ranked[0].C
    # PETLON and Satisficing do not evaluate feasibility: one value for every plan.
    for method in ("petlon", "satisficing"):
        assert len({round(s.F, 9) for s in results[method].ranked}) == 1
    # FCN-Planning has GROP's Fea^t (same Psi, same samples) but other goals.
    fcn_planning = results["fcn_planning"]
    assert dict(fcn_planning.side_feasibility) == dict(grop.side_feasibility)
    assert any(not np.array_equal(g, fcn_planning.side_goals[k])
               for k, g in grop.side_goals.items())
    assert max(s.U for s in fcn_planning.ranked) == fcn_planning.ranked[0].U


def test_dvh_and_satisficing_choose_arbitrarily_among_ties(setup):
    scenario, _, geometry, fcn, task = setup
    cost = CostModel.from_scenario(scenario)
    picks = {make_planner("satisficing", fcn, cost, seed=s).plan(task, geometry).ranked[0].index
             for s in range(6)}
    assert len(picks) > 1
    dvh = [make_planner("dvh", fcn, cost, seed=s).plan(task, geometry) for s in range(4)]
    assert all(max(x.F for x in r.ranked) == r.ranked[0].F for r in dvh)
    # Reproducible for a seed.
    again = make_planner("satisficing", fcn, cost, seed=3).plan(task, geometry)
    assert again.ranked[0].index == make_planner("satisficing", fcn, cost, seed=3).plan(
        task, geometry).ranked[0].index


@pytest.mark.parametrize("method", ["satisficing", "petlon", "dvh", "fcn_planning"])
def test_baseline_goals_are_free_and_close_to_the_target(results, setup, method):
    _, world, geometry, _, _ = setup
    fallbacks = 0
    for (name, side), goal in results[method].side_goals.items():
        t = geometry.target_position(name)
        assert goal is not None
        assert (goal[1] < 0) == (side == "south")
        assert world.occupancy.is_free(goal[:2])
        assert world.base_free(goal)  # exact footprint
        assert goal[2] == pytest.approx(facing_heading(goal[:2], t))
        d = np.linalg.norm(goal[:2] - t[:2])
        if d > DEFAULT_REACH_RADIUS:
            # Fallback: no obstacle-free candidate is close, so the nearest free one is used.
            region = results[method].regions[(name, side)]
            dist = np.linalg.norm(region.xy - t[:2], axis=1)
            free = np.array([world.base_free(p) for p in region.poses])
            assert not np.any(free & (dist <= DEFAULT_REACH_RADIUS))
            assert d == pytest.approx(dist[free].min())
            fallbacks += 1
    assert fallbacks < len(results[method].side_goals)


def test_grop_goals_come_from_the_heatmap_region(results, setup):
    _, world, geometry, _, _ = setup
    r = results["grop"]
    for key, goal in r.side_goals.items():
        region = r.regions[key]
        assert np.min(np.linalg.norm(region.xy - goal[:2], axis=1)) < 1e-9
