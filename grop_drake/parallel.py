"""Executors for trial batches, and the per-process cache of Drake worlds that workers use.

Every parallel entry point takes a plain :class:`concurrent.futures.Executor`, made by
:func:`make_executor`:

* ``serial``: runs each call in the calling process when it is submitted (debugging,
  profiling, tests);
* ``process``: a :class:`~concurrent.futures.ProcessPoolExecutor` with the ``spawn`` start
  method (Drake and VTK are not fork-safe);
* ``dask``: a Dask distributed cluster through ``Client.get_executor()``. Without an address a
  ``LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)`` is started; with
  one, the client connects to a running scheduler. On a cluster, start the scheduler and
  workers with the cluster's own tools and pass the address, e.g. SLURM (``pip install
  dask-jobqueue``; the scheduler lives in the Python process that made the cluster)::

      from dask_jobqueue import SLURMCluster
      cluster = SLURMCluster(cores=1, processes=1, memory="2GiB", walltime="01:00:00")
      cluster.scale(jobs=64)
      print(cluster.scheduler_address)  # then, while this process runs:
      # python -m experiments.collect_dataset --executor dask --workers 64 --scheduler ADDR

  or Kubernetes (``pip install dask-kubernetes``)::

      from dask_kubernetes.operator import KubeCluster
      cluster = KubeCluster(name="grop", image="<image with grop_drake>", n_workers=64)

  (or, in one script, ``with Client(cluster) as c: collect_dataset(..., c.get_executor(),
  lanes=64)``). Every worker needs the same grop_drake and Drake installed.
  Use one thread per worker process: a Drake world is not thread-safe, so the cache below
  keeps one world per thread and a multi-threaded worker would hold several.

Drake diagrams do not pickle, so work units carry plain data (the scenario as YAML text from
:func:`grop_drake.scenario.dump_scenario`, the environment as ``Environment.to_dict()`` JSON)
and workers rebuild the world through :func:`cached_trial_world` / :func:`cached_renderer`,
once per process (per thread) and environment.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent import futures

from pydrake.common.yaml import yaml_load_typed

from grop_drake.scenario import Scenario, ScenarioError
from grop_drake.scene import Environment

EXECUTOR_KINDS = ("process", "dask", "serial")


class SerialExecutor(futures.Executor):
    """An Executor that runs each call synchronously inside :meth:`submit`."""

    def __init__(self):
        self._shutdown = False

    def submit(self, fn, /, *args, **kwargs) -> futures.Future:
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future: futures.Future = futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as e:  # Delivered through the future, like a real executor.
            future.set_exception(e)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True


@contextlib.contextmanager
def make_executor(kind: str = "process", workers: int = 2, scheduler_address: str | None = None,
                 *, initializer: Callable | None = None,
                 initargs: tuple = ()) -> Iterator[futures.Executor]:
    """A context manager that yields a :class:`concurrent.futures.Executor`.

    Args:
        kind: ``process`` (spawn-based process pool), ``dask`` or ``serial``.
        workers: Worker processes (``process``; ``dask`` without an address). Ignored by
            ``serial``.
        scheduler_address: ``dask`` only: a running scheduler (``tcp://host:8786``); None
            starts a LocalCluster with ``workers`` single-threaded worker processes.
        initializer: Called as ``initializer(*initargs)`` once in every worker before it runs
            work (``serial``: once, here; ``dask``: on the workers present at start-up).
        initargs: Arguments of ``initializer``.

    Raises:
        ValueError: unknown kind or ``workers < 1``.
        ImportError: ``dask`` without ``dask[distributed]`` installed.

    On leaving the block the executor is shut down, waiting for running calls; if the block
    raised, queued calls are cancelled first.
    """
    if kind not in EXECUTOR_KINDS:
        raise ValueError(f"executor kind must be one of {EXECUTOR_KINDS}, got {kind!r}")
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if kind == "serial":
        if initializer is not None:
            initializer(*initargs)
        executor = SerialExecutor()
        yield executor
        executor.shutdown()
    elif kind == "process":
        executor = futures.ProcessPoolExecutor(
            max_workers=int(workers), mp_context=multiprocessing.get_context("spawn"),
            initializer=initializer, initargs=initargs)
        try:
            yield executor
        except BaseException:
            executor.shutdown(wait=True, cancel_futures=True)
            raise
        executor.shutdown(wait=True)
    else:
        with _dask_executor(int(workers), scheduler_address, initializer, initargs) as executor:
            yield executor


@contextlib.contextmanager
def _dask_executor(workers, address, initializer, initargs):
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if address is None:
            # No dashboard: a fixed port would clash between concurrent runs.
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(address))
        if initializer is not None:
            client.run(initializer, *initargs)
        executor = client.get_executor()
        try:
            yield executor
        except BaseException:
            executor.shutdown(wait=False)
            raise
        executor.shutdown(wait=True)


def map_grouped(executor: futures.Executor, fn: Callable, items: Sequence, *,
               lanes: int) -> Iterator[tuple[int, object]]:
    """``fn(item)`` for every item, yielded as ``(index, result)`` in completion order.

    The items should be sorted so that neighbours share a world (same environment). They are
    cut into ``lanes`` contiguous blocks and each lane keeps one call in flight, so with as
    many lanes as workers each worker walks its own block and builds each environment's world
    once, instead of every worker building every world. A lane that runs dry takes items from
    the far end of the longest remaining block (load balancing). Which worker runs what never
    changes results; this only saves world builds.

    Raises:
        Whatever a call raised (the remaining in-flight calls are left to the executor).
    """
    lanes = max(1, min(int(lanes), len(items)))
    bounds = [round(i * len(items) / lanes) for i in range(lanes + 1)]
    blocks = [list(range(bounds[i], bounds[i + 1])) for i in range(lanes)]
    in_flight: dict[futures.Future, tuple[int, int]] = {}

    def submit_next(lane: int) -> None:
        if blocks[lane]:
            index = blocks[lane].pop(0)
        else:
            donor = max(range(lanes), key=lambda b: len(blocks[b]))
            if not blocks[donor]:
                return
            index = blocks[donor].pop()
        in_flight[executor.submit(fn, items[index])] = (lane, index)

    for lane in range(lanes):
        submit_next(lane)
    while in_flight:
        done, _ = futures.wait(in_flight, return_when=futures.FIRST_COMPLETED)
        for future in done:
            lane, index = in_flight.pop(future)
            result = future.result()
            submit_next(lane)
            yield index, result


# ---------------------------------------------------------------------------------------------
# Per-process world cache (used inside workers).

class _WorldCache(threading.local):
    """Recently used worlds of this thread, keyed by (kind, scenario sha, environment json)."""

    def __init__(self, maxsize: int = 4):
        self.maxsize = maxsize
        self.entries: OrderedDict = OrderedDict()
        self.scenarios: dict[str, Scenario] = {}


_CACHE = _WorldCache()


def scenario_from_yaml(scenario_yaml: str) -> Scenario:
    """Parses YAML from :func:`~grop_drake.scenario.dump_scenario` (a complete scenario).

    Unlike ``LoadScenario(scenario_text=...)`` nothing is layered on the default file, so the
    worker sees exactly the parent's scenario.

    Raises:
        ScenarioError: on YAML that does not parse as a Scenario or is inconsistent.
    """
    key = _sha256(scenario_yaml)
    scenario = _CACHE.scenarios.get(key)
    if scenario is None:
        try:
            scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml).validate()
        except RuntimeError as e:
            raise ScenarioError(f"scenario YAML: {e}") from e
        _CACHE.scenarios = {key: scenario}  # One study at a time; keep the last only.
    return scenario


def cached_trial_world(scenario_yaml: str, environment_json: str):
    """This process's :class:`~grop_drake.trial.TrialWorld` for the scenario and environment."""
    from grop_drake.trial import TrialWorld

    return _cached("trial", scenario_yaml, environment_json, TrialWorld)


def cached_renderer(scenario_yaml: str, environment_json: str):
    """This process's :class:`~grop_drake.camera.TopDownRenderer` for the environment."""
    from grop_drake.camera import TopDownRenderer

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
    scenario = scenario_from_yaml(scenario_yaml)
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
