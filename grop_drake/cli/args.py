"""Parsing the command lines: the parser, argument types, and the flags every command shares
(output folder, executor, --quiet, the scenario). The library below takes typed values; only
this package (and the commands above it) sees an ``argparse.Namespace``."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from grop_drake.errors import UserError
from grop_drake.parallel import EXECUTOR_KINDS, set_drake_log_level
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME, LoadScenario, Scenario

__all__ = ["ArgumentParser", "add_executor_arguments", "add_output_arguments",
           "add_quiet_argument", "add_scenario_arguments", "claim_output", "finite_float",
           "float_list", "int_at_least", "name_list", "non_negative_float", "non_negative_int",
           "output_mode", "positive_float", "positive_int", "quiet_drake_logging",
           "scenario_from_args"]

# ------------------------------------------------------------------------------ parsing
class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    pass


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` with the project's help format and one-line errors."""

    def __init__(self, prog: str, description: str | None = None, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(prog=prog, description=description, **kwargs)

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        sys.exit(2)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def int_at_least(minimum: int, what: str):
    """argparse type: an integer >= ``minimum``; ``what`` names the quantity in the error
    (e.g. ``int_at_least(7000, "calibration root seeds")``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{what} are >= {minimum}, got {value}")
        return value

    parse.__name__ = f"int_at_least_{minimum}"
    return parse


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def float_list(text: str) -> list[float]:
    """argparse type: comma-separated finite numbers > 0 (e.g. ``0.2,0.4,0.8``)."""
    parts = [p for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}")
    return [positive_float(p) for p in parts]


def name_list(choices: Sequence[str]) -> Callable[[str], list[str]]:
    """argparse type: comma-separated names, each one of ``choices``."""

    def parse(text: str) -> list[str]:
        names = [p.strip() for p in text.split(",") if p.strip()]
        unknown = [n for n in names if n not in choices]
        if not names or unknown:
            raise argparse.ArgumentTypeError(f"unknown {unknown or text!r}; choose from "
                                             f"{', '.join(choices)}")
        return names

    return parse


def add_quiet_argument(parser: argparse.ArgumentParser) -> None:
    """``--quiet`` (no progress bars) and ``--verbose`` (Drake's INFO logging)."""
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--verbose", action="store_true", help="show Drake's INFO logging")


def add_output_arguments(parser: argparse.ArgumentParser, *, help_out: str,
                         default: str | None = None, resume: bool = True) -> None:
    """``--out`` with ``--overwrite`` (and ``--resume`` where a run can be continued)."""
    parser.add_argument("--out", required=default is None, default=default, help=help_out)
    group = parser.add_mutually_exclusive_group()
    if resume:
        group.add_argument("--resume", action="store_true",
                           help="continue the run already in --out (same configuration)")
    group.add_argument("--overwrite", action="store_true",
                       help="replace what --out already holds")


def output_mode(args: argparse.Namespace) -> str:
    """``new``, ``resume`` or ``overwrite`` from the flags of :func:`add_output_arguments`."""
    if getattr(args, "resume", False):
        return "resume"
    return "overwrite" if args.overwrite else "new"


def claim_output(path: str | Path, args: argparse.Namespace, *, folder: bool = True) -> Path:
    """The ``--out`` of a command that cannot resume: a new or empty folder (or a new file),
    or, with ``--overwrite``, whatever is there is replaced.

    Raises:
        UserError: ``path`` exists (and is not empty) without ``--overwrite``.
    """
    path = Path(path)
    if folder:
        busy = path.is_dir() and any(path.iterdir())
        if path.exists() and not path.is_dir():
            raise UserError(f"--out {path} exists and is not a folder")
    else:
        busy = path.exists()
        if path.is_dir():
            raise UserError(f"--out {path} is a folder; give a file name")
    if busy and not args.overwrite:
        raise UserError(f"--out {path} already exists{' and is not empty' if folder else ''}: "
                        f"pass --overwrite to replace it, or choose another --out")
    (path if folder else path.parent).mkdir(parents=True, exist_ok=True)
    return path


def add_executor_arguments(parser: argparse.ArgumentParser, workers: int = 2) -> None:
    """``--workers``, ``--executor`` and ``--scheduler``."""
    parser.add_argument("--workers", type=positive_int, default=workers,
                        help="worker processes (with --scheduler: tasks kept in flight)")
    parser.add_argument("--executor", choices=EXECUTOR_KINDS, default="process",
                        help="process (spawn pool), dask (pip install 'grop_drake[dask]') or "
                             "serial")
    parser.add_argument("--scheduler", default=None,
                        help="dask scheduler address tcp://HOST:PORT (default: a LocalCluster)")


def quiet_drake_logging(verbose: bool = False) -> None:
    """Drake logs INFO lines (e.g. for every collision checker) that break progress bars:
    keep warnings only, unless ``verbose``."""
    set_drake_log_level(logging.INFO if verbose else logging.WARNING)


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds the layered ``--scenario_file/--scenario_name/--scenario_text`` flags."""
    parser.add_argument("--scenario_file", default=None,
                        help="a *.scenarios.yaml file (default: the shipped grop.scenarios.yaml)")
    parser.add_argument("--scenario_name", default=None,
                        help=f"entry in the scenario file (default: {DEFAULT_SCENARIO_NAME})")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML overrides applied last, e.g. '{noise: {sigma_xy: 0.05}}' "
                             "(default: {})")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Loads the scenario named by the flags of :func:`add_scenario_arguments`."""
    return LoadScenario(filename=args.scenario_file, scenario_name=args.scenario_name,
                        scenario_text=args.scenario_text)
