"""The per-process cache of Drake worlds that workers use (one per thread and environment).

Drake diagrams do not pickle, so work units carry plain data (the scenario as YAML text from
:func:`grop_drake.world.scenario_io.dump_scenario`, the environment as
``Environment.to_json()``) and
workers rebuild the :class:`~grop_drake.trials.TrialWorld` and the
:class:`~grop_drake.world.camera.TopDownRenderer` here, once per process (per thread) and
environment. A Drake world is not thread-safe, so the cache is thread-local: run one thread
per worker process.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections import OrderedDict
from collections.abc import Iterable

from grop_drake.trials.trial import TrialWorld
from grop_drake.world.camera import TopDownRenderer
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import scenario_from_yaml
from grop_drake.world.scene import Environment

__all__ = ["cached_renderer", "cached_scenario", "cached_trial_world", "warm_worlds"]


class _WorldCache(threading.local):
    """Recently used worlds of this thread, keyed by (kind, scenario sha, environment json)."""

    def __init__(self, maxsize: int = 4):
        self.maxsize = maxsize
        self.entries: OrderedDict = OrderedDict()
        self.scenarios: dict[str, Scenario] = {}


_CACHE = _WorldCache()


def cached_scenario(scenario_yaml: str) -> Scenario:
    """:func:`grop_drake.world.scenario_io.scenario_from_yaml`, cached in this process (thread).

    Raises:
        ScenarioError: on YAML that does not parse as a Scenario or is inconsistent.
    """
    key = _sha256(scenario_yaml)
    scenario = _CACHE.scenarios.get(key)
    if scenario is None:
        scenario = scenario_from_yaml(scenario_yaml)
        _CACHE.scenarios = {key: scenario}  # One study at a time; keep the last only.
    return scenario


def cached_trial_world(scenario_yaml: str, environment_json: str):
    """This process's :class:`~grop_drake.trials.TrialWorld` for the scenario and environment."""
    return _cached("trial", scenario_yaml, environment_json, TrialWorld)


def cached_renderer(scenario_yaml: str, environment_json: str):
    """This process's :class:`~grop_drake.world.camera.TopDownRenderer` for the environment."""
    return _cached("render", scenario_yaml, environment_json, TopDownRenderer)


def warm_worlds(scenario_yaml: str, environment_jsons: Iterable[str], render: bool = False):
    """Builds (and caches) the worlds of the given environments; an executor initializer."""
    for env_json in environment_jsons:
        cached_trial_world(scenario_yaml, env_json)
        if render:
            cached_renderer(scenario_yaml, env_json)


def _cached(kind: str, scenario_yaml: str, environment_json: str, factory):
    key = (kind, _sha256(scenario_yaml), environment_json)
    entries = _CACHE.entries
    if key in entries:
        entries.move_to_end(key)
        return entries[key]
    scenario = cached_scenario(scenario_yaml)
    environment = Environment.from_dict(json.loads(environment_json))
    value = factory(scenario, environment)
    entries[key] = value
    # Keep `maxsize` environments' worth of each kind (a world and a renderer per env).
    while sum(k[0] == kind for k in entries) > _CACHE.maxsize:
        oldest = next(k for k in entries if k[0] == kind)
        del entries[oldest]
    return value


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()
