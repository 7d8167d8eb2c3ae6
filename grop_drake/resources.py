"""Files shipped with grop_drake, and the Drake package map that finds the models.

Everything is located through :mod:`importlib.resources`, so the same code works from a source
checkout (``pip install -e``) and from an installed wheel:

* ``grop_drake.models`` is the model package (SDF files, ``package.xml``, ``*.dmd.yaml`` and
  ``*.scenarios.yaml``). In the repository it lives at the top-level ``models/sdf/`` (the
  design card's layout); ``pyproject.toml`` maps it into the package, so a wheel carries it
  as ``grop_drake/models/``.
* ``grop_drake/checkpoints/fcn_small.pt`` is the shipped feasibility network.

Model URIs are ``package://grop_drake/<file>``; nothing refers to Drake's downloadable models.
"""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Iterable
from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

__all__ = ["AddGropPackage", "MakeParser", "PACKAGE_NAME", "default_scenario_file",
           "models_dir", "resolve_model_uri", "shipped_checkpoint"]

#: The Drake package name of the shipped models (``package://grop_drake/...``).
PACKAGE_NAME = "grop_drake"
#: The shipped scenario file and its default entry.
SCENARIO_FILE_NAME = "grop.scenarios.yaml"
#: The shipped checkpoint, relative to the ``grop_drake`` package.
CHECKPOINT_NAME = "checkpoints/fcn_small.pt"


def _on_disk(resource, what: str) -> Path:
    path = Path(str(resource))
    if not path.exists():
        raise FileNotFoundError(f"grop_drake's {what} is missing at {path}: the installation is "
                                f"incomplete (reinstall grop_drake)")
    return path


def models_dir() -> Path:
    """The folder of the ``grop_drake`` model package (holds ``package.xml``)."""
    return _on_disk(importlib.resources.files("grop_drake.models"), "model folder")


def default_scenario_file() -> Path:
    """The shipped ``grop.scenarios.yaml``."""
    return _on_disk(models_dir() / SCENARIO_FILE_NAME, "scenario file")


def shipped_checkpoint(name: str = CHECKPOINT_NAME) -> Path:
    """An FCN checkpoint shipped with the package: by default ``fcn_small`` (the default
    world's, trained by our pipeline); ``name`` is its path inside the package."""
    return _on_disk(importlib.resources.files("grop_drake").joinpath(name),
                    "shipped checkpoint")


def AddGropPackage(package_map: PackageMap, package_xmls: Iterable[str | Path] = ()) -> None:
    """Registers the ``grop_drake`` model package, and any extra ``package.xml`` files, with
    ``package_map`` (idempotent: a package name already known is left as it is)."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(models_dir() / "package.xml"))
    for xml in package_xmls:
        path = Path(xml)
        if not path.is_file():
            raise FileNotFoundError(f"package.xml not found: {path}")
        probe = PackageMap.MakeEmpty()
        probe.AddPackageXml(str(path))
        for name in probe.GetPackageNames():
            if not package_map.Contains(name):
                package_map.Add(name, probe.GetPath(name))
            elif Path(package_map.GetPath(name)).resolve() != Path(probe.GetPath(name)).resolve():
                raise ValueError(f"{path} declares package {name!r}, which is already known at "
                                 f"{package_map.GetPath(name)}")


def MakeParser(plant, scene_graph=None, *, package_xmls: Iterable[str | Path] = ()) -> Parser:
    """A strict Parser for ``plant`` that knows ``package://grop_drake`` (and ``package_xmls``)."""
    parser = Parser(plant, scene_graph) if scene_graph is not None else Parser(plant)
    parser.SetStrictParsing()
    AddGropPackage(parser.package_map(), package_xmls)
    return parser


def resolve_model_uri(uri: str, package_map: PackageMap | None = None) -> Path:
    """The file of a ``package://NAME/...`` or ``file://`` URI (or a plain path), refusing a
    package URI that climbs out of its package (``package://grop_drake/../../etc``).

    Args:
        uri: The URI.
        package_map: Resolves package names (default: one that knows ``grop_drake`` only).

    Raises:
        ValueError: a malformed URI, an unknown package, or a path outside its package.
    """
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    if not uri.startswith("package://"):
        if "://" in uri:
            raise ValueError(f"unsupported model URI scheme: {uri!r} (use package://, file:// "
                             f"or a path)")
        return Path(uri)
    rest = uri[len("package://"):]
    name, _, relative = rest.partition("/")
    if not name or not relative:
        raise ValueError(f"malformed model URI {uri!r}: want package://NAME/PATH")
    if package_map is None:
        package_map = PackageMap.MakeEmpty()
        AddGropPackage(package_map)
    if not package_map.Contains(name):
        raise ValueError(f"model URI {uri!r}: unknown package {name!r} (known: "
                         f"{sorted(package_map.GetPackageNames())})")
    root = Path(package_map.GetPath(name)).resolve()
    path = Path(os.path.normpath(root / relative))
    if root != path and root not in path.parents:
        raise ValueError(f"model URI {uri!r} leaves its package {name!r} ({root})")
    return path
