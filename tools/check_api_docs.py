"""Checks the API reference: pdoc documents every public module of grop_drake, with no warning.

    python -m tools.check_api_docs OUTDIR

Runs ``python -m pdoc -o OUTDIR grop_drake`` (OUTDIR must be absent or empty, so that no stale
page from an earlier run can stand in for a missing one) and fails, with exit status 1 and one
line per problem, when pdoc exits non-zero, warns (pdoc prints every warning as a ``Warn:``
line: an ``__all__`` entry that does not resolve, a module that does not import, ...), or
writes no page for a public module. Exit status 2: bad arguments.

Public modules: every module file of the installed ``grop_drake`` whose dotted name has no
part starting with ``_`` (a package's ``__init__.py`` is the package's page). pdoc walks only
the submodules a package's ``__all__`` names, so a package with ``__all__`` must list its
submodules there (see ``grop_drake/__init__.py``); this check is what notices when one is
forgotten. Not collected by pytest (no ``test_`` prefix).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

PACKAGE = "grop_drake"


def package_dir(package: str = PACKAGE) -> Path:
    """The folder of the package that ``python -m pdoc`` imports (found, not imported)."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit(f"error: package {package} not found")
    return Path(next(iter(spec.submodule_search_locations)))


def public_modules(root: Path, package: str = PACKAGE) -> list[str]:
    """The dotted names of the public modules in the folder ``root`` of ``package``, sorted."""
    out = []
    for path in root.rglob("*.py"):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        # A file in a folder without __init__.py is no module of the package (pdoc skips it).
        if not any(p.startswith("_") for p in parts) and (path.parent / "__init__.py").is_file():
            out.append(".".join(parts))
    return sorted(out)


def page_of(module: str) -> Path:
    """pdoc's page of a module, relative to its output folder (``a/b/c.html`` for ``a.b.c``)."""
    return Path(*module.split(".")).with_suffix(".html")


def missing_pages(outdir: Path, modules: list[str]) -> list[str]:
    """The modules that have no page under ``outdir``."""
    return [m for m in modules if not (outdir / page_of(m)).is_file()]


def pdoc_warnings(output: str) -> list[str]:
    """pdoc's warnings in its printed output (each starts a line with ``Warn:``)."""
    return [line for line in output.splitlines() if line.startswith("Warn:")]


def check(outdir: Path, package: str = PACKAGE, path: Path | None = None) -> list[str]:
    """Runs pdoc on ``package`` into ``outdir`` and returns the problems (empty: the reference
    is complete). ``path``: a folder to put first on pdoc's module path (the tests' packages)."""
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(path), *filter(None, [env.get("PYTHONPATH")])])
    r = subprocess.run([sys.executable, "-m", "pdoc", "-o", str(outdir), package],
                       capture_output=True, text=True, env=env)
    problems = [f"pdoc warns: {w}" for w in pdoc_warnings(r.stdout + r.stderr)]
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        problems.append(f"pdoc exited with status {r.returncode}: {tail}")
    problems += [f"no page for public module {m} (expected {page_of(m)}; is it in its "
                 f"package's __all__?)" for m in missing_pages(outdir, public_modules(
                     package_dir(package) if path is None else path / package, package))]
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.check_api_docs",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("outdir", type=Path, help="where pdoc writes the pages (absent or empty)")
    args = parser.parse_args(argv)
    if args.outdir.exists() and (not args.outdir.is_dir() or any(args.outdir.iterdir())):
        print(f"error: {args.outdir} exists and is not an empty folder (stale pages would hide "
              f"missing ones); give a new folder", file=sys.stderr)
        return 2
    problems = check(args.outdir)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        return 1
    print(f"API reference complete: {len(public_modules(package_dir()))} public modules, no "
          f"pdoc warning ({args.outdir})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
