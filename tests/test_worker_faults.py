"""No worker outlives its parent; SIGTERM stops the CLIs like Ctrl-C (issue 12, item 1).

The CLIs are started as subprocesses in a session of their own. The tests wait until the
workers exist and are tied to the parent (their ``grop-watch`` thread is visible in
``/proc/PID/task/*/comm``), kill the parent with -9 or -TERM, and then assert that nothing of
the session survives: neither the recorded children nor anything else whose session or
ancestry is the parent's (the multiprocessing resource tracker included).
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from grop_drake import lifecycle

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="walks /proc (Linux)")

ROOT = Path(__file__).resolve().parents[1]
COLLECT = ["--num_envs", "1", "--tasks_per_env", "4", "--grid", "4x2", "--trials", "2",
           "--workers", "2", "--quiet"]
GONE_S = 5.0  # Every descendant must be gone this long after the parent was killed.


# ------------------------------------------------------------------------------ /proc helpers
def _stat(pid: int) -> dict | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    f = text[text.rindex(")") + 2:].split()
    return {"state": f[0], "ppid": int(f[1]), "sid": int(f[3]), "start": int(f[19])}


def _processes() -> dict[int, dict]:
    out = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (st := _stat(int(name))) is not None and st["state"] != "Z":
            out[int(name)] = st
    return out


def _descendants(root: int) -> dict[int, dict]:
    """Live processes below ``root`` (by ancestry) or in its session (orphans keep that)."""
    procs = _processes()
    found = {p for p, st in procs.items() if st["sid"] == root and p != root}
    frontier = [root]
    while frontier:
        parent = frontier.pop()
        for p, st in procs.items():
            if st["ppid"] == parent and p not in found:
                found.add(p)
                frontier.append(p)
    return {p: procs[p] for p in found}


def _survivors(root: int, recorded: dict[int, dict]) -> dict[int, str]:
    alive = _descendants(root)
    for pid, st in recorded.items():  # Same pid and start time: the same process.
        now = _stat(pid)
        if now is not None and now["state"] != "Z" and now["start"] == st["start"]:
            alive[pid] = now
    return {p: _cmdline(p) for p in alive}


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
    except OSError:
        return "?"


def _tied(pid: int) -> bool:
    """Whether the process runs lifecycle.tie_to_parent's watcher thread."""
    for comm in Path(f"/proc/{pid}/task").glob("*/comm"):
        try:
            if comm.read_text().strip() == lifecycle.WATCH_THREAD_NAME:
                return True
        except OSError:
            pass
    return False


def _wait_for(predicate, timeout: float, what: str, proc: subprocess.Popen | None = None):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended (rc {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


# ------------------------------------------------------------------------------ fixtures
class _Runner:
    """Starts commands in new sessions; kills whatever of theirs is left at teardown."""

    def __init__(self, tmp_path: Path):
        self.tmp_path = tmp_path
        self.started: list[tuple[subprocess.Popen, dict]] = []

    def start(self, args: list[str], name: str) -> subprocess.Popen:
        env = dict(os.environ, DRAKE_ALLOW_NETWORK="meshcat:package_map",
                   PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
        # Files, not pipes: an orphan holding a pipe would also block the reader.
        err = open(self.tmp_path / f"{name}.err", "w")  # noqa: SIM115
        out = open(self.tmp_path / f"{name}.out", "w")  # noqa: SIM115
        proc = subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env, stdout=out,
                                stderr=err, stdin=subprocess.DEVNULL, start_new_session=True)
        err.close()
        out.close()
        self.started.append((proc, {}))
        return proc

    def record(self, proc: subprocess.Popen) -> dict[int, dict]:
        """The process's descendants now (kept for teardown and the survivor check)."""
        found = _descendants(proc.pid)
        for p, recorded in self.started:
            if p is proc:
                recorded.update(found)
        return found

    def cleanup(self) -> None:
        for proc, recorded in self.started:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            for pid in _survivors(proc.pid, recorded):
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)


@pytest.fixture
def runner(tmp_path):
    r = _Runner(tmp_path)
    yield r
    r.cleanup()


def _tied_workers(proc: subprocess.Popen, count: int):
    """``count`` tied worker processes below ``proc`` (the descendants), or None."""
    found = _descendants(proc.pid)
    tied = [p for p in found if _tied(p)]
    return found if len(tied) >= count else None


def _kill_and_check(runner: _Runner, proc: subprocess.Popen, sig: int, workers: int = 2,
                  exit_within: float = 15.0) -> tuple[int, float]:
    """Kills ``proc`` once its workers are recorded; asserts none survives. (rc, seconds)."""
    recorded = runner.record(proc)
    assert len([p for p in recorded if _tied(p)]) >= workers, recorded
    killed = time.monotonic()
    os.kill(proc.pid, sig)
    rc = proc.wait(timeout=exit_within)
    _wait_for(lambda: not _survivors(proc.pid, recorded), GONE_S,
             f"no descendant of {proc.pid} to survive: {_survivors(proc.pid, recorded)}")
    return rc, time.monotonic() - killed


def _shard_files(out: Path) -> list[str]:
    try:
        return [s["file"] for s in json.loads((out / "manifest.json").read_text())["shards"]]
    except (OSError, ValueError, KeyError):
        return []


# ------------------------------------------------------------------------ collect_dataset
def test_collect_kill9_leaves_no_worker(runner, tmp_path):
    proc = runner.start(["-m", "experiments.collect_dataset", "--out", str(tmp_path / "ds"),
                         *COLLECT], "collect")
    _wait_for(lambda: _tied_workers(proc, 2), 60, "2 tied workers", proc)
    recorded = runner.record(proc)
    assert any("resource_tracker" in _cmdline(p) for p in recorded), recorded
    rc, _ = _kill_and_check(runner, proc, signal.SIGKILL)
    assert rc == -signal.SIGKILL


@pytest.mark.slow
def test_collect_sigterm_exits_143_keeps_shards_and_resumes(runner, tmp_path):
    # Three environments with one task each on two workers: one worker does two of them and
    # builds a second world in between, so there are seconds between the first shards and
    # the last one (with one environment all four shards land within ~0.3 s).
    out = tmp_path / "ds"
    args = ["-m", "experiments.collect_dataset", "--out", str(out), *COLLECT, "--num_envs",
            "3", "--tasks_per_env", "1"]
    proc = runner.start(args, "collect")
    _wait_for(lambda: _shard_files(out), 90, "a finished shard", proc)
    _wait_for(lambda: _tied_workers(proc, 2), 30, "2 tied workers", proc)
    kept = _shard_files(out)
    before = {f: (out / f).read_bytes() for f in kept}
    rc, _ = _kill_and_check(runner, proc, signal.SIGTERM)
    assert rc == 143
    err = (tmp_path / "collect.err").read_text().splitlines()
    ours = [line for line in err if "SIGTERM" in line]
    assert ours == [f"terminated (SIGTERM): the shards listed in {out}/manifest.json are "
                    f"valid: rerun with --resume to continue"], err
    assert err[-1] == ours[0]
    assert set(_shard_files(out)) >= set(kept)
    kept = _shard_files(out)  # A shard may have landed before the signal was handled.
    before.update({f: (out / f).read_bytes() for f in kept if f not in before})
    assert len(kept) < 3, "the run finished before SIGTERM: nothing left to resume"
    # The rerun (in-process executor, to keep the test short) computes only the rest.
    again = runner.start([*args, "--executor", "serial", "--json", "--resume"], "rerun")
    assert again.wait(timeout=120) == 0, (tmp_path / "rerun.err").read_text()
    summary = json.loads((tmp_path / "rerun.out").read_text().splitlines()[-1])
    assert summary["tasks"] == 3 and summary["computed_tasks"] == 3 - len(kept)
    assert all((out / f).read_bytes() == data for f, data in before.items())


@pytest.mark.slow
def test_collect_dask_local_cluster_kill9_leaves_no_worker(runner, tmp_path):
    import distributed  # noqa: F401 - the [dask] extra is part of the test install
    proc = runner.start(["-m", "experiments.collect_dataset", "--out", str(tmp_path / "ds"),
                         *COLLECT, "--executor", "dask"], "collect")
    _wait_for(lambda: _tied_workers(proc, 2), 60, "2 tied dask workers", proc)
    rc, _ = _kill_and_check(runner, proc, signal.SIGKILL)
    assert rc == -signal.SIGKILL


# --------------------------------------------------------------------------- fig3_methods
@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    return str(tiny_checkpoint)


# Both signals on a whole study (~25 s each): slow; collect_dataset's -9 case is the default one.
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill9", "term"])
def test_fig3_kill_leaves_no_worker(runner, tmp_path, checkpoint, sig):
    proc = runner.start(["-m", "experiments.fig3_methods", "--out", str(tmp_path / "run"),
                         "--num_tasks", "6", "--num_envs", "2", "--trials", "2", "--chunk", "2",
                         "--checkpoint", checkpoint, "--executor", "process", "--workers", "2",
                         "--quiet"], "fig3")
    _wait_for(lambda: _tied_workers(proc, 2), 90, "2 tied workers", proc)
    rc, _ = _kill_and_check(runner, proc, sig)
    if sig == signal.SIGKILL:
        assert rc == -signal.SIGKILL
        return
    assert rc == 143
    err = (tmp_path / "fig3.err").read_text().splitlines()
    assert err[-1] == (f"terminated (SIGTERM): stopped; the records in {tmp_path / 'run'} are "
                       f"kept: rerun with --resume to continue"), err
    assert "Traceback" not in "\n".join(err)


# ------------------------------------------------------------------ lifecycle, in isolation
_CHILD = ("import sys, time; from grop_drake import lifecycle; mode = sys.argv[1]\n"
          "if mode != 'pdeathsig': lifecycle._set_parent_death_signal = lambda: False\n"
          "else: lifecycle._watch_parent = lambda pid, sentinel, started: started.set()\n"
          "lifecycle.tie_to_parent(int(sys.argv[2]) if len(sys.argv) > 2 else None)\n"
          "print('tied', flush=True); time.sleep(120)\n")

_PARENT = ("import multiprocessing as mp, os, subprocess, sys, time\n"
           "mode, child = sys.argv[1], sys.argv[2]\n"
           "if __name__ == '__main__':\n"
           "    if mode == 'poll':  # a plain subprocess: no multiprocessing sentinel\n"
           "        subprocess.Popen([sys.executable, '-c', child, mode, str(os.getpid())])\n"
           "    else:\n"
           "        p = mp.get_context('spawn').Process(target=exec, args=(\n"
           "            'import sys; sys.argv = [\"\", %r]\\n' % mode + child,))\n"
           "        p.start()\n"
           "    time.sleep(120)\n")


@pytest.mark.parametrize("mode", ["pdeathsig", "sentinel", "poll"])
def test_tie_to_parent_each_mechanism_alone(runner, mode):
    """PR_SET_PDEATHSIG alone, the watcher on the multiprocessing sentinel alone, and the
    watcher polling os.getppid() alone (no sentinel) each end the child with its parent."""
    proc = runner.start(["-c", _PARENT, mode, _CHILD], f"tie_{mode}")
    out = runner.tmp_path / f"tie_{mode}.out"

    def tied() -> bool:
        kids = [p for p in _descendants(proc.pid) if "resource_tracker" not in _cmdline(p)]
        if mode == "pdeathsig":  # No watcher thread to look for: the child's print.
            return bool(kids) and "tied" in out.read_text()
        return bool(kids) and all(_tied(p) for p in kids)

    _wait_for(tied, 30, "the tied child", proc)
    recorded = runner.record(proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    _wait_for(lambda: not _survivors(proc.pid, recorded), GONE_S,
             f"the child to exit ({mode})")


def test_pool_workers_outlive_a_submitting_thread_and_die_on_interrupt():
    """Workers start from the thread entering make_executor (PDEATHSIG follows the forking
    thread, so a worker started by a short-lived submitting thread would be killed with it);
    KeyboardInterrupt in the block kills them instead of waiting for the running call."""
    from grop_drake.parallel import make_executor

    with make_executor("process", 1) as ex:
        t = threading.Thread(target=lambda: ex.submit(os.getpid).result())
        t.start()
        t.join()
        time.sleep(0.3)
        pid = ex.submit(os.getpid).result()  # No BrokenProcessPool: the worker lives.
        assert _tied(pid)
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt), make_executor("process", 1) as ex:
        pid = ex.submit(os.getpid).result()
        ex.submit(time.sleep, 60)
        time.sleep(0.2)
        raise KeyboardInterrupt
    assert time.monotonic() - start < 30
    assert _stat(pid) is None or _stat(pid)["state"] == "Z"


# --------------------------------------------------------------------- handle_termination
@pytest.fixture
def python_sigint():
    """Python's Ctrl-C handler, as a foreground terminal gives it, also where the suite runs
    with SIGINT ignored (a non-interactive shell's background job); restored afterwards."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_handle_termination_statuses_message_and_restore(capsys, python_sigint):
    before = signal.getsignal(signal.SIGTERM)

    @lifecycle.handle_termination
    def main(sig):
        if sig is not None:
            os.kill(os.getpid(), sig)
            time.sleep(5)  # Interrupted by the handler long before this ends.
        return 0

    assert main(None) == 0
    assert main(signal.SIGTERM) == 143
    assert capsys.readouterr().err == f"terminated (SIGTERM): {lifecycle.RESUME_HINT}\n"
    assert main(signal.SIGINT) == 130
    assert capsys.readouterr().err == f"interrupted (SIGINT): {lifecycle.RESUME_HINT}\n"
    assert signal.getsignal(signal.SIGTERM) is before
    assert isinstance(lifecycle.Terminated(), KeyboardInterrupt)
    assert not isinstance(lifecycle.Terminated(), Exception)
    # From another thread nothing is installed (signal.signal would raise there).
    seen = []
    thread = threading.Thread(target=lambda: seen.append(
        lifecycle.handle_termination(lambda: signal.getsignal(signal.SIGTERM))()))
    thread.start()
    thread.join()
    assert seen == [before]


def test_a_second_sigterm_ends_the_process_at_once(tmp_path):
    code = ("import os, signal, time\nfrom grop_drake import lifecycle\n"
            "@lifecycle.handle_termination\ndef main():\n"
            "    try:\n        os.kill(os.getpid(), signal.SIGTERM); time.sleep(5)\n"
            "    finally:\n        os.kill(os.getpid(), signal.SIGTERM); time.sleep(5)\n"
            "raise SystemExit(main())\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    rc = subprocess.run([sys.executable, "-c", code], env=env, timeout=30).returncode
    assert rc == -signal.SIGTERM
