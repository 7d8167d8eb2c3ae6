"""The inverse-reachability Psi: the map's nodes, their symmetry, the footprint
mask, the landing noise, and its agreement with trials."""

import math

import numpy as np
import pytest

from grop_drake.evaluation.methods import Psi, get_method
from grop_drake.planning.costs import CostModel
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.reachability import (
    IrmEvaluator,
    IrmLattice,
    irm_node,
    irm_reach_map,
    map_key,
)
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.robot import MAX_REACH
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import ChairPose, Environment
from grop_drake.world.tables import table_geometry

#: A coarse lattice keeps the tests fast: edge nodes 0, 0.15, 0.30, 0.45 m; end nodes 0 and
#: 1.5 m (the cap).
LATTICE = IrmLattice(edge_step=0.15, end_step=1.5, end_cap=1.5)
#: On lattice nodes: 0.30 m from the south / north edge, far from the ends.
SOUTH = np.array([0.0, -0.15, 0.75])
NORTH = np.array([0.0, 0.15, 0.75])


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


def _world(scenario, chairs=()):
    return TrialWorld(scenario, Environment(seed=0, chairs=tuple(chairs),
                                            table=table_geometry(scenario)))


@pytest.fixture(scope="module")
def empty(scenario):
    return _world(scenario)


def test_node_is_the_reach_of_noise_free_trials(scenario, empty):
    yaml = map_key(scenario)
    node = irm_node(yaml, LATTICE, 2, 1)  # 0.30 m from the edge, far from the end
    assert set(np.unique(node)) == {0.0, 1.0} and node.sum() > 10
    image = IrmEvaluator(empty, LATTICE).image_geometry
    target = np.array([2.4 - 1.5, -0.45 + 0.30, 0.75])  # the node's own target
    centres = image.pixel_centers_world(target)
    d = np.linalg.norm(centres - target[:2], axis=-1)
    assert not node[d > MAX_REACH + 0.1].any()  # out of reach
    assert not node[np.abs(centres[..., 1]) < 0.45].any()  # nobody stands on the table
    assert node[centres[..., 1] > 0.45].any()  # the far side reaches across it
    # Spot-check pixels against the trial itself.
    for v, u in list(zip(*np.nonzero(node), strict=True))[:3] + [(16, 20)]:
        xy = centres[v, u]
        pose = np.array([xy[0], xy[1], facing_heading(xy, target)])
        assert run_trial(empty, target, pose, 0, noise=False).success == bool(node[v, u])


def test_mirror_symmetry_and_interpolation(scenario):
    yaml = map_key(scenario)
    table = table_geometry(scenario)
    south = irm_reach_map(yaml, LATTICE, table, SOUTH)
    north = irm_reach_map(yaml, LATTICE, table, NORTH)
    np.testing.assert_array_equal(north, south[:, ::-1])
    np.testing.assert_array_equal(south, irm_node(yaml, LATTICE, 2, 1))
    # Between two edge nodes: the weighted mean of both.
    mid = irm_reach_map(yaml, LATTICE, table, np.array([0.0, -0.45 + 0.25, 0.75]))
    np.testing.assert_allclose(mid, irm_node(yaml, LATTICE, 1, 1) / 3
                               + 2 * irm_node(yaml, LATTICE, 2, 1) / 3)
    # The noise, chairs and targets do not enter the map's key; the robot's tables do.
    assert map_key(LoadScenario(scenario_text="{noise: {sigma_xy: 0.1}}")) == yaml
    assert map_key(LoadScenario(scenario_name="banquet_shifted")) != yaml


def test_footprint_mask_and_landing_noise(scenario, empty):
    h_empty = IrmEvaluator(empty, LATTICE).heatmap(SOUTH)
    # A chair where the best goals are: the map drops there, and only there.
    xy = h_empty.world_points().reshape(-1, 2)
    best = xy[int(np.argmax(h_empty.values))]
    chairs = [ChairPose(float(best[0]), float(best[1]) - 0.1, math.pi / 2)]
    h_chair = IrmEvaluator(_world(scenario, chairs), LATTICE).heatmap(SOUTH)
    assert h_chair.fea_m(best) < 0.5 * h_empty.fea_m(best)
    far = best + [1.2, 0.0]
    assert h_chair.fea_m(far) == pytest.approx(h_empty.fea_m(far), abs=1e-9)
    # Without landing noise the map is the binary R0 * F (no blur).
    exact = LoadScenario(scenario_text="{noise: {kind: none}}")
    h_exact = IrmEvaluator(_world(exact), LATTICE).heatmap(SOUTH)
    assert set(np.unique(h_exact.values)) <= {0.0, 1.0}
    assert not np.allclose(h_exact.values, h_empty.values)


def test_engineering_parameters_come_from_the_scenario(scenario, empty):
    """``baselines.irm_clearance`` erodes the free footprint; ``irm_noise_scale`` widens the
    blur; both read from the scenario the evaluator's world was built with."""
    base = IrmEvaluator(empty, LATTICE)
    r0 = base.reach_map(SOUTH)
    free0, free1 = base.freedom(SOUTH, r0), base.freedom(SOUTH, r0, 0.15)
    assert np.all(free1 <= free0) and free1.sum() < free0.sum()
    clear = LoadScenario(scenario_text="{baselines: {irm_clearance: 0.15}}")
    h_clear = IrmEvaluator(_world(clear), LATTICE)
    np.testing.assert_array_equal(h_clear.freedom(SOUTH, r0), free1)
    assert h_clear.heatmap(SOUTH).values.sum() < base.heatmap(SOUTH).values.sum()
    wide = IrmEvaluator(_world(LoadScenario(
        scenario_text="{baselines: {irm_noise_scale: 2.0}}")), LATTICE)
    assert wide.sigma == pytest.approx(2 * base.sigma)
    assert wide.heatmap(SOUTH).values.max() < base.heatmap(SOUTH).values.max()


def test_agrees_with_noisy_trials(empty):
    """At a few cells the map's value is the noisy trials' success rate (within noise)."""
    h = IrmEvaluator(empty, LATTICE).heatmap(SOUTH)
    geometry = LocationGeometry(empty, {"t": SOUTH})
    region = geometry.region(Location.near("t", "south"))
    values = h.fea_m(region.xy)
    picks = [int(np.argmax(values)), int(np.argmin(np.abs(values - 0.5)))]
    for i in picks:
        wins = [run_trial(empty, SOUTH, region.poses[i], (3, i, k)).success for k in range(30)]
        assert abs(np.mean(wins) - values[i]) < 0.3


def test_grop_irm_is_grop_with_the_irm_psi(scenario, empty):
    method = get_method("grop_irm")
    goals = method.planner.goals
    assert method.psi is Psi.IRM and method.no_learning and math.isinf(goals.power)
    assert goals.refine_radius == 0.25  # the calibrated refinement
    irm = IrmEvaluator(empty, LATTICE)
    geometry = LocationGeometry(empty, {"t": SOUTH})
    result = Grop(irm, CostModel.from_scenario(scenario), method.planner, 0).plan(
        TaskDescription.for_targets(("t",)), geometry)
    h = irm.heatmap(SOUTH)
    for side in ("south", "north"):
        region = geometry.region(Location.near("t", side))
        values = h.fea_m(region.xy)
        goal = result.side_goals[("t", side)]
        # The refined argmax: at least the best cell's value, Fea^t its own value.
        assert h.fea_m(goal[:2]) >= values.max() - 1e-12
        assert result.side_feasibility[("t", side)] == pytest.approx(float(h.fea_m(goal[:2])))
    assert irm.seconds > 0 and irm.computed == 1


@pytest.mark.slow
def test_the_rivals_run_as_study_methods(scenario):
    """grop_irm and petlon_standoff through the studies' work unit (no FCN needed)."""
    from grop_drake.evaluation.run import RunSpec, TaskUnit, run_task_unit
    from grop_drake.evaluation.tasks import make_tasks
    from grop_drake.planning.goals.standoff import standoff_goal
    from grop_drake.world.scenario_io import dump_scenario

    task = make_tasks(scenario, 1, 1, 0, "rivals_test")[0]
    runs = (RunSpec("grop_irm", 0.6), RunSpec("petlon_standoff", 0.6))
    out = dict(run_task_unit(TaskUnit(dump_scenario(scenario), None, task, runs)))
    irm, standoff = out["run/0/grop_irm"], out["run/0/petlon_standoff"]
    assert irm["method"] == "grop_irm" and standoff["method"] == "petlon_standoff"
    world = TrialWorld(scenario, task.environment())
    geometry = LocationGeometry(world, task.target_map())
    ev = IrmEvaluator(world)
    for name, sides in irm["side_feasibility"].items():
        h = ev.heatmap(task.target_map()[name])
        for side, fea in sides.items():
            region = geometry.region(Location.near(name, side))
            best = float(h.fea_m(region.xy).max())  # the refined goal is at least the cell
            assert best - 1e-6 <= fea <= min(1.0, best + 0.5)
    # PETLON-standoff's goals are the rule's (the record keeps each side goal's distance).
    rule = get_method("petlon_standoff").planner.goals
    for name, sides in standoff["side_distance_m"].items():
        for side, d in sides.items():
            goal = standoff_goal(geometry, Location.near(name, side), rule)
            assert d == pytest.approx(world.navigator.distance(world.start, goal), abs=2e-3)
