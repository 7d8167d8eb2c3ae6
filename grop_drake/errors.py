"""The one base of every error a user's input can cause (the ground floor: imports nothing).

Every command line runs its body through :func:`grop_drake.cli.run_main`, which catches
:class:`UserError` alone: a subclass prints as one line ``error: ...`` and exits with status 2,
anything else is a bug and keeps its traceback. Each package defines the subclasses that name
its own problems (a bad scenario, a damaged checkpoint, a folder that holds another run, ...),
keeping a standard base beside this one (``ValueError``, ``RuntimeError``) where callers
already catch that.
"""

from __future__ import annotations

__all__ = ["UserError"]


class UserError(Exception):
    """A mistake in what the user asked for (a flag, a file, a folder, a configuration); the
    message names it and, where there is one, the fix."""
