"""Goals off the grid (issue 20): the refined argmax of a dense heatmap."""

import math

import numpy as np
import pytest

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.planning.config import HeatmapGoals, PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FixedEvaluator
from grop_drake.planning.goals.refine import refine_goal, refine_lattice
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry

TARGET = np.array([0.3, -0.15, 0.75])
#: Straight in front of the target, between label-grid cells (their centres lie +-0.125 m,
#: +-0.375 m, ... from the target along x, never at its x).
PEAK = np.array([0.3, -0.86])


@pytest.fixture(scope="module")
def setup():
    scenario = LoadScenario()
    world = TrialWorld(scenario, Environment(seed=0, chairs=(), table=table_geometry(scenario)))
    geometry = LocationGeometry(world, {"t": TARGET})
    image = geometry_from_scenario(scenario)[0]
    xy = image.pixel_centers_world(TARGET)
    values = np.exp(-np.sum((xy - PEAK) ** 2, axis=-1) / (2 * 0.08 ** 2))
    return scenario, geometry, Heatmap(values, image, TARGET)


def test_lattice():
    off = refine_lattice(0.1, 0.05)
    assert np.array_equal(off[0], [0.0, 0.0])
    assert len(off) == 13 and np.all(np.linalg.norm(off, axis=1) <= 0.1 + 1e-9)


def test_refinement_finds_the_peak_between_cells(setup):
    _, geometry, h = setup
    location = Location.near("t", "south")
    region = geometry.region(location)
    cell = region.xy[int(np.argmax(h.fea_m(region.xy)))]
    assert np.linalg.norm(cell - PEAK) > 0.05  # the grid cannot stand there
    goal, value = refine_goal(h, geometry, location, HeatmapGoals(math.inf, refine_radius=0.3,
                                                                  refine_step=0.02))
    assert np.linalg.norm(goal[:2] - PEAK) < 0.02
    assert value == pytest.approx(float(h.fea_m(goal[:2]))) and value > h.fea_m(cell)
    # The radius is wired: a tiny one stays next to the cell.
    near, _ = refine_goal(h, geometry, location, HeatmapGoals(math.inf, refine_radius=0.02,
                                                              refine_step=0.02))
    assert np.linalg.norm(near[:2] - cell) <= 0.02 + 1e-9
    # Smoothing scores by the smoothed map (a wide blur of a symmetric peak keeps it).
    smooth, v = refine_goal(h, geometry, location, HeatmapGoals(math.inf, smooth_sigma=0.05,
                                                                refine_radius=0.3,
                                                                refine_step=0.02))
    assert np.linalg.norm(smooth[:2] - PEAK) < 0.03 and v < value


def test_grop_plans_with_refined_goals(setup):
    scenario, geometry, h = setup
    rule = HeatmapGoals(math.inf, refine_radius=0.3, refine_step=0.02)
    config = PlannerConfig(name="refined", goals=rule)
    result = Grop(FixedEvaluator([h]), CostModel.from_scenario(scenario), config, 0).plan(
        TaskDescription.for_targets(("t",)), geometry)
    goal = result.side_goals[("t", "south")]
    assert np.linalg.norm(goal[:2] - PEAK) < 0.02
    assert result.side_feasibility[("t", "south")] == pytest.approx(float(h.fea_m(goal[:2])))
    assert config.to_json()["goals"]["heatmap"]["refine_radius"] == 0.3
    assert "refine_radius" not in PlannerConfig().to_json()["goals"]["heatmap"]


def test_validation():
    with pytest.raises(ValueError, match="power=inf"):
        HeatmapGoals(power=1.0, refine_radius=0.1)
    with pytest.raises(ValueError, match="refine_step"):
        HeatmapGoals(math.inf, refine_radius=0.1, refine_step=0.0)
    with pytest.raises(ValueError, match="refine_radius"):
        HeatmapGoals(math.inf, refine_radius=-1.0)
