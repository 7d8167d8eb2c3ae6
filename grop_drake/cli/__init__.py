"""One convention for every command line of grop_drake, and the ``grop-drake`` dispatcher.

Every entry point (``python -m grop_drake.demo``, ``python -m experiments.<study>``, or
``grop-drake <command>`` from an installed wheel):

* builds its parser with :class:`ArgumentParser`: defaults shown in ``--help``, a bad flag is
  one line ``PROG: error: ... (see --help)`` and exit status 2;
* runs its body through :func:`run_main`: a user mistake (any
  :class:`~grop_drake.errors.UserError` : an unknown scenario name, a missing
  checkpoint, a damaged dataset, a folder that holds another run, ...) is one line
  ``error: ...`` naming the problem and the fix, exit status 2, never a traceback; SIGINT
  stops with 130 and SIGTERM (what ``timeout``, SLURM and Kubernetes send) with 143, after
  the finished work is stored;
* takes ``--quiet`` (no progress bars; Drake's INFO logging is off unless ``--verbose``);
* never silently resumes, refuses or overwrites a non-empty ``--out``: ``--resume`` and
  ``--overwrite`` say which (:func:`grop_drake.evaluation.store.prepare_output`).

Modules: :mod:`~.args` (the parser, argument types, the shared flags), :mod:`~.running`
(:func:`run_main`), :mod:`~.study` (:class:`Study` and :func:`study_main`, the runner every
study command uses). The dispatcher below imports a command's module by name when it is
called (``grop-drake fig3_methods``), so listing the commands loads none of them.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

from grop_drake.cli.args import (
    ArgumentParser,
    add_executor_arguments,
    add_judge_argument,
    add_output_arguments,
    add_quiet_argument,
    add_scenario_arguments,
    claim_output,
    finite_float,
    float_list,
    installed_command,
    int_at_least,
    name_list,
    non_negative_float,
    non_negative_int,
    output_mode,
    plan_seconds,
    positive_float,
    positive_int,
    quiet_drake_logging,
    scenario_from_args,
    seed_int,
)
from grop_drake.cli.running import run_main
from grop_drake.errors import UserError

__all__ = ["COMMANDS", "ArgumentParser", "UserError", "add_executor_arguments",
           "add_judge_argument",
           "command_summary", "installed_command", "add_output_arguments", "add_quiet_argument",
           "add_scenario_arguments",
           "claim_output", "finite_float", "float_list", "int_at_least", "main", "name_list",
           "non_negative_float", "non_negative_int", "output_mode", "plan_seconds",
           "positive_float", "positive_int", "quiet_drake_logging", "run_main",
           "scenario_from_args", "seed_int"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["args", "running", "study"]

#: ``grop-drake <command>`` -> the module whose ``main(argv)`` runs it.
COMMANDS = {
    "demo": "grop_drake.demo",
    "view": "grop_drake.view",
    **{name: f"grop_drake.experiments.{name}" for name in (
        "collect_dataset", "show_dataset", "train_fcn", "evaluate_fcn", "fcn_data_scaling",
        "bench_trials", "bench_fcn", "bench_planning", "bench_execution", "fig3_methods",
        "table1_velocity", "fig4_illustrative", "loading_demo", "tradeoff_sweep", "sensitivity",
        "calibrate_world", "selector_probe", "goal_rivals", "goal_rivals_pair",
        "goal_rivals_draws", "report", "scale_study", "judge_agreement", "fit_rivals",
        "fig3_pairs")},
}


def command_summary(name: str) -> str:
    """The first line of a command's module docstring, read from its source (importing the
    17 commands for a listing would load Drake and torch)."""
    spec = importlib.util.find_spec(COMMANDS[name])
    if spec is None or not spec.origin:
        return ""
    try:
        doc = ast.get_docstring(ast.parse(Path(spec.origin).read_text())) or ""
    except (OSError, SyntaxError):
        return ""
    return installed_command(doc.strip().split("\n\n")[0].replace("\n", " "))


def main(argv: Sequence[str] | None = None) -> int:
    """``grop-drake <command> [args]``: runs one of :data:`COMMANDS`."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        width = max(map(len, COMMANDS))
        print("usage: grop-drake COMMAND [ARGS]   (grop-drake COMMAND --help for its flags)\n"
              "\ncommands:\n" + "\n".join(f"  {name:<{width}}  {command_summary(name)}"
                                         for name in COMMANDS))
        return 0 if args else 2
    name, rest = args[0], args[1:]
    if name not in COMMANDS:
        print(f"grop-drake: error: unknown command {name!r}; commands: {', '.join(COMMANDS)}",
              file=sys.stderr)
        return 2
    return int(importlib.import_module(COMMANDS[name]).main(rest) or 0)
