"""Deliberate bugs the suite must catch: each is applied alone to this checkout, the given
tests run (default: the files that should catch them), and the file is restored.

    python -m tools.mutants [TEST_PATHS...]

A mutant is *killed* when pytest fails; the exit status is 1 if any survives. The source
files are edited in place and restored in a ``finally`` (do not run it beside other work in
the same checkout). Not collected by pytest (no ``test_`` prefix).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

MUTANTS = {
    "utility sign (U = R F + C)": ("grop_drake/planning/scoring.py",
        "U = R * F - C if math.isfinite(C)", "U = R * F + C if math.isfinite(C)"),
    "Eq. 4 expectation (mean h, not E_p[h])": ("grop_drake/feasibility/heatmap.py",
        "return float((p * h).sum()) if h.sum() > 0 else 0.0",
        "return float(h.mean()) if h.sum() > 0 else 0.0"),
    "completion aggregation (seats set per task)": ("grop_drake/evaluation/stats.py",
        "m_cr, s_cr = mean_std([r.completion_rate for r in records])",
        "m_cr, s_cr = mean_std([float(r.seats_set) for r in records])"),
    "unload tolerance (doubled)": ("grop_drake/trials/trial.py",
        "r = 0.95 * man.unload_tolerance", "r = 0.95 * 2.0 * man.unload_tolerance"),
}

DEFAULT_TESTS = ("tests/planning/test_grop.py", "tests/feasibility/test_heatmap.py",
                 "tests/evaluation/test_stats.py", "tests/trials/test_trial.py",
                 "tests/planning/test_side_choice.py", "tests/experiments/test_golden.py")


def main(argv: list[str] | None = None) -> int:
    tests = list(argv if argv is not None else sys.argv[1:]) or list(DEFAULT_TESTS)
    repo = Path(__file__).resolve().parent.parent
    survived = 0
    for name, (rel, old, new) in MUTANTS.items():
        survived += not _killed(repo, name, rel, old, new, tests)
    return 1 if survived else 0


def _killed(repo: Path, name: str, rel: str, old: str, new: str, tests: list[str]) -> bool:
    path = repo / rel
    text = path.read_text()
    if text.count(old) != 1:
        raise SystemExit(f"{rel}: the code {name!r} mutates has changed; update tools/mutants.py")
    path.write_text(text.replace(old, new))
    start = time.monotonic()
    try:
        r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-m", "not slow",
                            "-p", "no:cacheprovider", *tests], cwd=repo, capture_output=True,
                           text=True, env={**os.environ,
                                           "DRAKE_ALLOW_NETWORK": "meshcat:package_map"})
    finally:
        path.write_text(text)
    failed = [ln for ln in r.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]
    killed = r.returncode != 0
    print(f"{name}: {'killed' if killed else 'SURVIVED'} in {time.monotonic() - start:.0f} s"
          f"{' by ' + failed[0] if failed else ''}", flush=True)
    return killed


if __name__ == "__main__":
    raise SystemExit(main())
