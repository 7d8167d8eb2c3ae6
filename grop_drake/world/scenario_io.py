"""Scenario text: loading, YAML bounds, dumping, fingerprints and overrides.

The typed :class:`~grop_drake.world.scenario.Scenario` and its validation are
:mod:`grop_drake.world.scenario`'s; this module reads and writes it: :func:`LoadScenario`
(defaults, then a ``*.scenarios.yaml`` entry, then ``--scenario_text``), the bounds every
scenario YAML is checked against before Drake's loader sees it (:func:`check_yaml_bounds`),
:func:`dump_scenario` / :func:`scenario_from_yaml` / :func:`scenario_fingerprint`, and
:func:`with_overrides`, the one way to vary a scenario (with the calibrated
:data:`WORLD_PARAMETERS`).
"""

import dataclasses
import functools
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from grop_drake.resources import default_scenario_file
from grop_drake.world.scenario import (
    DEFAULT_SCENARIO_NAME,
    BaselineParams,
    NavigationParams,
    Scenario,
    ScenarioError,
    SimulationParams,
)

__all__ = ["LoadScenario", "MAX_SCENARIO_BYTES", "MAX_YAML_ALIASES", "MAX_YAML_DEPTH",
           "WORLD_PARAMETERS", "check_yaml_bounds", "dump_scenario", "outcome_world",
           "parameter_overrides", "scenario_fingerprint", "scenario_from_yaml", "scenario_names",
           "scenario_values", "shipped_fingerprint", "with_overrides"]


# ------------------------------------------------------------------------------ loading
#: Bounds on scenario YAML, checked before Drake's loader sees it (a 50 MB file or a
#: "billion laughs" of nested aliases would otherwise take minutes and gigabytes).
MAX_SCENARIO_BYTES = 1 << 20
MAX_YAML_ALIASES = 64
MAX_YAML_DEPTH = 32


def check_yaml_bounds(text: str, where: str) -> None:
    """Refuses YAML larger than :data:`MAX_SCENARIO_BYTES`, with more than
    :data:`MAX_YAML_ALIASES` aliases or nested deeper than :data:`MAX_YAML_DEPTH`, from
    PyYAML's event stream (nothing is constructed or expanded; any tag, e.g. Drake's
    ``!Rpy``, is fine here).

    Raises:
        ScenarioError: naming ``where`` and the bound.
    """
    size = len(text.encode())
    if size > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{where}: {size} bytes of YAML, at most {MAX_SCENARIO_BYTES}")
    aliases = depth = 0
    try:
        for event in yaml.parse(text):
            if isinstance(event, yaml.AliasEvent):
                aliases += 1
                if aliases > MAX_YAML_ALIASES:
                    raise ScenarioError(f"{where}: more than {MAX_YAML_ALIASES} YAML aliases")
            elif isinstance(event, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    raise ScenarioError(f"{where}: YAML nested deeper than {MAX_YAML_DEPTH}")
            elif isinstance(event, yaml.CollectionEndEvent):
                depth -= 1
    except yaml.YAMLError as e:
        raise ScenarioError(f"{where}: invalid YAML: {_one_line(e)}") from e


def _read_scenario_file(path: Path) -> str:
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{path}: {size} bytes, a scenario file has at most "
                                f"{MAX_SCENARIO_BYTES}")
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read scenario file: {_one_line(e)}") from e
    check_yaml_bounds(text, str(path))
    return text


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """The entry names of a ``*.scenarios.yaml`` file (default: the shipped one).

    The file is composed, not constructed: Drake's tags (``!Rpy``, ...) are accepted here as
    by ``yaml_load_typed``, and aliases are not expanded.
    """
    path = _scenario_file(filename)
    text = _read_scenario_file(path)
    try:
        node = yaml.compose(text)
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: cannot read scenario file: {_one_line(e)}") from e
    if not isinstance(node, yaml.MappingNode):
        raise ScenarioError(f"{path}: a scenario file must map names to scenarios")
    return sorted(str(k.value) for k, _ in node.value)


def _scenario_file(filename: str | Path | None) -> Path:

    path = Path(filename) if filename is not None else default_scenario_file()
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    return path


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split())


def LoadScenario(
    *,
    filename: str | Path | None = None,
    scenario_name: str | None = None,
    scenario_text: str = "{}",
) -> Scenario:
    """Loads a Scenario: defaults, then ``filename[scenario_name]``, then ``scenario_text``.

    Args:
        filename: A ``*.scenarios.yaml`` file (a map of names to scenarios). Defaults to the
            shipped ``grop.scenarios.yaml``.
        scenario_name: The entry in ``filename``; defaults to ``banquet``.
        scenario_text: YAML applied on top (e.g. ``"{noise: {sigma_xy: 0.05}}"``).

    Raises:
        ScenarioError: on an unknown file, name or key, invalid YAML, or inconsistent values.
    """
    path = _scenario_file(filename)
    scenario_name = scenario_name or DEFAULT_SCENARIO_NAME
    names = scenario_names(path)
    if scenario_name not in names:
        raise ScenarioError(f"unknown scenario name {scenario_name!r} in {path.name}; valid "
                            f"names: {', '.join(names)}")
    scenario = _load_typed(f"{path.name} [{scenario_name}]", filename=str(path),
                           child_name=scenario_name, defaults=Scenario())
    if scenario_text.strip():
        check_yaml_bounds(scenario_text, "scenario_text")
        scenario = _load_typed("scenario_text", data=scenario_text, defaults=scenario)
    scenario.package_xmls = [str((path.parent / p).resolve()) if not Path(p).is_absolute()
                             else p for p in scenario.package_xmls]
    return scenario.validate()


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (round-trips through :func:`scenario_from_yaml`)."""
    return yaml_dump_typed(scenario)


def scenario_from_yaml(text: str) -> Scenario:
    """Parses a complete scenario from :func:`dump_scenario` text (nothing layered under it,
    so a worker sees exactly the parent's scenario).

    Raises:
        ScenarioError: on YAML that does not parse as a Scenario or is inconsistent.
    """
    return _load_typed("scenario YAML", data=text).validate()


def scenario_fingerprint(scenario: Scenario) -> str:
    """A stable sha256 of the scenario's YAML (for dataset manifests and result stores)."""
    return hashlib.sha256(dump_scenario(scenario).encode()).hexdigest()


def outcome_world(scenario: Scenario) -> Scenario:
    """The scenario with the sections that change no trial outcome and no image at their
    defaults: ``navigation.velocity`` (a cost), ``baselines`` (the rivals' own parameters) and
    ``simulation`` (the station's). Two scenarios with equal outcome worlds give a Psi the same
    images and the kinematic judge the same labels (a Psi or a Fea^t calibration of one holds
    for the other)."""
    return dataclasses.replace(
        scenario, baselines=BaselineParams(), simulation=SimulationParams(),
        navigation=dataclasses.replace(scenario.navigation,
                                       velocity=NavigationParams().velocity))


@functools.lru_cache(maxsize=8)
def shipped_fingerprint(name: str) -> str:
    """The fingerprint of the shipped scenario file's entry ``name``: a scenario *is* that
    shipped world when its own fingerprint equals it (parsed once per process).

    Raises:
        ScenarioError: no such entry.
    """
    return scenario_fingerprint(LoadScenario(scenario_name=name))


def with_overrides(scenario: Scenario, overrides: Mapping[str, Any] | str, *,
                   where: str = "scenario overrides") -> Scenario:
    """``scenario`` with ``overrides`` layered on top, validated: the one way to vary a
    scenario (the sensitivity study's settings, the calibration's candidate worlds,
    ``--scenario_text``).

    Nested fields merge (``{"noise": {"sigma_xy": 0.1}}`` changes one field of ``noise`` and
    keeps the others). ``overrides`` is a nested mapping of plain values, or YAML text (which
    may use Drake's tags, e.g. ``!Rpy``); either way Drake's ``yaml_load_typed`` reads it
    against the schema, so an unknown key or a wrong type is refused.

    Raises:
        ScenarioError: ``where: <the problem>`` for unknown keys, wrong types or bad values.
    """
    text = overrides if isinstance(overrides, str) else json.dumps(_plain(overrides))
    check_yaml_bounds(text, where)
    out = _load_typed(where, data=text, defaults=scenario)
    try:
        return out.validate()
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from e


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists and mappings as dicts (JSON is YAML flow syntax)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


#: The world's calibrated parameters (BUILD-notes.md, "World calibration"): name -> the
#: scenario field it is, or the two fields of a ``[low, high]`` pair held apart in the schema.
#: The calibration's candidate worlds and every study's ``world`` summary read them here.
WORLD_PARAMETERS: dict[str, str | tuple[str, str]] = {
    "placement": "targets.placement", "edge_margin": "targets.edge_margin",
    "edge_offset_range": "targets.edge_offset_range",
    "chairs": ("environment.min_chairs", "environment.max_chairs"),
    "gap": "environment.edge_gap_range", "sigma_xy": "noise.sigma_xy"}


def _field(scenario: Scenario, path: str) -> Any:
    value: Any = scenario
    for name in path.split("."):
        value = getattr(value, name)
    return list(value) if isinstance(value, list | tuple) else value


def scenario_values(scenario: Scenario,
                    parameters: Mapping[str, str | tuple[str, str]] = WORLD_PARAMETERS
                    ) -> dict[str, Any]:
    """Parameter name -> the scenario's value (a pair of fields as ``[low, high]``)."""
    return {name: ([_field(scenario, p) for p in path] if isinstance(path, tuple)
                   else _field(scenario, path)) for name, path in parameters.items()}


def parameter_overrides(values: Mapping[str, Any],
                        parameters: Mapping[str, str | tuple[str, str]] = WORLD_PARAMETERS
                        ) -> dict[str, Any]:
    """The nested overrides (for :func:`with_overrides`) that set the named parameters,
    in ``parameters``' order."""
    out: dict[str, Any] = {}
    for name, path in parameters.items():
        if name not in values:
            continue
        pairs = (zip(path, values[name], strict=True) if isinstance(path, tuple)
                 else [(path, values[name])])
        for field_path, value in pairs:
            *parents, leaf = field_path.split(".")
            node = out
            for parent in parents:
                node = node.setdefault(parent, {})
            node[leaf] = _plain(value)
    return out


#: What Drake's typed YAML loader raises for text that is not a Scenario.
_YAML_ERRORS = (RuntimeError, KeyError, TypeError, ValueError, yaml.YAMLError)


def _load_typed(where: str, **kwargs) -> Scenario:
    """``yaml_load_typed(schema=Scenario, **kwargs)`` with every failure as one
    :class:`ScenarioError` naming ``where`` (the one error wrapping of scenario text)."""
    try:
        return yaml_load_typed(schema=Scenario, **kwargs)
    except ScenarioError:
        raise
    except _YAML_ERRORS as e:
        raise ScenarioError(f"{where}: {_one_line(e)}") from e
