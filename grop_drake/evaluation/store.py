"""The result store of a study: an output folder with its identity and an append-only log.

``DIR/config.json`` holds the identity of the study (scenario, checkpoint digest, seeds, the
grid of tasks); ``DIR/records.jsonl`` holds one ``{"key", "data"}`` line per finished record,
written and fsynced by the parent process only. What happens to a folder that already holds
something is the caller's explicit choice (:class:`OutputMode`), never a silent one:

* ``new`` (default): a missing or empty folder is used; anything else is refused with a line
  that names ``--resume`` and ``--overwrite``;
* ``resume``: the folder must hold a run with the same identity; its records are kept and
  only what is missing is computed (a torn last line, left by a killed run, is dropped);
* ``overwrite``: a folder that grop_drake created (its ownership marker,
  :data:`grop_drake.fileio.OWNER_MARKER`, not a ``config.json`` that anyone may have) and
  that holds nothing the marker does not list is emptied of exactly those files first; any
  other non-empty folder is refused, before anything is deleted.

Each record line carries the run's identity digest (:func:`run_identity`) and a sha256 of its
content: on ``--resume`` an edited record, or one appended from another run (another seed),
is named and refused instead of being aggregated.

The store holds a :class:`~grop_drake.fileio.FolderLock` while it is open, so two runs never
write into one folder; a caller that writes more outputs after the records (the study's
results) keeps it open until the last one is written.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shlex
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

from grop_drake.errors import UserError
from grop_drake.fileio import (
    FolderLock,
    FolderLockedError,
    OutputFolderError,
    claim_folder,
    is_owned,
    register_output,
    write_json,
    write_text,
)

__all__ = ["OutputMode", "ResultStore", "StudyError", "command_line", "prepare_output",
           "read_records", "read_run_info", "record_run_info", "run_identity", "write_json",
           "write_text"]

OutputMode = Literal["new", "resume", "overwrite"]
OUTPUT_MODES = ("new", "resume", "overwrite")


class StudyError(UserError, RuntimeError):
    """A study cannot run or resume; the message says why and what to do."""


def prepare_output(out_dir: str | Path, mode: OutputMode, command: str = "") -> Path:
    """Applies the output-folder policy of :func:`grop_drake.fileio.claim_folder` (ownership
    marker; ``overwrite`` deletes only what the marker lists); returns the folder.

    Raises:
        StudyError: the folder cannot be used in that mode (nothing was changed).
    """
    try:
        return claim_folder(out_dir, mode, command=command)
    except OutputFolderError as e:
        raise StudyError(str(e)) from e


def run_identity(identity: Mapping) -> str:
    """The identity digest every record of one run carries (records of another run, e.g.
    another seed's, appended to the log are recognised and refused)."""
    text = json.dumps(identity, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _record_digest(key: str, data: dict, run: str) -> str:
    text = json.dumps({"key": key, "data": data, "run": run}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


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

    def __init__(self, out_dir: str | Path, identity: Mapping, mode: OutputMode = "new",
                 command: str = ""):
        self.out_dir = Path(out_dir)
        self.identity = json.loads(json.dumps(identity, sort_keys=True, allow_nan=False))
        self.run_id = run_identity(self.identity)
        self.mode = mode
        self.command = command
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
        except (FolderLockedError, OutputFolderError) as e:
            raise StudyError(str(e)) from e
        self._lock = lock
        try:
            self._check_identity()
            prepare_output(self.out_dir, self.mode, self.command)
            config = self.out_dir / self.CONFIG
            if not config.exists() or config.is_symlink():
                write_json(config, self.identity)
            register_output(self.out_dir / self.RECORDS)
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
        if self.mode != "resume" or not config.exists() or not is_owned(self.out_dir):
            return  # (a folder that is not ours is refused by prepare_output)
        try:
            old = json.loads(config.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise StudyError(f"{config} is corrupt ({e}); choose another --out or pass "
                             f"--overwrite") from e
        if config.is_symlink():
            raise StudyError(f"{config} is a symlink, not a file this project wrote; choose "
                             f"another --out")
        if old != self.identity:
            diff = sorted(k for k in set(old) | set(self.identity)
                          if old.get(k) != self.identity.get(k))
            raise StudyError(f"{self.out_dir} holds a run with another configuration (differs "
                             f"in {diff}); refusing to mix them: choose another --out or pass "
                             f"--overwrite (nothing was changed)")

    def _read_records(self, *, repair: bool = True) -> None:
        path = self.out_dir / self.RECORDS
        if path.is_symlink():
            raise StudyError(f"{path} is a symlink, not a file this project wrote; choose "
                             f"another --out or pass --overwrite")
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
                key, data, run, digest = item["key"], item["data"], item["run"], item["sha256"]
            except (ValueError, KeyError, TypeError) as e:
                if last:  # A killed run's torn last line: drop it, recompute that record.
                    break
                raise StudyError(f"{path} line {number} is corrupt ({type(e).__name__}); the "
                                 f"records after it are intact: remove that line to resume, or "
                                 f"pass --overwrite") from e
            if run != self.run_id:
                raise StudyError(f"{path} line {number} belongs to another run (identity "
                                 f"{str(run)[:16]}, this run is {self.run_id}): records were "
                                 f"appended from elsewhere; remove them to resume, or pass "
                                 f"--overwrite")
            if digest != _record_digest(key, data, run):
                raise StudyError(f"{path} line {number} does not match its checksum (the "
                                 f"record was edited or damaged): remove that line to recompute "
                                 f"it, or pass --overwrite")
            self.records[key] = data
            good += len(line)
        if good != len(raw) and repair:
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
        # Round-trip first: the digest is of what a reader will parse back.
        data = json.loads(json.dumps(data, sort_keys=True, allow_nan=False))
        line = json.dumps({"key": key, "data": data, "run": self.run_id,
                           "sha256": _record_digest(key, data, self.run_id)},
                          sort_keys=True, allow_nan=False) + "\n"
        path = self.out_dir / self.RECORDS
        # O_NOFOLLOW: a symlink planted at records.jsonl is refused, never appended through.
        try:
            fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as e:
            raise StudyError(f"cannot append to {path}: {e.strerror}") from e
        try:
            with os.fdopen(fd, "a") as f:
                f.write(line)
                f.flush()
                os.fsync(f.fileno())
        except OSError as e:  # disk full, quota: the records before this one are intact
            raise StudyError(f"cannot append to {path}: {e.strerror}; the {len(self.records)} "
                             f"records before it are kept: free space and rerun with "
                             f"--resume") from e
        self.records[key] = data


# ------------------------------------------------------------------------------ run info
def read_records(out_dir: str | Path) -> dict[str, dict]:
    """The records of a run folder (finished or not), verified and read only: the identity
    from its ``config.json``, every line's run id and checksum checked as a resume does, a torn
    last line left out (and left on disk).

    Raises:
        StudyError: the folder holds no run, or a record is corrupt or from another run.
    """
    out = Path(out_dir)
    config = out / ResultStore.CONFIG
    try:
        identity = json.loads(config.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise StudyError(f"{out} holds no readable run ({config}: {e})") from None
    store = ResultStore(out, identity, "resume")
    store._read_records(repair=False)
    return store.records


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
