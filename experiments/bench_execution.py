"""The kinematic trial model checked against physics (issue 21).

    python -m experiments.bench_execution [--envs 40 --trials_per_env 5] [--workers 1] [--json]

Runs ``--envs`` x ``--trials_per_env`` trials both ways -- the kinematic ``run_trial`` and the
same trial (goal, landing-noise draw, arm path) executed by the simulated station -- and
prints their agreement, the placement error of the released objects against the
``unload_tolerance``, the cost per trial both ways and every disagreement with its class
(procedure: :mod:`grop_drake.evaluation.execution_check`). ``--json`` prints the figures as
JSON (per-trial rows included); ``--workers`` runs environments in that many processes.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from grop_drake.cli import ArgumentParser, positive_int, quiet_drake_logging, run_main
from grop_drake.evaluation.execution_check import (
    TrialComparison,
    compare_environment,
    summarize,
)
from grop_drake.world.scenario import (
    add_scenario_arguments,
    dump_scenario,
    scenario_from_args,
    scenario_from_yaml,
)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser("python -m experiments.bench_execution", __doc__)
    parser.add_argument("--envs", type=positive_int, default=40, help="environments")
    parser.add_argument("--trials_per_env", type=positive_int, default=5,
                        help="trials (targets) per environment")
    parser.add_argument("--workers", type=positive_int, default=1, help="processes")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--rows", default=None,
                        help="also append each environment's rows to this JSON-lines file as "
                             "they finish (a long run can be summarised part-way with "
                             "--summarize)")
    parser.add_argument("--summarize", default=None,
                        help="summarise the rows of a --rows file instead of running")
    add_scenario_arguments(parser)
    args = parser.parse_args(argv)
    return run_main(lambda: _run(args))


def _environment(job):
    scenario_yaml, e, n = job
    quiet_drake_logging()
    return compare_environment(scenario_from_yaml(scenario_yaml), e, n)


def _keep(rows, path):
    if path is not None:
        with open(path, "a") as f:
            for r in rows:
                f.write(json.dumps(_finite(dataclasses.asdict(r))) + "\n")
    return rows


def _read_rows(path) -> list[TrialComparison]:
    out = []
    for line in Path(path).read_text().splitlines():
        d = json.loads(line)
        d["contacts"] = tuple(d["contacts"])
        for key in ("error", "tilt", "simulated_release_time"):
            d[key] = math.inf if d[key] is None and key == "error" else (
                math.nan if d[key] is None else d[key])
        out.append(TrialComparison(**d))
    return sorted(out, key=lambda r: (r.env, r.index))


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _run(args) -> int:
    quiet_drake_logging()
    scenario = scenario_from_args(args)
    start = time.perf_counter()
    if args.summarize is not None:
        rows = _read_rows(args.summarize)
    else:
        jobs = [(dump_scenario(scenario), e, args.trials_per_env) for e in range(args.envs)]
        rows = []
        if args.workers > 1:
            with ProcessPoolExecutor(args.workers) as pool:
                futures = [pool.submit(_environment, job) for job in jobs]
                for future in as_completed(futures):
                    rows += _keep(future.result(), args.rows)
        else:
            for job in jobs:
                rows += _keep(_environment(job), args.rows)
        rows.sort(key=lambda r: (r.env, r.index))
    summary = summarize(rows, scenario.manipulation.unload_tolerance)
    summary["elapsed_s"] = time.perf_counter() - start
    summary["time_step"] = scenario.simulation.time_step
    if args.json:
        print(json.dumps(_finite(summary), indent=1))
        return 0
    print(f"{summary['trials']} trials: agreement {summary['agreement']:.3f} "
          f"({summary['kinematic_successes']} kinematic successes, agreement on them "
          f"{summary['agreement_on_kinematic_successes']:.3f})")
    print("kinematic outcomes:", summary["kinematic_reasons"])
    print("disagreements:", summary["disagreements"] or "none")
    e = summary["placement_error_m"]
    if e is not None:
        print(f"placement error (m): mean {e['mean']:.4f}, median {e['median']:.4f}, p95 "
              f"{e['p95']:.4f}, max {e['max']:.4f}; within {summary['tolerance_m']} m: "
              f"{summary['within_tolerance']:.3f}")
    for name in ("kinematic_cost_s", "simulated_release_time_s"):
        c = summary[name]
        if c is not None:
            print(f"{name}: mean {c['mean']:.2f}, median {c['median']:.2f}")
    print(f"robot contact in {summary['robot_contact_trials']} trials "
          f"({summary['robot_contact_trials_kinematic_success']} kinematic successes); "
          f"{summary['sim_time_s']:.0f} s simulated in {summary['wall_time_s']:.0f} s")
    for r in summary["rows"]:
        if r["disagreement"]:
            print(f"  env {r['env']} trial {r['index']}: {r['disagreement']} (kinematic "
                  f"{r['kinematic_reason']}, error {r['error']} m, tilt {r['tilt']}, "
                  f"contacts {r['contacts']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
