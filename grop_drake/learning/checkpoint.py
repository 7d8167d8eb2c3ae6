"""Self-describing, atomically written checkpoints of Psi (``torch.load(weights_only=True)``).

A checkpoint is a plain dict (only tensors, str, numbers, bools, None, lists and dicts, so the
safe ``weights_only`` unpickler reads it)::

    {"format": "grop_drake.fcn_checkpoint/1", "model_config": {...}, "train_config": {...}|None,
     "dataset_manifest_sha256": str|None, "metrics": {...}, "split": {...}|None,
     "image_geometry": {...}|None, "label_grid": {...}|None, "torch_version": str,
     "state_dict": {...}}
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from grop_drake.feasibility.image_geometry import (
    LabelGrid,
    TopDownImageGeometry,
    geometry_from_scenario,
)
from grop_drake.fileio import write_atomic
from grop_drake.learning.config import ModelConfig, TrainConfig
from grop_drake.learning.errors import CheckpointError
from grop_drake.learning.models import MODELS, FeasibilityNet, build_model
from grop_drake.resources import shipped_checkpoint
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME, Scenario
from grop_drake.world.scenario_io import (
    LoadScenario,
    outcome_world,
    scenario_fingerprint,
    shipped_fingerprint,
)

__all__ = ["FAMILY_CHECKPOINTS", "FEA_CALIBRATION_SUFFIX", "FORMAT",
           "CheckpointError", "CheckpointRef",
           "load_checkpoint", "save_checkpoint"]

#: The shipped checkpoints trained for a world family other than the default, by the family's
#: name in the shipped scenario file (their provenance: BUILD-notes.md, "World families" and "Ψ").
#: :meth:`CheckpointRef.shipped` picks one for a scenario that *is* that family (the same
#: fingerprint); every other scenario gets ``fcn_small``.
FAMILY_CHECKPOINTS = {"banquet_tabletop": "checkpoints/fcn_tabletop.pt",
                      "banquet_guests": "checkpoints/fcn_guests.pt"}

def _shipped_family(path: Path) -> str | None:
    """The shipped world a shipped checkpoint was trained in (None: not a shipped file)."""
    path = Path(path).resolve()
    if path == shipped_checkpoint().resolve():
        return DEFAULT_SCENARIO_NAME
    return next((name for name, file in FAMILY_CHECKPOINTS.items()
                 if path == shipped_checkpoint(file).resolve()), None)


@functools.lru_cache(maxsize=8)
def _shipped_outcome_fingerprint(name: str) -> str:
    return scenario_fingerprint(outcome_world(LoadScenario(scenario_name=name)))


FORMAT = "grop_drake.fcn_checkpoint/1"
#: The name of a checkpoint's calibration file, after its stem (:attr:`CheckpointRef.
#: fea_calibration_path`).
FEA_CALIBRATION_SUFFIX = ".fea_calibration.json"
_REQUIRED = ("format", "model_config", "state_dict")


def save_checkpoint(path: str | Path, model: torch.nn.Module, model_config: ModelConfig,
                    train_config: TrainConfig | None, dataset_manifest_sha256: str | None,
                    metrics: dict[str, Any] | None, *, split: dict[str, list[int]] | None = None,
                    image_geometry: TopDownImageGeometry | None = None,
                    label_grid: LabelGrid | None = None,
                    scenario_sha256: str | None = None) -> Path:
    """Writes a checkpoint atomically (temporary file in the same folder + ``os.replace``).

    Args:
        path: Destination file (its folder is created).
        model: The model whose ``state_dict`` is saved.
        model_config: Its configuration (rebuilds the model on load).
        train_config: The training configuration, or None.
        dataset_manifest_sha256: The training data's manifest digest, or None.
        metrics: JSON-like metrics (numbers, strings, lists, dicts), or None.
        split: The environment split ``{"train": [...], "val": [...], "test": [...]}``.
        image_geometry: The image geometry the model was trained for.
        label_grid: The label grid of the training data.
        scenario_sha256: The fingerprint of the scenario the training data was collected in
            (:func:`grop_drake.world.scenario_io.scenario_fingerprint`): a run in another
            scenario is warned about (:meth:`CheckpointRef.scenario_mismatch`).

    Returns:
        The path written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "model_config": model_config.to_dict(),
        "train_config": train_config.to_dict() if train_config is not None else None,
        "dataset_manifest_sha256": dataset_manifest_sha256,
        "metrics": dict(metrics or {}),
        "split": {k: [int(e) for e in v] for k, v in split.items()} if split else None,
        "image_geometry": dataclasses.asdict(image_geometry) if image_geometry else None,
        "label_grid": dataclasses.asdict(label_grid) if label_grid else None,
        "scenario_sha256": scenario_sha256,
        "torch_version": str(torch.__version__),
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    # write_atomic: temp file + os.replace (a symlink at ``path`` is replaced, not followed),
    # and the file is listed in its owned output folder's marker.
    return write_atomic(path, buffer.getvalue())


#: The largest checkpoint read (on disk and unpacked): the shipped models are ~1 MB, so a
#: file past this is not one of ours, and an archive that unpacks past it (a zip bomb) is
#: refused before torch allocates anything.
MAX_CHECKPOINT_BYTES = 256 << 20
#: The largest magnitude a weight may have (a trained model's are O(1); 1e30 is damage).
MAX_WEIGHT = 1e6


def _check_archive(path: Path) -> None:
    size = path.stat().st_size
    if size > MAX_CHECKPOINT_BYTES:
        raise CheckpointError(f"{path}: {size} bytes, a checkpoint has at most "
                              f"{MAX_CHECKPOINT_BYTES}")
    if not zipfile.is_zipfile(path):
        return  # torch.load names what else it is
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, OSError) as e:
        raise CheckpointError(f"cannot load checkpoint {path} (corrupt archive): {e}") from e
    unpacked = sum(i.file_size for i in infos)
    if len(infos) > 10_000 or unpacked > MAX_CHECKPOINT_BYTES:
        raise CheckpointError(f"{path}: the archive unpacks to {unpacked} bytes in "
                              f"{len(infos)} entries (at most {MAX_CHECKPOINT_BYTES}); not a "
                              f"grop_drake checkpoint")


def load_checkpoint(path: str | Path) -> tuple[FeasibilityNet, dict[str, Any]]:
    """Loads a checkpoint with ``torch.load(weights_only=True)`` and rebuilds the model.

    Returns:
        ``(model, meta)``: the model in eval mode; ``meta`` is the checkpoint dict without
        ``state_dict``, with ``model_config`` / ``train_config`` as dataclasses and
        ``image_geometry`` / ``label_grid`` as geometry objects (or None).

    Raises:
        CheckpointError: on a missing, corrupt or truncated file, a missing key, a foreign
            format, an unknown model name, or a state_dict that does not match the model.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    _check_archive(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - any failure to unpickle a user file is "corrupt"
        # The weights-only unpickler raises whatever the garbage provokes (IndexError,
        # UnpicklingError, BadZipFile, ...); none of it is a bug here, all of it is a bad file.
        raise CheckpointError(f"cannot load checkpoint {path} (corrupt, truncated or not a "
                              f"weights-only file): {type(e).__name__}: {e}") from e
    if not isinstance(payload, dict):
        raise CheckpointError(f"{path}: not a grop_drake checkpoint (a {type(payload).__name__})")
    for key in _REQUIRED:
        if key not in payload:
            raise CheckpointError(f"{path}: missing key {key!r}")
    if payload["format"] != FORMAT:
        raise CheckpointError(f"{path}: format {payload['format']!r}, expected {FORMAT!r}")
    try:
        model_config = ModelConfig.from_dict(payload["model_config"])
    except (TypeError, ValueError, AttributeError) as e:
        raise CheckpointError(f"{path}: invalid model_config: {e}") from e
    if model_config.name not in MODELS:
        raise CheckpointError(f"{path}: unknown model name {model_config.name!r}; known: "
                              f"{sorted(MODELS)}")
    try:
        train_config = (TrainConfig.from_dict(payload["train_config"])
                        if payload.get("train_config") is not None else None)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"{path}: invalid train_config: {e}") from e
    model = build_model(model_config)
    state = payload["state_dict"]
    if not isinstance(state, dict):
        raise CheckpointError(f"{path}: state_dict is a {type(state).__name__}, not a dict")
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    wrong = sorted(k for k in set(own) & set(state)
                   if not isinstance(state[k], torch.Tensor) or state[k].shape != own[k].shape)
    if missing or unexpected or wrong:
        parts = [f"{name} {keys[:5]}{'...' if len(keys) > 5 else ''}"
                 for name, keys in (("missing", missing), ("unexpected", unexpected),
                                    ("shape mismatch", wrong)) if keys]
        raise CheckpointError(f"{path}: state_dict does not match model {model_config.name!r} "
                              f"({model_config}): " + "; ".join(parts))
    for name in sorted(own):
        tensor = state[name]
        if tensor.is_floating_point() and tensor.numel() and not (
                torch.isfinite(tensor).all() and tensor.abs().max() <= MAX_WEIGHT):
            raise CheckpointError(f"{path}: tensor {name!r} holds non-finite values or values "
                                  f"beyond {MAX_WEIGHT:g} (a damaged or diverged model)")
    model.load_state_dict(state, strict=True)
    model.eval()
    meta = {k: v for k, v in payload.items() if k != "state_dict"}
    meta["model_config"] = model_config
    meta["train_config"] = train_config
    try:
        meta["image_geometry"] = (TopDownImageGeometry(**payload["image_geometry"])
                                  if payload.get("image_geometry") else None)
        meta["label_grid"] = (LabelGrid(**payload["label_grid"])
                              if payload.get("label_grid") else None)
    except TypeError as e:
        raise CheckpointError(f"{path}: invalid geometry: {e}") from e
    return model, meta


# ------------------------------------------------------------------------------ reference
@dataclass(frozen=True)
class CheckpointRef:
    """A checkpoint file and the sha256 of its bytes, as one value.

    Studies record it (a rerun with another checkpoint is another study), workers load it
    (:meth:`load` refuses a file that changed since the reference was made), and every load
    checks the network against the scenario's image geometry.

    Attributes:
        path: The file (absolute).
        sha256: The digest of its bytes.
    """

    path: Path
    sha256: str

    @classmethod
    def from_path(cls, path: str | Path) -> CheckpointRef:
        """References an existing checkpoint file.

        Raises:
            CheckpointError: the file does not exist.
        """
        path = Path(path)
        if not path.is_file():
            raise CheckpointError(f"checkpoint not found: {path} (train one with "
                                  f"'python -m experiments.train_fcn', or pass --checkpoint)")
        return cls(path.resolve(), _file_sha256(path))

    @property
    def fea_calibration_path(self) -> Path:
        """Where this checkpoint's task-level Fea^t calibrations live: beside it, named
        ``<stem>.fea_calibration.json`` (a :class:`~grop_drake.feasibility.calibration.
        FeaCalibrationFile`; :mod:`~grop_drake.learning.fea_calibration` reads it)."""
        return self.path.with_name(self.path.stem + FEA_CALIBRATION_SUFFIX)

    @classmethod
    def shipped(cls, scenario: Scenario | None = None) -> CheckpointRef:
        """The checkpoint shipped for ``scenario``: the one trained for its world family
        (:data:`FAMILY_CHECKPOINTS`) when the scenario is exactly that family, otherwise (and
        for None) ``fcn_small``, the default world's. A variant of a family (any field
        changed) gets ``fcn_small``: no shipped network was trained for it."""
        if scenario is not None:
            fingerprint = scenario_fingerprint(scenario)
            for name, file in FAMILY_CHECKPOINTS.items():
                if shipped_fingerprint(name) == fingerprint:
                    return cls.from_path(shipped_checkpoint(file))
        return cls.from_path(shipped_checkpoint())

    def scenario_mismatch(self, scenario: Scenario | str) -> str | None:
        """A warning when ``scenario`` is not the world the checkpoint was trained in (a model
        outside its training world can be confidently wrong), else None.

        The training world is the scenario the checkpoint records, and for a shipped
        checkpoint its shipped world (``banquet`` for ``fcn_small``, each family's for
        :data:`FAMILY_CHECKPOINTS`). A scenario whose only differences are
        sections that change no image and no label
        (:func:`~grop_drake.world.scenario_io.outcome_world`: the rivals' parameters, a
        velocity, the station's settings) is the same world. Other checkpoints that record no
        scenario give None.

        Args:
            scenario: The run's scenario, or its fingerprint.
        """
        # A shipped file is judged by its shipped world: the digest it records was taken when
        # it was trained, and the scenario schema has gained fields since.
        family = _shipped_family(self.path)
        trained = None if family else self.load()[1].get("scenario_sha256")
        if not trained and (family is None or isinstance(scenario, str)):
            return None
        if isinstance(scenario, str):
            same, current = {scenario}, scenario
        else:
            current = scenario_fingerprint(scenario)
            same = {current, scenario_fingerprint(outcome_world(scenario))}
        if family is not None:
            if _shipped_outcome_fingerprint(family) in same:
                return None
            return (f"warning: checkpoint {self.path.name} was trained in the shipped world "
                    f"{family!r}, not in this scenario (sha256 {current[:12]}...): its "
                    f"feasibility predictions may be far off here; train one for it "
                    f"(collect_dataset, then train_fcn) or pass --checkpoint")
        if trained in same:
            return None
        return (f"warning: checkpoint {self.path.name} was trained in another scenario "
                f"(sha256 {trained[:12]}..., this run's is {current[:12]}...): its "
                f"feasibility predictions may be far off here")

    @classmethod
    def resolve(cls, checkpoint: CheckpointRef | str | Path | None,
                scenario: Scenario | None = None) -> CheckpointRef:
        """The one rule for a checkpoint argument: None is the shipped checkpoint for
        ``scenario`` (:meth:`shipped`), a CheckpointRef is itself, a path is
        :meth:`from_path` of it.

        Raises:
            CheckpointError: the path (or the shipped file) does not exist.
            TypeError: anything else (a bug in the caller, not a user error).
        """
        if checkpoint is None:
            return cls.shipped(scenario)
        if isinstance(checkpoint, CheckpointRef):
            return checkpoint
        if isinstance(checkpoint, str | Path):
            return cls.from_path(checkpoint)
        raise TypeError(f"a checkpoint is a CheckpointRef, a path or None; got "
                        f"{type(checkpoint).__name__}")

    def load_for(self, scenario) -> tuple[FeasibilityNet, dict[str, Any]]:
        """:meth:`load`, checked against the image geometry the scenario renders.

        Raises:
            CheckpointError: as :meth:`load`; notably a checkpoint trained for another image
                geometry than ``geometry_from_scenario(scenario)[0]``.
        """
        return self.load(geometry_from_scenario(scenario)[0])

    def load(self, image_geometry: TopDownImageGeometry | None = None
             ) -> tuple[FeasibilityNet, dict[str, Any]]:
        """The model and its meta (cached per process by path and digest).

        Args:
            image_geometry: The geometry the caller renders (e.g. from the scenario); the
                checkpoint must have been trained on exactly it.

        Raises:
            CheckpointError: a corrupt file, a file changed since this reference was made, a
                checkpoint that records no image geometry, or one trained for another geometry.
        """
        model, meta = _load_cached(str(self.path), self.sha256)
        if image_geometry is not None:
            trained = meta.get("image_geometry")
            if trained is None:
                raise CheckpointError(f"{self.path.name} records no image geometry, so it cannot "
                                      f"be checked against the scenario's {image_geometry}: "
                                      f"re-save it with save_checkpoint(..., image_geometry=...)")
            if trained != image_geometry:
                raise CheckpointError(f"{self.path.name} was trained on images {trained}, the "
                                      f"scenario renders {image_geometry}")
        return model, meta

    def info(self) -> dict[str, Any]:
        """What reports say about the checkpoint (file, digest, model, training data)."""
        _, meta = self.load()
        stat = self.path.stat()
        return {"path": self.path.name, "sha256": self.sha256, "size": stat.st_size,
                "mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(stat.st_mtime)),
                "model": getattr(meta.get("model_config"), "name", None),
                "metrics": meta.get("metrics") or {},
                "dataset_manifest_sha256": meta.get("dataset_manifest_sha256")}


def _file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, sha256: str):
    model, meta = load_checkpoint(path)
    if _file_sha256(path) != sha256:
        raise CheckpointError(f"checkpoint {path} changed after it was referenced (sha256 "
                              f"{sha256[:12]}...): rerun with the file you want")
    return model, meta
