"""Executing task-motion plans: noisy landings, unload outcomes, accounting, determinism."""

import dataclasses

import numpy as np
import pytest

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FixedEvaluator, GroundTruthEvaluator
from grop_drake.planning.execution import execute_plan
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.trial import TrialWorld, run_trial
from grop_drake.world.navigation import NavigationError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def setup():
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    world = TrialWorld(scenario, env)
    geometry = LocationGeometry(world, TARGETS)
    evaluator = GroundTruthEvaluator(world, trials=2, seed=1)
    grop = Grop(evaluator, CostModel.from_scenario(scenario), seed=0)
    result = grop.plan(TaskDescription.for_targets(tuple(TARGETS)), geometry)
    return scenario, env, world, geometry, result


def test_execution_follows_the_plan_and_accounts_for_every_action(setup):
    scenario, _, world, _, result = setup
    ex = execute_plan(world, result, seed=0)
    pairs = result.best.scored.pairs
    assert len(ex.actions) == len(pairs) == 6
    assert ex.method == "grop"
    for a, ps in zip(ex.actions, pairs, strict=True):
        assert a.pair is ps.pair
        assert a.predicted_feasibility == ps.feasibility
        assert a.predicted_cost == pytest.approx(ps.cost)
    loads = [a for a in ex.actions if not a.is_unload]
    assert all(a.success and a.reason == "assumed" for a in loads)
    assert np.allclose(loads[-1].end_pose, scenario.loading_poses["south"])
    # Each pair starts where the previous one ended; the first at the robot's start.
    assert np.allclose(ex.actions[0].start, world.start)
    for prev, nxt in zip(ex.actions, ex.actions[1:], strict=False):
        assert np.allclose(nxt.start, prev.end_pose)
    seats = ex.seats
    assert set(seats) == set(TARGETS)
    assert ex.completion_rate == pytest.approx(np.mean(list(seats.values())))
    assert ex.total_time == pytest.approx(
        sum(a.nav_distance for a in ex.actions) / scenario.navigation.velocity
        + sum(a.arm_duration for a in ex.actions))
    for a in ex.unloads:
        assert a.success == (a.reason == "ok")
        if a.success:
            assert np.linalg.norm(a.placed[:2] - a.target[:2]) <= 0.1 + 1e-9
            assert a.arm_duration > 0 and a.arm_waypoints is not None
        else:
            assert a.placed is None and a.arm_duration == 0.0
    assert "completion" in ex.table() and repr(ex).startswith("ExecutionResult(grop")


def test_execution_is_deterministic_for_a_seed(setup):
    _, _, world, _, result = setup
    a = execute_plan(world, result, seed=3)
    b = execute_plan(world, result, seed=3)
    assert [x.reason for x in a.actions] == [x.reason for x in b.actions]
    assert all(np.array_equal(x.landed, y.landed) for x, y in zip(a.actions, b.actions,
                                                                   strict=True))
    c = execute_plan(world, result, seed=4)
    assert any(not np.array_equal(x.landed, y.landed) for x, y in zip(a.unloads, c.unloads,
                                                                       strict=True))


def test_a_failed_unload_leaves_the_seat_unset_and_the_robot_continues(setup):
    _, _, world, geometry, result = setup
    scored = result.best.scored
    pairs = list(scored.pairs)
    first = next(i for i, p in enumerate(pairs) if p.is_unload)
    # Aim the first unload at a free pose that is far out of reach of its target.
    t = pairs[first].target
    region = geometry.region(Location.near(pairs[first].pair.manipulate.target,
                                           pairs[first].pair.location.side))
    far = region.poses[np.argmax(np.linalg.norm(region.xy - t[:2], axis=1))]
    pairs[first] = dataclasses.replace(pairs[first], goal=np.array(far))
    # And leave the last unload without any goal.
    pairs[-1] = dataclasses.replace(pairs[-1], goal=None)
    broken = dataclasses.replace(scored, pairs=tuple(pairs))
    ex = execute_plan(world, broken, seed=0)
    assert len(ex.actions) == 6
    assert not ex.actions[first].success and ex.actions[first].reason != "ok"
    assert ex.actions[-1].reason == "no_goal" and not ex.actions[-1].success
    assert ex.actions[-1].nav_distance == 0.0
    assert not ex.seats[pairs[first].pair.manipulate.target]
    # The middle unload was still executed.
    assert ex.actions[first + 1].reason != "no_goal"
    assert ex.completion_rate == pytest.approx(sum(ex.seats.values()) / 3)


def test_without_noise_execution_matches_the_planned_unloads(setup):
    scenario, env, _, _, _ = setup
    exact = LoadScenario(scenario_name="banquet_no_noise")
    world = TrialWorld(exact, env)
    geometry = LocationGeometry(world, TARGETS)
    image_geometry, grid = geometry_from_scenario(exact)
    # Heatmaps that are 1 at the cells where a nominal unload succeeds (oracle, noise-free).
    from grop_drake.planning.costs import NominalUnloads

    nominal = NominalUnloads(world)
    maps = []
    for name in TARGETS:
        t = geometry.target_position(name)
        label = np.zeros(grid.shape)
        for side in ("south", "north"):
            region = geometry.region(Location.near(name, side))
            for (r, c), pose in zip(region.cells, region.poses, strict=True):
                label[r, c] = float(nominal(t, pose).success)
        maps.append(Heatmap.from_label_grid(label, grid, image_geometry, t))
    grop = Grop(FixedEvaluator(maps), CostModel.from_scenario(exact))
    result = grop.plan(TaskDescription.for_targets(tuple(TARGETS)), geometry)
    planned = [arm.success for arm in result.best.arm_motions if arm is not None]
    ex = execute_plan(world, result, seed=0)
    assert [a.success for a in ex.unloads] == planned
    assert ex.completion_rate == pytest.approx(np.mean(planned))
    assert ex.completion_rate > 0
    for a, arm in zip(ex.unloads, [m for m in result.best.arm_motions if m is not None],
                      strict=True):
        assert np.allclose(a.landed, a.goal)  # exact landing
        if a.success:
            assert a.arm_duration == pytest.approx(arm.arm_duration)


def test_episode_timeline_replays_every_action(setup):
    from grop_drake.visualization.episode import episode_timeline

    _, _, world, _, result = setup
    ex = execute_plan(world, result, seed=0)
    timeline = episode_timeline(ex, world.start)
    times = np.asarray(timeline.times)
    assert np.all(np.diff(times) >= 0)
    assert np.allclose(timeline.base[0], world.start)
    assert np.allclose(timeline.base[-1], ex.actions[-1].end_pose)
    # At least the driving and the arm motions are in it.
    assert timeline.end_time >= ex.nav_distance / ex.velocity + sum(
        a.arm_duration for a in ex.unloads)
    for a in ex.unloads:  # every noisy landing is visited
        assert any(np.allclose(b, a.landed) for b in timeline.base)


# ------------------------------------------------------------- NavigationError on the way
OFF_MAP = np.array([40.0, -1.0, 0.0])  # outside the room: run_trial raises NavigationError


def _with_goal(scored, index, goal):
    pairs = list(scored.pairs)
    pairs[index] = dataclasses.replace(pairs[index], goal=np.array(goal, dtype=float))
    return dataclasses.replace(scored, pairs=tuple(pairs))


def test_a_navigation_error_blocks_that_unload_only(setup):
    _, _, world, _, result = setup
    scored = result.best.scored
    first = next(i for i, p in enumerate(scored.pairs) if p.is_unload)
    with pytest.raises(NavigationError, match="outside the map"):
        run_trial(world, scored.pairs[first].target, OFF_MAP, (0, first))
    ex = execute_plan(world, _with_goal(scored, first, OFF_MAP), seed=0)
    ref = execute_plan(world, scored, seed=0)
    a = ex.actions[first]
    assert a.reason == "navigation_blocked" and not a.success
    assert a.nav_distance == 0.0 and a.arm_duration == 0.0 and a.placed is None
    # The robot did not move: it landed and ends where it started, and goes on from there.
    assert np.array_equal(a.landed, a.start) and np.array_equal(a.end_pose, a.start)
    assert np.array_equal(ex.actions[first + 1].start, a.start)
    assert np.array_equal(a.start, ref.actions[first].start)
    assert not ex.seats[a.target_name]
    # Everything before it is the unmodified run; every later pair was still executed.
    for x, y in zip(ex.actions[:first], ref.actions[:first], strict=True):
        assert x.reason == y.reason and np.array_equal(x.end_pose, y.end_pose)
    assert all(x.reason != "not_executed" for x in ex.actions[first + 1:])
    assert ex.nav_distance == pytest.approx(sum(x.nav_distance for x in ex.actions))


def test_closed_loop_replans_from_where_a_navigation_error_left_the_robot(setup):
    from grop_drake.planning.evaluators import UniformEvaluator
    from grop_drake.planning.replanning import ClosedLoopGrop

    scenario, _, world, _, _ = setup
    blocked = []

    class FirstUnloadOffTheMap:
        """The round's planner, except that round 0's first unload goal is off the map."""

        def __init__(self, grop):
            self.grop = grop

        def plan(self, task, geometry):
            result = self.grop.plan(task, geometry)
            if blocked:
                return result
            best = result.ranked[0]
            i = next(k for k, p in enumerate(best.pairs) if p.is_unload)
            blocked.append(best.pairs[i].pair.manipulate.target)
            return dataclasses.replace(result, ranked=(_with_goal(best, i, OFF_MAP),
                                                       *result.ranked[1:]))

    class Loop(ClosedLoopGrop):
        def planner(self, seed, evaluator):
            return FirstUnloadOffTheMap(super().planner(seed, evaluator))

    loop = Loop(PlannerConfig(), CostModel.from_scenario(scenario), seed=0, max_retries=1)
    res = loop.run(world, UniformEvaluator.from_scenario(0.6, scenario),
                   TaskDescription.for_targets(tuple(TARGETS)), TARGETS, 5)
    (target,) = blocked
    first = res.rounds[0].executed[-1]
    assert first.reason == "navigation_blocked" and first.target_name == target
    assert np.array_equal(first.end_pose, first.start)
    # Round 1 plans from that pose, with the object still in hand and its goal kept ...
    assert np.array_equal(res.rounds[1].start, first.start)
    assert target in res.rounds[1].result.best_plan.summary()
    # ... and retries it once, with a goal on the map.
    tries = [a for a in res.unload_attempts if a.target_name == target]
    assert len(tries) == 2 and tries[1].reason != "navigation_blocked"
    assert world.occupancy.grid.inside(tries[1].goal[:2])
    assert len(res.rounds) == len(res.unload_attempts) <= 6
    assert all(sum(a.target_name == t for a in res.unload_attempts) <= 2 for t in TARGETS)
    assert res.seats[target] == tries[1].success
    assert res.completion_rate == pytest.approx(sum(res.seats.values()) / 3)
