"""One convention for every command line of grop_drake, and the ``grop-drake`` dispatcher.

Every entry point (``python -m grop_drake.demo``, ``python -m experiments.<study>``, or
``grop-drake <command>`` from an installed wheel):

* builds its parser with :class:`ArgumentParser`: defaults shown in ``--help``, a bad flag is
  one line ``PROG: error: ... (see --help)`` and exit status 2;
* runs its body through :func:`run_main`: a user mistake (an unknown scenario name, a missing
  checkpoint, a damaged dataset, a folder that holds another run, ...) is one line
  ``error: ...`` naming the problem and the fix, exit status 2, never a traceback; SIGINT
  stops with 130 and SIGTERM (what ``timeout``, SLURM and Kubernetes send) with 143, after
  the finished work is stored;
* takes ``--quiet`` (no progress bars; Drake's INFO logging is off unless ``--verbose``);
* never silently resumes, refuses or overwrites a non-empty ``--out``: ``--resume`` and
  ``--overwrite`` say which (:func:`grop_drake.evaluation.store.prepare_output`).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from grop_drake.lifecycle import describe, exit_status, sigterm_raises

__all__ = ["COMMANDS", "ArgumentParser", "UserError", "add_executor_arguments",
           "add_output_arguments", "add_quiet_argument", "claim_output", "finite_float",
           "float_list", "int_at_least", "main", "name_list", "non_negative_float",
           "non_negative_int", "output_mode", "positive_float", "positive_int",
           "quiet_drake_logging", "run_main"]

#: ``grop-drake <command>`` -> the module whose ``main(argv)`` runs it.
COMMANDS = {
    "demo": "grop_drake.demo",
    "view": "grop_drake.view",
    **{name: f"grop_drake.experiments.{name}" for name in (
        "collect_dataset", "show_dataset", "train_fcn", "evaluate_fcn", "fcn_data_scaling",
        "bench_trials", "bench_fcn", "bench_planning", "bench_execution", "fig3_methods",
        "table1_velocity",
        "fig4_illustrative", "loading_demo", "tradeoff_sweep", "sensitivity",
        "calibrate_world", "selector_probe", "report")},
}


class UserError(Exception):
    """A mistake in what the user asked for; the message names it and the fix."""


def _user_errors() -> tuple[type[BaseException], ...]:
    from grop_drake.dataset.store import DatasetError
    from grop_drake.evaluation.store import StudyError
    from grop_drake.evaluation.tasks import TaskError
    from grop_drake.fileio import FolderLockedError
    from grop_drake.learning.errors import CheckpointError, TrainingError
    from grop_drake.parallel import ExecutorError
    from grop_drake.task_planning import TaskDescriptionError
    from grop_drake.world.scenario import ScenarioError
    from grop_drake.world.tables import ModelError

    return (UserError, ScenarioError, CheckpointError, DatasetError, StudyError, TaskError,
            FolderLockedError, ExecutorError, ModelError, TrainingError, TaskDescriptionError)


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
    from grop_drake.parallel import EXECUTOR_KINDS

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
    import logging

    from grop_drake.parallel import set_drake_log_level

    set_drake_log_level(logging.INFO if verbose else logging.WARNING)


# ------------------------------------------------------------------------------ running
def run_main(body: Callable[[], int | None], *, interrupted: str | None = None) -> int:
    """Runs a command's body with the convention of the module docstring.

    SIGTERM raises :class:`grop_drake.lifecycle.Terminated` (a ``KeyboardInterrupt``) in the
    main thread while the body runs (:func:`grop_drake.lifecycle.sigterm_raises`), so the
    executors abandon their running calls and kill their workers exactly as after Ctrl-C.

    Args:
        body: The command (returns its exit status; None means 0).
        interrupted: What to say after SIGINT/SIGTERM, after "interrupted (SIGINT): "
            (default: that finished work is kept).

    Returns:
        The exit status (130 SIGINT, 143 SIGTERM, 2 a user mistake).
    """
    user_errors = _user_errors()
    try:
        with sigterm_raises():
            status = body()
    except KeyboardInterrupt as e:
        print(f"{describe(e)}: {interrupted or 'finished work is kept'}", file=sys.stderr,
              flush=True)
        return exit_status(e)
    except user_errors as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0 if status is None else int(status)


def main(argv: Sequence[str] | None = None) -> int:
    """``grop-drake <command> [args]``: runs one of :data:`COMMANDS`."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print("usage: grop-drake COMMAND [ARGS]   (grop-drake COMMAND --help for its flags)\n"
              "commands: " + ", ".join(COMMANDS))
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"grop-drake: error: unknown command {name!r}; commands: {', '.join(COMMANDS)}",
              file=sys.stderr)
        return 2
    return int(importlib.import_module(COMMANDS[name]).main(rest) or 0)
