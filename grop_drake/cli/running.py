"""Running a command's body: one line and exit status 2 for a user mistake, 130/143 after
SIGINT/SIGTERM with the finished work kept, a traceback only for a bug."""

from __future__ import annotations

import sys
from collections.abc import Callable

from grop_drake.errors import UserError
from grop_drake.lifecycle import describe, exit_status, sigterm_raises

__all__ = ["run_main"]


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
    try:
        with sigterm_raises():
            status = body()
    except KeyboardInterrupt as e:
        print(f"{describe(e)}: {interrupted or 'finished work is kept'}", file=sys.stderr,
              flush=True)
        return exit_status(e)
    except UserError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0 if status is None else int(status)
