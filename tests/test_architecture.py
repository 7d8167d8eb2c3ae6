"""The package's structure: floors import only from below, no cycles, no god modules, every
package in the wheel, no import-time heavy loads."""

from __future__ import annotations

import ast
import collections
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "grop_drake"

#: Floors, bottom first (README, "Contributing"). A module may import from its own floor and
#: those below, at module level or inside a function.
FLOORS = [
    ["errors", "fileio", "lifecycle", "resources", "parallel", "models"],
    ["feasibility.image_geometry"],
    ["feasibility"],
    ["world.scenario", "world.ur5e_dh"],
    ["world.scenario_io"],
    ["world.tables", "world.robot"],
    ["world.scene", "world.camera"],
    ["world.objects", "world.navigation"],
    ["world.planning_model"],
    ["world"],
    ["manipulation"],
    ["trials.trial"],
    ["trials.cache"],
    ["trials"],
    ["dataset.store"],
    ["dataset"],
    ["learning"],
    ["task_planning"],
    ["planning"],
    ["station.control", "station.holds", "station.judge"],
    ["station.drive", "station.program", "station.diagram"],
    ["station.executor"],
    ["station.episode"],
    ["station.physics"],
    ["station.check"],
    ["station"],
    ["systems"],
    ["visualization"],
    ["evaluation"],
    ["studies"],
    ["cli"],
    ["demo", "view", "experiments", "grop_drake"],
]

def _floor(module: str) -> int:
    """The floor of ``grop_drake.<module>`` (the longest matching prefix decides; ``""``, the
    package's own ``__init__``, is ``grop_drake``)."""
    module = module or "grop_drake"
    best, best_len = None, -1
    for i, names in enumerate(FLOORS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > best_len:
                best, best_len = i, len(name)
    assert best is not None, module
    return best


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(module: str, path: Path) -> list[tuple[str, int, bool]]:
    """``(imported grop_drake module, line, at module level)`` of a module."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    out = []
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                full = ".".join(["grop_drake", *base, *( [node.module] if node.module else [])])
            else:
                full = node.module or ""
            names = [full] + [f"{full}.{a.name}" for a in node.names]
        for name in names:
            if name == "grop_drake" or name.startswith("grop_drake."):
                out.append((name[len("grop_drake."):] if "." in name else "", node.lineno,
                            id(node) in top))
    return out


def test_no_import_cycles_and_no_upward_imports():
    modules = _modules()
    graph = collections.defaultdict(set)
    upward = []
    for module, path in modules.items():
        for target, line, _top in _imports(module, path):
            if target not in modules or target == "":
                # A name imported from a module (grop_drake.world.scene.Environment), or
                # ``from grop_drake import <submodule>`` (the submodule is listed itself).
                continue
            if target != module:
                # Function-level imports count: a loop closed inside a function is a loop.
                graph[module].add(target)
            if _floor(target) > _floor(module):
                upward.append(f"{module}:{line} imports {target}")
    assert not upward, "imports from a higher floor:\n" + "\n".join(upward)
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph[node]:
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*stack, node, nxt]))
            if not state.get(nxt):
                visit(nxt, [*stack, node])
        state[node] = 2

    for module in modules:
        if not state.get(module):
            visit(module, [])


def test_the_check_sees_a_planted_upward_import(tmp_path):
    """The floor check is not vacuous: an upward import in a copy of a module is found."""
    path = tmp_path / "scene.py"
    path.write_text("def f():\n    from grop_drake.planning.grop import Grop\n")
    found = [(t, _floor(t) > _floor("world.scene"))
             for t, _, _ in _imports("world.scene", path)]
    assert ("planning.grop", True) in found


def test_no_god_modules():
    big = {m: n for m, p in _modules().items()
           if (n := len(p.read_text().splitlines())) > 900}
    assert not big, f"modules over 900 lines: {big}"


def test_every_package_is_in_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {"grop_drake" + ("." + ".".join(p.parent.relative_to(PACKAGE).parts)
                             if p.parent != PACKAGE else "")
             for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    assert config["package-dir"] == {"grop_drake.models": "models/sdf",
                                     "grop_drake.experiments": "experiments",
                                     "grop_drake.examples": "examples"}


#: The imports kept light on purpose, and what it buys (measured on the 2-core machine):
#: ``import grop_drake`` resolves its public names on first use (the whole API loads Drake,
#: torch, clingo and OMPL: ~2 s, torch alone 1.5 s); the CLI package loads no torch, so
#: ``--help`` and argument errors answer without it; the dataset format and the synthetic
#: dataset read shards without Drake (``grop_drake.dataset`` 0.14 s, with the collection
#: 1.0 s). Everything else imports at module top (:data:`FUNCTION_LEVEL_IMPORTS` lists the
#: few imports of the project's own modules made inside a function, and why).
LIGHT = {"grop_drake": ("torch", "pydrake"), "grop_drake.world.scenario": ("torch",),
         "grop_drake.world.scenario_io": ("torch",),
         "grop_drake.cli": ("torch",), "grop_drake.feasibility": ("torch", "pydrake"),
         "grop_drake.dataset": ("torch", "pydrake"),
         "grop_drake.learning.synthetic": ("torch", "pydrake"),
         # The wheel's torch-free commands (CI runs them on Python 3.12 and 3.13, where PyPI's
         # torch is a CUDA build): a dataset under either judge and its figure.
         "grop_drake.dataset.collect": ("torch",), "grop_drake.station": ("torch",),
         "experiments.collect_dataset": ("torch",), "experiments.show_dataset": ("torch",)}


@pytest.mark.parametrize("module", sorted(LIGHT))
def test_light_imports(module):
    """The imports of :data:`LIGHT` stay light."""
    code = (f"import sys, {module}; print('torch' in sys.modules, "
            f"'pydrake' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split()
    if "torch" in LIGHT[module]:
        assert out[0] == "False", f"{module} imports torch"
    if "pydrake" in LIGHT[module]:
        assert out[1] == "False", f"{module} imports Drake"


#: Imports of the project's own modules made inside a function, and why (module: reason).
#: Everything else imports at module top.
FUNCTION_LEVEL_IMPORTS: dict[str, str] = {}


def test_no_function_level_imports():
    """Library modules import the project's own modules at module top (so the structure the
    floors describe is the structure that runs), except :data:`FUNCTION_LEVEL_IMPORTS`."""
    found = sorted({f"{m}:{line} imports {t}" for m, p in _modules().items()
                    for t, line, top in _imports(m, p) if not top and m not in
                    FUNCTION_LEVEL_IMPORTS})
    assert not found, "function-level imports:\n" + "\n".join(found)


def test_the_readme_quotes_the_floors():
    """The README's floors are :data:`FLOORS` (this file is their single source)."""
    readme = (ROOT / "README.md").read_text()
    block = readme.split("<!-- floors -->")[1].split("<!-- /floors -->")[0]
    quoted = [line.strip()[2:].split(", ") for line in block.strip().splitlines()
              if line.strip().startswith("- ")]
    assert quoted == FLOORS, "README.md's floors differ from tests/test_architecture.py FLOORS"


def test_the_root_holds_the_face_and_the_infrastructure_only():
    """At most 10 modules at the package root; every package under ~2,500 lines, or divided
    into subpackages a newcomer can read from their names."""
    root = sorted(p.stem for p in PACKAGE.glob("*.py"))
    assert len(root) <= 10, f"the root of grop_drake holds {len(root)} modules: {root}"
    for pkg in (p for p in PACKAGE.iterdir() if (p / "__init__.py").exists()):
        lines = sum(len(f.read_text().splitlines()) for f in pkg.rglob("*.py"))
        divided = any((sub / "__init__.py").exists() for sub in pkg.iterdir() if sub.is_dir())
        assert lines <= 2500 or divided, f"grop_drake/{pkg.name}: {lines} lines, one folder"
