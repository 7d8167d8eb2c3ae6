"""Drake diagrams of the GROP world.

* :func:`MakeGropStation` builds the simulation/visualisation diagram (plant, SceneGraph,
  top-down camera, optional Meshcat) and returns it with handles (:class:`GropStation`).
* :func:`MakePlanningDiagram` builds the separate planning ``RobotDiagram`` from the same
  scenario; :func:`MakeCollisionChecker` wraps it in a ``SceneGraphCollisionChecker``.

The world itself (directives, chairs) is added by :func:`grop_drake.world.tables.AddWorld`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from pydrake.common import Parallelism
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.systems.framework import DiagramBuilder

from grop_drake.resources import MakeParser
from grop_drake.world.camera import AddTopDownCamera
from grop_drake.world.robot import AddMobileManipulator, RobotModels
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import AddWorld, ModelError

__all__ = ["STATION_OUTPUT_PORTS", "GropStation", "MakeCollisionChecker", "MakeGropStation",
           "MakePlanningDiagram", "ModelError", "PlanningModel"]

#: The exported output ports of :func:`MakeGropStation`'s diagram.
STATION_OUTPUT_PORTS = ("rgb_image", "depth_image", "query_object", "body_poses", "state")

#: ``callback(parser)``: called with the station's Parser before or after the world and the
#: robot are added (manipulation's ``parser_preload_callback`` / ``parser_prefinalize``).
ParserCallback = Callable[[object], None]


@dataclass
class PlanningModel:
    """The planning RobotDiagram and the handles the planners need."""

    diagram: object
    robot: RobotModels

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
    parser = MakeParser(plant, package_xmls=scenario.package_xmls)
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


@dataclass(frozen=True)
class GropStation:
    """What :func:`MakeGropStation` built.

    Attributes:
        diagram: The Diagram. Output ports (:data:`STATION_OUTPUT_PORTS`): ``rgb_image``
            (ImageRgba8U) and ``depth_image`` (ImageDepth32F) of the top-down camera,
            ``query_object`` (SceneGraph's QueryObject), ``body_poses`` (the plant's body
            poses) and ``state`` (the plant's state: the base's planar joint x, y, theta, the
            six arm joints). No input ports: the robot's configuration lives in the plant's
            context (set it with ``plant.SetPositions``).
        plant: The MultibodyPlant (named ``plant``).
        scene_graph: The SceneGraph (named ``scene_graph``).
        robot: The robot's model instances and base joint.
        camera: The top-down RgbdSensor (move it per context with ``camera.SetX_PB``, e.g.
            to :func:`grop_drake.world.camera.X_WCamera` of a target).
    """

    diagram: object
    plant: object
    scene_graph: object
    robot: RobotModels
    camera: object


def MakeGropStation(scenario: Scenario, environment: Environment | None = None, meshcat=None,
                    *, package_xmls: Iterable[str | Path] = (),
                    parser_preload_callback: ParserCallback | None = None,
                    parser_prefinalize_callback: ParserCallback | None = None) -> GropStation:
    """The simulation diagram: plant, SceneGraph, top-down camera and optional Meshcat.

    Args:
        scenario: The world description.
        environment: Chairs/people; None for the static world only.
        meshcat: Optional ``pydrake.geometry.Meshcat``; when given, a MeshcatVisualizer
            (illustration role) is added.
        package_xmls: Extra ``package.xml`` files for models the callbacks add (the
            scenario's own ``package_xmls`` are always registered).
        parser_preload_callback: Called with the Parser before the world is added.
        parser_prefinalize_callback: Called with the Parser after the world and the robot
            are added, before ``plant.Finalize()`` (add your own models or welds here).

    Returns:
        The :class:`GropStation` (its diagram's ports are listed there).
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    parser = MakeParser(plant, package_xmls=[*scenario.package_xmls, *package_xmls])
    if parser_preload_callback is not None:
        parser_preload_callback(parser)
    AddWorld(plant, scenario, environment, parser)
    robot = AddMobileManipulator(plant, parser)
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(parser)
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
    return GropStation(diagram, plant, scene_graph, robot, camera)
