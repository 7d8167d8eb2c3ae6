"""GropPlanner (LeafSystem) and the cameras -> FeasibilityPredictor -> GropPlanner diagram."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, FixedEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.systems.diagrams import MakeGropPlanningDiagram
from grop_drake.systems.grop_planner import GropPlanner
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def setup(tiny_checkpoint):
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    world = TrialWorld(scenario, env)
    checkpoint = tiny_checkpoint
    fcn = FcnEvaluator.from_checkpoint(checkpoint, scenario, env)
    return scenario, env, world, checkpoint, fcn


def _planner(setup):
    scenario, _, world, _, fcn = setup
    geometry = LocationGeometry(world, TARGETS)
    grop = Grop(fcn, CostModel.from_scenario(scenario), seed=2)
    task = TaskDescription.for_targets(tuple(TARGETS))
    return GropPlanner(geometry, task, seed=2), grop, geometry, task


def test_grop_planner_system_matches_grop_on_fixed_inputs(setup):
    scenario, _, world, _, fcn = setup
    system, grop, geometry, task = _planner(setup)
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == [
        "feasibility_map_0", "feasibility_map_1", "feasibility_map_2", "robot_pose"]
    context = system.CreateDefaultContext()
    maps = [fcn.heatmap(geometry.target_position(n)) for n in TARGETS]
    for i, h in enumerate(maps):
        system.GetInputPort(f"feasibility_map_{i}").FixValue(context, AbstractValue.Make(h))
    system.GetInputPort("robot_pose").FixValue(context, world.start)
    result = system.GetOutputPort("plan").Eval(context)
    reference = grop.plan(task, geometry)
    assert [s.index for s in result.ranked] == [s.index for s in reference.ranked]
    assert [s.U for s in result.ranked] == pytest.approx([s.U for s in reference.ranked])
    goals = system.GetOutputPort("base_goals").Eval(context).reshape(3, 3)
    for i, name in enumerate(TARGETS):
        side = dict(result.best_plan.unload_sides)[name]
        assert np.allclose(goals[i], result.side_goals[(name, side)])
    # A different robot pose changes the navigation costs (x^init) of the first pair.
    other = system.CreateDefaultContext()
    for i, h in enumerate(maps):
        system.GetInputPort(f"feasibility_map_{i}").FixValue(other, AbstractValue.Make(h))
    system.GetInputPort("robot_pose").FixValue(other, np.array([2.5, -2.0, 0.0]))
    moved = system.GetOutputPort("plan").Eval(other)
    assert moved.ranked[0].pairs[0].nav_cost > result.ranked[0].pairs[0].nav_cost


def test_grop_planner_rejects_a_heatmap_of_another_target(setup):
    _, _, _, _, fcn = setup
    system, _, geometry, _ = _planner(setup)
    context = system.CreateDefaultContext()
    wrong = fcn.heatmap(geometry.target_position("t1"))
    for i in range(3):
        system.GetInputPort(f"feasibility_map_{i}").FixValue(context, AbstractValue.Make(wrong))
    with pytest.raises(ValueError, match="feasibility_map_1"):
        system.GetOutputPort("plan").Eval(context)


def test_planning_diagram_renders_predicts_and_plans(setup):
    scenario, env, world, checkpoint, fcn = setup
    built = MakeGropPlanningDiagram(scenario, env, TARGETS, checkpoint, world=world, seed=2)
    diagram = built.diagram
    assert set(built.sensors) == set(TARGETS) == set(built.predictors)
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("robot_pose").FixValue(context, world.start)
    result = diagram.GetOutputPort("plan").Eval(context)
    # The cameras sit above their targets: the diagram's heatmaps are Psi(IM^y) of the
    # renderer's images of the same targets.
    for name in TARGETS:
        expected = fcn.heatmap(built.geometry.target_position(name))
        assert np.allclose(result.heatmaps[name].values, expected.values, atol=1e-5)
        image = diagram.GetOutputPort(f"color_image_{name}").Eval(context)
        assert image.data.shape == (32, 64, 4)
    reference = Grop(FixedEvaluator(result.heatmaps.values()),
                     CostModel.from_scenario(scenario), seed=2).plan(
        built.task, built.geometry)
    assert result.ranked[0].index == reference.ranked[0].index
    assert pytest.approx(reference.ranked[0].U) == result.ranked[0].U
    goals = diagram.GetOutputPort("base_goals").Eval(context)
    assert goals.shape == (9,) and np.all(np.isfinite(goals))
