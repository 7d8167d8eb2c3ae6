"""Durable file writes and output-folder locks (standard library only).

* :func:`write_atomic` writes through a temporary file in the same folder and
  ``os.replace``: a crash never exposes a half-written file, and a failed write leaves nothing
  behind (the temporary file is removed).
* :func:`write_json` writes strict JSON (``allow_nan=False``): a non-finite number is a bug
  to report, not a value to store. Where a non-finite number is a legitimate "undefined"
  (a metric over an empty set), :func:`json_safe` maps it to None first.
* :class:`FolderLock` is an advisory lock (``fcntl.flock``) on a folder: a second writer gets
  a clear error instead of duplicating (or interleaving) the first one's work.
* :func:`claim_folder` makes a folder an *owned output*: the marker file :data:`OWNER_MARKER`
  says grop_drake created it and lists every file written into it since (each write through
  :func:`write_atomic` under an owned folder adds its name, size and sha256). ``--overwrite``
  deletes exactly what the marker lists, only after checking that the folder holds nothing
  else and that no listed file changed since it was written, so a folder that merely looks
  like ours (it has a ``config.json``) is never emptied and a user's file saved under a
  listed name is never deleted. An owned folder inside another counts as the outer one's only
  when the outer marker lists its marker (grop_drake claimed it there).
* A write never goes through, nor replaces, a symlink or a folder: a symlink on the way to an
  output inside an owned folder, or at the output's own path, is refused with one line, so no
  write lands outside ``--out`` and no user's link is lost.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import io
import json
import math
import numbers
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, Literal

from grop_drake.errors import UserError

__all__ = ["OWNER_MARKER", "FolderLock", "FolderLockedError", "OutputFolderError",
           "OutputWriteError", "claim_folder", "is_owned", "json_safe", "owned_files",
           "owner_root", "register_output", "save_figure", "write_atomic", "write_json",
           "write_text"]

#: The file that says grop_drake created its folder and lists what it wrote there.
OWNER_MARKER = ".grop_drake-output.json"
_OWNER_FORMAT = "grop_drake.output/1"
#: How far above a written file an owned folder's marker is looked for (``--out/a/b/file``).
_OWNER_DEPTH = 4
#: An owned folder with more entries than this is refused rather than walked.
_MAX_ENTRIES = 200_000

OutputMode = Literal["new", "resume", "overwrite"]


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Writes ``data`` to ``path`` through a temporary file in the same folder.

    Raises:
        OSError: if writing fails (disk full, permissions); the temporary file is removed
        and ``path`` is left as it was.
    """
    path = Path(path)
    root = owner_root(path)
    if root is not None:
        _refuse_symlinked_folders(root, path)
    if path.is_symlink() or path.is_dir():
        raise OutputWriteError(errno.EEXIST, f"cannot write {path}: it is a "
                               f"{'symlink' if path.is_symlink() else 'folder'} grop_drake did "
                               f"not create; refusing to replace it (choose another path)")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise _user_write_error(e, path) from e
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o644)  # mkstemp's 0600 would hide results from others.
            f.write(data)
            f.flush()
            # Durable before it becomes visible: a crash never exposes a half-written file.
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, OutputWriteError):
            raise _user_write_error(e, path) from e
        raise
    if root is not None:
        _register(root, path, _digest(data))
    return path


class OutputWriteError(UserError, OSError):
    """A write failed for a reason of the machine's, not the program's (read-only
    filesystem, disk full, no permission): one line for the user; still an ``OSError``."""


#: The errnos that are the user's situation (anything else stays a plain OSError: a bug).
_USER_ERRNOS = {errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM,
                errno.EISDIR, errno.ENOTDIR, errno.ENAMETOOLONG, errno.ELOOP}


def _user_write_error(error: OSError, path: Path) -> OSError:
    if error.errno not in _USER_ERRNOS:
        return error
    return OutputWriteError(error.errno, f"cannot write {path}: {error.strerror}")


def save_figure(fig: Any, path: str | Path, **savefig_kwargs: Any) -> Path:
    """Saves a matplotlib figure atomically (rendered in memory, then :func:`write_atomic`;
    the format is the file's suffix)."""
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".") or "png", **savefig_kwargs)
    _make_parent(path)
    return write_atomic(path, buffer.getvalue())


def write_text(path: str | Path, text: str) -> Path:
    """Writes a text file atomically (creating its folder); returns its path."""
    path = Path(path)
    _make_parent(path)
    return write_atomic(path, text.encode())


def _make_parent(path: Path) -> None:
    """Creates the folder ``path`` is written into: inside an owned folder without going
    through a symlink (:func:`_refuse_symlinked_folders`), elsewhere as ``mkdir -p``."""
    root = owner_root(path)
    try:
        if root is not None:
            _refuse_symlinked_folders(root, path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        if isinstance(e, UserError):
            raise
        raise _user_write_error(e, path) from e


def write_json(path: str | Path, data: Any) -> Path:
    """Writes strict, sorted JSON atomically.

    Raises:
        ValueError: the data holds NaN or infinity.
    """
    return write_text(path, json.dumps(data, indent=1, sort_keys=True, allow_nan=False) + "\n")


def json_safe(obj: Any) -> Any:
    """NaN/inf -> None, recursively through dicts, lists and tuples (strict JSON)."""
    # numbers.Real covers numpy's floating scalars too (float32 is no float subclass).
    if isinstance(obj, numbers.Real) and not isinstance(obj, numbers.Integral):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    return obj


class FolderLockedError(UserError, RuntimeError):
    """Another process is writing to the folder."""


class FolderLock:
    """An exclusive advisory lock on ``folder`` (the file ``folder/.lock``), as a context
    manager. The lock dies with the process that holds it (even on SIGKILL).

    The lock file is removed on release (while still held), and a folder the lock created is
    removed again if it is still empty, so a refused or finished run leaves no trace of the
    lock. Whoever locks a file that was removed meanwhile notices (the path no longer names
    the file it holds) and takes the new one instead."""

    NAME = ".lock"

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self._fd: int | None = None
        self._created = False

    def __enter__(self) -> FolderLock:
        if self.folder.is_symlink() and not self.folder.exists():
            raise OutputFolderError(f"--out {self.folder} is a dangling symlink; choose "
                                    f"another --out")
        if self.folder.exists() and not self.folder.is_dir():
            raise OutputFolderError(f"--out {self.folder} exists and is not a folder")
        self._created = not self.folder.exists()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputFolderError(f"cannot use --out {self.folder}: {e.strerror or e}") from e
        for _ in range(100):
            fd = self._lock_once()
            if fd is not None:
                self._fd = fd
                return self
        raise FolderLockedError(f"{self.folder}: its lock file keeps being replaced; another "
                                f"run is starting and stopping there")

    def _lock_once(self) -> int | None:
        """The locked descriptor of the current lock file (None: it was removed while we
        locked it; try again)."""
        path = self.folder / self.NAME
        try:
            # O_NOFOLLOW: a symlink planted at .lock is refused, never truncated through.
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as e:
            self._remove_created_folder()
            raise OutputFolderError(f"cannot use --out {self.folder}: {e.strerror or e}") from e
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.read(fd, 64).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise FolderLockedError(f"{self.folder} is in use by another run (pid {holder}); "
                                    f"wait for it or choose another folder") from None
        try:
            same = os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
        except OSError:
            same = False
        if not same:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            return None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        return fd

    def _remove_created_folder(self) -> None:
        if self._created:
            with contextlib.suppress(OSError):
                self.folder.rmdir()  # only if empty

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, 0)
            with contextlib.suppress(OSError):
                os.unlink(self.folder / self.NAME)  # still held: nobody else has it
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
            self._remove_created_folder()


# ------------------------------------------------------------------------------ ownership
class OutputFolderError(UserError, RuntimeError):
    """An output folder cannot be used as asked; nothing was changed."""


def _read_marker(folder: Path) -> dict | None:
    """The marker of ``folder`` (None: not owned). A marker that is a symlink, not a regular
    file, or not ours is no marker."""
    path = folder / OWNER_MARKER
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > 64 << 20:
            return None
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != _OWNER_FORMAT \
            or not isinstance(data.get("files"), list) \
            or not all(isinstance(f, str) for f in data["files"]):
        return None
    if not isinstance(data.get("digests"), dict):
        data["digests"] = {}  # a marker listing names only: its files are trusted by name
    return data


def _write_marker(folder: Path, data: dict) -> None:
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{OWNER_MARKER}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            os.fchmod(f.fileno(), 0o644)
            f.write(text)
        os.replace(tmp, folder / OWNER_MARKER)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def owner_root(path: str | Path) -> Path | None:
    """The owned folder (:func:`claim_folder`) that ``path`` is written into: the nearest of its
    first few ancestors that holds the marker, or None."""
    folder = Path(path).parent
    for _ in range(_OWNER_DEPTH):
        if _read_marker(folder) is not None:
            return folder
        if folder.parent == folder:
            break
        folder = folder.parent
    return None


def is_owned(folder: str | Path) -> bool:
    """Whether ``folder`` holds grop_drake's ownership marker."""
    return _read_marker(Path(folder)) is not None


def owned_files(folder: str | Path) -> list[str]:
    """The files (relative paths) the marker of ``folder`` lists; empty when not owned."""
    data = _read_marker(Path(folder))
    return list(data["files"]) if data else []


def _relative(root: Path, path: Path) -> str:
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(root))).as_posix()


def _refuse_symlinked_folders(root: Path, path: Path) -> None:
    """Makes every folder between ``root`` and ``path`` a real folder inside ``root`` (creating
    the missing ones); a symlink there is refused, never followed nor replaced (it may be the
    user's link to elsewhere).

    Raises:
        OutputFolderError: a symlink or a file on the way.
    """
    rel = _relative(root, path)
    if rel.startswith("../") or rel == "..":
        return
    folder = root
    for part in Path(rel).parts[:-1]:
        folder = folder / part
        if folder.is_symlink():
            raise OutputFolderError(f"cannot write {path}: {folder} is a symlink grop_drake "
                                    f"did not create; refusing to write through or replace "
                                    f"it (choose another path)")
        if not folder.exists():
            folder.mkdir()
        elif not folder.is_dir():
            raise OutputFolderError(f"cannot write {path}: {folder} is not a folder")


def register_output(path: str | Path) -> None:
    """Lists ``path`` in the marker of the owned folder it lies in (for a file written other
    than by :func:`write_atomic`, e.g. an append-only log whose records carry their own
    checksums): by name, without a digest; nothing outside an owned folder."""
    path = Path(path)
    root = owner_root(path)
    if root is not None:
        _register(root, path, None)


def _digest(data: bytes) -> dict:
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _file_digest(path: Path) -> dict:
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return {"size": size, "sha256": h.hexdigest()}


def _register(root: Path, path: Path, digest: dict | None) -> None:
    """Lists ``path`` in ``root``'s marker with its digest (None: by name only)."""
    data = _read_marker(root)
    rel = _relative(root, path)
    if data is None or rel.startswith("../"):
        return
    digests = dict(data["digests"])
    if rel in data["files"] and digests.get(rel) == digest:
        return
    data["files"] = sorted({*data["files"], rel})
    if digest is None:
        digests.pop(rel, None)
    else:
        digests[rel] = digest
    data["digests"] = digests
    _write_marker(root, data)


def _changed(folder: Path, rel: str, digest) -> bool:
    """Whether the listed file ``rel`` differs from the digest it was written with (a file
    listed by name only, or a symlink, which write_atomic never leaves, is not checked)."""
    path = folder / rel
    if not isinstance(digest, dict) or path.is_symlink() or not path.is_file():
        return False
    try:
        if os.stat(path).st_size != digest.get("size"):
            return True
        return _file_digest(path)["sha256"] != digest.get("sha256")
    except OSError:
        return True


def _is_our_temp(name: str) -> bool:
    return name.startswith(".") and name.endswith(".tmp")


def _entries(folder: Path) -> tuple[list[str], list[str]]:
    """``(files, folders)`` under ``folder``, relative, symlinks counted as files and never
    followed; the lock, the marker and our temporary files are left out.

    Raises:
        OutputFolderError: more than ``_MAX_ENTRIES`` entries.
    """
    files, folders = [], []
    for top, dirs, names in os.walk(folder, followlinks=False):
        rel_top = Path(os.path.relpath(top, folder))
        for d in list(dirs):
            if os.path.islink(os.path.join(top, d)):
                dirs.remove(d)
                names.append(d)
            else:
                folders.append((rel_top / d).as_posix())
        for name in names:
            if rel_top == Path(".") and name in (OWNER_MARKER, FolderLock.NAME):
                continue
            if _is_our_temp(name):
                continue
            files.append((rel_top / name).as_posix().removeprefix("./"))
        if len(files) + len(folders) > _MAX_ENTRIES:
            raise OutputFolderError(f"{folder} holds more than {_MAX_ENTRIES} entries; "
                                    f"choose another --out")
    return files, [f.removeprefix("./") for f in folders]


def claim_folder(folder: str | Path, mode: OutputMode, *, command: str = "") -> Path:
    """Makes ``folder`` this command's output folder; returns it.

    * ``new``: the folder must be missing or empty;
    * ``resume``: the folder must be missing, empty, or owned (its marker is kept);
    * ``overwrite``: a non-empty folder must be owned and hold nothing but what its marker
      lists; then exactly those files (and the folders they emptied) are deleted.

    Every check comes before the first deletion. The marker is (re)written listing nothing
    yet (``resume``: keeping its list).

    Raises:
        OutputFolderError: the folder is a file, a dangling symlink, not owned, or holds files
            grop_drake did not write; nothing was changed then.
    """
    folder = Path(folder)
    if mode not in ("new", "resume", "overwrite"):
        raise OutputFolderError(f"output mode must be new, resume or overwrite, got {mode!r}")
    if folder.is_symlink() and not folder.exists():
        raise OutputFolderError(f"--out {folder} is a dangling symlink; choose another --out")
    if folder.exists() and not folder.is_dir():
        raise OutputFolderError(f"--out {folder} exists and is not a folder")
    marker = _read_marker(folder) if folder.is_dir() else None
    files, folders = _entries(folder) if folder.is_dir() else ([], [])
    listed = set(marker["files"]) if marker else set()
    digests = {rel: marker["digests"].get(rel) for rel in listed} if marker else {}
    # An owned folder inside (calibrate_world's fcn_*/) counts only when this marker lists its
    # marker: grop_drake claimed it here; a run the user moved in stays the user's.
    for sub in sorted(folders, key=lambda f: f.count("/")):
        inner = _read_marker(folder / sub)
        if inner is not None and f"{sub}/{OWNER_MARKER}" in listed:
            listed |= {f"{sub}/{name}" for name in (*inner["files"], FolderLock.NAME)}
            digests.update({f"{sub}/{rel}": inner["digests"].get(rel)
                            for rel in inner["files"]})
    if files or folders:
        if mode == "new":
            raise OutputFolderError(
                f"--out {folder} holds a previous run: pass --resume to continue it (where the "
                f"command can), --overwrite to replace it, or choose another --out" if marker
                else f"--out {folder} is not empty ({sorted(files + folders)[:3]}): choose an "
                     f"empty or new --out")
        if marker is None:
            raise OutputFolderError(
                f"--out {folder} was not created by grop_drake (no {OWNER_MARKER}); refusing "
                f"to {'resume' if mode == 'resume' else 'overwrite'} it: choose another --out")
        foreign = sorted(f for f in files if f not in listed)
        if mode == "overwrite" and foreign:
            raise OutputFolderError(
                f"--out {folder} holds files grop_drake did not write ({foreign[:3]}"
                f"{'...' if len(foreign) > 3 else ''}); refusing to overwrite it: move them "
                f"or choose another --out (nothing was changed)")
        changed = [f for f in sorted(files) if mode == "overwrite"
                   and _changed(folder, f, digests.get(f))]
        if changed:
            raise OutputFolderError(
                f"--out {folder}: {changed[0]} changed since grop_drake wrote it (its size or "
                f"sha256 differs from the marker's); refusing to delete it: move it or choose "
                f"another --out (nothing was changed)")
    folder.mkdir(parents=True, exist_ok=True)
    if mode == "overwrite" and marker is not None:
        for rel in sorted(files):
            os.unlink(folder / rel)  # unlink removes a symlink itself, never its target
        for rel in sorted(folders, key=lambda f: -f.count("/")):
            with contextlib.suppress(OSError):  # only folders left empty
                os.rmdir(folder / rel)
    keep = sorted(marker["files"]) if mode == "resume" and marker is not None else []
    kept = ({rel: d for rel, d in marker["digests"].items() if rel in keep}
            if keep else {})
    _write_marker(folder, {"format": _OWNER_FORMAT, "command": command, "files": keep,
                           "digests": kept})
    outer = owner_root(folder)
    if outer is not None:  # claimed inside an owned folder: the outer one lists it
        _register(outer, folder / OWNER_MARKER, None)
    return folder
