"""The trial simulator: determinism, every failure reason, fast vs reference, bad input."""

import dataclasses

import numpy as np
import pytest

from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.trials.trial import (
    FailureReason,
    TrialWorld,
    cached_trial,
    facing_heading,
    run_trial,
)
from grop_drake.world.navigation import NavigationError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment, sample_targets
from grop_drake.world.tables import table_geometry


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


@pytest.fixture(scope="module")
def world(scenario):
    return TrialWorld(scenario, make_environment(scenario, 1))


def _goal(xy, target):
    return np.array([xy[0], xy[1], facing_heading(xy, target)])


def test_cached_trial_is_run_trial_memoised_per_world_and_arguments(scenario, world):
    target = np.array([0.3, -0.2, 0.75])
    goal = _goal([0.3, -0.95], target)
    world.trial_cache.clear()
    a = cached_trial(world, target, goal, (4, 5))
    assert cached_trial(world, target, goal, (4, 5)) is a  # memoised
    fresh = run_trial(world, target, goal, (4, 5))
    assert (a.success, a.reason) == (fresh.success, fresh.reason)
    assert np.array_equal(a.landed, fresh.landed)
    # Every argument is part of the key: another seed, start or noise is another trial.
    assert cached_trial(world, target, goal, (4, 6)) is not a
    assert not np.array_equal(cached_trial(world, target, goal, (4, 6)).landed, a.landed)
    exact = cached_trial(world, target, goal, (4, 5), noise=False)
    assert np.array_equal(exact.landed, goal) and exact is not a
    assert cached_trial(world, target, goal, (4, 5), start=goal) is not a
    assert len(world.trial_cache) == 4


def test_trial_is_a_pure_function_of_its_inputs(scenario, world):
    target = np.array([0.3, -0.2, 0.75])
    goal = _goal([0.3, -0.95], target)
    a = run_trial(world, target, goal, (1, 2, 3))
    other = TrialWorld(scenario, make_environment(scenario, 1))
    run_trial(other, target, _goal([0.5, -1.0], target), 99)  # unrelated history
    b = run_trial(other, target, goal, (1, 2, 3))
    assert a.success == b.success and a.reason == b.reason
    assert np.array_equal(a.landed, b.landed)
    if a.success:
        assert np.array_equal(a.arm_waypoints, b.arm_waypoints)
    c = run_trial(world, target, goal, (1, 2, 4))
    assert not np.array_equal(a.landed, c.landed)


def test_success_produces_a_timed_collision_free_motion(world):
    target = np.array([0.3, -0.25, 0.75])
    outcomes = [run_trial(world, target, _goal([0.3, -0.95], target), k) for k in range(10)]
    ok = [o for o in outcomes if o.success]
    assert ok, [o.reason for o in outcomes]
    o = ok[0]
    assert o.reason == FailureReason.NONE
    assert np.linalg.norm(o.placed[:2] - target[:2]) <= 0.1 + 1e-9
    traj = o.arm_trajectory()
    assert traj.end_time() == pytest.approx(o.arm_duration) and o.arm_duration > 0
    world.motion.set_base(world.q_full(o.landed))
    for t in np.linspace(traj.start_time(), traj.end_time(), 40):
        assert world.motion.config_free(traj.value(t).ravel())
    # The TCP of the final configuration is over the placement point, pointing down.
    from grop_drake.manipulation.ur5e_ik import fk_tcp
    from grop_drake.trials.trial import X_WBase

    X_W0 = X_WBase(o.landed).multiply(world.X_BaseArm)
    X_0T = fk_tcp(o.arm_waypoints[-1])
    p_W = X_W0.multiply(X_0T[:3, 3])
    assert np.allclose(p_W, o.placed, atol=1e-6)
    assert np.allclose(X_W0.rotation().matrix() @ X_0T[:3, 2], [0, 0, -1], atol=1e-6)
    assert np.isfinite(o.nav_distance) and o.nav_duration(0.6) > 0


def test_navigation_blocked_inside_the_table_and_behind_walls(world):
    target = np.array([0.0, 0.0, 0.75])
    o = run_trial(world, target, np.array([0.0, 0.0, 0.0]), 0)
    assert o.reason == FailureReason.NAVIGATION_BLOCKED and not o.success


def test_base_collision_after_noisy_landing(world):
    target = np.array([0.0, -0.3, 0.75])
    # Facing the table with the bumper 1 cm from its edge (no chair there in env 1): noise
    # often pushes it in.
    goal = np.array([0.0, -0.45 - 0.295 - 0.01, np.pi / 2])
    assert world.base_free(goal)
    reasons = {run_trial(world, target, goal, k).reason for k in range(20)}
    assert FailureReason.BASE_COLLISION in reasons


def test_unreachable_when_standing_too_far(scenario):
    s = dataclasses.replace(scenario, noise=dataclasses.replace(scenario.noise, kind="none"))
    world = TrialWorld(s, make_environment(s, 1))
    target = np.array([0.3, -0.3, 0.75])
    o = run_trial(world, target, _goal([0.3, -1.9], target), 0)
    assert o.reason == FailureReason.UNREACHABLE


def test_the_unload_tolerance_lets_a_slightly_far_target_succeed():
    """Standing 0.94 m behind a target (no noise, no chairs), the arm cannot place at y itself
    but can 0.095 m closer to its shoulder, inside the 0.1 m tolerance disc; without the
    tolerance the same trial is UNREACHABLE."""
    from grop_drake.trials.trial import X_WBase
    from grop_drake.world.scene import Environment

    exact = LoadScenario(scenario_text="{noise: {kind: none}}")
    strict = LoadScenario(scenario_text="{noise: {kind: none}, "
                                        "manipulation: {unload_tolerance: 0.0}}")
    env = Environment(seed=0, chairs=(), table=table_geometry(exact))
    target = np.array([0.0, -0.3, 0.75])
    goal = np.array([0.0, -1.24, np.pi / 2])
    world = TrialWorld(exact, env)
    o = run_trial(world, target, goal, 0)
    assert o.success, o.reason
    shoulder = X_WBase(goal).multiply(world.X_BaseArm).translation()
    toward = (shoulder[:2] - target[:2]) / np.linalg.norm(shoulder[:2] - target[:2])
    np.testing.assert_allclose(o.placed[:2], target[:2] + 0.95 * 0.1 * toward, atol=1e-9)
    assert o.placed[2] == pytest.approx(0.75 + 0.10)  # table top + place height
    assert run_trial(TrialWorld(strict, env), target, goal, 0).reason == \
        FailureReason.UNREACHABLE


@pytest.mark.slow
def test_no_motion_when_the_carried_gripper_is_caged():
    """Four short pegs box the carried gripper in horizontally (1 cm clearance): the carry
    and unload poses are both collision-free, but no arm motion connects them."""
    from grop_drake.manipulation.ur5e_ik import fk_tcp
    from grop_drake.trials.trial import X_WBase
    from grop_drake.world.robot import Q_CARRY
    from grop_drake.world.scene import Environment

    env = Environment(seed=0, chairs=(), table=table_geometry(LoadScenario()))
    plain = LoadScenario(scenario_text="{noise: {kind: none}}")
    goal = np.array([0.0, -0.95, np.pi / 2])
    X_W0 = X_WBase(goal).multiply(TrialWorld(plain, env).X_BaseArm)
    p = X_W0.multiply(fk_tcp(Q_CARRY)[:3, 3])
    pegs = "".join(
        f", {{add_model: {{name: peg{i}, file: 'package://grop_drake/peg.sdf'}}}}, "
        f"{{add_weld: {{parent: world, child: peg{i}::peg_link, "
        f"X_PC: {{translation: [{p[0] + dx}, {p[1] + dy}, 0.48]}}}}}}"
        for i, (dx, dy) in enumerate([(0.115, 0), (-0.115, 0), (0, 0.115), (0, -0.115)]))
    caged = LoadScenario(scenario_text=(
        "{noise: {kind: none}, directives: [{add_directives: "
        "{file: 'package://grop_drake/banquet_hall.dmd.yaml'}}" + pegs + "]}"))
    world = TrialWorld(caged, env)
    assert world.base_free(goal)
    target = np.array([0.0, -0.3, 0.75])
    assert run_trial(TrialWorld(plain, env), target, goal, 0).success
    assert run_trial(world, target, goal, 0).reason == FailureReason.NO_MOTION


def test_fast_path_agrees_with_drake_ik_reference(scenario, world):
    _, grid = geometry_from_scenario(scenario)
    target = sample_targets(world.scenario, world.environment, 1, 3)[0]
    cells = grid.cell_positions(target).reshape(-1, 2)
    rng = np.random.default_rng(0)
    # Sample mostly cells near the reachable band, where the two paths could disagree.
    d = np.linalg.norm(cells - target[:2], axis=1)
    idx = rng.choice(np.flatnonzero((d > 0.4) & (d < 1.1)), 10, replace=False)
    agree = sum(run_trial(world, target, _goal(cells[i], target), i).success
                == run_trial(world, target, _goal(cells[i], target), i,
                            ik_mode="reference").success for i in idx)
    assert agree >= 9


@pytest.mark.parametrize("target, goal, error, match", [
    ([0.0, 2.0], [0.0, -1.0, 0.0], ValueError, "off the table"),
    ([np.nan, 0.0], [0.0, -1.0, 0.0], ValueError, "NaN"),
    ([0.0, 0.0], [np.inf, -1.0, 0.0], NavigationError, "finite"),
    ([0.0, 0.0], [0.0, -1.0, np.nan], NavigationError, "finite"),
    ([0.0, 0.0], [40.0, -1.0, 0.0], NavigationError, "outside the map"),
])
def test_bad_trial_input(world, target, goal, error, match):
    with pytest.raises(error, match=match):
        run_trial(world, target, goal, 0)
