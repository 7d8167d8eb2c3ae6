"""Executors for trial batches (the workers' per-process world cache is grop_drake.trials.cache).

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
  Use one thread per worker process: a Drake world is not thread-safe, so the world cache
  (:mod:`grop_drake.trials.cache`) keeps one world per thread and a multi-threaded worker
  would hold several.

Worker processes die with the process that made the executor, however it ends (``kill -9``
included; :func:`grop_drake.lifecycle.tie_to_parent`), and a :class:`KeyboardInterrupt` (Ctrl-C,
or SIGTERM under :func:`grop_drake.cli.run_main`) inside the ``with`` block kills the pool's
workers instead of waiting for their running calls.

Drake diagrams do not pickle, so work units carry plain data (the scenario as YAML text from
:func:`grop_drake.world.scenario_io.dump_scenario`, the environment as
``Environment.to_json()``) and
workers rebuild the world through :mod:`grop_drake.trials.cache`'s per-process cache, once per
process (per thread) and environment.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent import futures

from grop_drake import lifecycle
from grop_drake.errors import UserError

EXECUTOR_KINDS = ("process", "dask", "serial")
#: Seconds to wait for a Dask scheduler to accept a connection before giving up.
SCHEDULER_CONNECT_TIMEOUT = 5.0


class ExecutorError(UserError, RuntimeError):
    """An executor that cannot be made (a missing package, an unreachable scheduler)."""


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
        ExecutorError: ``dask`` without ``dask[distributed]`` installed, or an unreachable
            scheduler.

    On leaving the block the executor is shut down, waiting for running calls; if the block
    raised, queued calls are cancelled first, and if it raised :class:`KeyboardInterrupt`
    (which includes :class:`grop_drake.lifecycle.Terminated`) the running calls are abandoned:
    ``process`` kills its workers, ``dask`` closes its LocalCluster without waiting.

    The workers of ``process`` and of a started LocalCluster are tied to this process
    (:func:`grop_drake.lifecycle.tie_to_parent`, before ``initializer``): they exit when it
    dies, even by SIGKILL. ``process`` starts all ``workers`` processes on entry, from the
    calling thread (on Linux a worker is killed when the thread that started it exits, and
    this thread outlives the block). Workers of a remote scheduler are left alone.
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
            initializer=_init_worker,
            initargs=(os.getpid(), _drake_log_level(), initializer, tuple(initargs)))
        try:
            _start_all_workers(executor, int(workers))
            yield executor
        except BaseException as e:
            if isinstance(e, KeyboardInterrupt):
                _kill_workers(executor)
            executor.shutdown(wait=True, cancel_futures=True)
            raise
        executor.shutdown(wait=True)
    else:
        with _dask_executor(int(workers), scheduler_address, initializer, initargs) as executor:
            yield executor


def _drake_log_level() -> int:
    """This process's level of Drake's logger (workers inherit it)."""
    import logging

    return logging.getLogger("drake").getEffectiveLevel()


def set_drake_log_level(level: int) -> None:
    """Sets Drake's logger level in this process (spdlog follows the Python logger)."""
    import logging

    import pydrake.common  # noqa: F401 - installs the "drake" logger that spdlog forwards to

    logging.getLogger("drake").setLevel(level)


def _init_worker(parent_pid: int, drake_log_level: int, initializer: Callable | None,
                 initargs: tuple) -> None:
    """Pool-worker initializer: tie to the parent, log like it, then the caller's
    initializer."""
    lifecycle.tie_to_parent(parent_pid)
    set_drake_log_level(drake_log_level)
    if initializer is not None:
        initializer(*initargs)


def _start_all_workers(executor: futures.ProcessPoolExecutor, workers: int) -> None:
    """Starts the pool's processes now, from this thread (spawn pools start them lazily from
    whichever thread submits; PR_SET_PDEATHSIG ties a worker to that thread)."""
    launch = getattr(executor, "_launch_processes", None)  # CPython 3.9+
    if launch is not None:
        with executor._shutdown_lock:
            launch()
        executor.submit(os.getpid)  # Starts the manager thread, which also stops them.
    else:  # Each submit starts one worker while none is idle.
        for _ in range(workers):
            executor.submit(os.getpid)


def _kill_workers(executor: futures.ProcessPoolExecutor) -> None:
    """SIGKILLs the pool's worker processes (their running calls are abandoned)."""
    kill = getattr(executor, "kill_workers", None)  # CPython 3.14+
    if kill is not None:
        kill()
        return
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            process.kill()


def _check_scheduler(address: str) -> None:
    """Fails fast (one line) when nothing listens at a ``tcp://host:port`` address."""
    import socket
    from urllib.parse import urlparse

    url = urlparse(address if "://" in address else f"tcp://{address}")
    if url.hostname is None or url.port is None:
        raise ExecutorError(f"--scheduler {address!r}: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((url.hostname, url.port),
                                      timeout=SCHEDULER_CONNECT_TIMEOUT):
            pass
    except OSError as e:
        raise ExecutorError(f"cannot reach the Dask scheduler at {address} ({e}); start one "
                            f"(dask scheduler) or drop --scheduler for a local cluster") from e


@contextlib.contextmanager
def _dask_executor(workers, address, initializer, initargs):
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:
        raise ExecutorError("--executor dask needs Dask: pip install 'grop_drake[dask]'") from e
    if address is not None:
        _check_scheduler(address)

    with contextlib.ExitStack() as stack:
        if address is None:
            # No dashboard: a fixed port would clash between concurrent runs.
            # The preload ties every worker process (restarted ones too) to this process.
            cluster = stack.enter_context(LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None, preload=["grop_drake.lifecycle"]))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(address))
        client.run(set_drake_log_level, _drake_log_level())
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
