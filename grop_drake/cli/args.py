"""Parsing the command lines: the parser, argument types, and the flags every command shares
(output folder, executor, --quiet, the scenario). The library below takes typed values; only
this package (and the commands above it) sees an ``argparse.Namespace``."""

from __future__ import annotations

import argparse
import logging
import math
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from grop_drake.errors import UserError
from grop_drake.fileio import claim_folder
from grop_drake.parallel import EXECUTOR_KINDS, set_drake_log_level
from grop_drake.trials.judge import JUDGE_NAMES
from grop_drake.trials.trial import check_scenario_world
from grop_drake.world.scenario import DEFAULT_SCENARIO_NAME, Scenario, ScenarioError
from grop_drake.world.scenario_io import LoadScenario

__all__ = ["ArgumentParser", "add_executor_arguments", "add_output_arguments",
           "add_quiet_argument", "add_scenario_arguments", "claim_output", "finite_float",
           "float_list", "int_at_least", "name_list", "non_negative_float", "non_negative_int",
           "output_mode", "plan_seconds", "positive_float", "positive_int", "quiet_drake_logging",
           "scenario_from_args", "seed_int", "MAX_COUNT", "MAX_PLAN_SECONDS", "MAX_SEED"]

# ------------------------------------------------------------------------------ parsing
class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Raw descriptions, and every flag's default in its help: added once (not beside a help
    text that already states it, nor a ``None`` that means "see the text")."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, argparse.SUPPRESS) \
                or isinstance(action, argparse._StoreTrueAction | argparse._StoreFalseAction) \
                or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)".lstrip()


def installed_command(text: str) -> str:
    """``text`` with ``python -m experiments.X`` / ``python -m grop_drake.X`` as the command a
    user has after installing the package, ``grop-drake X`` (``experiments`` is not a
    top-level package of the wheel)."""
    return re.sub(r"python -m (?:grop_drake\.experiments\.|experiments\.|grop_drake\.)(\w+)",
                  lambda m: f"grop-drake {m.group(1)}", text)


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` with the project's help format and one-line errors; the
    usage and description name the installed command (:func:`installed_command`)."""

    def __init__(self, prog: str, description: str | None = None, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(prog=installed_command(prog),
                         description=installed_command(description) if description else None,
                         **kwargs)

    def add_argument(self, *args, **kwargs):
        # A flag without a help text still shows its default ("defaults in every
        # --help").
        if kwargs.get("help") is None and kwargs.get("default") is not None \
                and kwargs.get("action") not in ("store_true", "store_false") \
                and args and str(args[0]).startswith("-"):
            kwargs["help"] = "(default: %(default)s)"
        return super().add_argument(*args, **kwargs)

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        sys.exit(2)


#: The largest count any flag takes (tasks, environments, trials, ...): a typo such as
#: ``--num_tasks 1000000000000`` is refused at once instead of planning for minutes first.
MAX_COUNT = 1_000_000
#: Seeds are 32-bit (what numpy's SeedSequence entropy and the dataset manifests keep).
MAX_SEED = 2 ** 32 - 1


def _int(text: str, lo: int, hi: int, what: str, too_low: str | None = None) -> int:
    """``text`` as an integer in [lo, hi]; ``too_low`` names the lower bound's meaning."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if value < lo:
        raise argparse.ArgumentTypeError(f"{too_low or 'must be'} >= {lo}, got {value}")
    if value > hi:
        raise argparse.ArgumentTypeError(f"must be <= {hi}, got {value}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer in [1, :data:`MAX_COUNT`]."""
    return _int(text, 1, MAX_COUNT, "a positive integer")


def non_negative_int(text: str) -> int:
    """argparse type: an integer in [0, :data:`MAX_COUNT`]."""
    return _int(text, 0, MAX_COUNT, "an integer >= 0")


def seed_int(text: str) -> int:
    """argparse type: a seed, an integer in [0, :data:`MAX_SEED`]."""
    return _int(text, 0, MAX_SEED, "an integer seed >= 0")


def int_at_least(minimum: int, what: str):
    """argparse type: an integer >= ``minimum``; ``what`` names the quantity in the error
    (e.g. ``int_at_least(7000, "calibration root seeds")``)."""

    def parse(text: str) -> int:
        return _int(text, minimum, MAX_SEED, "an integer", too_low=f"{what} are")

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


#: The longest planning budget a command accepts (s): an hour.
MAX_PLAN_SECONDS = 3600.0


def plan_seconds(text: str) -> float:
    """argparse type: a planning budget in seconds, 0 to :data:`MAX_PLAN_SECONDS`."""
    value = non_negative_float(text)
    if value > MAX_PLAN_SECONDS:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_PLAN_SECONDS:g} s, got {text!r}")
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


def claim_output(path: str | Path, args: argparse.Namespace, *, folder: bool = True,
                 command: str = "") -> Path:
    """The ``--out`` of a command that cannot resume.

    A folder is claimed with :func:`grop_drake.fileio.claim_folder`: a new or empty folder
    (or, with ``--overwrite``, one that grop_drake created and that holds only what its
    ownership marker lists: exactly those files are deleted, so no stale file of another run
    stays beside the new ones and nothing of the user's is touched). A file (``folder=False``)
    must be new unless ``--overwrite``; it is then replaced atomically (a symlink there is
    replaced, not followed).

    Raises:
        UserError: the path cannot be used so (nothing was changed).
    """
    path = Path(path)
    if folder:
        return claim_folder(path, "overwrite" if args.overwrite else "new", command=command)
    if path.is_dir():
        raise UserError(f"--out {path} is a folder; give a file name")
    if (path.exists() or path.is_symlink()) and not args.overwrite:
        raise UserError(f"--out {path} already exists: pass --overwrite to replace it, or "
                        f"choose another --out")
    if path.parent.exists() and not path.parent.is_dir():
        raise UserError(f"--out {path}: {path.parent} is not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"cannot create {path.parent}: {e.strerror or e}") from e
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


def add_judge_argument(parser: argparse.ArgumentParser) -> None:
    """``--judge``: who decides every attempt (:mod:`grop_drake.trials.judge`; the command
    builds it with :func:`grop_drake.station.physics.make_judge`)."""
    parser.add_argument("--judge", choices=JUDGE_NAMES, default="kinematic",
                        help="who decides each attempt: the kinematic trial model, physics "
                             "(the attempt run in the simulated station), or both (physics "
                             "decides; the kinematic verdict of the same attempt is kept "
                             "beside it)")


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
    """Loads the scenario named by the flags of :func:`add_scenario_arguments` and checks its
    world (:func:`grop_drake.trials.trial.check_scenario_world`: tables, start and loading
    poses), so every command refuses an impossible world before any work.

    Raises:
        ScenarioError: naming the problem.
    """
    try:
        scenario = LoadScenario(filename=args.scenario_file, scenario_name=args.scenario_name,
                                scenario_text=args.scenario_text)
    except ScenarioError as e:
        # The library names its argument; a command line names the flag.
        text = str(e)
        if text.startswith("scenario_text:"):
            raise ScenarioError("--" + text) from None
        raise
    check_scenario_world(scenario)
    return scenario
