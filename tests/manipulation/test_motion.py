"""Arm motion planning (grop_drake.manipulation.motion): the RRT-Connect detour and its
shortcutting, and the trajectory timing, against the collision checker and closed forms."""

import numpy as np
import pytest

from grop_drake.manipulation.motion import MakeArmTrajectory
from grop_drake.trials.trial import TrialWorld, run_trial
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry
from grop_drake.world.ur5e_dh import V_MAX

GOAL = np.array([0.0, -0.95, np.pi / 2])  # facing the table, no chair around
TARGET = np.array([0.0, -0.3, 0.75])
#: A 0.3 m peg in mid-air, right where both cheap paths carry -> pre-place sweep the arm.
PEG = (0.30, -0.90, 0.72)


def _scenario(obstacle: bool) -> LoadScenario:
    directives = "{add_directives: {file: 'package://grop_drake/banquet_hall.dmd.yaml'}}"
    if obstacle:
        directives += (", {add_model: {name: peg, file: 'package://grop_drake/peg.sdf'}}, "
                       "{add_weld: {parent: world, child: peg::peg_link, "
                       f"X_PC: {{translation: [{PEG[0]}, {PEG[1]}, {PEG[2]}]}}}}}}")
    return LoadScenario(scenario_text=f"{{noise: {{kind: none}}, directives: [{directives}]}}")


@pytest.fixture(scope="module")
def detour():
    """(world with the peg, q_pre of the unload planned without it)."""
    free_world = TrialWorld(_scenario(False), Environment(0, (), table_geometry(LoadScenario())))
    nominal = run_trial(free_world, TARGET, GOAL, 0)
    assert nominal.success and len(nominal.arm_waypoints) == 3  # carry -> pre -> place: straight
    q_pre = nominal.arm_waypoints[1]
    world = TrialWorld(_scenario(True), free_world.environment)
    world.motion.set_base(world.q_full(GOAL))
    return world, q_pre


def _edge_free_fine(world, a, b, step=0.01) -> bool:
    """Our own dense check of an edge: every configuration ``step`` rad apart."""
    n = max(2, int(np.ceil(np.max(np.abs(b - a)) / step)) + 1)
    return all(world.checker.CheckConfigCollisionFree(world.q_full(GOAL, a + s * (b - a)))
               for s in np.linspace(0.0, 1.0, n))


def test_the_peg_blocks_the_straight_and_the_pan_first_paths(detour):
    world, q_pre = detour
    m = world.motion
    assert world.base_free(GOAL) and m.config_free(Q_CARRY) and m.config_free(q_pre)
    assert not m.edge_free(Q_CARRY, q_pre)
    assert not _edge_free_fine(world, Q_CARRY, q_pre)
    q_turn = Q_CARRY.copy()
    q_turn[0] = q_pre[0]
    assert not (m.config_free(q_turn) and m.path_free([Q_CARRY, q_turn, q_pre]))
    assert m.plan_simple(Q_CARRY, q_pre) is None
    assert m.plan(Q_CARRY, q_pre, seed=1, max_checks=0) is None  # no RRT: no path


def test_rrt_connect_detours_around_the_peg(detour):
    world, q_pre = detour
    path = world.motion.plan(Q_CARRY, q_pre, seed=1)
    assert path is not None and len(path) >= 3
    np.testing.assert_array_equal(path[0], Q_CARRY)
    np.testing.assert_array_equal(path[-1], q_pre)
    for a, b in zip(path[:-1], path[1:], strict=True):
        assert world.checker.CheckEdgeCollisionFree(world.q_full(GOAL, a), world.q_full(GOAL, b))
        assert _edge_free_fine(world, a, b)
    # Greedy shortcutting keeps only needed waypoints: no waypoint can be skipped.
    for i in range(len(path) - 2):
        for j in range(i + 2, len(path)):
            assert not world.motion.edge_free(path[i], path[j]), (i, j)
    # Deterministic for a seed, whatever ran before.
    world.motion.plan(Q_CARRY, q_pre, seed=7)
    again = world.motion.plan(Q_CARRY, q_pre, seed=1)
    assert len(again) == len(path) and all(np.array_equal(a, b) for a, b in zip(again, path,
                                                                              strict=True))


def test_arm_trajectory_timing_is_the_slowest_joint_at_the_scaled_limit():
    q0 = np.zeros(6)
    q1 = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    q2 = np.array([0.5, -1.0, 0.2, 0.0, 0.0, 3.0])
    traj = MakeArmTrajectory([q0, q1, q2], velocity_scale=0.5)
    # Segment 1: joint 0 moves 0.5 rad; segment 2: the slowest of 1.0 / (0.5 V1), 0.2 /
    # (0.5 V2) and 3.0 / (0.5 V5).
    t1 = 0.5 / (0.5 * V_MAX[0])
    t2 = max(1.0 / (0.5 * V_MAX[1]), 0.2 / (0.5 * V_MAX[2]), 3.0 / (0.5 * V_MAX[5]))
    np.testing.assert_allclose(traj.get_segment_times(), [0.0, t1, t1 + t2])
    np.testing.assert_allclose(traj.value(t1 / 2).ravel(), (q0 + q1) / 2)
    # A repeated waypoint still takes the minimum 1 ms.
    assert MakeArmTrajectory([q0, q0]).end_time() == pytest.approx(1e-3)
