"""A user's diagram on the station: its cameras -> Psi -> GropPlanner fed from ``base_pose``."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from grop_drake.demo import DEFAULT_TARGETS, parse_targets
from grop_drake.evaluation.methods import get_method
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.station import MakeGropStation
from grop_drake.systems import FeasibilityPredictor, GropPlanner
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment


@pytest.fixture(scope="module")
def setup():
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    targets = parse_targets(DEFAULT_TARGETS, env.table)
    world = TrialWorld(scenario, env)
    geometry = LocationGeometry(world, targets)
    return scenario, env, targets, world, geometry


def _station_planner(scenario, env, targets, geometry, config):
    station = MakeGropStation(scenario, env, targets=targets)
    task = TaskDescription.for_targets(tuple(targets))
    builder = DiagramBuilder()
    builder.AddNamedSystem("station", station.diagram)
    planner = builder.AddNamedSystem("planner", GropPlanner(geometry, task, config))
    checkpoint = CheckpointRef.shipped()
    for i, (name, target) in enumerate(targets.items()):
        predictor = builder.AddNamedSystem(f"psi_{name}", FeasibilityPredictor(checkpoint))
        source = builder.AddSystem(ConstantVectorSource(target))
        builder.Connect(source.get_output_port(), predictor.GetInputPort("target"))
        builder.Connect(station.diagram.GetOutputPort(f"color_image_{name}"),
                        predictor.GetInputPort("color_image"))
        builder.Connect(predictor.GetOutputPort("feasibility_map"),
                        planner.GetInputPort(f"feasibility_map_{i}"))
    builder.Connect(station.diagram.GetOutputPort("base_pose"),
                    planner.GetInputPort("robot_pose"))
    builder.ExportOutput(planner.GetOutputPort("plan"), "plan")
    for name in ("base_pose_command", "arm_position_command"):
        builder.ExportInput(station.diagram.GetInputPort(name), name)
    return station, builder.Build()


def test_planner_fed_from_base_pose_plans_as_grop_from_the_start(setup):
    scenario, env, targets, world, geometry = setup
    config = get_method("grop").planner
    station, diagram = _station_planner(scenario, env, targets, geometry, config)
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("base_pose_command").FixValue(context, station.start)
    diagram.GetInputPort("arm_position_command").FixValue(context, Q_CARRY)
    from_diagram = diagram.GetOutputPort("plan").Eval(context)

    evaluator = FcnEvaluator.from_checkpoint(CheckpointRef.shipped(), scenario, env)
    reference = Grop(evaluator, CostModel.from_scenario(scenario), config, 0).plan(
        TaskDescription.for_targets(tuple(targets)), geometry)
    np.testing.assert_allclose(station.start, scenario.robot_start)
    assert pytest.approx(reference.best_plan.U, rel=1e-9) == from_diagram.best_plan.U
    assert from_diagram.best_plan.summary() == reference.best_plan.summary()
    # A robot that starts elsewhere plans elsewhere: the pose really comes from the plant.
    moved = diagram.CreateDefaultContext()
    plant = station.plant
    plant_context = plant.GetMyMutableContextFromRoot(moved)
    q = plant.GetPositions(plant_context)
    q[station.robot.planar_joint.position_start()] += 2.0
    plant.SetPositions(plant_context, q)
    diagram.GetInputPort("base_pose_command").FixValue(moved, station.start)
    diagram.GetInputPort("arm_position_command").FixValue(moved, Q_CARRY)
    assert pytest.approx(
        reference.best_plan.U, rel=1e-6) != diagram.GetOutputPort("plan").Eval(moved).best_plan.U
