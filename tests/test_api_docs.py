"""The API reference (pdoc, ``tools/check_api_docs.py``): every public module gets a page, the
lazy top-level names are documented where they live, and the check catches what broke it."""

import ast
import re
import textwrap

import pytest

import grop_drake
from tools import check_api_docs
from tools.check_api_docs import check, package_dir, page_of, public_modules

ROOT = package_dir()


def _all_names(init) -> set[str]:
    """The strings a package's ``__init__.py`` puts in ``__all__`` (``=`` and ``+=``)."""
    names = set()
    for node in ast.parse(init.read_text()).body:
        target = (node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1
                  else node.target if isinstance(node, ast.AugAssign) else None)
        if isinstance(target, ast.Name) and target.id == "__all__":
            names |= {c.value for c in ast.walk(node.value)
                      if isinstance(c, ast.Constant) and isinstance(c.value, str)}
    return names


def test_public_modules_and_their_pages():
    modules = public_modules(ROOT)
    assert {"grop_drake", "grop_drake.world.scenario", "grop_drake.studies.calibration.oracle",
            "grop_drake.learning.checkpoint", "grop_drake.cli"} <= set(modules)
    assert not [m for m in modules if any(p.startswith("_") for p in m.split("."))]
    assert page_of("grop_drake") == page_of("grop_drake.x").parent.with_suffix(".html")
    assert str(page_of("grop_drake.world.scenario")) == "grop_drake/world/scenario.html"


def test_every_package_all_lists_its_public_submodules():
    """pdoc walks only the submodules ``__all__`` names (the check's fast half)."""
    modules = public_modules(ROOT)
    forgotten = {}
    for init in ROOT.rglob("__init__.py"):
        names = _all_names(init)
        if not names:
            continue  # no __all__: pdoc documents every public submodule
        package = ".".join(["grop_drake", *init.parent.relative_to(ROOT).parts])
        children = {m.rsplit(".", 1)[1] for m in modules
                    if "." in m and m.rsplit(".", 1)[0] == package}
        if children - names:
            forgotten[package] = sorted(children - names)
    assert not forgotten, f"public submodules missing from __all__: {forgotten}"


def test_the_lazy_top_level_names_are_documented_where_they_live():
    # The package's __all__ is its modules (pdoc cannot resolve lazy names); the names
    # importable from it are listed in its docstring, each under its defining module.
    doc = grop_drake.__doc__
    listed = set(re.findall(r"`(grop_drake(?:\.\w+)+)`", doc))
    expected = {f"grop_drake.{module}.{name}" for name, module in grop_drake._EXPORTS.items()}
    assert listed == expected
    assert set(grop_drake.__all__) == {m.split(".")[1] for m in public_modules(ROOT)
                                       if m.count(".") == 1}
    assert set(grop_drake._EXPORTS) <= set(dir(grop_drake))


def _package(root, init: str) -> None:
    (root / "lazypkg").mkdir(parents=True)
    (root / "lazypkg" / "__init__.py").write_text(textwrap.dedent(init))
    (root / "lazypkg" / "sub.py").write_text('"""A submodule."""\n\n\n'
                                             'def thing():\n    """A function."""\n')


def test_the_check_catches_lazy_all_entries_and_hidden_submodules(tmp_path):
    # The state this check was written for: a lazy name in __all__ ("does not resolve") and
    # an __all__ that hides the submodule (no page).
    _package(tmp_path / "bad", '''\
        """A package with a lazy re-export."""
        __all__ = ["thing"]


        def __getattr__(name):
            if name == "thing":
                from lazypkg.sub import thing
                return thing
            raise AttributeError(name)
        ''')
    problems = check(tmp_path / "bad_api", "lazypkg", tmp_path / "bad")
    assert any(p.startswith("pdoc warns:") and "'thing'" in p and "does not resolve" in p
               for p in problems), problems
    assert any("no page for public module lazypkg.sub" in p for p in problems), problems
    # The fix this repository uses: __all__ names the submodule.
    _package(tmp_path / "good", '"""A package."""\n__all__ = ["sub"]\n')
    assert check(tmp_path / "good_api", "lazypkg", tmp_path / "good") == []
    assert (tmp_path / "good_api" / "lazypkg" / "sub.html").is_file()


def test_the_check_refuses_a_folder_with_pages(tmp_path, capsys):
    (tmp_path / "old.html").write_text("stale")
    assert check_api_docs.main([str(tmp_path)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("error:") and "not an empty folder" in err[0]


@pytest.mark.slow
def test_grop_drake_api_reference_is_complete(tmp_path, capsys):
    assert check_api_docs.main([str(tmp_path / "api")]) == 0, capsys.readouterr().err
    assert (tmp_path / "api" / "grop_drake" / "world" / "scenario.html").is_file()
