"""The GROP perception-planning diagram: ceiling cameras -> Psi per target -> GropPlanner.

::

    SceneGraph --query--> camera_<t> (RgbdSensor above target t) --color_image--+
                          target_<t> (ConstantVectorSource y) ------target----+--> feasibility_<t>
    feasibility_<t> --feasibility_map--> GropPlanner.feasibility_map_i
    robot_pose (exported input) --> GropPlanner.robot_pose
    GropPlanner.plan / .base_goals --> exported outputs ``plan`` / ``base_goals``

The scene holds the static world and the environment's chairs (obstacles only, like the
dataset's images); each camera is :func:`~grop_drake.world.camera.AddTopDownCamera` with its
default ``X_PB`` set above its target.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from grop_drake.feasibility.image_geometry import TopDownImageGeometry
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.locations import LocationGeometry
from grop_drake.systems.feasibility_predictor import FeasibilityPredictor
from grop_drake.systems.grop_planner import GropPlanner
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.camera import AddTopDownCamera, X_WCamera
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import AddWorld

__all__ = ["GropPlanningDiagram", "MakeGropPlanningDiagram"]

#: ``(model, meta, image_geometry) -> LeafSystem`` with ports ``color_image``, ``target`` in and
#: ``feasibility_map`` out.
PredictorFactory = Callable[[object, dict, TopDownImageGeometry], object]


def _MakeDefaultPredictor(model, meta: dict, image_geometry: TopDownImageGeometry):

    return FeasibilityPredictor(model, image_geometry)


@dataclass
class GropPlanningDiagram:
    """The built diagram and handles to its parts.

    Attributes:
        diagram: The Diagram (input ``robot_pose``; outputs ``plan``, ``base_goals`` and
            ``color_image_<t>`` per target).
        planner: The GropPlanner.
        geometry: The location binding the planner uses.
        task: The task description.
        sensors: Target name -> RgbdSensor.
        predictors: Target name -> feasibility predictor system.
    """

    diagram: object
    planner: GropPlanner
    geometry: LocationGeometry
    task: TaskDescription
    sensors: dict
    predictors: dict


def MakeGropPlanningDiagram(scenario: Scenario, environment: Environment,
                            targets: Mapping[str, np.ndarray],
                            checkpoint: CheckpointRef | str | Path | None = None, *,
                            task: TaskDescription | None = None,
                            config: PlannerConfig | None = None, seed: int = 0,
                            world: TrialWorld | None = None,
                            cost_model: CostModel | None = None,
                            predictor_factory: PredictorFactory | None = None
                            ) -> GropPlanningDiagram:
    """Builds cameras -> FeasibilityPredictor per target -> GropPlanner.

    Args:
        scenario: The world description.
        environment: The chair configuration.
        targets: Target name -> world position [x, y(, z)].
        checkpoint: The FCN checkpoint (default: the shipped one).
        task: The task (default ``TaskDescription.for_targets`` of the targets).
        config: The planner configuration (default: GROP as in the paper).
        seed: The planner's seed.
        world: The environment's TrialWorld (built when None).
        cost_model: Cst (default: the scenario's velocity, planned unloads).
        predictor_factory: Builds each predictor (default: ``FeasibilityPredictor(model,
            image_geometry)``).

    Raises:
        grop_drake.learning.checkpoint.CheckpointError: missing or corrupt checkpoint, or one
            trained for another image geometry than the scenario renders.
    """

    model, meta = CheckpointRef.resolve(checkpoint, scenario).load_for(scenario)
    world = world if world is not None else TrialWorld(scenario, environment)
    geometry = LocationGeometry(world, targets)
    names = tuple(geometry.targets)
    task = task if task is not None else TaskDescription.for_targets(names)
    cost_model = cost_model if cost_model is not None else CostModel.from_scenario(scenario)
    factory = predictor_factory if predictor_factory is not None else _MakeDefaultPredictor

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    AddWorld(plant, scenario, environment)
    plant.Finalize()
    planner = builder.AddNamedSystem("grop_planner", GropPlanner(
        geometry, task, config, cost_model, seed, names))
    sensors, predictors = {}, {}
    for i, name in enumerate(names):
        target = geometry.target_position(name)
        sensor = AddTopDownCamera(builder, scene_graph, scenario.camera, name=f"camera_{name}")
        sensor.set_default_X_PB(X_WCamera(target, scenario.camera))
        predictor = builder.AddNamedSystem(f"feasibility_{name}",
                                           factory(model, meta, geometry.image_geometry))
        target_port = predictor.GetInputPort("target")
        source = builder.AddNamedSystem(f"target_{name}",
                                        ConstantVectorSource(target[:target_port.size()]))
        builder.Connect(source.get_output_port(), target_port)
        builder.Connect(sensor.color_image_output_port(), predictor.GetInputPort("color_image"))
        builder.Connect(predictor.GetOutputPort("feasibility_map"),
                        planner.GetInputPort(f"feasibility_map_{i}"))
        builder.ExportOutput(sensor.color_image_output_port(), f"color_image_{name}")
        sensors[name], predictors[name] = sensor, predictor
    builder.ExportInput(planner.GetInputPort("robot_pose"), "robot_pose")
    builder.ExportOutput(planner.GetOutputPort("plan"), "plan")
    builder.ExportOutput(planner.GetOutputPort("base_goals"), "base_goals")
    diagram = builder.Build()
    diagram.set_name("grop_planning")
    return GropPlanningDiagram(diagram, planner, geometry, task, sensors, predictors)
