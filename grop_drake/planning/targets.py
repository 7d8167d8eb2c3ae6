"""The key a target is known by in caches and seeds (numpy only: planning's light floor).

Seeds and caches key a target by its position, never by its name or by the order in which
targets are queried, so the same target gets the same draws in every plan, method and study.
"""

from __future__ import annotations

import numpy as np

__all__ = ["target_key"]


def target_key(target: np.ndarray) -> tuple[int, int]:
    """A hashable, non-negative integer key of a target's (x, y) in millimetres.

    Used for caches and as the target's id in seeds (so seeds do not depend on names or on
    the order in which targets are queried).
    """
    t = np.asarray(target, dtype=float).reshape(-1)
    return (int(round(float(t[0]) * 1000.0)) + 1_000_000,
            int(round(float(t[1]) * 1000.0)) + 1_000_000)
