"""Tests of grop_drake.parallel: executors, grouped submission and the world cache."""

import math
import operator
from concurrent import futures

import pytest

from grop_drake.parallel import (
    CachedRenderer,
    CachedTrialWorld,
    EnvironmentJson,
    MakeExecutor,
    MapGrouped,
    ScenarioFromYaml,
    SerialExecutor,
)
from grop_drake.scenario import (
    DumpScenario,
    LoadScenario,
    ScenarioError,
    ScenarioFingerprint,
)
from grop_drake.scene import MakeEnvironment


def test_serial_executor_delivers_results_and_errors():
    with MakeExecutor("serial") as ex:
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
    with pytest.raises(ValueError), MakeExecutor(kind, workers):
        pass


def test_initializer_runs_in_serial_executor():
    seen = []
    with MakeExecutor("serial", initializer=seen.append, initargs=(7,)):
        pass
    assert seen == [7]


@pytest.mark.parametrize("lanes", [1, 2, 3, 10])
def test_map_grouped_runs_every_item_once(lanes):
    items = list(range(-7, 6))
    got = dict(MapGrouped(SerialExecutor(), abs, items, lanes=lanes))
    assert got == {i: abs(v) for i, v in enumerate(items)}


def test_map_grouped_keeps_lanes_on_their_blocks():
    # With one call in flight per lane, lane 0 walks the first block in order and lane 1
    # the second; a dry lane steals from the far end.
    order = [i for i, _ in MapGrouped(SerialExecutor(), abs, list(range(6)), lanes=2)]
    assert sorted(order) == list(range(6))
    assert set(order[:2]) == {0, 3}


def test_map_grouped_on_a_spawn_pool_and_propagates_errors():
    with MakeExecutor("process", 2) as ex:
        assert dict(MapGrouped(ex, abs, [-1, -2, -3], lanes=2)) == {0: 1, 1: 2, 2: 3}
        with pytest.raises(ValueError, match="math domain"):
            list(MapGrouped(ex, math.log, [1.0, 0.0], lanes=2))


def test_scenario_yaml_round_trip_and_errors():
    scenario = LoadScenario(scenario_text="{noise: {sigma_xy: 0.05}}")
    text = DumpScenario(scenario)
    again = ScenarioFromYaml(text)
    assert ScenarioFingerprint(again) == ScenarioFingerprint(scenario)
    assert again.noise.sigma_xy == 0.05
    with pytest.raises(ScenarioError):
        ScenarioFromYaml("{noise: {no_such_key: 1}}")
    with pytest.raises(ScenarioError):
        ScenarioFromYaml("{noise: {kind: bogus}}")


def test_world_cache_builds_once_per_environment():
    scenario = LoadScenario()
    text = DumpScenario(scenario)
    a, b = (EnvironmentJson(MakeEnvironment(scenario, s)) for s in (11, 12))
    world = CachedTrialWorld(text, a)
    assert CachedTrialWorld(text, a) is world
    assert CachedTrialWorld(text, b) is not world
    assert CachedTrialWorld(text, a) is world
    renderer = CachedRenderer(text, a)
    assert CachedRenderer(text, a) is renderer
    assert world.environment == MakeEnvironment(scenario, 11)
