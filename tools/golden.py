"""Golden numbers of the tiny studies (Fig. 3, Table I, the R sweep), pinned in tests/golden/.

    python -m tools.golden --update   # regenerate tests/golden/*.json (review the diff)
    python -m tools.golden            # compare a fresh tiny run with them (exit 1 if not equal)

The tiny studies are byte-deterministic, so their key numbers are pinned: completion rate and
mean execution time per method and group (or velocity, or R), the chosen side of every
target of every task, and the per-(target, side) Fea^t (ground truth, FCN, and the planner's
own). They are run with a network known in closed form
(:func:`tests.helpers.make_closed_form_checkpoint`: its heatmaps are the same on every CPU,
unlike a trained one's, whose convolution sums depend on the CPU's vector width) and with the
world spelled out on the command line (:data:`tests.helpers.SCENARIO_TEXT`), not with the
shipped checkpoint or the default scenario, so only a change of the code moves them.
``tests/experiments/test_golden.py`` compares the runs of the test session with these files.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

os.environ["DRAKE_ALLOW_NETWORK"] = "meshcat:package_map"  # as tests/conftest.py

from tests.helpers import (  # noqa: E402
    SCENARIO_TEXT,
    fig3_argv,
    make_closed_form_checkpoint,
    table1_argv,
    tradeoff_argv,
    weights_digest,
)

GOLDEN_DIR = Path(__file__).resolve().parents[1] / "tests" / "golden"
STUDIES = ("fig3", "table1", "tradeoff")
#: Floats are compared to this absolute tolerance: records round to 4-6 decimals, and a value
#: in the last ulps before a rounding boundary may round either way (one unit of the 6th).
FLOAT_TOL = 2e-6
UPDATE_HINT = ("if the change is meant to move these numbers, regenerate them with "
               "`python -m tools.golden --update` and review the diff of tests/golden/*.json")


# ------------------------------------------------------------------------------ running
def study_argv(name: str, out: Path, checkpoint: Path) -> list[str]:
    """The command line the tests (and ``--update``) run study ``name`` with."""
    return {"fig3": fig3_argv, "table1": table1_argv, "tradeoff": tradeoff_argv}[name](
        out, checkpoint)


def study_main(name: str) -> Callable[[list[str]], int]:
    from experiments import fig3_methods, table1_velocity, tradeoff_sweep

    return {"fig3": fig3_methods.main, "table1": table1_velocity.main,
            "tradeoff": tradeoff_sweep.main}[name]


def run_study(name: str, out: Path, checkpoint: Path) -> list[str]:
    """Runs tiny study ``name`` into ``out``; returns its argv."""
    argv = study_argv(name, out, checkpoint)
    rc = study_main(name)(argv)
    if rc != 0:
        raise RuntimeError(f"tiny {name} study failed with exit status {rc}")
    return argv


def read_records(out: Path) -> dict[str, dict]:
    """``records.jsonl`` as ``{key: data}`` (plain JSON, no library code)."""
    records = {}
    for line in (Path(out) / "records.jsonl").read_text().splitlines():
        if line.strip():
            item = json.loads(line)
            records[item["key"]] = item["data"]
    return records


# --------------------------------------------------------------------------- extraction
def _runs(records: dict[str, dict]) -> dict[str, dict[int, dict]]:
    """label -> task -> run record."""
    out: dict[str, dict[int, dict]] = {}
    for key, data in records.items():
        kind, *rest = key.split("/")
        if kind == "run":
            task, label = rest
            out.setdefault(label, {})[int(task)] = data
    return out


def _sides(records: dict[str, dict]) -> dict[str, dict[str, dict[str, str]]]:
    return {label: {str(k): r["sides"] for k, r in sorted(tasks.items())}
            for label, tasks in sorted(_runs(records).items())}


def _cr_time(summary: dict) -> dict:
    return {"completion_rate": summary["completion_rate"],
            "mean_time_s": summary["mean_time_s"], "seats_set": summary["seats_set"]}


def extract(name: str, out: Path) -> dict:
    """The pinned numbers of one finished tiny study in ``out``."""
    results = json.loads((Path(out) / "results.json").read_text())
    records = read_records(out)
    golden: dict = {"sides": _sides(records)}
    if name == "fig3":
        golden["by_method"] = {m: {g: _cr_time(s) for g, s in groups.items()}
                               for m, groups in results["by_method"].items()}
        golden["tasks"] = {}
        for key, d in sorted(records.items()):
            if key.startswith("difficulty/"):
                golden["tasks"][key.split("/")[1]] = {
                    "area_m2": d["area_m2"], "gt_fea_t": d["gt_fea"], "fcn_fea_t": d["fcn_fea"]}
        golden["planner_fea_t"] = {
            label: {str(k): r["side_feasibility"] for k, r in sorted(tasks.items())}
            for label, tasks in sorted(_runs(records).items()) if label in ("grop", "dvh")}
    elif name == "table1":
        golden["by_method"] = {m: {v: _cr_time(s) for v, s in vs.items()}
                               for m, vs in results["by_method"].items()}
    elif name == "tradeoff":
        golden["by_velocity"] = {
            v: {"grop": {R: _cr_time(s) for R, s in e["grop"].items()},
                "baselines": {b: _cr_time(s) for b, s in e["baselines"].items()}}
            for v, e in results["by_velocity"].items()}
    else:
        raise KeyError(name)
    return golden


def golden_document(name: str, out: Path, checkpoint: Path, argv: list[str]) -> dict:
    """What ``tests/golden/<name>.json`` holds."""
    shown = [a for a in argv if a not in (str(out), str(checkpoint))]
    return {"study": name, "argv_without_paths": shown, "scenario_text": SCENARIO_TEXT,
            "network_weights_sha256": weights_digest(checkpoint),
            "numbers": extract(name, out)}


# --------------------------------------------------------------------------- comparison
def _flatten(value, prefix: str = "") -> dict[str, object]:
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(value, list):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}[{i}]"))
        return out
    return {prefix: value}


def _same(a, b) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a is b or a == b
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(a, b, rel_tol=0.0, abs_tol=FLOAT_TOL)
    return type(a) is type(b) and a == b


def differences(expected: dict, actual: dict, limit: int = 25) -> list[str]:
    """Lines naming every differing leaf (integers and strings exact, floats to
    :data:`FLOAT_TOL`)."""
    e, a = _flatten(expected), _flatten(actual)
    lines = []
    for key in sorted(set(e) | set(a)):
        if key not in a:
            lines.append(f"{key}: expected {e[key]!r}, missing now")
        elif key not in e:
            lines.append(f"{key}: new value {a[key]!r} (not pinned)")
        elif not _same(e[key], a[key]):
            lines.append(f"{key}: expected {e[key]!r}, got {a[key]!r}")
    if len(lines) > limit:
        lines = [*lines[:limit], f"... and {len(lines) - limit} more"]
    return lines


def load_golden(name: str) -> dict:
    path = GOLDEN_DIR / f"{name}.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: create it with "
                                f"`python -m tools.golden --update`")
    return json.loads(path.read_text())


def check(name: str, out: Path, checkpoint: Path) -> list[str]:
    """The differences of a finished tiny run from ``tests/golden/<name>.json`` (empty: equal),
    as report lines that end with how to regenerate the file."""
    golden = load_golden(name)
    lines = []
    digest = weights_digest(checkpoint)
    if digest != golden["network_weights_sha256"]:
        lines.append(f"the closed-form test network's weights differ from the ones the golden "
                     f"numbers were made with ({digest[:12]} vs "
                     f"{golden['network_weights_sha256'][:12]}): "
                     f"tests.helpers.red_channel_model or CLOSED_FORM_NET changed")
    lines += differences(golden["numbers"], extract(name, out))
    if lines:
        lines = [f"tests/golden/{name}.json: the tiny {name} study moved:", *lines,
                 UPDATE_HINT]
    return lines


def write_golden(name: str, document: dict) -> Path:
    GOLDEN_DIR.mkdir(exist_ok=True)
    path = GOLDEN_DIR / f"{name}.json"
    path.write_text(json.dumps(document, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return path


# --------------------------------------------------------------------------------- CLI
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.golden", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--update", action="store_true",
                        help="rewrite tests/golden/*.json from a fresh tiny run")
    parser.add_argument("--studies", default=",".join(STUDIES),
                        help=f"comma-separated subset of {','.join(STUDIES)}")
    args = parser.parse_args(argv)
    names = [s for s in args.studies.split(",") if s]
    unknown = sorted(set(names) - set(STUDIES))
    if unknown:
        parser.error(f"unknown studies {unknown}; known: {', '.join(STUDIES)}")
    failed = False
    with tempfile.TemporaryDirectory(prefix="golden_") as tmp:
        tmp = Path(tmp)
        checkpoint = make_closed_form_checkpoint(tmp / "fcn")
        for name in names:
            out = tmp / name
            run_argv = run_study(name, out, checkpoint)
            if args.update:
                path = write_golden(name, golden_document(name, out, checkpoint, run_argv))
                print(f"wrote {path}")
            else:
                lines = check(name, out, checkpoint)
                failed |= bool(lines)
                print("\n".join(lines) if lines else f"{name}: equal to tests/golden/{name}.json")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
