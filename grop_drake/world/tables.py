"""The scenario's static world in a MultibodyPlant, and the geometry read back from it.

* :func:`AddWorld` adds the scenario's directives (and an environment's chairs) to a plant,
  after checking every included directives file and model URI (no include cycles, no path
  that climbs out of its package).
* :func:`table_geometry` reads a table's pose and size from its collision boxes in the plant,
  so nothing downstream restates the models' geometry: chairs, targets, the sides of the
  table and the loading check all use what the directives actually put in the world.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Box
from pydrake.multibody.parsing import (
    ModelDirective,
    ModelDirectives,
    PackageMap,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from grop_drake.errors import UserError
from grop_drake.resources import AddGropPackage, MakeParser, resolve_model_uri
from grop_drake.world.scenario import Scenario, ScenarioError, world_aligned
from grop_drake.world.scenario_io import dump_scenario, scenario_from_yaml

__all__ = ["MAX_INCLUDE_DEPTH", "AddWorld", "ModelError", "TableGeometry", "check_directives",
           "table_geometry"]

#: Deepest allowed nesting of ``add_directives`` files.
MAX_INCLUDE_DEPTH = 16


class ModelError(UserError, RuntimeError):
    """A model file or directive that Drake cannot load (names the file)."""


@dataclass(frozen=True)
class TableGeometry:
    """An axis-aligned table: centre (x, y), size (length along x, width along y), top z."""

    center: tuple[float, float]
    size: tuple[float, float]
    top_z: float

    @property
    def half(self) -> np.ndarray:
        return 0.5 * np.asarray(self.size)

    def contains_xy(self, p: np.ndarray, margin: float = 0.0) -> bool:
        """True if the point is on the table top at least ``margin`` from every edge."""
        d = np.abs(np.asarray(p, dtype=float)[:2] - np.asarray(self.center))
        return bool(np.all(d <= self.half - margin))

    def distance_xy(self, p: np.ndarray) -> float:
        """Horizontal distance from a point to the table top's rectangle (0 on it)."""
        d = np.abs(np.asarray(p, dtype=float)[:2] - np.asarray(self.center)) - self.half
        return float(np.linalg.norm(np.maximum(d, 0.0)))

    def side_of(self, p: np.ndarray) -> str:
        """The long side ('south' for y below the centre line, else 'north')."""
        return "south" if float(p[1]) < self.center[1] else "north"

    def to_dict(self) -> dict:
        return {"center": [float(v) for v in self.center],
                "size": [float(v) for v in self.size], "top_z": float(self.top_z)}

    @staticmethod
    def from_dict(d: dict) -> TableGeometry:
        return TableGeometry(tuple(float(v) for v in d["center"]),
                             tuple(float(v) for v in d["size"]), float(d["top_z"]))


# ------------------------------------------------------------------------------ directives
def _included_files(directive: ModelDirective) -> list[str]:
    out = []
    if directive.add_directives is not None:
        out.append(directive.add_directives.file)
    return out


def _model_files(directive: ModelDirective) -> list[str]:
    return [directive.add_model.file] if directive.add_model is not None else []


def check_directives(directives: Iterable[ModelDirective], package_map: PackageMap) -> None:
    """Walks the directives and every file they include, before Drake does.

    Raises:
        ScenarioError: an include cycle, nesting deeper than :data:`MAX_INCLUDE_DEPTH`, a model
            or directives URI outside its package, or a missing / unparsable file.
    """
    from pydrake.common.yaml import yaml_load_typed

    def walk(items, chain: tuple[Path, ...]) -> None:
        for d in items:
            for uri in _model_files(d):
                try:
                    path = resolve_model_uri(uri, package_map)
                except ValueError as e:
                    raise ScenarioError(f"directives: {e}") from e
                if not path.is_file():
                    raise ScenarioError(f"directives: model file not found: {uri} ({path})")
            for uri in _included_files(d):
                try:
                    path = resolve_model_uri(uri, package_map).resolve()
                except ValueError as e:
                    raise ScenarioError(f"directives: {e}") from e
                if path in chain:
                    cycle = " -> ".join(p.name for p in (*chain, path))
                    raise ScenarioError(f"directives include themselves: {cycle}")
                if len(chain) >= MAX_INCLUDE_DEPTH:
                    raise ScenarioError(f"directives nest deeper than {MAX_INCLUDE_DEPTH} "
                                        f"files at {uri}")
                if not path.is_file():
                    raise ScenarioError(f"directives: file not found: {uri} ({path})")
                try:
                    nested = yaml_load_typed(schema=ModelDirectives, filename=str(path))
                except Exception as e:  # noqa: BLE001 - any parse failure of a user file
                    raise ScenarioError(f"directives file {path.name}: "
                                        f"{' '.join(str(e).split())}") from e
                walk(nested.directives, (*chain, path))

    walk(list(directives), ())


def AddWorld(plant, scenario: Scenario, environment=None, parser=None):
    """Adds the static world and the environment's chairs/people (all welded) to ``plant``.

    Args:
        plant: An unfinalized MultibodyPlant.
        scenario: Its directives (and ``package_xmls``).
        environment: A :class:`grop_drake.world.scene.Environment` (chairs), or None.
        parser: The Parser to use (default :func:`grop_drake.resources.MakeParser`).

    Returns:
        The list of added ModelInstanceInfo.

    Raises:
        ScenarioError: bad directives (see :func:`check_directives`).
        ModelError: Drake cannot load a model.
    """
    if parser is None:
        parser = MakeParser(plant, package_xmls=scenario.package_xmls)
    else:
        AddGropPackage(parser.package_map(), scenario.package_xmls)
    directives = list(scenario.directives)
    check_directives(directives, parser.package_map())
    if environment is not None:
        directives += environment.directives()
    try:
        return ProcessModelDirectives(ModelDirectives(directives=directives), plant, parser)
    except RuntimeError as e:
        raise ModelError(f"could not load the scenario's world: {e}") from e


# --------------------------------------------------------------------------- table geometry
def table_geometry(scenario: Scenario, model: str | None = None) -> TableGeometry:
    """The pose and size of a table model of the scenario, read from its collision boxes.

    Args:
        scenario: The scenario (its directives add the table).
        model: The model instance name (default: ``scenario.banquet_table``).

    Raises:
        ScenarioError: no such model instance, a table without collision boxes, or one that is
            not axis-aligned (the sides of the table are world south/north).
    """

    return _table_geometry(dump_scenario(scenario), model or scenario.banquet_table)


class _SdformatWarnings(logging.Handler):
    """Collects the warnings Drake's parsers log (pydrake sends them to ``logging``'s
    ``drake`` logger) while the block runs."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())

    def __enter__(self) -> _SdformatWarnings:
        logging.getLogger("drake").addHandler(self)
        return self

    def __exit__(self, *exc) -> None:
        logging.getLogger("drake").removeHandler(self)


@functools.lru_cache(maxsize=16)
def _table_geometry(scenario_yaml: str, model: str) -> TableGeometry:

    scenario = scenario_from_yaml(scenario_yaml)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    with _SdformatWarnings() as warnings:
        AddWorld(plant, scenario)
    # SDFormat replaces a zero or negative <size> by a 1 m cube and only warns: refuse it.
    boxes = [w for w in warnings.messages if "<size>" in w or "Box" in w]
    if boxes:
        raise ScenarioError(f"a model of the scenario has a box of zero or negative size "
                            f"(SDFormat: {boxes[0]}); sizes must be positive")
    plant.Finalize()
    names = [plant.GetModelInstanceName(ModelInstanceIndex(i))
             for i in range(plant.num_model_instances())]
    if not plant.HasModelInstanceNamed(model):
        raise ScenarioError(f"the scenario names table {model!r}, but its directives add no "
                            f"such model (models: {', '.join(sorted(names))})")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    inspector = scene_graph.model_inspector()
    instance = plant.GetModelInstanceByName(model)
    corners = []
    for body_index in plant.GetBodyIndices(instance):
        body = plant.get_body(body_index)
        X_WB = plant.EvalBodyPoseInWorld(plant_context, body)
        for geometry_id in plant.GetCollisionGeometriesForBody(body):
            shape = inspector.GetShape(geometry_id)
            if not isinstance(shape, Box):
                raise ScenarioError(f"table {model!r}: collision geometry "
                                    f"{inspector.GetName(geometry_id)!r} is a "
                                    f"{type(shape).__name__}; tables must be boxes")
            X_WG = X_WB.multiply(inspector.GetPoseInFrame(geometry_id))
            R = X_WG.rotation().matrix()
            # Only 0 or 180 deg of yaw: the sides (north/south = long edges) and the label
            # grid are laid out in world axes, so a table turned by 90 deg would silently get
            # its short ends as "north"/"south"; refuse it and say how to express it instead.
            if not world_aligned(R):
                yaw = math.degrees(math.atan2(R[1, 0], R[0, 0]))
                raise ScenarioError(
                    f"table {model!r} is rotated (yaw {yaw:.1f} deg, or tilted); only yaw 0 "
                    f"or 180 deg is supported (sides and label grid are in world axes): for "
                    f"a table turned by 90 deg, swap its box's length and width instead")
            half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
            for sx in (-1, 1):
                for sy in (-1, 1):
                    for sz in (-1, 1):
                        corners.append(X_WG.multiply(half * np.array([sx, sy, sz])))
    if not corners:
        raise ScenarioError(f"table {model!r} has no collision geometry")
    pts = np.array(corners)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center = tuple(float(round(v, 9)) for v in 0.5 * (lo[:2] + hi[:2]))
    size = tuple(float(round(v, 9)) for v in hi[:2] - lo[:2])
    return TableGeometry(center, size, float(round(hi[2], 9)))

