"""The GROP mobile manipulator: UR5e arm on a Segway RMP 110 base with a Robotiq 2F-140.

The robot is described by ``models/sdf/robot.dmd.yaml`` (base, arm and gripper welded together);
:func:`AddMobileManipulator` loads it into a :class:`~pydrake.multibody.plant.MultibodyPlant`,
adds the planar base joint ``world -> rmp110::base_link`` (x, y, theta) and declares the
robot's collision filters. It must be called before ``plant.Finalize()`` and works with
:class:`pydrake.planning.RobotDiagramBuilder`::

    builder = RobotDiagramBuilder(time_step=0.0)
    models = AddMobileManipulator(builder.plant())
    builder.plant().Finalize()
    diagram = builder.Build()

Frames: ``B`` = ``rmp110::base_link`` (on the floor, chassis centre, x forward), ``A`` =
``ur5e::ur_base_link`` (DH frame 0), ``F`` = ``ur5e::wrist_3_link`` (the tool flange, DH
frame 6), ``T`` = ``robotiq_2f140::tcp`` (between the finger pads).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, PlanarJoint

from grop_drake.resources import AddGropPackage, MakeParser
from grop_drake.world.ur5e_dh import JOINT_NAMES

#: Model directives that add the whole robot (base not welded to the world).
ROBOT_DIRECTIVES_URI = "package://grop_drake/robot.dmd.yaml"

#: Model instance names created by the directives.
BASE_MODEL = "rmp110"
ARM_MODEL = "ur5e"
GRIPPER_MODEL = "robotiq_2f140"

#: Body of the mobile base (frame on the floor at the chassis centre, x forward).
BASE_BODY = "base_link"
#: Body of the arm's base (DH frame 0), welded at ``rmp110::arm_mount``.
ARM_BASE_BODY = "ur_base_link"
#: Body whose frame is the tool flange (DH frame 6).
FLANGE_BODY = "wrist_3_link"
#: The lumped gripper body (frame = flange).
GRIPPER_BODY = "gripper_body"
#: Tool centre point frame of the gripper model (between the finger pads).
TCP_FRAME = "tcp"
#: Name of the planar joint added between the world and the base.
BASE_JOINT = "base_planar_joint"

#: Pose of the arm base frame A in the base frame B (the ``arm_mount`` frame of rmp110.sdf).
X_BaseArm = RigidTransform([0.10, 0.0, 0.67])
#: Pose of the TCP frame T in the flange frame F.
X_FlangeTcp = RigidTransform([0.0, 0.0, 0.19])
#: The arm's reach from the base: the largest base-centre-to-target distance (m) of any
#: successful unload, rounded up. Measured in a noise-free sweep of the full label grid
#: (6 environments x 6 targets, 229 successful unloads): every success was within
#: [0.58, 1.01] m (median 0.89 m).
MAX_REACH = 1.05
#: Half extents (x, y) of the chassis footprint in the base frame (m).
BASE_HALF_EXTENTS = (0.295, 0.21)

#: Planar joint position limits (x [m], y [m], theta [rad]).
BASE_Q_LOWER = np.array([-20.0, -20.0, -1e6])
BASE_Q_UPPER = -BASE_Q_LOWER

#: Compact "carry" arm configuration (rad). The upper arm leans back ~12 deg from vertical, the
#: forearm folds down behind the arm column and the gripper points straight down
#: (q2 + q3 + q4 = -3pi/2, q5 = pi/2), the TCP at ~(-0.16, -0.13, 0.65) in the base frame, 0.2 m
#: above the chassis top (room for a held object). All arm/gripper geometry lies inside the
#: chassis footprint in x-y and below ~1.31 m; >= 3 cm clearance to the base and between
#: non-filtered links (tests/world/test_robot.py checks it is collision-free).
Q_CARRY = np.array([-2.2, -1.37, -2.69, -1.5 * np.pi + 1.37 + 2.69, 0.5 * np.pi, 0.0])


@dataclass(frozen=True)
class RobotModels:
    """Model instances and the base joint of the mobile manipulator.

    Attributes:
        base: The ``rmp110`` model instance.
        arm: The ``ur5e`` model instance.
        gripper: The ``robotiq_2f140`` model instance.
        planar_joint: The ``base_planar_joint`` (world -> base_link; q = x, y, theta).
    """

    base: ModelInstanceIndex
    arm: ModelInstanceIndex
    gripper: ModelInstanceIndex
    planar_joint: PlanarJoint

    @property
    def instances(self) -> list[ModelInstanceIndex]:
        """The three robot model instances (base, arm, gripper)."""
        return [self.base, self.arm, self.gripper]


#: Robot body pairs (model, body) whose collisions are filtered, with the reason. Adjacent
#: (jointed) bodies and welded bodies are filtered by MultibodyPlant itself; the welded pairs are
#: listed again so the filters do not depend on that behaviour.
ROBOT_FILTERED_PAIRS = (
    # Welded; the arm base sits on the mounting plate (always in contact).
    ((BASE_MODEL, BASE_BODY), (ARM_MODEL, ARM_BASE_BODY)),
    # The shoulder is always >= 8.75 cm above the plate and never reaches the base.
    ((BASE_MODEL, BASE_BODY), (ARM_MODEL, "shoulder_link")),
    # Separated along the shoulder-lift axis by the 0.138 m shoulder offset; cannot collide.
    ((ARM_MODEL, ARM_BASE_BODY), (ARM_MODEL, "upper_arm_link")),
    # Wrist group: the wrist offsets keep these apart for every configuration, and the
    # gripper is symmetric about the flange axis, so wrist_2/gripper distance is constant.
    ((ARM_MODEL, "wrist_1_link"), (ARM_MODEL, FLANGE_BODY)),
    ((ARM_MODEL, "wrist_1_link"), (GRIPPER_MODEL, GRIPPER_BODY)),
    ((ARM_MODEL, "wrist_2_link"), (GRIPPER_MODEL, GRIPPER_BODY)),
    # Welded; the gripper coupling is bolted on the flange (always in contact).
    ((ARM_MODEL, FLANGE_BODY), (GRIPPER_MODEL, GRIPPER_BODY)),
)


def _instance_by_name(plant: MultibodyPlant, instances, name: str) -> ModelInstanceIndex:
    for instance in instances:
        if plant.GetModelInstanceName(instance).split("::")[-1] == name:
            return instance
    raise RuntimeError(f"robot directives did not create a model named {name!r}")


def AddMobileManipulator(plant: MultibodyPlant, parser: Parser | None = None) -> RobotModels:
    """Adds the mobile manipulator to ``plant`` (before ``Finalize()``).

    Loads ``robot.dmd.yaml``, adds a :class:`PlanarJoint` named ``base_planar_joint``
    between the world frame and ``rmp110::base_link`` (positions x, y, theta; limits
    ``BASE_Q_LOWER``/``BASE_Q_UPPER``; zero damping) and declares the collision filters of
    ``ROBOT_FILTERED_PAIRS`` on the plant's SceneGraph (if it has one). The filters are
    declared on the model SceneGraph, so contexts and collision checkers created later
    (e.g. from a ``RobotDiagramBuilder``) see them.

    Args:
        plant: An unfinalized plant, registered with a SceneGraph for collision geometry.
        parser: Parser to use; defaults to :func:`grop_drake.resources.MakeParser` on
            ``plant``. It must know ``package://grop_drake`` (added if missing).

    Returns:
        The robot's model instances and planar joint.

    Raises:
        RuntimeError: If ``plant`` is already finalized or the models fail to parse.
    """
    if plant.is_finalized():
        raise RuntimeError("AddMobileManipulator must be called before plant.Finalize()")
    if parser is None:
        parser = MakeParser(plant)
    else:
        AddGropPackage(parser.package_map())
    added = parser.AddModels(url=ROBOT_DIRECTIVES_URI)
    base = _instance_by_name(plant, added, BASE_MODEL)
    arm = _instance_by_name(plant, added, ARM_MODEL)
    gripper = _instance_by_name(plant, added, GRIPPER_MODEL)

    base_body = plant.GetBodyByName(BASE_BODY, base)
    joint = plant.AddJoint(
        PlanarJoint(BASE_JOINT, plant.world_frame(), base_body.body_frame(), np.zeros(3))
    )
    joint.set_position_limits(BASE_Q_LOWER, BASE_Q_UPPER)

    if plant.geometry_source_is_registered():
        instances = {BASE_MODEL: base, ARM_MODEL: arm, GRIPPER_MODEL: gripper}
        manager = parser.scene_graph().collision_filter_manager()
        declaration = CollisionFilterDeclaration()
        for (model_a, body_a), (model_b, body_b) in ROBOT_FILTERED_PAIRS:
            frame_a = plant.GetBodyFrameIdOrThrow(
                plant.GetBodyByName(body_a, instances[model_a]).index()
            )
            frame_b = plant.GetBodyFrameIdOrThrow(
                plant.GetBodyByName(body_b, instances[model_b]).index()
            )
            declaration.ExcludeBetween(GeometrySet(frame_a), GeometrySet(frame_b))
        manager.Apply(declaration)
    return RobotModels(base=base, arm=arm, gripper=gripper, planar_joint=joint)


def arm_joint_indices(plant: MultibodyPlant, models: RobotModels) -> np.ndarray:
    """Returns the indices of the 6 arm joint positions in the plant's q (finalized plant).

    Args:
        plant: The finalized plant holding the robot.
        models: As returned by :func:`AddMobileManipulator`.

    Returns:
        Integer array, ordered as ``JOINT_NAMES`` (shoulder pan ... wrist 3).
    """
    return np.array(
        [plant.GetJointByName(name, models.arm).position_start() for name in JOINT_NAMES],
        dtype=int,
    )


def base_joint_indices(plant: MultibodyPlant, models: RobotModels) -> np.ndarray:
    """Returns the indices of the planar base coordinates (x, y, theta) in the plant's q.

    Args:
        plant: The finalized plant holding the robot.
        models: As returned by :func:`AddMobileManipulator`.

    Returns:
        Integer array ``[i_x, i_y, i_theta]``.
    """
    del plant  # The joint knows its own position range.
    start = models.planar_joint.position_start()
    return np.arange(start, start + 3, dtype=int)


def robot_positions(
    plant: MultibodyPlant,
    models: RobotModels,
    base_xytheta,
    q_arm,
    q: np.ndarray | None = None,
) -> np.ndarray:
    """Writes a base pose and arm configuration into a full plant position vector.

    Args:
        plant: The finalized plant holding the robot.
        models: As returned by :func:`AddMobileManipulator`.
        base_xytheta: Base (x, y, theta) in the world.
        q_arm: The 6 arm joint angles.
        q: Position vector to start from (copied); defaults to the plant's default positions.

    Returns:
        The plant position vector (length ``plant.num_positions()``).
    """
    q_out = (
        np.array(q, dtype=float, copy=True)
        if q is not None
        else plant.GetPositions(plant.CreateDefaultContext())
    )
    q_out[base_joint_indices(plant, models)] = np.asarray(base_xytheta, dtype=float)
    q_out[arm_joint_indices(plant, models)] = np.asarray(q_arm, dtype=float)
    return q_out
