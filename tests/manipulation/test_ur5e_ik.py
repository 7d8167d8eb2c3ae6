"""Tests of the closed-form UR5e kinematics and of the Drake top-down IK reference."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import PlanarJoint, SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder

from grop_drake.manipulation.drake_ik import solve_top_down_ik_drake
from grop_drake.manipulation.ur5e_ik import (
    TCP_OFFSET,
    expand_branches,
    fk,
    fk_batch,
    fk_tcp,
    ik,
    ik_batch,
    ik_top_down,
    select_solutions,
    top_down_pose,
    top_down_yaw,
    wrap_to_pi,
)
from grop_drake.world.ur5e_dh import (
    ALPHA,
    JOINT_NAMES,
    LINK_NAMES,
    MASSES,
    Q_LOWER,
    Q_UPPER,
    A,
    D,
)

# --------------------------------------------------------------------------------------------
# Helpers.


def _ur5e_sdf() -> str:
    """A minimal SDF of the DH chain: link i posed Tz(d)Tx(a)Rx(alpha) in link i-1."""
    links = [f'<link name="{LINK_NAMES[0]}"/>']
    joints = []
    for i in range(6):
        parent, child = LINK_NAMES[i], LINK_NAMES[i + 1]
        pose = f"{A[i]} 0 {D[i]} {ALPHA[i]} 0 0"
        links.append(
            f'<link name="{child}"><pose relative_to="{parent}">{pose}</pose>'
            f"<inertial><mass>{MASSES[i]}</mass><inertia><ixx>0.01</ixx><iyy>0.01</iyy>"
            f"<izz>0.01</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial></link>"
        )
        joints.append(
            f'<joint name="{JOINT_NAMES[i]}" type="revolute"><parent>{parent}</parent>'
            f'<child>{child}</child><pose relative_to="{parent}">0 0 0 0 0 0</pose>'
            f"<axis><xyz>0 0 1</xyz><limit><lower>{Q_LOWER[i]}</lower>"
            f"<upper>{Q_UPPER[i]}</upper></limit></axis></joint>"
        )
    tcp = (
        f'<frame name="tcp" attached_to="{LINK_NAMES[6]}">'
        f"<pose>0 0 {TCP_OFFSET} 0 0 0</pose></frame>"
    )
    body = "".join(links + joints) + tcp
    return f'<?xml version="1.0"?><sdf version="1.9"><model name="ur5e">{body}</model></sdf>'


#: Pose of the arm base on the mobile base body.
X_BA = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.12, -0.05, 0.45])


def _make_plant(mobile: bool):
    """Plant with the SDF arm, either welded to the world or on a planar (x, y, theta) base."""
    plant = MultibodyPlant(0.0)
    (model,) = Parser(plant).AddModelsFromString(_ur5e_sdf(), "sdf")
    arm_base = plant.GetFrameByName(LINK_NAMES[0], model)
    if mobile:
        base = plant.AddRigidBody(
            "base",
            plant.AddModelInstance("mobile_base"),
            SpatialInertia(20.0, np.zeros(3), UnitInertia.SolidBox(0.5, 0.5, 0.4)),
        )
        plant.AddJoint(
            PlanarJoint("base_planar", plant.world_frame(), base.body_frame(), np.zeros(3))
        )
        plant.WeldFrames(base.body_frame(), arm_base, X_BA)
    else:
        plant.WeldFrames(plant.world_frame(), arm_base)
    plant.Finalize()
    return plant, model


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(Q_LOWER, Q_UPPER, size=(n, 6))


def _min_wrapped_dist(Q: np.ndarray, q: np.ndarray) -> float:
    if Q.shape[0] == 0:
        return math.inf
    return float(np.abs(wrap_to_pi(Q - q)).max(axis=1).min())


def _non_singular(q: np.ndarray, tol: float = 1e-4) -> bool:
    """Away from wrist, elbow and shoulder singularities (branches distinct)."""
    T = fk(q)
    p5 = T[:3, 3] - D[5] * T[:3, 2]
    r = math.hypot(p5[0], p5[1])
    return abs(math.sin(q[4])) > tol and abs(math.sin(q[2])) > tol and r - D[3] > tol


# --------------------------------------------------------------------------------------------
# Forward kinematics.


def test_fk_matches_drake_rigid_transform_products():
    rng = np.random.default_rng(0)
    for q in _random_q(rng, 50):
        X = RigidTransform()
        for i in range(6):
            X = (
                X
                @ RigidTransform(RotationMatrix.MakeZRotation(q[i]))
                @ RigidTransform([0.0, 0.0, D[i]])
                @ RigidTransform([A[i], 0.0, 0.0])
                @ RigidTransform(RotationMatrix.MakeXRotation(ALPHA[i]))
            )
        np.testing.assert_allclose(fk(q), X.GetAsMatrix4(), atol=1e-12)


def test_fk_matches_sdf_plant_and_batch():
    plant, model = _make_plant(mobile=False)
    ctx = plant.CreateDefaultContext()
    base = plant.GetFrameByName(LINK_NAMES[0], model)
    flange = plant.GetFrameByName(LINK_NAMES[6], model)
    tcp = plant.GetFrameByName("tcp", model)
    rng = np.random.default_rng(1)
    Q = _random_q(rng, 40)
    Tb = fk_batch(Q)
    for q, T in zip(Q, Tb, strict=True):
        plant.SetPositions(ctx, q)
        X_AF = plant.CalcRelativeTransform(ctx, base, flange).GetAsMatrix4()
        X_AT = plant.CalcRelativeTransform(ctx, base, tcp).GetAsMatrix4()
        np.testing.assert_allclose(fk(q), X_AF, atol=1e-12)
        np.testing.assert_allclose(T, X_AF, atol=1e-12)
        np.testing.assert_allclose(fk_tcp(q), X_AT, atol=1e-12)


# --------------------------------------------------------------------------------------------
# Closed-form IK.


def test_ik_round_trip_500():
    rng = np.random.default_rng(2)
    n_checked = 0
    for q in _random_q(rng, 500):
        T = fk(q)
        S = ik(T)
        assert 1 <= S.shape[0] <= 8 and S.shape[1] == 6
        assert np.all(np.isfinite(S))
        assert np.all(-np.pi < S) and np.all(np.pi >= S)
        np.testing.assert_allclose(fk_batch(S), np.broadcast_to(T, (len(S), 4, 4)), atol=1e-8)
        if _non_singular(q):
            n_checked += 1
            assert _min_wrapped_dist(S, q) < 1e-8
    assert n_checked > 450


def test_ik_batch_matches_ik():
    rng = np.random.default_rng(3)
    Q = _random_q(rng, 300)
    Ts = fk_batch(Q)
    B, V = ik_batch(Ts)
    assert B.shape == (300, 8, 6) and V.shape == (300, 8)
    assert np.all(np.isfinite(B))
    for i in range(300):
        S = ik(Ts[i])
        if _non_singular(Q[i]):
            np.testing.assert_allclose(B[i][V[i]], S, atol=1e-9)
        np.testing.assert_allclose(
            fk_batch(B[i][V[i]]), np.broadcast_to(Ts[i], (V[i].sum(), 4, 4)), atol=1e-8
        )


def test_unreachable_poses_are_empty():
    T = np.eye(4)
    for p in ([2.0, 0.0, 0.3], [0.0, 0.0, 3.0], [1.0, 1.0, -1.0]):
        T[:3, 3] = p
        assert ik(T).shape == (0, 6)
        assert not ik_batch(T[None])[1].any()
    # Wrist centre on the base axis (shoulder singular position): unreachable since d4 > 0.
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.5 + D[5]]
    assert ik(T).shape == (0, 6)
    assert not ik_batch(T[None])[1].any()
    # Non-finite input.
    assert ik(np.full((4, 4), np.nan)).shape == (0, 6)
    assert not ik_batch(np.full((1, 4, 4), np.nan))[1].any()


@pytest.mark.parametrize(
    "q5", [0.0, 1e-15, -1e-13, 1e-12, 1e-10, -1e-8, 1e-6, np.pi, np.pi - 1e-12, -np.pi + 1e-9]
)
def test_wrist_singularity_finite_and_exact(q5):
    rng = np.random.default_rng(4)
    for _ in range(60):
        q = rng.uniform(-np.pi, np.pi, 6)
        q[4] = q5
        T = fk(q)
        for S in (ik(T), ik_batch(T[None])[0][0][ik_batch(T[None])[1][0]]):
            assert S.shape[0] >= 1
            assert np.all(np.isfinite(S))
            np.testing.assert_allclose(fk_batch(S), np.broadcast_to(T, (len(S), 4, 4)), atol=1e-8)
            # No duplicated solutions.
            d = np.abs(wrap_to_pi(S[:, None] - S[None])).max(axis=2) + 10 * np.eye(len(S))
            assert d.min() > 1e-7


def test_wrist_singularity_q6_free():
    q = np.array([0.4, -1.2, 1.5, -0.7, 0.0, 2.0])
    T = fk(q)
    for q6 in (0.0, 2.0, -1.0):
        S = ik(T, q6_free=q6)
        assert len(S) > 0
        # The singular branch has q5 exactly 0; the other shoulder branch is regular.
        assert np.any(S[:, 4] == 0.0)
        np.testing.assert_allclose(fk_batch(S), np.broadcast_to(T, (len(S), 4, 4)), atol=1e-9)
    S = ik(T, q6_free=2.0)
    assert _min_wrapped_dist(S, q) < 1e-9


@pytest.mark.parametrize("q3", [0.0, np.pi, 1e-12])
def test_elbow_singularity(q3):
    q = np.array([0.3, -0.8, q3, 0.5, 1.1, -0.4])
    T = fk(q)
    S = ik(T)
    assert S.shape[0] >= 1 and np.all(np.isfinite(S))
    np.testing.assert_allclose(fk_batch(S), np.broadcast_to(T, (len(S), 4, 4)), atol=1e-8)
    assert _min_wrapped_dist(S, q) < 1e-6


def test_shoulder_boundary_is_finite():
    # Wrist centre at distance exactly d4 from the base axis: the two shoulder branches merge.
    p5 = np.array([0.0, D[3], 0.3])
    T = top_down_pose(p5, 0.0, tcp_offset=0.0)
    T[:3, 3] = p5 + D[5] * T[:3, 2]
    S = ik(T)
    # The two shoulder branches coincide: one shoulder angle, the 2 x 2 elbow/wrist branches.
    assert S.shape == (4, 6) and np.all(np.isfinite(S))
    np.testing.assert_allclose(S[:, 0], S[0, 0], atol=1e-6)
    assert len({tuple(np.round(q, 6)) for q in S}) == 4
    np.testing.assert_allclose(fk_batch(S), np.broadcast_to(T, (len(S), 4, 4)), atol=1e-7)


def test_all_branches():
    rng = np.random.default_rng(5)
    for q in _random_q(rng, 50):
        T = fk(q)
        S = ik(T)
        Sa = ik(T, all_branches=True)
        assert np.all(Sa >= Q_LOWER - 1e-12) and np.all(Sa <= Q_UPPER + 1e-12)
        assert Sa.shape[0] >= S.shape[0]
        np.testing.assert_allclose(fk_batch(Sa), np.broadcast_to(T, (len(Sa), 4, 4)), atol=1e-8)
        # The sampled q (not wrapped) is one of them when non-singular.
        if _non_singular(q):
            assert np.abs(Sa - q).max(axis=1).min() < 1e-8
    # Each solution has 2 copies per +-2pi joint and 1 for the elbow: 2^5 per solution.
    q = np.array([0.5, -1.0, 1.0, -1.0, 1.0, 0.5])
    assert expand_branches(q[None]).shape == (32, 6)


# --------------------------------------------------------------------------------------------
# Top-down IK.


def test_top_down_orientation_and_position():
    rng = np.random.default_rng(6)
    n_reach = 0
    for _ in range(300):
        p = rng.uniform([-0.9, -0.9, -0.4], [0.9, 0.9, 0.8])
        yaw = rng.uniform(-np.pi, np.pi)
        S = ik_top_down(p, yaw)
        assert np.all(np.isfinite(S))
        # Reachability does not depend on the yaw; only q6 does.
        S2 = ik_top_down(p, top_down_yaw(p))
        assert S.shape == S2.shape
        if len(S) == 0:
            continue
        n_reach += 1
        np.testing.assert_allclose(S[:, :5], S2[:, :5], atol=1e-9)
        for q in S:
            X = fk_tcp(q)
            np.testing.assert_allclose(X[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
            np.testing.assert_allclose(X[:3, 0], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-9)
            np.testing.assert_allclose(X[:3, 3], p, atol=1e-9)
    assert n_reach > 50


def test_top_down_yaw():
    assert top_down_yaw(np.array([0.0, 0.0, 0.3])) == 0.0
    assert top_down_yaw(np.array([0.0, 0.5, 0.3])) == pytest.approx(np.pi / 2)
    p = np.array([-0.3, -0.4, 0.1])
    yaw = top_down_yaw(p)
    for q in ik_top_down(p, yaw):
        x = fk_tcp(q)[:3, 0]
        np.testing.assert_allclose(x[:2], p[:2] / np.linalg.norm(p[:2]), atol=1e-9)


# --------------------------------------------------------------------------------------------
# Solution selection.


def test_select_solutions_respects_limits_and_sorts():
    rng = np.random.default_rng(7)
    lower = np.array([-np.pi, -np.pi, -np.pi, -np.pi, -np.pi, -np.pi]) * 1.5
    upper = -lower
    for q in _random_q(rng, 50):
        S = ik(fk(q))
        q_ref = rng.uniform(-4.0, 4.0, 6)
        for lo, hi in ((Q_LOWER, Q_UPPER), (lower, upper)):
            Sel = select_solutions(S, q_ref, lo, hi)
            assert Sel.shape[1] == 6 and Sel.shape[0] <= S.shape[0]
            assert np.all(Sel >= lo) and np.all(Sel <= hi)
            np.testing.assert_allclose(
                fk_batch(Sel), np.broadcast_to(fk(q), (len(Sel), 4, 4)), atol=1e-8
            )
            cost = np.sum((Sel - q_ref) ** 2, axis=1)
            assert np.all(np.diff(cost) >= -1e-12)
            # Each joint is the closest in-limit 2pi-equivalent to q_ref.
            for s in Sel:
                for k in (-2, -1, 1, 2):
                    alt = s + 2 * np.pi * k
                    inside = (alt >= lo) & (alt <= hi)
                    assert np.all(np.abs(alt - q_ref)[inside] >= np.abs(s - q_ref)[inside] - 1e-12)
    # Tight limits drop solutions whose joints cannot be brought inside.
    S = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    lo = np.full(6, -1.0)
    hi = np.full(6, 1.0)
    np.testing.assert_array_equal(select_solutions(S, np.zeros(6), lo, hi), S[:1])
    # 2pi shift towards the reference.
    Sel = select_solutions(np.array([[3.0, 0, 0, 0, 0, 0]]), np.array([-3.0, 0, 0, 0, 0, 0]))
    assert Sel[0, 0] == pytest.approx(3.0 - 2 * np.pi)
    assert select_solutions(np.zeros((0, 6)), np.zeros(6)).shape == (0, 6)
    # Weights change the order.
    S = np.array([[0.5, 0, 0, 0, 0, 0], [0, 0.4, 0.4, 0, 0, 0]])
    np.testing.assert_array_equal(select_solutions(S, np.zeros(6))[0], S[0])
    w = np.array([10.0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(select_solutions(S, np.zeros(6), weights=w)[0], S[1])


# --------------------------------------------------------------------------------------------
# Drake IK reference vs closed form.


def _robust_reachability(p: np.ndarray, margin: float = 0.02) -> bool | None:
    """True / False if p and its +-margin neighbours all agree on reachability, else None."""
    offsets = np.vstack([np.zeros(3), margin * np.eye(3), -margin * np.eye(3)])
    reach = {len(ik_top_down(p + o, 0.0)) > 0 for o in offsets}
    return reach.pop() if len(reach) == 1 else None


def test_drake_ik_agrees_with_closed_form():
    plant, model = _make_plant(mobile=True)
    ctx = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName("tcp", model)
    arm_base = plant.GetFrameByName(LINK_NAMES[0], model)
    arm_idx = [plant.GetJointByName(n, model).position_start() for n in JOINT_NAMES]
    base_joint = plant.GetJointByName("base_planar")
    rng = np.random.default_rng(8)

    reachable, unreachable = [], []
    while len(reachable) < 15 or len(unreachable) < 15:
        p_A = rng.uniform([-1.2, -1.2, -0.6], [1.2, 1.2, 1.0])
        label = _robust_reachability(p_A)
        if label is True and len(reachable) < 15:
            reachable.append(p_A)
        elif label is False and len(unreachable) < 15:
            unreachable.append(p_A)

    home = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
    for reach, targets in ((True, reachable), (False, unreachable)):
        for p_A in targets:
            xy_theta = rng.uniform([-2.0, -2.0, -np.pi], [2.0, 2.0, np.pi])
            q_full = np.zeros(plant.num_positions())
            plant.SetPositions(ctx, q_full)
            base_joint.set_translation(ctx, xy_theta[:2])
            base_joint.set_rotation(ctx, xy_theta[2])
            q_fixed = plant.GetPositions(ctx).copy()
            X_WA = plant.CalcRelativeTransform(ctx, plant.world_frame(), arm_base)
            p_W = X_WA @ p_A
            # Generic seeds (not from the closed form): home posture turned towards the target,
            # elbow up / down, shoulder left / right.
            psi = math.atan2(p_A[1], p_A[0])
            seeds = []
            for dq1, elbow in ((0.0, 1.0), (0.0, -1.0), (np.pi, 1.0), (np.pi, -1.0)):
                s = home.copy()
                s[0] = wrap_to_pi(psi + dq1)
                s[2] *= elbow
                seeds.append(s)
            q = solve_top_down_ik_drake(
                plant,
                ctx,
                tcp,
                p_W,
                seeds,
                fixed_positions=q_fixed,
                arm_q_indices=arm_idx,
            )
            assert (q is not None) == reach, (p_A, reach)
            if q is None:
                continue
            fixed_mask = np.ones(plant.num_positions(), dtype=bool)
            fixed_mask[arm_idx] = False
            np.testing.assert_array_equal(q[fixed_mask], q_fixed[fixed_mask])
            # The closed-form FK of the arm joints confirms the constraints.
            X_AT = fk_tcp(q[arm_idx])
            p_W_tcp = X_WA @ X_AT[:3, 3]  # the tolerance box is axis-aligned in the world
            assert np.abs(p_W_tcp - p_W).max() <= 1e-3 + 1e-6
            # The solver meets cos(angle) >= cos(1e-3) to its feasibility tolerance (~1e-6).
            assert -X_AT[2, 2] >= math.cos(1e-3) - 1e-5


def test_drake_ik_min_distance():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (model,) = Parser(plant).AddModelsFromString(_ur5e_sdf(), "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(LINK_NAMES[0], model))
    wrist_3 = plant.GetBodyByName(LINK_NAMES[6], model)
    friction = CoulombFriction()
    # A ball around the fingers (4 cm above the TCP) and a table whose top is at z = 0.
    plant.RegisterCollisionGeometry(
        wrist_3, RigidTransform([0.0, 0.0, TCP_OFFSET - 0.04]), Sphere(0.04), "tool", friction
    )
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform([0.5, 0.0, -0.05]), Box(0.4, 0.4, 0.1), "table", friction
    )
    plant.Finalize()
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    ctx = plant.GetMyContextFromRoot(root)
    tcp = plant.GetFrameByName("tcp", model)
    home = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
    # TCP on the table top: the ball touches the table, so a 1 cm clearance is infeasible.
    assert solve_top_down_ik_drake(plant, ctx, tcp, [0.5, 0.0, 0.0], [home]) is not None
    assert solve_top_down_ik_drake(plant, ctx, tcp, [0.5, 0.0, 0.0], [home],
                                   min_distance=0.01) is None
    q = solve_top_down_ik_drake(plant, ctx, tcp, [0.5, 0.0, 0.05], [home], min_distance=0.01)
    assert q is not None
    plant.SetPositions(ctx, q)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root))
    assert min(p.distance for p in query.ComputeSignedDistancePairwiseClosestPoints(1.0)) >= 0.0099


_REPO_UR5E_SDF = Path(__file__).resolve().parents[2] / "models" / "sdf" / "ur5e.sdf"


def test_fk_matches_repo_ur5e_sdf():
    """The repository's own ur5e.sdf (a required model) loads standalone and its base ->
    flange transform is the published DH chain's."""
    assert _REPO_UR5E_SDF.is_file()
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(_REPO_UR5E_SDF.parent))
    (model,) = parser.AddModels(str(_REPO_UR5E_SDF))
    base = plant.GetFrameByName(LINK_NAMES[0], model)
    plant.Finalize()  # welded or floating: only base -> flange matters
    ctx = plant.CreateDefaultContext()
    flange = plant.GetFrameByName(LINK_NAMES[6], model)
    joints = [plant.GetJointByName(n, model) for n in JOINT_NAMES]
    rng = np.random.default_rng(9)
    for q in _random_q(rng, 20):
        for j, qi in zip(joints, q, strict=True):
            j.set_angle(ctx, qi)
        X = plant.CalcRelativeTransform(ctx, base, flange).GetAsMatrix4()
        np.testing.assert_allclose(fk(q), X, atol=1e-9)
