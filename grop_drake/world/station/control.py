"""The station's low-level controllers: base PD, arm gravity compensation, the grasp.

* :class:`BasePdController`: planar-joint PD (desired x, y, theta and their rates) ->
  generalized forces on the base's three velocities. The base is a ``PlanarJoint``, which a
  ``JointActuator`` cannot drive (actuators are one-dof), so the controller writes the
  plant's ``applied_generalized_force`` input; the gains are a stiff, critically damped
  servo (the RMP 110's own wheel controller is not modelled).
* :class:`ArmGravityCompensation`: the arm's gravity torques, fed forward to the arm's
  actuation input; the arm's PD is the plant's implicit PD on its joint actuators (Drake's
  ``PdControllerGains``, solved implicitly by SAP, so stiff gains are stable at any step).
* :class:`GraspController`: holds each object whose ``grasp_command`` entry is 1 at its
  grasp pose under the gripper (2: in its slot of the carry rack above the base's rear, where
  a plan's loaded objects ride until their unload) with a saturated 6-dof spring-damper
  (plus its weight), and applies the reaction to the gripper (or base). It is the grasp
  constraint of the lumped 2F-140 (no finger joints): releasing is setting the command to 0,
  after which the object moves under contact and gravity only. A Drake weld constraint
  cannot be switched from inside a diagram (its active flag is a context parameter no
  system may write), a force can.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from grop_drake.world.ur5e_dh import JOINT_NAMES

__all__ = ["ARM_PD_GAINS", "BASE_PD_GAINS", "GRASP_DEPTH", "GRASP_GAINS", "OBJECT_URIS",
           "AddCarriedObjects", "ArmGravityCompensation", "BasePdController",
           "GraspController", "X_BaseRack", "X_GripperObject", "X_WLoadedObject",
           "set_default_robot_positions", "wrap_angle"]

#: (kp, kd) per base coordinate (x [N/m, N s/m], y, theta [N m/rad, N m s/rad]): about
#: 10 rad/s bandwidth, critically damped, for the ~75 kg robot and its ~6 kg m^2 yaw inertia.
#: Explicit forces: kd * time_step / mass stays below 0.1 for time steps up to 5 ms.
BASE_PD_GAINS = ((7500.0, 1500.0), (7500.0, 1500.0), (600.0, 120.0))
#: (kp [N m/rad], kd [N m s/rad]) of the arm's implicit joint PD (shoulder/elbow, wrist):
#: with gravity fed forward the PD only sees the held object and the base's accelerations.
ARM_PD_GAINS = ((4000.0, 200.0), (400.0, 20.0))
#: (bandwidth [rad/s], damping ratio, max approach speed [m/s], max approach rate [rad/s])
#: of the grasp spring. The saturation only matters while a loaded object is brought from
#: the loading table into the rack, or from the rack into the gripper.
GRASP_GAINS = (30.0, 1.0, 1.0, 3.0)


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


class BasePdController(LeafSystem):
    """PD on the base's planar joint.

    Ports:

    * input ``desired_state`` (6): ``[x, y, theta, xdot, ydot, thetadot]``;
    * input ``state`` (the plant's full state);
    * output ``generalized_force`` (``plant.num_velocities()``): the PD forces at the base's
      three velocities, zero elsewhere (for ``applied_generalized_force``).

    The heading error is wrapped to [-pi, pi), so a command of theta + 2 pi does not spin.
    """

    def __init__(self, plant: MultibodyPlant, planar_joint,
                 gains: Sequence[tuple[float, float]] = BASE_PD_GAINS):
        super().__init__()
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._iq = planar_joint.position_start() + np.arange(3)
        self._iv = planar_joint.velocity_start() + np.arange(3)
        self._kp = np.array([g[0] for g in gains], dtype=float)
        self._kd = np.array([g[1] for g in gains], dtype=float)
        self._desired = self.DeclareVectorInputPort("desired_state", 6)
        self._state = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._CalcForce)

    def _CalcForce(self, context, output: BasicVector) -> None:
        d = self._desired.Eval(context)
        x = self._state.Eval(context)
        q, v = x[self._iq], x[self._nq + self._iv]
        error = d[:3] - q
        error[2] = wrap_angle(error[2])
        f = np.zeros(self._nv)
        f[self._iv] = self._kp * error + self._kd * (d[3:] - v)
        output.SetFromVector(f)


class ArmGravityCompensation(LeafSystem):
    """The arm's gravity torques at the measured state, for the arm's actuation input.

    Ports: input ``state`` (the plant's full state); output ``actuation`` (6, the arm
    actuators' order). It evaluates the station's own plant on a private context.
    """

    def __init__(self, plant: MultibodyPlant, arm_instance):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        # Actuated velocity of each arm actuator, in actuator order.
        self._iv = np.array([plant.get_joint_actuator(i).joint().velocity_start()
                             for i in plant.GetJointActuatorIndices(arm_instance)], dtype=int)
        self._state = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("actuation", len(self._iv), self._CalcActuation)

    def _CalcActuation(self, context, output: BasicVector) -> None:
        x = self._state.Eval(context)
        self._plant.SetPositions(self._context, x[:self._nq])
        # tau_g is the generalized gravity force; the actuators must cancel it.
        tau_g = self._plant.CalcGravityGeneralizedForces(self._context)
        output.SetFromVector(-tau_g[self._iv])


class GraspController(LeafSystem):
    """Holds the commanded objects at their grasp pose under the gripper.

    Ports:

    * input ``grasp_command`` (n): entry k = 1 holds object k in the gripper, 2 in its rack
      slot on the base (``X_BR[k]``), 0 lets it go (values are rounded);
    * inputs ``body_poses`` / ``body_spatial_velocities`` (the plant's outputs);
    * output ``spatial_forces`` (list of ``ExternallyAppliedSpatialForce``, for the plant's
      ``applied_spatial_force`` input): for each held object a spring-damper toward
      ``X_WG * X_GO`` (or ``X_WB * X_BR[k]``) at its centre of mass plus its weight, and the
      opposite wrench on the carrying body.

    Args:
        plant: The finalized station plant.
        gripper_body: The body that carries the object (the lumped gripper).
        object_bodies: One free body per object.
        X_GO: Each object's pose in the gripper body's frame when held.
        base_body: The body that carries the rack.
        X_BR: Each object's rack slot in the base body's frame.
        gains: ``GRASP_GAINS`` layout.
    """

    def __init__(self, plant: MultibodyPlant, gripper_body, object_bodies: Sequence,
                 X_GO: Sequence[RigidTransform], base_body, X_BR: Sequence[RigidTransform],
                 gains=GRASP_GAINS):
        super().__init__()
        if not len(object_bodies) == len(X_GO) == len(X_BR):
            raise ValueError(f"{len(object_bodies)} objects but {len(X_GO)} grasp poses and "
                             f"{len(X_BR)} rack slots")
        self._gripper = gripper_body.index()
        self._base = base_body.index()
        self._X_BR = list(X_BR)
        self._objects = [b.index() for b in object_bodies]
        self._X_GO = list(X_GO)
        context = plant.CreateDefaultContext()
        self._mass = [b.default_mass() for b in object_bodies]
        self._com = [np.asarray(b.default_com(), dtype=float) for b in object_bodies]
        # The largest principal moment about the centre of mass sets the rotational gains.
        self._inertia = []
        for b in object_bodies:
            M = b.CalcSpatialInertiaInBodyFrame(context).Shift(b.default_com())
            self._inertia.append(float(np.max(np.linalg.eigvalsh(
                M.CalcRotationalInertia().CopyToFullMatrix3()))))
        self._omega, self._zeta, self._a_max, self._alpha_max = (float(g) for g in gains)
        self._g = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        self._command = self.DeclareVectorInputPort("grasp_command", len(self._objects))
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate())
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces)

    @property
    def num_objects(self) -> int:
        return len(self._objects)

    def _CalcForces(self, context, output: AbstractValue) -> None:
        command = self._command.Eval(context)
        forces = []
        where = np.rint(command).astype(int)
        if where.max(initial=0) > 0:
            poses = self._poses.Eval(context)
            velocities = self._velocities.Eval(context)
            for k, w in enumerate(where):
                if w == 1:
                    forces.extend(self._hold(k, self._gripper, self._X_GO[k], poses,
                                             velocities))
                elif w == 2:
                    forces.extend(self._hold(k, self._base, self._X_BR[k], poses, velocities))
        output.set_value(forces)

    def _hold(self, k, carrier, X_GO, poses, velocities):
        X_WG, V_WG = poses[carrier], velocities[carrier]
        body = self._objects[k]
        X_WO, V_WO = poses[body], velocities[body]
        R_WO = X_WO.rotation()
        p_Wcm = X_WO.multiply(self._com[k])
        X_WD = X_WG.multiply(X_GO)
        p_Wcm_des = X_WD.multiply(self._com[k])
        # Velocities at the centre of mass: the object's own and the grasp frame's there.
        w = V_WO.rotational()
        v_cm = V_WO.translational() + _cross(w, R_WO.multiply(self._com[k]))
        w_des = V_WG.rotational()
        v_des = V_WG.translational() + _cross(w_des, p_Wcm_des - X_WG.translation())
        m, inertia = self._mass[k], self._inertia[k]
        wn, z = self._omega, self._zeta
        # A PD written as a velocity servo, a = 2 z wn (v_ref - v) with v_ref = v_des +
        # wn / (2 z) e: the same PD near the grasp pose, but far from it (an object brought
        # from the loading table) the approach speed saturates, not the force.
        gain = 2.0 * z * wn
        v_ref = v_des + _saturate((wn / (2.0 * z)) * (p_Wcm_des - p_Wcm), self._a_max)
        f = m * (gain * (v_ref - v_cm) - self._g)
        rotation = (X_WD.rotation().multiply(R_WO.inverse())).ToAngleAxis()
        angle_error = rotation.axis() * wrap_angle(rotation.angle())
        w_ref = w_des + _saturate((wn / (2.0 * z)) * angle_error, self._alpha_max)
        tau = inertia * gain * (w_ref - w)
        on_object = ExternallyAppliedSpatialForce()
        on_object.body_index = body
        on_object.p_BoBq_B = self._com[k]
        on_object.F_Bq_W = SpatialForce(tau, f)
        # Newton's third law: the gripper carries the object (at the same point).
        on_gripper = ExternallyAppliedSpatialForce()
        on_gripper.body_index = carrier
        on_gripper.p_BoBq_B = X_WG.inverse().multiply(p_Wcm)
        on_gripper.F_Bq_W = SpatialForce(-tau, -f)
        return [on_object, on_gripper]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of 3-vectors (np.cross costs ~1 ms a call here: it runs every time step)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _saturate(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


def X_GripperObject(X_FlangeTcp: RigidTransform, grasp_depth: float) -> RigidTransform:
    """An upright object held top-down: its frame (bottom centre, z up) ``grasp_depth``
    below the TCP along the tool axis, with z opposite the tool axis."""
    R = RotationMatrix.MakeXRotation(math.pi)
    p = X_FlangeTcp.translation() + np.array([0.0, 0.0, grasp_depth])
    return RigidTransform(R, p)


#: Distance (m) from the TCP down to the held object's bottom: the object is held at half
#: its height (cup: 0.10 m tall, plate: 0.02 m), so it drops ``place_height`` minus this
#: onto the table when released.
GRASP_DEPTH = {"cup": 0.05, "plate": 0.01}
#: Object model files, by ``SimulationParams.object``.
OBJECT_URIS = {"cup": "package://grop_drake/cup.sdf", "plate": "package://grop_drake/plate.sdf"}
_OBJECT_BODIES = {"cup": "cup_link", "plate": "plate_link"}


def AddCarriedObjects(plant: MultibodyPlant, parser, kind: str, robot, count: int) -> list:
    """Adds ``count`` free objects of ``kind`` (named ``object_<k>``) that never collide with
    the robot (the lumped gripper has no fingers to collide with; see GraspController).

    Returns:
        Their bodies, in order.
    """
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    bodies = []
    for k in range(count):
        (instance,) = parser.AddModels(url=OBJECT_URIS[kind])
        plant.RenameModelInstance(instance, f"object_{k}")
        bodies.append(plant.GetBodyByName(_OBJECT_BODIES[kind], instance))
    if bodies and plant.geometry_source_is_registered():
        robot_bodies = [plant.get_body(b) for m in robot.instances
                        for b in plant.GetBodyIndices(m)]
        robot_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b.index()) for b in robot_bodies])
        object_set = GeometrySet([plant.GetBodyFrameIdOrThrow(b.index()) for b in bodies])
        parser.scene_graph().collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(robot_set, object_set))
    return bodies


def X_BaseRack(k: int) -> RigidTransform:
    """Rack slot ``k`` in the base frame: a column above the chassis' rear half (the carry
    pose's arm stays forward of it), 0.12 m apart from 0.47 m up."""
    return RigidTransform([-0.2, 0.0, 0.47 + 0.12 * k])


def X_WLoadedObject(table, k: int, count: int) -> RigidTransform:
    """Where object ``k`` of ``count`` waits on the loading table: a row along its long
    axis, 0.15 m apart, centred."""
    along = 0 if table.size[0] >= table.size[1] else 1
    offset = np.zeros(2)
    offset[along] = (k - (count - 1) / 2) * 0.15
    xy = np.asarray(table.center, dtype=float) + offset
    return RigidTransform([float(xy[0]), float(xy[1]), float(table.top_z)])


def set_default_robot_positions(plant: MultibodyPlant, robot, base_pose, q_arm) -> None:
    """Makes ``base_pose`` (x, y, theta) and ``q_arm`` the plant's default robot positions."""

    base_pose = np.asarray(base_pose, dtype=float)
    robot.planar_joint.set_default_translation(base_pose[:2])
    robot.planar_joint.set_default_rotation(float(base_pose[2]))
    for name, q in zip(JOINT_NAMES, q_arm, strict=True):
        plant.GetJointByName(name, robot.arm).set_default_angle(float(q))
