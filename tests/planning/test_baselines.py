"""The methods of the registry through GROP's machinery: what each optimises, and its goals."""

import math

import numpy as np
import pytest

from grop_drake.evaluation.methods import METHODS, Psi, get_method
from grop_drake.evaluation.run import RunSpec
from grop_drake.planning.config import HeatmapGoals, PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld, facing_heading
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def setup(tiny_checkpoint):
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    world = TrialWorld(scenario, env)
    geometry = LocationGeometry(world, TARGETS)
    fcn = FcnEvaluator.from_checkpoint(tiny_checkpoint,
                                       scenario, env)
    return scenario, world, geometry, fcn, TaskDescription.for_targets(tuple(TARGETS))


#: The paper's methods and GROP's (the no-learning rivals have their own tests:
#: tests/planning/test_standoff.py, test_reachability.py; so has grop_calibrated, which needs
#: a calibrated checkpoint: tests/planning/test_calibrated_fea.py).
OPEN_LOOP = [n for n, m in METHODS.items() if not m.closed_loop and m.psi is not Psi.ORACLE
             and not m.no_learning and not m.planner.calibrated_fea]


def make_planner(name, fcn, cost, seed=0):
    """The planner of a registry method, with the Psi its entry names."""
    method = get_method(name)
    evaluator = fcn if method.uses_fcn else UniformEvaluator(1.0, fcn.image_geometry)
    return Grop(evaluator, cost, method.planner, seed)


@pytest.fixture(scope="module")
def results(setup):
    scenario, _, geometry, fcn, task = setup
    cost = CostModel.from_scenario(scenario)
    return {m: make_planner(m, fcn, cost, seed=0).plan(task, geometry) for m in OPEN_LOOP}


def test_registry():
    assert set(OPEN_LOOP) == {"grop", "grop_sharp", "satisficing", "petlon", "dvh",
                              "fcn_planning", "grop_refined"}
    assert {n for n, m in METHODS.items() if m.baseline} == {"satisficing", "petlon", "dvh",
                                                             "fcn_planning"}
    with pytest.raises(KeyError, match="known"):
        get_method("astar")
    # The baselines without a learned Psi are the paper's "all actions share the same
    # feasibility" ones.
    assert {n for n, m in METHODS.items() if m.psi is Psi.UNIFORM} == {
        "petlon", "satisficing", "petlon_standoff"}
    # grop_calibrated (issue 20 item 4) is grop_sharp with calibrated Fea^t, nothing else.
    cal, sharp = get_method("grop_calibrated").planner, get_method("grop_sharp").planner
    assert cal.calibrated_fea and cal.replace(name=sharp.name, calibrated_fea=False) == sharp
    assert [n for n, m in METHODS.items() if m.planner.calibrated_fea] == ["grop_calibrated"]
    # The no-learning rivals (issue 20) are neither baselines nor GROP variants.
    assert {n for n, m in METHODS.items() if m.no_learning} == {"grop_irm", "petlon_standoff"}
    assert get_method("grop_irm").psi is Psi.IRM and not get_method("grop_irm").uses_fcn
    # R is the study's, the rest is the entry's.
    assert RunSpec.with_success_bonus("dvh", 0.6, 7.0).config.R == 7.0
    assert RunSpec.with_success_bonus("dvh", 0.6, 7.0).config.objective == "feasibility"
    assert RunSpec("dvh", 0.6).config is get_method("dvh").planner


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
    reach = geometry.scenario.baselines.reach_radius
    for (name, side), goal in results[method].side_goals.items():
        t = geometry.target_position(name)
        assert goal is not None
        assert (goal[1] < 0) == (side == "south")
        # The regions pre-screen with the un-inflated map; the exact footprint decides.
        assert world.occupancy.is_free(goal[:2], inflated=False)
        assert world.base_free(goal)  # exact footprint
        assert goal[2] == pytest.approx(facing_heading(goal[:2], t))
        d = np.linalg.norm(goal[:2] - t[:2])
        if d > reach:
            # Fallback: no obstacle-free candidate is close, so the nearest free one is used.
            region = results[method].regions[(name, side)]
            dist = np.linalg.norm(region.xy - t[:2], axis=1)
            free = np.array([world.base_free(p) for p in region.poses])
            assert not np.any(free & (dist <= reach))
            assert d == pytest.approx(dist[free].min())
            fallbacks += 1
    assert fallbacks < len(results[method].side_goals)


def test_grop_goals_come_from_the_heatmap_region(results, setup):
    _, world, geometry, _, _ = setup
    r = results["grop"]
    for key, goal in r.side_goals.items():
        region = r.regions[key]
        assert np.min(np.linalg.norm(region.xy - goal[:2], axis=1)) < 1e-9


def test_sharp_goals_are_the_argmax_and_its_fea_t_is_honest(results, setup):
    """grop_sharp's goal is the best cell of the side under the FCN, and its Fea^t is the
    FCN's value there (the expectation under the distribution it actually uses), which is at
    least the paper's Smp expectation sum h^2 / sum h."""
    _, _, _, fcn, _ = setup
    sharp, grop = results["grop_sharp"], results["grop"]
    assert isinstance(get_method("grop_sharp").planner.goals, HeatmapGoals)
    assert math.isinf(get_method("grop_sharp").planner.goals.power)
    for key, goal in sharp.side_goals.items():
        region = sharp.regions[key]
        h = sharp.heatmaps[key[0]].fea_m(region.xy)
        assert h[np.argmin(np.linalg.norm(region.xy - goal[:2], axis=1))] == pytest.approx(
            h.max())
        if h.max() > 0:
            assert sharp.side_feasibility[key] == pytest.approx(h.max())
            smp = (h * h).sum() / h.sum()
            assert grop.side_feasibility[key] == pytest.approx(smp, abs=0.15)  # N=100 samples
            assert sharp.side_feasibility[key] >= smp - 1e-12
        else:
            assert sharp.side_feasibility[key] == 0.0


def test_planner_config_validates_its_fields():
    for bad in ({"R": math.nan}, {"R": -1.0}, {"objective": "fast"}, {"goals": "best"},
                {"tie_break": "coin"}, {"n_samples": 0}, {"feasibility_combination": "max"},
                {"load_feasibility": 2.0}, {"max_plans": 0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PlannerConfig(**bad)
    with pytest.raises(ValueError, match="power"):
        HeatmapGoals(power=0.0)


def test_refined_goals_are_at_least_the_argmax_and_off_the_grid(results, setup):
    """grop_refined: the argmax cell refined within 0.25 m; never worse under Psi, free, and
    its Fea^t is Psi's value at the goal."""
    _, world, _, fcn, _ = setup
    sharp, refined = results["grop_sharp"], results["grop_refined"]
    moved = 0
    for key, goal in refined.side_goals.items():
        h = fcn.heatmap(refined.regions[key].target)
        cell = sharp.side_goals[key]
        assert h.fea_m(goal[:2]) >= h.fea_m(cell[:2]) - 1e-12
        assert np.linalg.norm(goal[:2] - cell[:2]) <= 0.25 + 1e-9
        assert world.base_free(goal)
        assert refined.side_feasibility[key] == pytest.approx(float(h.fea_m(goal[:2])))
        moved += not np.allclose(goal, cell)
    assert moved > 0
