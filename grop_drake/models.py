"""Package map for the models shipped under ``models/sdf`` (``package://grop_drake/...``)."""

from __future__ import annotations

from pathlib import Path

from pydrake.multibody.parsing import PackageMap, Parser

#: Root of the ``grop_drake`` model package (holds ``package.xml``).
MODELS_DIR = Path(__file__).resolve().parents[1] / "models" / "sdf"


def AddGropPackage(package_map: PackageMap) -> None:
    """Registers the ``grop_drake`` model package with ``package_map`` (idempotent)."""
    if not package_map.Contains("grop_drake"):
        package_map.AddPackageXml(str(MODELS_DIR / "package.xml"))


def MakeParser(plant, scene_graph=None) -> Parser:
    """Returns a strict Parser for ``plant`` that knows ``package://grop_drake``."""
    parser = Parser(plant, scene_graph) if scene_graph is not None else Parser(plant)
    parser.SetStrictParsing()
    AddGropPackage(parser.package_map())
    return parser


def resolve_model_uri(uri: str) -> Path:
    """Maps a ``package://grop_drake/...`` URI to its file path."""
    prefix = "package://grop_drake/"
    if not uri.startswith(prefix):
        raise ValueError(f"not a grop_drake model URI: {uri!r}")
    return MODELS_DIR / uri[len(prefix):]
