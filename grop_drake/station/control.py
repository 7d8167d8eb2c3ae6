"""The station's controllers, built from Drake's own systems.

* The base is a ``PlanarJoint``, which a one-dof ``JointActuator`` cannot drive, so its servo
  is Drake's ``PidController`` (state projection: the planar joint's positions and rates;
  output projection: the three base velocities of ``applied_generalized_force``) on the
  commanded pose differentiated by ``StateInterpolatorWithDiscreteDerivative``. The RMP 110's
  own wheel controller is not modelled: a stiff, critically damped servo stands for it.
* The arm's PD is the plant's implicit PD on its joint actuators (``PdControllerGains``, solved
  implicitly by SAP, so stiff gains are stable at any step) and the arm and gripper links are
  gravity-free (``set_gravity_enabled``): the feed-forward a real arm's controller computes,
  with no system evaluated per step. The held object keeps its weight, which the PD carries.
* :class:`BasePoseOutput`: the base pose with its heading wrapped to [-pi, pi) (the joint's
  angle is continuous; the servo tracks a continuous command).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, PdControllerGains
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import MatrixGain, StateInterpolatorWithDiscreteDerivative

from grop_drake.world.robot import RobotModels, arm_joint_indices, base_joint_indices
from grop_drake.world.ur5e_dh import JOINT_NAMES

__all__ = ["ARM_PD_GAINS", "BASE_PD_GAINS", "AddArmController", "AddBaseController",
           "BasePoseOutput", "set_default_robot_positions", "unwrap_toward", "wrap_angle"]

#: (kp, kd) per base coordinate (x [N/m, N s/m], y, theta [N m/rad, N m s/rad]): about
#: 10 rad/s bandwidth, critically damped, for the ~75 kg robot and its ~6 kg m^2 yaw inertia.
#: Explicit forces: kd * time_step / mass stays below 0.1 for time steps up to 5 ms.
BASE_PD_GAINS = ((7500.0, 1500.0), (7500.0, 1500.0), (600.0, 120.0))
#: (kp [N m/rad], kd [N m s/rad]) of the arm's implicit joint PD (shoulder/elbow, wrist):
#: the links are gravity-free, so the PD only sees the held object and the base's motion.
ARM_PD_GAINS = ((4000.0, 200.0), (400.0, 20.0))


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def unwrap_toward(angle: float, reference: float) -> float:
    """``angle`` moved by whole turns to within pi of ``reference`` (a continuous heading
    command from a wrapped one)."""
    return float(reference + wrap_angle(angle - reference))


def _selector(rows, n: int) -> MatrixGain:
    """A MatrixGain that picks ``rows`` of an ``n``-vector."""
    D = np.zeros((len(rows), n))
    D[np.arange(len(rows)), np.asarray(rows, dtype=int)] = 1.0
    return MatrixGain(D)


def AddBaseController(builder, plant: MultibodyPlant, robot: RobotModels,
                      gains=BASE_PD_GAINS):
    """The base servo: ``base_command_interpolator`` (input: pose, 3) -> ``base_controller``
    (PidController, no integral term) -> the plant's ``applied_generalized_force``.

    Returns:
        The interpolator (its input port is the station's ``base_pose_command``).
    """
    dt = plant.time_step()
    nq, nv = plant.num_positions(), plant.num_velocities()
    iq = base_joint_indices(plant, robot)
    iv = robot.planar_joint.velocity_start() + np.arange(3)
    state_projection = np.zeros((6, nq + nv))
    state_projection[np.arange(3), iq] = 1.0
    state_projection[3 + np.arange(3), nq + iv] = 1.0
    output_projection = np.zeros((nv, 3))
    output_projection[iv, np.arange(3)] = 1.0
    kp = np.array([g[0] for g in gains])
    kd = np.array([g[1] for g in gains])
    pid = builder.AddNamedSystem("base_controller", PidController(
        state_projection, output_projection, kp, np.zeros(3), kd))
    # Commands are positions; the interpolator adds their rates (as MakeHardwareStation's
    # position-only drivers do), starting from zero rate (no initial transient).
    interp = builder.AddNamedSystem("base_command_interpolator",
                                    StateInterpolatorWithDiscreteDerivative(3, dt, True))
    builder.Connect(interp.get_output_port(), pid.get_input_port_desired_state())
    builder.Connect(plant.get_state_output_port(), pid.get_input_port_estimated_state())
    builder.Connect(pid.get_output_port_control(),
                    plant.get_applied_generalized_force_input_port())
    return interp


def AddArmController(builder, plant: MultibodyPlant, robot: RobotModels):
    """``arm_command_interpolator`` (input: 6 joint angles) -> the plant's desired state of the
    arm (its implicit PD). Call before ``Finalize`` is not needed: gains are set here on the
    finalized plant's actuators only if they were not given before (see
    :func:`set_arm_gains`).

    Returns:
        The interpolator (its input port is the station's ``arm_position_command``).
    """
    interp = builder.AddNamedSystem(
        "arm_command_interpolator",
        StateInterpolatorWithDiscreteDerivative(6, plant.time_step(), True))
    builder.Connect(interp.get_output_port(), plant.get_desired_state_input_port(robot.arm))
    return interp


def set_arm_gains(plant: MultibodyPlant, robot: RobotModels, gains=ARM_PD_GAINS) -> None:
    """The arm actuators' implicit PD gains and gravity-free arm and gripper links (before
    ``Finalize``)."""
    for i in range(plant.num_actuators()):
        a = plant.get_joint_actuator(JointActuatorIndex(i))
        if a.model_instance() != robot.arm:
            continue
        kp, kd = gains[0] if a.effort_limit() > 100.0 else gains[1]
        a.set_controller_gains(PdControllerGains(p=kp, d=kd))
    for instance in (robot.arm, robot.gripper):
        plant.set_gravity_enabled(instance, False)


class BasePoseOutput(LeafSystem):
    """The base pose [x, y, theta] from the plant's state, theta wrapped to [-pi, pi).

    Ports: input ``state`` (the plant's full state); output ``base_pose`` (3). Nothing in the
    station evaluates it per step: it costs only when read.
    """

    def __init__(self, plant: MultibodyPlant, robot: RobotModels):
        super().__init__()
        self._iq = base_joint_indices(plant, robot)
        self._state = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities())
        self.DeclareVectorOutputPort("base_pose", 3, self._Calc)

    def _Calc(self, context, output: BasicVector) -> None:
        q = self._state.Eval(context)[self._iq].copy()
        q[2] = wrap_angle(q[2])
        output.SetFromVector(q)


def AddStateOutputs(builder, plant: MultibodyPlant, robot: RobotModels) -> dict:
    """``base_pose`` (wrapped heading) and ``arm_position`` from the plant's state.

    Returns:
        Port name -> output port.
    """
    nx = plant.num_positions() + plant.num_velocities()
    base = builder.AddNamedSystem("base_pose_output", BasePoseOutput(plant, robot))
    arm = builder.AddNamedSystem("arm_position_selector",
                                 _selector(arm_joint_indices(plant, robot), nx))
    for system in (base, arm):
        builder.Connect(plant.get_state_output_port(), system.get_input_port())
    return {"base_pose": base.get_output_port(), "arm_position": arm.get_output_port()}


def object_pose_selector(plant: MultibodyPlant, objects) -> MatrixGain:
    """A MatrixGain picking the objects' 7 floating positions (wxyz, xyz) from the state."""
    nx = plant.num_positions() + plant.num_velocities()
    rows = [i for b in objects for i in range(b.floating_positions_start(),
                                              b.floating_positions_start() + 7)]
    return _selector(rows, nx)


def set_default_robot_positions(plant: MultibodyPlant, robot, base_pose, q_arm) -> None:
    """Makes ``base_pose`` (x, y, theta) and ``q_arm`` the plant's default robot positions."""
    base_pose = np.asarray(base_pose, dtype=float)
    robot.planar_joint.set_default_translation(base_pose[:2])
    robot.planar_joint.set_default_rotation(float(base_pose[2]))
    for name, q in zip(JOINT_NAMES, q_arm, strict=True):
        plant.GetJointByName(name, robot.arm).set_default_angle(float(q))
