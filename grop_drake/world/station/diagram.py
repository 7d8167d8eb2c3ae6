"""Drake diagrams of the GROP world.

* :func:`MakeGropStation` builds the simulation diagram (discrete plant, SceneGraph,
  controllers, cameras, optional Meshcat; controllers in
  :mod:`grop_drake.world.station.control`) and returns it with handles
  (:class:`GropStation`).
* :func:`MakePlanningDiagram` builds the separate planning ``RobotDiagram`` from the same
  scenario; :func:`MakeCollisionChecker` wraps it in a ``SceneGraphCollisionChecker``.

The world itself (directives, chairs) is added by :func:`grop_drake.world.tables.AddWorld`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common import Parallelism
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    DiscreteContactApproximation,
)
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, StateInterpolatorWithDiscreteDerivative

from grop_drake.resources import MakeParser
from grop_drake.world.camera import AddTopDownCamera, X_WCamera
from grop_drake.world.robot import (
    BASE_BODY,
    GRIPPER_BODY,
    Q_CARRY,
    AddMobileManipulator,
    RobotModels,
    X_FlangeTcp,
    arm_joint_indices,
    base_joint_indices,
)
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment
from grop_drake.world.station.control import (
    ARM_PD_GAINS,
    GRASP_DEPTH,
    AddCarriedObjects,
    ArmGravityCompensation,
    BasePdController,
    GraspController,
    X_BaseRack,
    X_GripperObject,
    X_WLoadedObject,
    set_default_robot_positions,
)
from grop_drake.world.tables import AddWorld, ModelError, table_geometry

__all__ = ["STATION_INPUT_PORTS", "STATION_OUTPUT_PORTS", "GropStation", "MakeCollisionChecker",
           "MakeGropStation", "MakePlanningDiagram", "ModelError", "PlanningModel"]

#: The exported input ports of :func:`MakeGropStation`'s diagram (``grasp_command`` only
#: with objects).
STATION_INPUT_PORTS = ("base_pose_command", "arm_position_command", "grasp_command")
#: The exported output ports of :func:`MakeGropStation`'s diagram (besides the per-target
#: ``color_image_<name>``/``depth_image_<name>``; ``object_poses`` only with objects).
STATION_OUTPUT_PORTS = ("base_pose", "arm_position", "color_image", "depth_image",
                        "object_poses", "query_object", "body_poses", "contact_results",
                        "state")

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
        diagram: The Diagram (its ports: :func:`MakeGropStation`).
        plant: The discrete MultibodyPlant (named ``plant``).
        scene_graph: The SceneGraph (named ``scene_graph``).
        robot: The robot's model instances and base joint.
        camera: The top-down RgbdSensor of ``color_image``/``depth_image`` (move it per
            context with ``camera.SetX_PB``, e.g. to :func:`X_WCamera` of a target).
        cameras: Target name -> the RgbdSensor fixed above it (``color_image_<name>``).
        objects: The carried objects' free bodies (``object_<k>``), in order.
        X_GO: Each object's pose in the gripper body frame when held.
        start: The robot's default base pose (the scenario's ``robot_start``).
    """

    diagram: object
    plant: object
    scene_graph: object
    robot: RobotModels
    camera: object
    cameras: dict = field(default_factory=dict)
    objects: tuple = ()
    X_GO: RigidTransform = field(default_factory=RigidTransform)
    start: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def set_object_pose(self, station_context, k: int, X_WO: RigidTransform) -> None:
        """Puts object ``k`` at ``X_WO`` (at rest) in a context of the station's diagram
        (``station.diagram.GetMyMutableContextFromRoot(root)`` when it is a subsystem)."""
        plant_context = self.diagram.GetMutableSubsystemContext(self.plant, station_context)
        self.plant.SetFreeBodyPose(plant_context, self.objects[k], X_WO)
        self.plant.SetFreeBodySpatialVelocity(plant_context, self.objects[k],
                                              SpatialVelocity.Zero())

    def X_WGrasp(self, station_context) -> RigidTransform:
        """Where a held object sits (the gripper's pose times X_GO) in a context of the
        station's diagram."""
        plant_context = self.diagram.GetSubsystemContext(self.plant, station_context)
        gripper = self.plant.GetBodyByName(GRIPPER_BODY, self.robot.gripper)
        return self.plant.EvalBodyPoseInWorld(plant_context, gripper).multiply(self.X_GO)


def MakeGropStation(scenario: Scenario, environment: Environment | None = None, meshcat=None,
                    *, targets: Mapping[str, np.ndarray] | None = None, num_objects: int = 0,
                    package_xmls: Iterable[str | Path] = (),
                    parser_preload_callback: ParserCallback | None = None,
                    parser_prefinalize_callback: ParserCallback | None = None) -> GropStation:
    """The simulation diagram, ready to simulate (in the spirit of ``MakeHardwareStation``).

    A discrete plant (``scenario.simulation.time_step``, SAP) with the world, the robot at
    ``robot_start`` with the arm in ``Q_CARRY`` (the plant's default positions), controllers
    and cameras; optional Meshcat.

    .. pydrake_system::

        name: grop_station
        input_ports:
        - base_pose_command
        - arm_position_command
        - grasp_command
        output_ports:
        - base_pose
        - arm_position
        - color_image
        - depth_image
        - color_image_<target>
        - depth_image_<target>
        - object_poses
        - query_object
        - body_poses
        - contact_results
        - state

    Inputs: ``base_pose_command`` (3: x, y, theta; differentiated and tracked by
    :class:`BasePdController` on the planar joint), ``arm_position_command`` (6 joint
    angles; differentiated and tracked by the plant's implicit joint PD with gravity fed
    forward), ``grasp_command`` (``num_objects``; only when there are objects: entry k = 1
    holds object k under the gripper, 2 in its slot of the carry rack on the base, 0 lets it
    go: :class:`GraspController`). Leave the inputs unconnected
    and fix them (e.g. to ``start`` and ``Q_CARRY``) to hold the robot still.

    Outputs: ``base_pose`` (3), ``arm_position`` (6), ``color_image`` (ImageRgba8U) and
    ``depth_image`` (ImageDepth32F) of the movable top-down camera, per target
    ``color_image_<name>``/``depth_image_<name>`` of a camera fixed above it,
    ``object_poses`` (7 per object: quaternion wxyz, position), SceneGraph's
    ``query_object``, the plant's ``body_poses``, ``contact_results`` and ``state``.

    Args:
        scenario: The world description (``simulation`` sets the step and the object).
        environment: Chairs/people; None for the static world only.
        meshcat: Optional ``pydrake.geometry.Meshcat``; when given, a MeshcatVisualizer
            (illustration role) is added.
        targets: Target name -> world position; one fixed camera above each.
        num_objects: How many ``scenario.simulation.object`` models to add (free bodies,
            resting on the loading table by default; they never collide with the robot).
        package_xmls: Extra ``package.xml`` files for models the callbacks add (the
            scenario's own ``package_xmls`` are always registered).
        parser_preload_callback: Called with the Parser before the world is added.
        parser_prefinalize_callback: Called with the Parser after the world and the robot
            are added, before ``plant.Finalize()`` (add your own models or welds here).
    """
    sim = scenario.simulation
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=sim.time_step)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
    parser = MakeParser(plant, package_xmls=[*scenario.package_xmls, *package_xmls])
    if parser_preload_callback is not None:
        parser_preload_callback(parser)
    AddWorld(plant, scenario, environment, parser)
    robot = AddMobileManipulator(plant, parser)
    # SAP supports joint limits on one-dof joints only; the room's walls bound the base.
    robot.planar_joint.set_position_limits(np.full(3, -np.inf), np.full(3, np.inf))
    objects = AddCarriedObjects(plant, parser, sim.object, robot, num_objects)
    for i in range(plant.num_actuators()):
        a = plant.get_joint_actuator(JointActuatorIndex(i))
        if a.model_instance() != robot.arm:
            continue
        kp, kd = ARM_PD_GAINS[0] if a.effort_limit() > 100.0 else ARM_PD_GAINS[1]
        a.set_controller_gains(PdControllerGains(p=kp, d=kd))
    if objects:
        _add_floor_half_space(plant, parser, robot)
    if parser_prefinalize_callback is not None:
        parser_prefinalize_callback(parser)
    plant.Finalize()
    start = np.asarray(scenario.robot_start, dtype=float)
    set_default_robot_positions(plant, robot, start, Q_CARRY)
    X_GO = X_GripperObject(X_FlangeTcp, GRASP_DEPTH[sim.object])
    table = table_geometry(scenario, scenario.loading_table)
    for k, body in enumerate(objects):
        plant.SetDefaultFloatingBaseBodyPose(body, X_WLoadedObject(table, k, len(objects)))

    _add_controllers(builder, plant, robot, objects, X_GO)
    camera = AddTopDownCamera(builder, scene_graph, scenario.camera)
    builder.ExportOutput(camera.color_image_output_port(), "color_image")
    builder.ExportOutput(camera.depth_image_32F_output_port(), "depth_image")
    cameras = {}
    for name, target in (targets or {}).items():
        sensor = AddTopDownCamera(builder, scene_graph, scenario.camera, name=f"camera_{name}")
        sensor.set_default_X_PB(X_WCamera(np.asarray(target, dtype=float), scenario.camera))
        builder.ExportOutput(sensor.color_image_output_port(), f"color_image_{name}")
        builder.ExportOutput(sensor.depth_image_32F_output_port(), f"depth_image_{name}")
        cameras[name] = sensor
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(role=Role.kIllustration))
    diagram = builder.Build()
    diagram.set_name("grop_station")
    return GropStation(diagram, plant, scene_graph, robot, camera, cameras, tuple(objects),
                       X_GO, start)


def _selector(rows, n: int) -> MatrixGain:
    """A MatrixGain that picks ``rows`` of an ``n``-vector."""
    D = np.zeros((len(rows), n))
    D[np.arange(len(rows)), np.asarray(rows, dtype=int)] = 1.0
    return MatrixGain(D)


def _add_controllers(builder, plant, robot: RobotModels, objects, X_GO) -> None:
    """Base PD, arm PD + gravity feed-forward, the grasp, and the state selectors."""
    dt = plant.time_step()
    nx = plant.num_positions() + plant.num_velocities()
    state = plant.get_state_output_port()
    # Commands are positions; the interpolators add their rates (as MakeHardwareStation's
    # position-only drivers do), starting from zero rate (no initial transient).
    base_interp = builder.AddNamedSystem(
        "base_command_interpolator", StateInterpolatorWithDiscreteDerivative(3, dt, True))
    base_pd = builder.AddNamedSystem("base_controller",
                                     BasePdController(plant, robot.planar_joint))
    builder.ExportInput(base_interp.get_input_port(), "base_pose_command")
    builder.Connect(base_interp.get_output_port(), base_pd.GetInputPort("desired_state"))
    builder.Connect(state, base_pd.GetInputPort("state"))
    builder.Connect(base_pd.GetOutputPort("generalized_force"),
                    plant.get_applied_generalized_force_input_port())
    arm_interp = builder.AddNamedSystem(
        "arm_command_interpolator", StateInterpolatorWithDiscreteDerivative(6, dt, True))
    builder.ExportInput(arm_interp.get_input_port(), "arm_position_command")
    builder.Connect(arm_interp.get_output_port(), plant.get_desired_state_input_port(robot.arm))
    gravity = builder.AddNamedSystem("arm_gravity_compensation",
                                     ArmGravityCompensation(plant, robot.arm))
    builder.Connect(state, gravity.GetInputPort("state"))
    builder.Connect(gravity.GetOutputPort("actuation"),
                    plant.get_actuation_input_port(robot.arm))
    base_q = builder.AddNamedSystem("base_pose_selector",
                                    _selector(base_joint_indices(plant, robot), nx))
    arm_q = builder.AddNamedSystem("arm_position_selector",
                                   _selector(arm_joint_indices(plant, robot), nx))
    for selector, name in ((base_q, "base_pose"), (arm_q, "arm_position")):
        builder.Connect(state, selector.get_input_port())
        builder.ExportOutput(selector.get_output_port(), name)
    if not objects:
        return
    gripper = plant.GetBodyByName(GRIPPER_BODY, robot.gripper)
    base = plant.GetBodyByName(BASE_BODY, robot.base)
    grasp = builder.AddNamedSystem("grasp_controller", GraspController(
        plant, gripper, objects, [X_GO] * len(objects), base,
        [X_BaseRack(k) for k in range(len(objects))]))
    builder.ExportInput(grasp.GetInputPort("grasp_command"), "grasp_command")
    builder.Connect(plant.get_body_poses_output_port(), grasp.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    grasp.GetInputPort("body_spatial_velocities"))
    builder.Connect(grasp.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())
    rows = [i for b in objects for i in range(b.floating_positions_start(),
                                              b.floating_positions_start() + 7)]
    poses = builder.AddNamedSystem("object_pose_selector", _selector(rows, nx))
    builder.Connect(state, poses.get_input_port())
    builder.ExportOutput(poses.get_output_port(), "object_poses")


def _add_floor_half_space(plant, parser, robot: RobotModels) -> None:
    """A collision floor for dropped objects (the world's floor model is visual only, so
    collision checks and the occupancy map ignore it); the robot never touches it."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, HalfSpace
    from pydrake.multibody.plant import CoulombFriction

    floor = plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                            "station_floor", CoulombFriction(0.8, 0.8))
    robot_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b) for m in robot.instances
                             for b in plant.GetBodyIndices(m)])
    parser.scene_graph().collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(floor), robot_set))
