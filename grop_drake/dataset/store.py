"""On-disk format of feasibility datasets: one pickle-free ``.npz`` per task + ``manifest.json``.

A dataset directory holds ``task_{env:03d}_{task:03d}.npz`` shards (keys in
:data:`SHARD_KEYS`) and ``manifest.json``::

    {"format": "grop_drake.dataset/1",
     "shards": [{"file", "sha256", "env_index", "task_index", "bytes"}, ...],
     "params": {"num_envs", "tasks_per_env", "grid": {"cols", "rows"}, "trials", "seed",
                "judge" [, "physics_mode"] [, "subcell_shift": true]},
     "scenario_yaml", "scenario_sha256", "code_version", "drake_version", "created"}

Shard bytes are a pure function of their arrays (``np.savez`` writes fixed zip dates and the
keys in a fixed order), so identical inputs give identical sha256 digests on every run. Every
file is written atomically (a temporary file in the same directory, then ``os.replace``), and
the manifest is rewritten after each shard, so a killed writer leaves a consistent dataset.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grop_drake.errors import UserError
from grop_drake.fileio import write_atomic

FORMAT = "grop_drake.dataset/1"
MANIFEST = "manifest.json"
#: The shard keys training and evaluation read.
TRAINING_KEYS = ("image", "label", "label_uv", "cell_xy", "target", "env_index", "task_index",
                 "trials", "successes")
PARAM_KEYS = ("num_envs", "tasks_per_env", "grid", "trials", "seed")
SHARD_ENTRY_KEYS = ("file", "sha256", "env_index", "task_index", "bytes")

#: Every shard key, in file order, with its dtype and number of dimensions.
SHARD_KEYS: dict[str, tuple[np.dtype | str, int]] = {
    "image": (np.uint8, 3),            # (H, W, 3) top-down image IM^y
    "label": (np.float32, 2),          # (rows, cols) success rate
    "label_uv": (np.float32, 3),       # (rows, cols, 2) cell centres in pixels [u, v]
    "cell_xy": (np.float32, 3),        # (rows, cols, 2) cell centres in the world [x, y]
    "target": (np.float64, 1),         # (3,) unloading position y
    "env_index": (np.int64, 0),
    "task_index": (np.int64, 0),
    "trials": (np.int64, 0),           # N, trials per cell
    "successes": (np.int16, 2),        # (rows, cols)
    "trial_success": (np.bool_, 3),    # (rows, cols, N)
    "trial_reason": (np.int8, 3),      # (rows, cols, N) FailureReason
    "trial_landed": (np.float32, 4),   # (rows, cols, N, 3) landed pose x'
    "goal_theta": (np.float32, 2),     # (rows, cols) commanded heading
    "environment_json": ("U", 0),      # json of Environment.to_dict() (includes its seed)
    "seed_key": (np.int64, 1),         # trial seeds are (*seed_key, r, c, k)
}
#: Keys a shard holds only when its judge gives them, in file order after SHARD_KEYS.
OPTIONAL_SHARD_KEYS: dict[str, tuple[np.dtype | str, int]] = {
    "trial_kinematic_success": (np.bool_, 3),  # (rows, cols, N) judge "both": kinematic verdict
}


class DatasetError(UserError, ValueError):
    """A dataset that cannot be read, written or extended; the message names the file."""


def shard_name(env_index: int, task_index: int) -> str:
    """The file name of a task's shard."""
    return f"task_{int(env_index):03d}_{int(task_index):03d}.npz"


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _check_shard(arrays: Mapping[str, np.ndarray], where: str) -> None:
    """Raises DatasetError unless ``arrays`` has exactly the shard keys, dtypes and shapes."""
    keys = list(arrays)
    if not set(SHARD_KEYS) <= set(keys) <= set(SHARD_KEYS) | set(OPTIONAL_SHARD_KEYS):
        missing = sorted(set(SHARD_KEYS) - set(keys))
        extra = sorted(set(keys) - set(SHARD_KEYS) - set(OPTIONAL_SHARD_KEYS))
        raise DatasetError(f"{where}: wrong keys (missing {missing}, unexpected {extra})")
    for key, (dtype, ndim) in {**SHARD_KEYS, **OPTIONAL_SHARD_KEYS}.items():
        if key not in arrays:
            continue
        a = arrays[key]
        ok = a.dtype.kind == "U" if dtype == "U" else a.dtype == np.dtype(dtype)
        if not ok or a.ndim != ndim:
            raise DatasetError(f"{where}: {key!r} is {a.dtype} with {a.ndim} dims, expected "
                               f"{dtype} with {ndim}")
    rows, cols = arrays["label"].shape
    n = int(arrays["trials"])
    h, w, c = arrays["image"].shape
    expected = {"label_uv": (rows, cols, 2), "cell_xy": (rows, cols, 2), "target": (3,),
                "successes": (rows, cols), "trial_success": (rows, cols, n),
                "trial_reason": (rows, cols, n), "trial_landed": (rows, cols, n, 3),
                "goal_theta": (rows, cols), "trial_kinematic_success": (rows, cols, n)}
    for key, shape in expected.items():
        if key in arrays and arrays[key].shape != shape:
            raise DatasetError(f"{where}: {key!r} has shape {arrays[key].shape}, expected "
                               f"{shape}")
    if c != 3 or h < 1 or w < 1:
        raise DatasetError(f"{where}: image must be (H, W, 3), got {arrays['image'].shape}")


def encode_shard(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The ``.npz`` bytes of a shard (keys in :data:`SHARD_KEYS` order, then those of
    :data:`OPTIONAL_SHARD_KEYS` it has; deterministic).

    Values are converted to the shard dtypes first (e.g. a Python int to an int64 scalar).

    Raises:
        DatasetError: on missing or extra keys, or inconsistent shapes.
    """
    missing = set(SHARD_KEYS) - set(arrays)
    if missing:
        raise DatasetError(f"shard arrays: missing keys {sorted(missing)}")
    out = {}
    for key, (dtype, _) in {**SHARD_KEYS, **OPTIONAL_SHARD_KEYS}.items():
        if key not in arrays:
            continue
        value = arrays[key]
        out[key] = np.asarray(str(value)) if dtype == "U" else np.asarray(value, dtype=dtype)
    extra = set(arrays) - set(SHARD_KEYS) - set(OPTIONAL_SHARD_KEYS)
    if extra:
        raise DatasetError(f"shard arrays: unexpected keys {sorted(extra)}")
    _check_shard(out, "shard arrays")
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **out)
    return buffer.getvalue()


def write_shard(directory: str | Path, arrays: Mapping[str, np.ndarray]) -> dict:
    """Writes a task's shard atomically; returns its manifest entry."""
    data = encode_shard(arrays)
    env_index, task_index = int(arrays["env_index"]), int(arrays["task_index"])
    name = shard_name(env_index, task_index)
    write_atomic(Path(directory) / name, data)
    return {"file": name, "sha256": sha256_hex(data), "env_index": env_index,
            "task_index": task_index, "bytes": len(data)}


def read_shard(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of one shard (checked for keys, dtypes and shapes).

    Raises:
        DatasetError: naming the file if it is missing, truncated or malformed.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, KeyError) as e:
        raise DatasetError(f"cannot read shard {path}: {e}") from e
    except Exception as e:  # zipfile.BadZipFile and friends on a truncated file.
        raise DatasetError(f"cannot read shard {path}: {type(e).__name__}: {e}") from e
    _check_shard(arrays, str(path))
    return arrays


def new_manifest(params: Mapping, scenario_yaml: str, *, code_version: str,
                drake_version: str, created: str) -> dict:
    """A manifest with no shards yet."""
    return {"format": FORMAT, "shards": [], "params": dict(params),
            "scenario_yaml": scenario_yaml, "scenario_sha256": sha256_hex(scenario_yaml.encode()),
            "code_version": code_version, "drake_version": drake_version, "created": created}


def write_manifest(directory: str | Path, manifest: Mapping) -> None:
    """Writes ``manifest.json`` atomically, shards sorted by (env, task)."""
    manifest = dict(manifest)
    manifest["shards"] = sorted(manifest["shards"],
                                key=lambda e: (e["env_index"], e["task_index"]))
    write_atomic(Path(directory) / MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode())


def read_manifest(directory: str | Path) -> dict:
    """The parsed and structurally checked manifest of a dataset directory.

    Raises:
        DatasetError: naming ``manifest.json`` if it is missing, unparsable or malformed.
    """
    path = Path(directory) / MANIFEST
    try:
        raw = path.read_bytes()
    except FileNotFoundError as e:
        raise DatasetError(f"{path}: no manifest (not a grop_drake dataset directory)") from e
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e}") from e
    return _parse_manifest(raw, path)


def _parse_manifest(raw: bytes, path: Path) -> dict:
    try:
        manifest = json.loads(raw)
    except ValueError as e:
        raise DatasetError(f"{path}: corrupt manifest: {e}") from e

    def need(ok: bool, what: str) -> None:
        if not ok:
            raise DatasetError(f"{path}: corrupt manifest: {what}")

    need(isinstance(manifest, dict), "not a JSON object")
    need(manifest.get("format") == FORMAT,
         f"format {manifest.get('format')!r}, expected {FORMAT!r}")
    params = manifest.get("params")
    need(isinstance(params, dict) and all(k in params for k in PARAM_KEYS),
         f"params must have {PARAM_KEYS}")
    grid = params["grid"]
    need(isinstance(grid, dict) and all(isinstance(grid.get(k), int) and grid[k] > 0
                                        for k in ("cols", "rows")),
         f"params.grid must be {{'cols': int, 'rows': int}}, got {grid!r}")
    for key in ("num_envs", "tasks_per_env", "trials"):
        need(isinstance(params[key], int) and params[key] > 0, f"params.{key} must be > 0")
    need(isinstance(params["seed"], int) and params["seed"] >= 0, "params.seed must be >= 0")
    # A manifest written before judges were recorded was labelled by the kinematic model.
    params.setdefault("judge", "kinematic")
    need(isinstance(params["judge"], str) and params["judge"] != "",
         f"params.judge must name a judge, got {params['judge']!r}")
    need(params.get("subcell_shift", True) is True,
         "params.subcell_shift is written only as true (absent: the unshifted grid)")
    yaml_text = manifest.get("scenario_yaml")
    need(isinstance(yaml_text, str), "scenario_yaml missing")
    need(manifest.get("scenario_sha256") == sha256_hex(yaml_text.encode()),
         "scenario_sha256 does not match scenario_yaml")
    shards = manifest.get("shards")
    need(isinstance(shards, list), "shards must be a list")
    seen = set()
    for entry in shards:
        need(isinstance(entry, dict) and all(k in entry for k in SHARD_ENTRY_KEYS),
             f"shard entry {entry!r} lacks {SHARD_ENTRY_KEYS}")
        e, t = entry["env_index"], entry["task_index"]
        need(isinstance(e, int) and isinstance(t, int) and 0 <= e < params["num_envs"]
             and 0 <= t < params["tasks_per_env"], f"shard {entry['file']!r} index out of range")
        need(entry["file"] == shard_name(e, t), f"shard {entry['file']!r} != {shard_name(e, t)}")
        need((e, t) not in seen, f"shard {entry['file']!r} listed twice")
        seen.add((e, t))
    return manifest


def verify_shard(directory: str | Path, entry: Mapping) -> str | None:
    """None if the shard file matches its manifest entry, else what is wrong."""
    path = Path(directory) / entry["file"]
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return f"{path}: missing"
    except OSError as e:
        return f"{path}: unreadable: {e}"
    if len(data) != entry["bytes"]:
        return f"{path}: {len(data)} bytes, manifest says {entry['bytes']} (truncated?)"
    if sha256_hex(data) != entry["sha256"]:
        return f"{path}: sha256 mismatch with the manifest (modified or corrupt)"
    return None


@dataclass(frozen=True)
class Dataset:
    """A dataset directory whose manifest and shards were verified when it was opened.

    Every read checks the shard again (its bytes against the manifest's sha256, its env/task
    indices, trials and grid against the manifest's params), so what is read is what was
    verified, even if a file changes afterwards.

    Attributes:
        directory: The dataset directory.
        manifest: The parsed manifest.
        shard_paths: One path per task, sorted by (env_index, task_index).
        digest: sha256 of ``manifest.json``'s bytes: the identity of the data (it lists every
            shard's sha256, the params and the scenario). Checkpoints record it.
    """

    directory: Path
    manifest: dict
    shard_paths: tuple[Path, ...]
    digest: str

    def __len__(self) -> int:
        return len(self.shard_paths)

    @property
    def params(self) -> dict:
        return self.manifest["params"]

    @property
    def env_indices(self) -> np.ndarray:
        """Environment index of each shard, shape (len,)."""
        return np.array([e["env_index"] for e in self.manifest["shards"]], dtype=np.int64)

    @property
    def complete(self) -> bool:
        """True when every (env, task) of the params has a shard."""
        p = self.params
        return len(self) == p["num_envs"] * p["tasks_per_env"]

    def task(self, i: int) -> dict[str, np.ndarray]:
        """The arrays of the i-th shard, verified against its manifest entry and the params.

        Raises:
            DatasetError: the shard's bytes or contents disagree with the manifest.
        """
        entry = self.manifest["shards"][i]
        path = self.shard_paths[i]
        problem = verify_shard(self.directory, entry)
        if problem is not None:
            raise DatasetError(problem)
        arrays = read_shard(path)
        p = self.params
        got = (int(arrays["env_index"]), int(arrays["task_index"]), int(arrays["trials"]),
               arrays["label"].shape)
        want = (entry["env_index"], entry["task_index"], p["trials"],
                (p["grid"]["rows"], p["grid"]["cols"]))
        if got != want:
            raise DatasetError(f"{path}: (env, task, trials, grid) {got} disagrees with "
                               f"{self.directory / MANIFEST}: {want}")
        return arrays

    def tasks(self) -> Iterator[dict[str, np.ndarray]]:
        """Yields each task's arrays (see :data:`SHARD_KEYS`), in manifest order."""
        for i in range(len(self)):
            yield self.task(i)

    def stacked(self, keys: Sequence[str] = TRAINING_KEYS) -> dict[str, np.ndarray]:
        """Every task's ``keys`` stacked along a new first axis (verified reads).

        Raises:
            DatasetError: an empty dataset, or shards that disagree on an array's shape.
        """
        unknown = sorted(set(keys) - set(SHARD_KEYS))
        if unknown:
            raise DatasetError(f"unknown shard keys {unknown}")
        if len(self) == 0:
            raise DatasetError(f"{self.directory}: the dataset has no shards yet")
        columns: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        for arrays in self.tasks():
            for k in keys:
                columns[k].append(arrays[k])
        out = {}
        for k, items in columns.items():
            shapes = {a.shape for a in items}
            if len(shapes) != 1:
                raise DatasetError(f"{self.directory}: shards disagree on the shape of {k!r}: "
                                   f"{sorted(shapes)}")
            out[k] = np.stack(items)
        return out


def manifest_digest(directory: str | Path) -> str:
    """sha256 of a dataset's ``manifest.json`` bytes (:attr:`Dataset.digest`)."""
    path = Path(directory) / MANIFEST
    try:
        return sha256_hex(path.read_bytes())
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e}") from e


def load_dataset(directory: str | Path) -> Dataset:
    """Opens a dataset directory: the one reader every consumer uses (training, evaluation,
    ``show_dataset``, resumed collection, the disjointness check).

    Checks the manifest's structure and every shard's size and sha256 (and, on each later
    read, the shard's contents against the params).

    Raises:
        DatasetError: naming the file: missing or corrupt manifest, a missing, truncated,
        modified or swapped shard.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise DatasetError(f"{directory}: no such dataset directory (no manifest.json)")
    path = directory / MANIFEST
    try:
        raw = path.read_bytes()
    except FileNotFoundError as e:
        raise DatasetError(f"{path}: no manifest (not a grop_drake dataset directory)") from e
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e}") from e
    digest = sha256_hex(raw)  # of the very bytes parsed below
    manifest = _parse_manifest(raw, path)
    for entry in manifest["shards"]:
        problem = verify_shard(directory, entry)
        if problem is not None:
            raise DatasetError(problem)
    manifest["shards"] = sorted(manifest["shards"],
                                key=lambda e: (e["env_index"], e["task_index"]))
    paths = tuple(directory / e["file"] for e in manifest["shards"])
    return Dataset(directory, manifest, paths, digest)
