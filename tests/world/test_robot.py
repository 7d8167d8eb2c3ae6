"""Tests of the mobile manipulator model (grop_drake.world.robot + models/sdf/robot.dmd.yaml)."""


# See tests/models/test_sdf_models.py: "package_map" must be allowed for Drake 1.51 to
# construct a Parser
# at all; no model downloads anything (no drake_models package URIs).

import itertools

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker

from grop_drake.world import ur5e_dh
from grop_drake.world.robot import (
    ARM_BASE_BODY,
    BASE_BODY,
    BASE_HALF_EXTENTS,
    BASE_JOINT,
    FLANGE_BODY,
    Q_CARRY,
    ROBOT_FILTERED_PAIRS,
    TCP_FRAME,
    AddMobileManipulator,
    X_BaseArm,
    X_FlangeTcp,
    arm_joint_indices,
    base_joint_indices,
    robot_positions,
)

# UR5e standard DH parameters as published by Universal Robots (independent of ur5e_dh).
UR5E_D = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
UR5E_A = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
UR5E_ALPHA = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]


def dh_forward_kinematics(q):
    """Standard DH product T_06 = prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) (4x4 numpy)."""
    T = np.eye(4)
    for qi, d, a, alpha in zip(q, UR5E_D, UR5E_A, UR5E_ALPHA, strict=True):
        ct, st, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T


@pytest.fixture(scope="module")
def robot():
    builder = RobotDiagramBuilder(time_step=0.0)
    models = AddMobileManipulator(builder.plant())
    builder.plant().Finalize()
    diagram = builder.Build()
    return diagram, models


@pytest.fixture(scope="module")
def checker(robot):
    diagram, models = robot
    return SceneGraphCollisionChecker(
        model=diagram,
        robot_model_instances=models.instances,
        edge_step_size=0.05,
        env_collision_padding=0.0,
    )


def _contexts(diagram):
    context = diagram.CreateDefaultContext()
    plant_context = diagram.plant().GetMyMutableContextFromRoot(context)
    sg_context = diagram.scene_graph().GetMyContextFromRoot(context)
    return context, plant_context, sg_context


def _random_arm(rng, n):
    return rng.uniform(ur5e_dh.Q_LOWER, ur5e_dh.Q_UPPER, size=(n, 6))


def test_dh_constants_match_published_values():
    np.testing.assert_array_equal(ur5e_dh.D, UR5E_D)
    np.testing.assert_array_equal(ur5e_dh.A, UR5E_A)
    np.testing.assert_array_equal(ur5e_dh.ALPHA, UR5E_ALPHA)


def test_model_structure(robot):
    diagram, models = robot
    plant = diagram.plant()
    assert plant.num_positions() == 9
    for name, lower, upper, v_max in zip(
        ur5e_dh.JOINT_NAMES, ur5e_dh.Q_LOWER, ur5e_dh.Q_UPPER, ur5e_dh.V_MAX, strict=True
    ):
        joint = plant.GetJointByName(name, models.arm)
        assert joint.type_name() == "revolute"
        assert joint.position_lower_limits()[0] == pytest.approx(lower)
        assert joint.position_upper_limits()[0] == pytest.approx(upper)
        assert joint.velocity_upper_limits()[0] == pytest.approx(v_max)
    for name, mass in zip(ur5e_dh.LINK_NAMES[1:], ur5e_dh.MASSES, strict=True):
        assert plant.GetBodyByName(name, models.arm).default_mass() == pytest.approx(mass)
    assert plant.num_actuators() == 6
    gripper = plant.GetBodyByName("gripper_body", models.gripper)
    assert gripper.default_mass() == pytest.approx(1.0)


def test_fk_matches_independent_dh(robot):
    diagram, models = robot
    plant = diagram.plant()
    _, plant_context, _ = _contexts(diagram)
    arm_idx = arm_joint_indices(plant, models)
    frame_A = plant.GetBodyByName(ARM_BASE_BODY, models.arm).body_frame()
    frame_F = plant.GetBodyByName(FLANGE_BODY, models.arm).body_frame()
    rng = np.random.default_rng(1234)
    q = plant.GetPositions(plant_context)
    q[base_joint_indices(plant, models)] = [0.7, -1.3, 2.1]  # The base pose must not matter.
    for q_arm in _random_arm(rng, 200):
        q[arm_idx] = q_arm
        plant.SetPositions(plant_context, q)
        X_AF = plant.CalcRelativeTransform(plant_context, frame_A, frame_F)
        T = dh_forward_kinematics(q_arm)
        assert np.linalg.norm(X_AF.translation() - T[:3, 3]) <= 1e-6
        R_err = RotationMatrix(T[:3, :3]).InvertAndCompose(X_AF.rotation())
        assert abs(R_err.ToAngleAxis().angle()) <= 1e-6


def test_tcp_is_flange_plus_190mm(robot):
    diagram, models = robot
    plant = diagram.plant()
    _, plant_context, _ = _contexts(diagram)
    np.testing.assert_allclose(
        X_FlangeTcp.GetAsMatrix4(), RigidTransform([0, 0, 0.19]).GetAsMatrix4()
    )
    frame_F = plant.GetBodyByName(FLANGE_BODY, models.arm).body_frame()
    frame_T = plant.GetFrameByName(TCP_FRAME, models.gripper)
    rng = np.random.default_rng(5)
    for q_arm in _random_arm(rng, 10):
        plant.SetPositions(plant_context, models.arm, q_arm)
        X_FT = plant.CalcRelativeTransform(plant_context, frame_F, frame_T)
        assert X_FT.IsNearlyEqualTo(X_FlangeTcp, 1e-12)
        X_WF = plant.CalcRelativeTransform(plant_context, plant.world_frame(), frame_F)
        X_WT = frame_T.CalcPoseInWorld(plant_context)
        np.testing.assert_allclose(
            X_WT.translation(),
            X_WF.translation() + 0.19 * X_WF.rotation().matrix()[:, 2],
            atol=1e-12,
        )


def test_arm_mount(robot):
    diagram, models = robot
    plant = diagram.plant()
    _, plant_context, _ = _contexts(diagram)
    plant.SetPositions(plant_context, models.base, [1.0, 2.0, 0.5])
    X_BA = plant.CalcRelativeTransform(
        plant_context,
        plant.GetBodyByName(BASE_BODY, models.base).body_frame(),
        plant.GetBodyByName(ARM_BASE_BODY, models.arm).body_frame(),
    )
    np.testing.assert_allclose(X_BA.translation(), [0.10, 0.0, 0.67], atol=1e-12)
    np.testing.assert_allclose(X_BA.rotation().matrix(), np.eye(3), atol=1e-12)
    assert X_BA.IsNearlyEqualTo(X_BaseArm, 1e-12)


def test_carry_configuration_is_collision_free_and_compact(robot, checker):
    diagram, models = robot
    plant = diagram.plant()
    q = robot_positions(plant, models, [0.0, 0.0, 0.0], Q_CARRY)
    assert checker.CheckConfigCollisionFree(q)
    clearance = checker.CalcRobotClearance(q, 0.1)
    assert clearance.distances().min() >= 0.02
    # Everything but the arm base is inside the chassis footprint and below 1.35 m.
    _, plant_context, sg_context = _contexts(diagram)
    plant.SetPositions(plant_context, q)
    query = diagram.scene_graph().get_query_output_port().Eval(sg_context)
    inspector = query.inspector()
    hx, hy = BASE_HALF_EXTENTS
    for instance in (models.arm, models.gripper):
        for body_index in plant.GetBodyIndices(instance):
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
                shape = inspector.GetShape(g)
                X_WG = query.GetPoseInWorld(g)
                half = shape.length() / 2
                for t in (-half, half):
                    p = X_WG.translation() + t * X_WG.rotation().matrix()[:, 2]
                    r = shape.radius()
                    assert abs(p[0]) + r <= hx + 1e-3
                    assert abs(p[1]) + r <= hy + 1e-3
                    assert p[2] + r <= 1.35
    X_WT = plant.GetFrameByName(TCP_FRAME, models.gripper).CalcPoseInWorld(plant_context)
    assert X_WT.rotation().matrix()[:, 2] @ [0, 0, -1] > 0.999  # gripper points down
    assert X_WT.translation()[2] > 0.6  # well above the chassis top (0.45)


def test_declared_filters_present(robot):
    diagram, models = robot
    plant = diagram.plant()
    inspector = diagram.scene_graph().model_inspector()
    instances = {plant.GetModelInstanceName(m): m for m in models.instances}
    for (model_a, body_a), (model_b, body_b) in ROBOT_FILTERED_PAIRS:
        ga = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_a, instances[model_a]))
        gb = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_b, instances[model_b]))
        assert ga and gb
        for a, b in itertools.product(ga, gb):
            assert inspector.CollisionFiltered(a, b)
    # The upper arm against the base is a real collision and must stay unfiltered.
    ga = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("upper_arm_link", models.arm))
    gb = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(BASE_BODY, models.base))
    assert not inspector.CollisionFiltered(ga[0], gb[0])


def test_no_pair_is_almost_always_in_collision(robot):
    diagram, models = robot
    plant = diagram.plant()
    _, plant_context, sg_context = _contexts(diagram)
    inspector = diagram.scene_graph().model_inspector()
    rng = np.random.default_rng(42)
    n = 300
    counts = {}
    free = 0
    for q_arm in _random_arm(rng, n):
        plant.SetPositions(plant_context, models.arm, q_arm)
        query = diagram.scene_graph().get_query_output_port().Eval(sg_context)
        pairs = {
            tuple(
                sorted(
                    (
                        inspector.GetName(inspector.GetFrameId(p.id_A)),
                        inspector.GetName(inspector.GetFrameId(p.id_B)),
                    )
                )
            )
            for p in query.ComputePointPairPenetration()
        }
        free += not pairs
        for key in pairs:
            counts[key] = counts.get(key, 0) + 1
    worst = max(counts.items(), key=lambda kv: kv[1], default=(None, 0))
    assert worst[1] < 0.95 * n, f"pair {worst[0]} collides in {worst[1]}/{n} samples"
    assert free > 0.2 * n  # a sane fraction of random configurations is collision-free


def test_planar_joint_moves_base(robot):
    diagram, models = robot
    plant = diagram.plant()
    _, plant_context, _ = _contexts(diagram)
    joint = models.planar_joint
    assert joint.name() == BASE_JOINT
    assert joint.parent_body().index() == plant.world_body().index()
    assert joint.child_body().name() == BASE_BODY
    np.testing.assert_array_equal(joint.default_damping_vector(), np.zeros(3))
    assert np.all(np.isfinite(joint.position_lower_limits()))
    assert np.all(np.isfinite(joint.position_upper_limits()))
    base_idx = base_joint_indices(plant, models)
    arm_idx = arm_joint_indices(plant, models)
    assert len(set(base_idx) | set(arm_idx)) == 9
    x, y, theta = 1.5, -2.25, 2.5
    q = robot_positions(plant, models, [x, y, theta], Q_CARRY)
    plant.SetPositions(plant_context, q)
    np.testing.assert_allclose(joint.get_translation(plant_context), [x, y])
    assert joint.get_rotation(plant_context) == pytest.approx(theta)
    X_WB = plant.GetBodyByName(BASE_BODY, models.base).EvalPoseInWorld(plant_context)
    X_expected = RigidTransform(RotationMatrix.MakeZRotation(theta), [x, y, 0.0])
    assert X_WB.IsNearlyEqualTo(X_expected, 1e-12)
    X_WA = plant.GetBodyByName(ARM_BASE_BODY, models.arm).EvalPoseInWorld(plant_context)
    assert X_WA.IsNearlyEqualTo(X_expected @ X_BaseArm, 1e-12)
    np.testing.assert_allclose(plant.GetPositions(plant_context, models.arm), Q_CARRY)


def test_rejects_finalized_plant():
    builder = RobotDiagramBuilder(time_step=0.0)
    builder.plant().Finalize()
    with pytest.raises(RuntimeError, match="before plant.Finalize"):
        AddMobileManipulator(builder.plant())
