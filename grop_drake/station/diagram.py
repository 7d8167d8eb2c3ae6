"""The simulated station: :class:`GropStation`, a Drake ``Diagram`` of the world and the robot.

In the spirit of manipulation's ``MakeHardwareStation``: a discrete plant (SAP, the scenario's
``simulation.time_step``) with the world (:func:`~grop_drake.world.tables.AddWorld`), the
mobile manipulator at ``robot_start`` with its arm in ``Q_CARRY``, the carried objects with
their holds (:mod:`~grop_drake.station.holds`), the controllers
(:mod:`~grop_drake.station.control`, Drake's own systems), optional cameras and Meshcat.

Cameras are added only when asked for (``camera=True``, ``targets``): a renderer is posed at
every step whether anything reads an image or not (measured: about two thirds of a physics
trial's CPU time), and no physics run renders.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactResults,
    CoulombFriction,
    DiscreteContactApproximation,
)
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import PassThrough

from grop_drake.resources import MakeParser
from grop_drake.station.control import (
    AddArmController,
    AddBaseController,
    AddStateOutputs,
    object_pose_selector,
    set_arm_gains,
    set_default_robot_positions,
)
from grop_drake.station.holds import PARKED, RELEASED, Holds, X_WLoadedObject
from grop_drake.trials.trial import check_scenario_world
from grop_drake.world.camera import AddTopDownCamera, X_WCamera
from grop_drake.world.objects import GRASP_DEPTH, AddCarriedObjects, X_GripperObject
from grop_drake.world.robot import (
    BASE_BODY,
    GRIPPER_BODY,
    Q_CARRY,
    AddMobileManipulator,
    X_FlangeTcp,
)
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import AddWorld, table_geometry

__all__ = ["STATION_INPUT_PORTS", "STATION_OUTPUT_PORTS", "GropStation", "MakeGropStation",
           "RobotContactMonitor"]

#: The station's input ports (``grasp_command`` only with objects).
STATION_INPUT_PORTS = ("base_pose_command", "arm_position_command", "grasp_command")
#: Its output ports (besides, when asked for, ``color_image``/``depth_image`` of the movable
#: camera and ``color_image_<name>``/``depth_image_<name>`` per target; ``object_poses`` and
#: ``grasp_command`` only with objects).
STATION_OUTPUT_PORTS = ("base_pose", "arm_position", "object_poses", "robot_contacts",
                        "query_object", "body_poses", "contact_results", "state")

#: ``callback(parser)``: called with the station's Parser before or after the world and the
#: robot are added (manipulation's ``parser_preload_callback`` / ``parser_prefinalize``).
ParserCallback = Callable[[object], None]


class RobotContactMonitor(LeafSystem):
    """The robot's contacts with the world, as ``"bodyA / bodyB"`` scoped names (sorted).

    Ports: inputs ``contact_results`` (the plant's) and ``query_object`` (SceneGraph's, for
    hydroelastic contacts); output ``robot_contacts`` (abstract tuple of str): every robot
    body touching a body that is neither the robot nor a carried object. Nothing evaluates it
    per step; read it where you sample (the episode runner does at every executor update).
    """

    def __init__(self, plant, robot, objects):
        super().__init__()
        self._plant = plant
        self._robot = {int(b) for m in robot.instances for b in plant.GetBodyIndices(m)}
        self._ignore = self._robot | {int(b.index()) for b in objects}
        self._results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._query = self.DeclareAbstractInputPort(
            "query_object", plant.get_geometry_query_input_port().Allocate())
        self.DeclareAbstractOutputPort("robot_contacts", lambda: AbstractValue.Make(()),
                                       self._Calc)

    def _Calc(self, context, output) -> None:
        results = self._results.Eval(context)
        pairs = [(int(info.bodyA_index()), int(info.bodyB_index()))
                 for info in (results.point_pair_contact_info(i)
                              for i in range(results.num_point_pair_contacts()))]
        if results.num_hydroelastic_contacts():
            inspector = self._query.Eval(context).inspector()
            for i in range(results.num_hydroelastic_contacts()):
                surface = results.hydroelastic_contact_info(i).contact_surface()
                pairs.append(tuple(int(self._plant.GetBodyFromFrameId(
                    inspector.GetFrameId(g)).index()) for g in (surface.id_M(), surface.id_N())))
        def name(i):
            return self._plant.get_body(BodyIndex(i)).scoped_name().get_full()
        output.set_value(tuple(sorted({
            " / ".join(sorted((name(a), name(b)))) for a, b in pairs
            if (a in self._robot and b not in self._ignore)
            or (b in self._robot and a not in self._ignore)})))


class GropStation(Diagram):
    """The simulated station (a ``Diagram``: add it to your own builder as it is).

    .. pydrake_system::

        name: grop_station
        input_ports:
        - base_pose_command
        - arm_position_command
        - grasp_command
        output_ports:
        - base_pose
        - arm_position
        - object_poses
        - grasp_command
        - robot_contacts
        - query_object
        - body_poses
        - contact_results
        - state
        - color_image (camera=True)
        - depth_image (camera=True)
        - color_image_<target>
        - depth_image_<target>

    Inputs: ``base_pose_command`` (3: x, y, theta; differentiated and tracked by the base
    servo; theta continuous, as the joint's angle is), ``arm_position_command`` (6 joint
    angles; differentiated and tracked by the arm's implicit PD), ``grasp_command`` (one per
    object, only with objects: :data:`~grop_drake.station.holds.RELEASED`, ``IN_GRIPPER``,
    ``IN_RACK``, ``PARKED``; passed through to the ``grasp_command`` output, and made the
    active welds (and locks) by :meth:`update_holds` between simulation steps -- context
    parameters no system may write).
    Leave the inputs unconnected and fix them (e.g. to ``start`` and ``Q_CARRY``) to hold the
    robot still.

    Outputs: ``base_pose`` (3, heading wrapped to [-pi, pi)), ``arm_position`` (6),
    ``object_poses`` (7 per object: quaternion wxyz, position), ``robot_contacts`` (the
    robot's contacts with the world, :class:`RobotContactMonitor`), SceneGraph's
    ``query_object``, the plant's ``body_poses``, ``contact_results`` and ``state``; with
    ``camera=True`` ``color_image``/``depth_image`` of a movable top-down camera, and per
    target ``color_image_<name>``/``depth_image_<name>`` of a camera fixed above it.

    Args:
        scenario: The world description (``simulation`` sets the step and the object).
        environment: Chairs/people; None for the static world only.
        meshcat: Optional ``pydrake.geometry.Meshcat``; when given, a MeshcatVisualizer
            (illustration role) is added.
        camera: Add the movable top-down camera (``camera``; pose it per context with
            ``camera.SetX_PB``, e.g. to :func:`~grop_drake.world.camera.X_WCamera`).
        targets: Target name -> world position; one fixed camera above each.
        num_objects: How many ``scenario.simulation.object`` models to add (free bodies,
            resting on the loading table by default; they never collide with the robot).
        package_xmls: Extra ``package.xml`` files for models the callbacks add.
        parser_preload_callback: Called with the Parser before the world is added.
        parser_prefinalize_callback: Called with the Parser after the world and the robot
            are added, before ``plant.Finalize()``.

    Attributes:
        plant, scene_graph: The discrete MultibodyPlant (``plant``) and its SceneGraph.
        robot: The robot's model instances and base joint.
        objects: The carried objects' free bodies (``object_<k>``), in order.
        holds: Their welds (:class:`~grop_drake.station.holds.Holds`; None without objects).
        camera: The movable RgbdSensor (None unless ``camera=True``).
        cameras: Target name -> the RgbdSensor fixed above it.
        start: The robot's default base pose (the scenario's ``robot_start``).
        scenario, environment: What it was built from.
    """

    def __init__(self, scenario: Scenario, environment: Environment | None = None,
                 meshcat=None, *, camera: bool = False,
                 targets: Mapping[str, np.ndarray] | None = None, num_objects: int = 0,
                 package_xmls: Iterable[str | Path] = (),
                 parser_preload_callback: ParserCallback | None = None,
                 parser_prefinalize_callback: ParserCallback | None = None):
        super().__init__()
        # What only a plant can tell (tables in the room, start and loading poses free and
        # reachable): a library user gets the checks the commands make (cached per scenario).
        check_scenario_world(scenario)
        sim = scenario.simulation
        self.scenario, self.environment = scenario, environment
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
        set_arm_gains(plant, robot)
        objects = AddCarriedObjects(plant, parser, sim.object, robot, int(num_objects))
        holds = None
        if objects:
            _add_floor_half_space(plant, parser, robot)
            holds = Holds.Add(plant, plant.GetBodyByName(GRIPPER_BODY, robot.gripper),
                              plant.GetBodyByName(BASE_BODY, robot.base), objects,
                              X_GripperObject(X_FlangeTcp, GRASP_DEPTH[sim.object]), sim.object)
        if parser_prefinalize_callback is not None:
            parser_prefinalize_callback(parser)
        plant.Finalize()
        start = np.asarray(scenario.robot_start, dtype=float)
        set_default_robot_positions(plant, robot, start, Q_CARRY)
        table = table_geometry(scenario, scenario.loading_table)
        for k, body in enumerate(objects):
            plant.SetDefaultFloatingBaseBodyPose(body, X_WLoadedObject(table, k, len(objects)))

        base = AddBaseController(builder, plant, robot)
        builder.ExportInput(base.get_input_port(), "base_pose_command")
        arm = AddArmController(builder, plant, robot)
        builder.ExportInput(arm.get_input_port(), "arm_position_command")
        for name, port in AddStateOutputs(builder, plant, robot).items():
            builder.ExportOutput(port, name)
        if objects:
            poses = builder.AddNamedSystem("object_pose_selector",
                                           object_pose_selector(plant, objects))
            builder.Connect(plant.get_state_output_port(), poses.get_input_port())
            builder.ExportOutput(poses.get_output_port(), "object_poses")
            grasp = builder.AddNamedSystem("grasp_command", PassThrough(len(objects)))
            builder.ExportInput(grasp.get_input_port(), "grasp_command")
            builder.ExportOutput(grasp.get_output_port(), "grasp_command")
        contacts = builder.AddNamedSystem("robot_contact_monitor",
                                          RobotContactMonitor(plant, robot, objects))
        builder.Connect(plant.get_contact_results_output_port(),
                        contacts.GetInputPort("contact_results"))
        builder.Connect(scene_graph.get_query_output_port(),
                        contacts.GetInputPort("query_object"))
        builder.ExportOutput(contacts.get_output_port(), "robot_contacts")
        self.camera, self.cameras = None, {}
        if camera:
            self.camera = AddTopDownCamera(builder, scene_graph, scenario.camera)
            builder.ExportOutput(self.camera.color_image_output_port(), "color_image")
            builder.ExportOutput(self.camera.depth_image_32F_output_port(), "depth_image")
        for name, target in (targets or {}).items():
            sensor = AddTopDownCamera(builder, scene_graph, scenario.camera,
                                      name=f"camera_{name}")
            sensor.set_default_X_PB(X_WCamera(np.asarray(target, dtype=float), scenario.camera))
            builder.ExportOutput(sensor.color_image_output_port(), f"color_image_{name}")
            builder.ExportOutput(sensor.depth_image_32F_output_port(), f"depth_image_{name}")
            self.cameras[name] = sensor
        builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
        builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
        builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
        builder.ExportOutput(plant.get_state_output_port(), "state")
        if meshcat is not None:
            MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                           MeshcatVisualizerParams(role=Role.kIllustration))
        builder.BuildInto(self)
        self.set_name("grop_station")
        self.plant, self.scene_graph, self.robot = plant, scene_graph, robot
        self.objects, self.holds, self.start = tuple(objects), holds, start
        self._gripper = plant.GetBodyByName(GRIPPER_BODY, robot.gripper)

    @property
    def diagram(self) -> GropStation:
        """The station itself (it is the Diagram)."""
        return self

    @property
    def X_GO(self) -> RigidTransform:
        """Where a held object sits in the gripper body's frame."""
        return self.holds.X_GO if self.holds is not None else RigidTransform()

    def _plant_context(self, context, mutable: bool = False):
        station_context = self.GetMyMutableContextFromRoot(context) if mutable else \
            self.GetMyContextFromRoot(context)
        get = self.GetMutableSubsystemContext if mutable else self.GetSubsystemContext
        return get(self.plant, station_context)

    def set_holds(self, context, command) -> None:
        """Makes ``command`` (one :mod:`~grop_drake.station.holds` value per object) the active
        welds in ``context`` (the station's or a root context holding it), unchecked. A new
        context has every weld active: set them before simulating (the runner does)."""
        if self.holds is not None:
            self.holds.apply(self.plant, self._plant_context(context, True), command)

    def active_holds(self, context) -> np.ndarray:
        """The welds active in ``context``, as a grasp command."""
        if self.holds is None:
            return np.zeros(0, dtype=int)
        return self.holds.active(self.plant, self._plant_context(context))

    def update_holds(self, context) -> tuple[int, ...]:
        """Makes the ``grasp_command`` input the active welds, as physics allows: a grasp
        closes only on an object within :data:`~grop_drake.station.holds.HOLD_DISTANCE` of
        the grasp pose; a rack hold of an object that is not in its slot stands for the
        loading table's arm (not modelled) putting it there, so the object is moved into its
        slot first.

        Returns:
            The objects whose grasp was refused (too far from the gripper).
        """
        if self.holds is None:
            return ()
        station_context = self.GetMyContextFromRoot(context)
        wanted = np.rint(self.GetInputPort("grasp_command").Eval(station_context)).astype(int)
        active = self.active_holds(context)
        if np.array_equal(wanted, active):
            return ()
        plant_context = self._plant_context(context, True)
        X_WG = self.plant.EvalBodyPoseInWorld(plant_context, self._gripper)
        base = self.plant.GetBodyByName(BASE_BODY, self.robot.base)
        X_WB = self.plant.EvalBodyPoseInWorld(plant_context, base)
        refused = []
        command = active.copy()
        for k, (w, a) in enumerate(zip(wanted, active, strict=True)):
            if w == a:
                continue
            if w in (RELEASED, PARKED):  # let go, or locked where it stands
                command[k] = w
                continue
            X_WO = self.plant.EvalBodyPoseInWorld(plant_context, self.objects[k])
            if w == 1:  # IN_GRIPPER
                if self.holds.can_hold(X_WG, X_WO):
                    command[k] = w
                else:
                    refused.append(k)
            else:  # IN_RACK
                X_WSlot = X_WB.multiply(self.holds.X_BR[k])
                self.plant.SetFreeBodyPose(plant_context, self.objects[k], X_WSlot)
                self.plant.SetFreeBodySpatialVelocity(plant_context, self.objects[k],
                                                      SpatialVelocity.Zero())
                command[k] = w
        self.holds.apply(self.plant, plant_context, command)
        return tuple(refused)

    def set_object_pose(self, context, k: int, X_WO: RigidTransform) -> None:
        """Puts object ``k`` at ``X_WO`` (at rest) in ``context``."""
        plant_context = self._plant_context(context, True)
        self.plant.SetFreeBodyPose(plant_context, self.objects[k], X_WO)
        self.plant.SetFreeBodySpatialVelocity(plant_context, self.objects[k],
                                              SpatialVelocity.Zero())

    def X_WGrasp(self, context) -> RigidTransform:
        """Where a held object sits (the gripper's pose times ``X_GO``) in ``context``."""
        plant_context = self._plant_context(context)
        return self.plant.EvalBodyPoseInWorld(plant_context, self._gripper).multiply(self.X_GO)

    def set_base_pose(self, context, pose) -> None:
        """Puts the base at ``pose`` (x, y, theta), at rest, in ``context``."""
        plant_context = self._plant_context(context, True)
        self.robot.planar_joint.set_pose(plant_context, np.asarray(pose[:2], dtype=float),
                                         float(pose[2]))
        self.robot.planar_joint.set_translational_velocity(plant_context, np.zeros(2))
        self.robot.planar_joint.set_angular_velocity(plant_context, 0.0)


def MakeGropStation(scenario: Scenario, environment: Environment | None = None, meshcat=None,
                    **options) -> GropStation:
    """The simulated station, ready to simulate (``MakeHardwareStation``'s spelling of
    :class:`GropStation`; the same arguments)."""
    return GropStation(scenario, environment, meshcat, **options)


def _add_floor_half_space(plant, parser, robot) -> None:
    """A collision floor for dropped objects (the world's floor model is visual only, so
    collision checks and the occupancy map ignore it); the robot never touches it."""
    floor = plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(),
                                            "station_floor", CoulombFriction(0.8, 0.8))
    robot_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b) for m in robot.instances
                             for b in plant.GetBodyIndices(m)])
    parser.scene_graph().collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeBetween(GeometrySet(floor), robot_set))
