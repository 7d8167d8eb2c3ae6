"""The result store of a study: an output folder with its identity and an append-only log.

``DIR/config.json`` holds the identity of the study (scenario, checkpoint digest, seeds, the
grid of tasks); ``DIR/records.jsonl`` holds one ``{"key", "data"}`` line per finished record,
written and fsynced by the parent process only. What happens to a folder that already holds
something is the caller's explicit choice (:class:`OutputMode`), never a silent one:

* ``new`` (default): a missing or empty folder is used; anything else is refused with a line
  that names ``--resume`` and ``--overwrite``;
* ``resume``: the folder must hold a run with the same identity; its records are kept and
  only what is missing is computed (a torn last line, left by a killed run, is dropped);
* ``overwrite``: a folder that holds one of our runs (it has ``config.json``) is emptied
  first; any other non-empty folder is refused.

The store holds a :class:`~grop_drake.fileio.FolderLock` while it is open, so two runs never
write into one folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import shlex
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

from grop_drake.errors import UserError
from grop_drake.fileio import FolderLock, FolderLockedError, write_json, write_text

__all__ = ["OutputMode", "ResultStore", "StudyError", "command_line", "prepare_output",
           "read_run_info", "record_run_info", "write_json", "write_text"]

OutputMode = Literal["new", "resume", "overwrite"]
OUTPUT_MODES = ("new", "resume", "overwrite")


class StudyError(UserError, RuntimeError):
    """A study cannot run or resume; the message says why and what to do."""


def prepare_output(out_dir: str | Path, mode: OutputMode, marker: str) -> Path:
    """Applies the output-folder policy of the module docstring; returns the folder.

    Args:
        out_dir: The folder.
        mode: ``new``, ``resume`` or ``overwrite``.
        marker: The file that marks one of our outputs (``config.json``, ``manifest.json``).

    Raises:
        StudyError: the folder cannot be used in that mode (nothing was changed).
    """
    out = Path(out_dir)
    if mode not in OUTPUT_MODES:
        raise StudyError(f"output mode must be one of {OUTPUT_MODES}, got {mode!r}")
    if out.exists() and not out.is_dir():
        raise StudyError(f"{out} exists and is not a folder")
    entries = [p.name for p in out.iterdir()] if out.is_dir() else []
    entries = [e for e in entries if e != FolderLock.NAME]
    ours = (out / marker).is_file()
    if entries and mode == "new":
        what = "holds a previous run" if ours else f"is not empty ({sorted(entries)[:3]})"
        raise StudyError(f"{out} {what}: pass --resume to continue it, --overwrite to replace "
                         f"it, or choose another --out" if ours else
                         f"{out} {what}: choose an empty or new --out")
    if entries and mode == "overwrite":
        if not ours:
            raise StudyError(f"{out} is not one of our output folders (no {marker}); "
                             f"refusing to overwrite it: choose another --out")
        for name in entries:
            path = out / name
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
    if mode == "resume" and entries and not ours:
        raise StudyError(f"{out} holds no run to resume (no {marker}): choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    return out


class ResultStore:
    """Append-only per-record store in an output folder, with an identity guard.

    Use it as a context manager (it holds the folder's lock while open).

    Args:
        out_dir: The output folder.
        identity: JSON-ready identity of the study.
        mode: What to do with a non-empty folder (module docstring).
    """

    CONFIG = "config.json"
    RECORDS = "records.jsonl"

    def __init__(self, out_dir: str | Path, identity: Mapping, mode: OutputMode = "new"):
        self.out_dir = Path(out_dir)
        self.identity = json.loads(json.dumps(identity, sort_keys=True, allow_nan=False))
        self.mode = mode
        self.records: dict[str, dict] = {}
        self._lock: FolderLock | None = None

    # ------------------------------------------------------------------ open / close
    def __enter__(self) -> ResultStore:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        """Takes the folder's lock, applies the output mode, writes or checks the identity and
        reads the records.

        Raises:
            StudyError: the folder is in use, cannot be used in this mode, or holds another
                study (nothing was changed then).
        """
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise StudyError(f"{self.out_dir} exists and is not a folder")
        existed = self.out_dir.exists()
        lock = FolderLock(self.out_dir)
        try:
            lock.__enter__()
        except FolderLockedError as e:
            raise StudyError(str(e)) from e
        self._lock = lock
        try:
            self._check_identity()
            prepare_output(self.out_dir, self.mode, self.CONFIG)
            config = self.out_dir / self.CONFIG
            if not config.exists():
                write_json(config, self.identity)
            self._read_records()
        except BaseException:
            self.close()
            if not existed:  # Leave no trace of a refused run.
                shutil.rmtree(self.out_dir, ignore_errors=True)
            raise

    def close(self) -> None:
        if self._lock is not None:
            self._lock.__exit__(None, None, None)
            self._lock = None

    def _check_identity(self) -> None:
        config = self.out_dir / self.CONFIG
        if self.mode != "resume" or not config.exists():
            return
        try:
            old = json.loads(config.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise StudyError(f"{config} is corrupt ({e}); choose another --out or pass "
                             f"--overwrite") from e
        if old != self.identity:
            diff = sorted(k for k in set(old) | set(self.identity)
                          if old.get(k) != self.identity.get(k))
            raise StudyError(f"{self.out_dir} holds a run with another configuration (differs "
                             f"in {diff}); refusing to mix them: choose another --out or pass "
                             f"--overwrite (nothing was changed)")

    def _read_records(self) -> None:
        path = self.out_dir / self.RECORDS
        if not path.exists():
            return
        raw = path.read_bytes()
        lines = raw.splitlines(keepends=True)
        good = 0
        for number, line in enumerate(lines, 1):
            last = number == len(lines)
            try:
                if not line.endswith(b"\n"):
                    raise ValueError("torn line")
                item = json.loads(line)
                key, data = item["key"], item["data"]
            except (ValueError, KeyError, TypeError) as e:
                if last:  # A killed run's torn last line: drop it, recompute that record.
                    break
                raise StudyError(f"{path} line {number} is corrupt ({type(e).__name__}); the "
                                 f"records after it are intact: remove that line to resume, or "
                                 f"pass --overwrite") from e
            self.records[key] = data
            good += len(line)
        if good != len(raw):
            with open(path, "r+b") as f:
                f.truncate(good)

    # ------------------------------------------------------------------ records
    def __contains__(self, key: str) -> bool:
        return key in self.records

    def __len__(self) -> int:
        return len(self.records)

    def get(self, key: str) -> dict | None:
        return self.records.get(key)

    def append(self, key: str, data: dict) -> None:
        """Stores one record (durably) unless the key is already there.

        Raises:
            ValueError: the record holds NaN or infinity (strict JSON).
        """
        if key in self.records:
            return
        line = json.dumps({"key": key, "data": data}, sort_keys=True, allow_nan=False) + "\n"
        with open(self.out_dir / self.RECORDS, "a") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        self.records[key] = json.loads(line)["data"]


# ------------------------------------------------------------------------------ run info
def command_line(module: str, argv: Sequence[str] | None) -> str:
    """The command that reproduces this run (for reports)."""
    args = list(sys.argv[1:] if argv is None else argv)
    return "python -m " + module + (" " + " ".join(shlex.quote(a) for a in args) if args else "")


def record_run_info(out_dir: str | Path, command: str, wall_s: float, computed: int,
                    extra: Mapping | None = None) -> dict:
    """Appends this invocation's wall time to ``DIR/run_info.json`` (not part of results)."""
    path = Path(out_dir) / "run_info.json"
    runs = read_run_info(out_dir)
    info = {"command": command, "wall_s": round(wall_s, 2), "units_computed": int(computed),
            "cpu_count": os.cpu_count(), **(dict(extra) if extra else {})}
    runs.append(info)
    write_json(path, {"invocations": runs})
    return info


def read_run_info(out_dir: str | Path) -> list[dict]:
    """The invocations recorded by :func:`record_run_info` (empty when none)."""
    path = Path(out_dir) / "run_info.json"
    with contextlib.suppress(OSError, json.JSONDecodeError, AttributeError):
        return list(json.loads(path.read_text()).get("invocations", []))
    return []
