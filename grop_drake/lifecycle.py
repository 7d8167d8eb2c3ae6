"""Process lifecycle: workers that die with their parent, and SIGTERM handled like Ctrl-C.

Two halves, one per side of a process pool:

* **Worker side**: :func:`tie_to_parent`, called once in every worker process that
  :func:`grop_drake.parallel.make_executor` starts (``process`` pools and the worker processes
  of a Dask ``LocalCluster``; not for ``serial``, nor for workers of a remote scheduler). The
  worker then exits when its parent is gone, whatever killed the parent (``kill -9``
  included):

  - on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker the moment
    the parent *thread that forked it* exits. ``make_executor`` therefore starts every pool
    worker up front from the thread that enters it (the main thread of the CLIs), and the
    pool is shut down before that thread can leave the ``with`` block;
  - everywhere (also Linux, as a second line): a daemon thread that blocks on
    ``multiprocessing.parent_process().sentinel`` (a pipe whose write end only the parent
    holds, so it reads EOF when the parent dies) and then checks ``os.getppid()``; without a
    sentinel it polls ``os.getppid()`` once a second. It calls ``os._exit(1)``. This is
    the only mechanism on macOS. A thread needs the GIL, so there a worker busy in a long
    C++ call that holds the GIL exits when that call returns (PDEATHSIG has no such limit).
    On Linux the thread's OS-level name is ``grop-watch`` (``ps -L``,
    ``/proc/PID/task/*/comm``): it marks a tied process.

  A worker is tied once its start-up (the imports of a spawn child) is over; a parent that
  dies before that leaves the worker running until its imports finish, and then it exits
  at once (its parent pid is no longer ``parent_pid``).

  The ``multiprocessing`` resource tracker needs nothing: it reads a pipe that the parent and
  every worker hold open and exits at EOF, i.e. once the parent and the workers are gone
  (measured: within ~1 s of the last of them).

* **Main-process side**: :func:`handle_termination`, a decorator for a CLI ``main()``. During
  the call SIGTERM (what ``timeout``, SLURM and Kubernetes send) raises :class:`Terminated`
  in the main thread, a subclass of :class:`KeyboardInterrupt`, so every ``except
  KeyboardInterrupt`` and every ``with make_executor(...)`` treats it exactly like Ctrl-C
  (``except Exception`` does not swallow it). Work already written stays written (the stores
  are append-only / atomic), running pool calls are abandoned (their workers are killed),
  one line goes to stderr, and ``main`` returns the exit status:

  =========  ===========================================
  status     meaning
  =========  ===========================================
  130        interrupted by SIGINT (Ctrl-C): 128 + 2
  143        terminated by SIGTERM: 128 + 15
  =========  ===========================================

  The handler is installed for the duration of the call only (main thread only; from any
  other thread the call runs unchanged) and is one-shot: a second SIGTERM while the first is
  being handled gets the default action and ends the process at once (the workers still die
  with it). Other signals (SIGHUP, SIGQUIT) keep their default action: the process dies
  and the workers die with it.

Wiring a CLI is one line::

    @handle_termination
    def main(argv=None) -> int:
        ...

A ``main`` that wants its own message catches ``KeyboardInterrupt as e`` itself and returns
``exit_status(e)``, with :func:`describe` for the first words of the message.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["Terminated", "describe", "exit_status", "handle_termination", "sigterm_raises",
           "tie_to_parent"]

# The message :func:`handle_termination` prints after the reason ("terminated (SIGTERM)").
RESUME_HINT = "finished work is kept: rerun the same command with --resume to continue"

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_PR_SET_NAME = 15
#: Name of the watcher thread (also its OS-level name on Linux) of a tied process.
WATCH_THREAD_NAME = "grop-watch"
_POLL_S = 1.0


class Terminated(KeyboardInterrupt):
    """Raised in the main thread when a handled termination signal (SIGTERM) arrives.

    A :class:`KeyboardInterrupt`, so code that cleans up after Ctrl-C does the same here.

    Attributes:
        signum: The signal number.
    """

    def __init__(self, signum: int = signal.SIGTERM):
        self.signum = int(signum)
        super().__init__(f"terminated by {signal.Signals(self.signum).name}")


def exit_status(exc: BaseException) -> int:
    """The process exit status for an interruption: ``128 + signal`` (SIGTERM 143, SIGINT 130)."""
    if isinstance(exc, Terminated):
        return 128 + exc.signum
    return 128 + int(signal.SIGINT)


def describe(exc: BaseException) -> str:
    """``"terminated (SIGTERM)"`` or ``"interrupted (SIGINT)"``: the start of a stop message."""
    if isinstance(exc, Terminated):
        return f"terminated ({signal.Signals(exc.signum).name})"
    return "interrupted (SIGINT)"


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` in the main thread inside the block (one-shot)."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal.signal only works in the main thread; leave signals alone.
        return

    def handler(signum, frame):
        # One-shot: a second SIGTERM during the clean-up ends the process at once.
        signal.signal(signum, signal.SIG_DFL)
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def handle_termination(main: Callable[..., int]) -> Callable[..., int]:
    """Decorates a CLI ``main``: SIGTERM and SIGINT stop it cleanly with a documented status.

    While the decorated function runs, SIGTERM raises :class:`Terminated` (a
    :class:`KeyboardInterrupt`) in the main thread. A :class:`KeyboardInterrupt` that leaves
    ``main`` (Ctrl-C or SIGTERM) is turned into one line on stderr, ``"<describe(e)>:
    finished work is kept: rerun the same command to resume"``, and the return value
    :func:`exit_status` (130 SIGINT, 143 SIGTERM) instead of a traceback.
    """

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        with sigterm_raises():
            try:
                return main(*args, **kwargs)
            except KeyboardInterrupt as e:
                print(f"{describe(e)}: {RESUME_HINT}", file=sys.stderr, flush=True)
                return exit_status(e)

    return wrapper


# ---------------------------------------------------------------------------------- workers
def tie_to_parent(parent_pid: int | None = None) -> None:
    """Makes this (worker) process exit when its parent process is gone.

    Call it once, early, from the worker's main thread (a pool initializer, a Dask preload).
    See the module docstring for how; it is idempotent and never raises.

    Args:
        parent_pid: The pid of the process whose death should end this one; by default
            ``multiprocessing.parent_process()``'s, or ``os.getppid()``. If this process's
            parent is already another process (the parent died before this call), it exits
            at once.
    """
    global _TIED
    if _TIED:
        return
    parent = multiprocessing.parent_process()
    if parent_pid is None:
        parent_pid = parent.pid if parent is not None else os.getppid()
    _set_parent_death_signal()
    if _parent_gone(parent_pid):  # Died before the prctl: nobody will signal us.
        os._exit(1)
    sentinel = getattr(parent, "sentinel", None) if parent is not None and \
        parent.pid == parent_pid else None
    started = threading.Event()
    threading.Thread(target=_watch_parent, args=(parent_pid, sentinel, started), daemon=True,
                     name=WATCH_THREAD_NAME).start()
    started.wait(5.0)
    _TIED = True


_TIED = False


def _prctl(option: int, arg) -> bool:
    """Linux ``prctl(option, arg, 0, 0, 0) == 0``; False elsewhere or on failure."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(option, arg, 0, 0, 0) == 0
    except (OSError, AttributeError, TypeError):
        return False


def _set_parent_death_signal() -> bool:
    """Linux: SIGKILL this process when the thread that forked it exits. False elsewhere."""
    return _prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))


def _parent_gone(parent_pid: int) -> bool:
    # POSIX reparents an orphan (to init or a subreaper), so its ppid changes. Windows does
    # not reparent; there the sentinel alone decides.
    return sys.platform != "win32" and os.getppid() != parent_pid


def _watch_parent(parent_pid: int, sentinel, started: threading.Event) -> None:
    # The OS thread name (Linux: /proc/PID/task/TID/comm, `ps -L`) shows a tied process.
    _prctl(_PR_SET_NAME, WATCH_THREAD_NAME.encode())
    started.set()
    if sentinel is not None:
        with contextlib.suppress(OSError, ValueError):
            multiprocessing.connection.wait([sentinel])
            if sys.platform == "win32" or _parent_gone(parent_pid):
                os._exit(1)
    # No sentinel, or it became readable while the parent lives (someone closed it): poll.
    while not _parent_gone(parent_pid):
        time.sleep(_POLL_S)
    os._exit(1)


def dask_setup(worker=None) -> None:
    """Dask preload hook (``LocalCluster(preload=["grop_drake.lifecycle"])``): runs
    :func:`tie_to_parent` in each worker process the cluster's nannies start."""
    tie_to_parent()
