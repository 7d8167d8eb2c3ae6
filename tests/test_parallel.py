"""Tests of grop_drake.parallel: executors, grouped submission and the world cache."""

import math
import operator
from concurrent import futures

import pytest

from grop_drake.parallel import SerialExecutor, make_executor, map_grouped
from grop_drake.trials.cache import cached_renderer, cached_scenario, cached_trial_world
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario, dump_scenario, scenario_fingerprint
from grop_drake.world.scene import make_environment


def test_serial_executor_delivers_results_and_errors():
    with make_executor("serial") as ex:
        assert isinstance(ex, futures.Executor)
        assert ex.submit(operator.add, 2, 3).result() == 5
        failing = ex.submit(operator.truediv, 1, 0)
        with pytest.raises(ZeroDivisionError):
            failing.result()
        assert list(ex.map(abs, [-1, 2])) == [1, 2]
    with pytest.raises(RuntimeError):
        ex.submit(abs, 1)


@pytest.mark.parametrize("kind, workers", [("threads", 1), ("process", 0), ("serial", -1)])
def test_make_executor_rejects_bad_arguments(kind, workers):
    with pytest.raises(ValueError), make_executor(kind, workers):
        pass


def test_initializer_runs_in_serial_executor():
    seen = []
    with make_executor("serial", initializer=seen.append, initargs=(7,)):
        pass
    assert seen == [7]


@pytest.mark.parametrize("lanes", [1, 2, 3, 10])
def test_map_grouped_runs_every_item_once(lanes):
    items = list(range(-7, 6))
    got = dict(map_grouped(SerialExecutor(), abs, items, lanes=lanes))
    assert got == {i: abs(v) for i, v in enumerate(items)}


def test_map_grouped_keeps_lanes_on_their_blocks():
    # With one call in flight per lane, lane 0 walks the first block in order and lane 1
    # the second; a dry lane steals from the far end.
    order = [i for i, _ in map_grouped(SerialExecutor(), abs, list(range(6)), lanes=2)]
    assert sorted(order) == list(range(6))
    assert set(order[:2]) == {0, 3}


def test_map_grouped_on_a_spawn_pool_and_propagates_errors():
    with make_executor("process", 2) as ex:
        assert dict(map_grouped(ex, abs, [-1, -2, -3], lanes=2)) == {0: 1, 1: 2, 2: 3}
        with pytest.raises(ValueError, match="math domain"):
            list(map_grouped(ex, math.log, [1.0, 0.0], lanes=2))


def test_scenario_yaml_round_trip_and_errors():
    scenario = LoadScenario(scenario_text="{noise: {sigma_xy: 0.07}}")
    text = dump_scenario(scenario)
    again = cached_scenario(text)
    assert scenario_fingerprint(again) == scenario_fingerprint(scenario)
    assert again.noise.sigma_xy == 0.07
    with pytest.raises(ScenarioError):
        cached_scenario("{noise: {no_such_key: 1}}")
    with pytest.raises(ScenarioError):
        cached_scenario("{noise: {kind: bogus}}")


def test_world_cache_builds_once_per_environment():
    scenario = LoadScenario()
    text = dump_scenario(scenario)
    a, b = (make_environment(scenario, s).to_json() for s in (11, 12))
    world = cached_trial_world(text, a)
    assert cached_trial_world(text, a) is world
    assert cached_trial_world(text, b) is not world
    assert cached_trial_world(text, a) is world
    renderer = cached_renderer(text, a)
    assert cached_renderer(text, a) is renderer
    assert world.environment == make_environment(scenario, 11)
