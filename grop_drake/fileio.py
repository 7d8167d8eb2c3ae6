"""Durable file writes and output-folder locks (standard library only).

* :func:`write_atomic` writes through a temporary file in the same folder and
  ``os.replace``: a crash never exposes a half-written file, and a failed write leaves nothing
  behind (the temporary file is removed).
* :func:`write_json` writes strict JSON (``allow_nan=False``): a non-finite number is a bug
  to report, not a value to store. Where a non-finite number is a legitimate "undefined"
  (a metric over an empty set), :func:`json_safe` maps it to None first.
* :class:`FolderLock` is an advisory lock (``fcntl.flock``) on a folder: a second writer gets
  a clear error instead of duplicating (or interleaving) the first one's work.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from grop_drake.errors import UserError

__all__ = ["FolderLock", "FolderLockedError", "json_safe", "write_atomic", "write_json",
           "write_text"]


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Writes ``data`` to ``path`` through a temporary file in the same folder.

    Raises:
        OSError: if writing fails (disk full, permissions); the temporary file is removed
        and ``path`` is left as it was.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o644)  # mkstemp's 0600 would hide results from others.
            f.write(data)
            f.flush()
            # Durable before it becomes visible: a crash never exposes a half-written file.
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Writes a text file atomically (creating its folder); returns its path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, text.encode())


def write_json(path: str | Path, data: Any) -> Path:
    """Writes strict, sorted JSON atomically.

    Raises:
        ValueError: the data holds NaN or infinity.
    """
    return write_text(path, json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n")


def json_safe(obj: Any) -> Any:
    """NaN/inf -> None, recursively through dicts, lists and tuples (strict JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


class FolderLockedError(UserError, RuntimeError):
    """Another process is writing to the folder."""


class FolderLock:
    """An exclusive advisory lock on ``folder`` (the file ``folder/.lock``), as a context
    manager. The lock dies with the process that holds it (even on SIGKILL)."""

    NAME = ".lock"

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / self.NAME
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise FolderLockedError(f"{self.folder} is in use by another run (pid {holder}); "
                                    f"wait for it or choose another folder") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
