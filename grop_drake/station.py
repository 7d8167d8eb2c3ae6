"""Drake diagrams of the GROP world.

* :func:`AddWorld` adds the scenario's static world and an environment's chairs to a plant.
* :func:`MakeGropStation` builds the simulation/visualisation diagram (plant, SceneGraph,
  top-down camera, optional Meshcat).
* :func:`MakePlanningDiagram` builds the separate planning ``RobotDiagram`` from the same
  scenario; :func:`MakeCollisionChecker` wraps it in a ``SceneGraphCollisionChecker``.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.common import Parallelism
from pydrake.multibody.parsing import ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.systems.framework import DiagramBuilder

from grop_drake.camera import AddTopDownCamera
from grop_drake.models import MakeParser
from grop_drake.robot import AddMobileManipulator
from grop_drake.scenario import Scenario
from grop_drake.scene import Environment


class ModelError(RuntimeError):
    """A model file or directive that Drake cannot load (names the file)."""


def AddWorld(plant, scenario: Scenario, environment: Environment | None, parser=None):
    """Adds the static world and the environment's chairs/people (all welded) to ``plant``.

    Returns:
        The list of added ModelInstanceInfo.
    """
    parser = parser or MakeParser(plant)
    directives = list(scenario.directives)
    if environment is not None:
        directives += environment.directives()
    from pydrake.multibody.parsing import ModelDirectives

    try:
        return ProcessModelDirectives(ModelDirectives(directives=directives), plant, parser)
    except RuntimeError as e:
        raise ModelError(f"could not load the scenario's world: {e}") from e


@dataclass
class PlanningModel:
    """The planning RobotDiagram and the handles the planners need."""

    diagram: object
    robot: object  # grop_drake.robot.RobotModels

    @property
    def plant(self):
        return self.diagram.plant()

    @property
    def robot_instances(self):
        return [self.robot.base, self.robot.arm, self.robot.gripper]


def MakePlanningDiagram(scenario: Scenario, environment: Environment | None) -> PlanningModel:
    """A RobotDiagram (plant + SceneGraph, no camera) of the world and the mobile manipulator."""
    builder = RobotDiagramBuilder(time_step=0.0)
    plant = builder.plant()
    parser = MakeParser(plant)
    AddWorld(plant, scenario, environment, parser)
    robot = AddMobileManipulator(plant, parser)
    plant.Finalize()
    diagram = builder.Build()
    return PlanningModel(diagram, robot)


def MakeCollisionChecker(model: PlanningModel, edge_step_size: float = 0.05):
    """A SceneGraphCollisionChecker over the whole robot (base planar joint + arm)."""
    return SceneGraphCollisionChecker(
        model=model.diagram,
        robot_model_instances=model.robot_instances,
        edge_step_size=edge_step_size,
        env_collision_padding=0.0,
        self_collision_padding=0.0,
        # One context: our workers are processes; more only logs and allocates.
        implicit_context_parallelism=Parallelism(1),
    )


def MakeGropStation(scenario: Scenario, environment: Environment | None = None, meshcat=None):
    """The simulation diagram: plant, SceneGraph, top-down camera and optional Meshcat.

    Exported ports: ``rgb_image`` and ``depth_image`` (the top-down camera), ``query_object``,
    ``body_poses`` and ``state`` (the plant's).

    Args:
        scenario: The world description.
        environment: Chairs/people; None for the static world only.
        meshcat: Optional ``pydrake.geometry.Meshcat``; when given, a MeshcatVisualizer
            (illustration role) is added.

    Returns:
        (diagram, plant, robot) with ``robot`` a ``grop_drake.robot.RobotModels``.
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    parser = MakeParser(plant)
    AddWorld(plant, scenario, environment, parser)
    robot = AddMobileManipulator(plant, parser)
    plant.Finalize()
    camera = AddTopDownCamera(builder, scene_graph, scenario.camera)
    builder.ExportOutput(camera.color_image_output_port(), "rgb_image")
    builder.ExportOutput(camera.depth_image_32F_output_port(), "depth_image")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("grop_station")
    return diagram, plant, robot
