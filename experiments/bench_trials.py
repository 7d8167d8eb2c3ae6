"""Trial throughput with 1 and 2 worker processes, and fast-vs-reference IK agreement.

    python -m experiments.bench_trials [--json] [--trials N] [--agreement_samples M]

The task set is the first ``--envs`` environments x ``--targets`` targets of the default
dataset (seed 0), every cell of the ``--grid``, N trials each, cut into one unit per grid row.
Worker start-up and world building happen before the clock starts (every worker builds every
world, then waits at a barrier); they are reported separately. Agreement: M trials drawn at
random among those that reach the arm (fast outcome NONE, UNREACHABLE or NO_MOTION; earlier
failures never call IK and agree trivially) are rerun with ``ik_mode="reference"``; it is the
fraction whose success matches. ``--json`` prints exactly
``{"trials_per_s": {"1": ..., "2": ...}, "speedup": ..., "agreement": ..., "trials": ...}``.
"""

from __future__ import annotations

import json
import multiprocessing
import sys
import time

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    add_scenario_arguments,
    non_negative_int,
    positive_int,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
)
from grop_drake.dataset.collect import dataset_environment, dataset_target, task_seed_key
from grop_drake.feasibility.image_geometry import LabelGrid
from grop_drake.parallel import make_executor
from grop_drake.trials.cache import cached_trial_world, warm_worlds
from grop_drake.trials.monte_carlo import WorkUnit, run_unit, scenario_label_grid
from grop_drake.trials.trial import FailureReason, facing_heading, run_trial
from grop_drake.world.scenario_io import dump_scenario

#: Outcomes of trials that reached the arm (where the IK modes can differ).
_ARM_STAGE = (FailureReason.NONE, FailureReason.UNREACHABLE, FailureReason.NO_MOTION)


def _warm_and_wait(barrier, scenario_yaml: str, environment_jsons: list[str]) -> None:
    """Worker initializer: build every world, then wait until all workers have."""
    warm_worlds(scenario_yaml, environment_jsons)
    barrier.wait(timeout=600)


def _ready() -> bool:
    return True


def _reference_trials(scenario_yaml: str, environment_json: str, target: tuple, grid: tuple,
                     seed_key: tuple, cells: list[tuple[int, int, int]]) -> list[tuple]:
    """(success, reason) of trials (r, c, k) of one task with the reference IK."""
    world = cached_trial_world(scenario_yaml, environment_json)
    target = np.asarray(target)
    positions = LabelGrid(*grid).cell_positions(target)
    out = []
    for r, c, k in cells:
        xy = positions[r, c]
        goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
        o = run_trial(world, target, goal, (*seed_key, r, c, k), ik_mode="reference")
        out.append((bool(o.success), int(o.reason)))
    return out


def bench_units(scenario, envs: int, targets: int, grid: tuple[int, int] | None,
               trials: int) -> tuple[list[WorkUnit], list[str]]:
    """One unit per (env, target, grid row); also the environments' JSON."""
    scenario_yaml = dump_scenario(scenario)
    g = scenario_label_grid(scenario, grid)
    grid_tuple = (g.rows, g.cols, g.pitch_along, g.pitch_across)
    units, env_jsons = [], []
    for e in range(envs):
        env = dataset_environment(scenario, 0, e)
        env_jsons.append(env.to_json())
        for t in range(targets):
            target = tuple(map(float, dataset_target(scenario, env, 0, e, t)))
            units += [WorkUnit(scenario_yaml, env_jsons[-1], target, grid_tuple, trials,
                               task_seed_key(0, e, t), rows=(r,), env_index=e, task_index=t)
                      for r in range(g.rows)]
    return units, env_jsons


def time_workers(units: list[WorkUnit], env_jsons: list[str], workers: int,
                agreement: tuple | None = None) -> dict:
    """Runs the units on a fresh spawn pool; only the trials are timed.

    Args:
        agreement: Optional (samples, rng seed): also run that many reference trials on the
            same pool.
    """
    start = time.perf_counter()
    barrier = multiprocessing.get_context("spawn").Barrier(workers)
    scenario_yaml = units[0].scenario_yaml
    with make_executor("process", workers, initializer=_warm_and_wait,
                      initargs=(barrier, scenario_yaml, env_jsons)) as executor:
        # One call per worker spawns them all; any answer means every world is built.
        for f in [executor.submit(_ready) for _ in range(workers)]:
            f.result()
        warm = time.perf_counter()
        results = list(executor.map(run_unit, units))
        done = time.perf_counter()
        out = {"startup_s": warm - start, "trial_s": done - warm, "results": results}
        if agreement is not None:
            out.update(_agreement(executor, units, results, *agreement))
    trials = sum(r.heatmap.trial_success.size for r in results)
    out["trials"] = trials
    out["trials_per_s"] = trials / out["trial_s"]
    # Immune to other load on the machine: trials per second of worker CPU time.
    out["trials_per_cpu_s"] = trials / max(sum(r.cpu_seconds for r in results), 1e-9)
    return out


def _agreement(executor, units, results, samples: int, seed: int) -> dict:
    candidates = []
    for i, (unit, result) in enumerate(zip(units, results, strict=True)):
        reasons = result.heatmap.trial_reason
        for j, c, k in zip(*np.nonzero(np.isin(reasons, [int(r) for r in _ARM_STAGE])),
                           strict=True):
            candidates.append((i, unit.rows[j], int(c), int(k),
                               bool(result.heatmap.trial_success[j, c, k]),
                               int(reasons[j, c, k])))
    all_trials = sum(r.heatmap.trial_success.size for r in results)
    if not candidates or samples <= 0:
        return {"agreement": 1.0, "agreement_samples": 0, "reason_agreement": 1.0,
                "arm_stage_fraction": len(candidates) / max(all_trials, 1), "ref_s": 0.0}
    rng = np.random.default_rng(seed)
    picks = sorted(rng.choice(len(candidates), size=min(samples, len(candidates)),
                              replace=False).tolist())
    chosen = [candidates[p] for p in picks]
    # Small batches per task keep both workers busy until the end.
    batches = []
    for i in sorted({c[0] for c in chosen}):
        cells = [c for c in chosen if c[0] == i]
        for b in range(0, len(cells), 4):
            batches.append((i, cells[b:b + 4]))
    start = time.perf_counter()
    calls = [executor.submit(_reference_trials, units[i].scenario_yaml,
                             units[i].environment_json, units[i].target, units[i].grid,
                             units[i].seed_key, [(r, c, k) for _, r, c, k, _, _ in cells])
             for i, cells in batches]
    same_success = same_reason = 0
    for (_, cells), call in zip(batches, calls, strict=True):
        for (_, _, _, _, fast_ok, fast_reason), (ref_ok, ref_reason) in zip(
                cells, call.result(), strict=True):
            same_success += fast_ok == ref_ok
            same_reason += fast_reason == ref_reason
    n = len(chosen)
    return {"agreement": same_success / n, "agreement_samples": n,
            "reason_agreement": same_reason / n,
            "arm_stage_fraction": len(candidates) / max(all_trials, 1),
            "ref_s": time.perf_counter() - start}


def _parse_grid(text: str) -> tuple[int, int]:
    from .collect_dataset import parse_grid

    return parse_grid(text)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser("python -m experiments.bench_trials", __doc__)
    parser.add_argument("--trials", type=positive_int, default=10, help="trials per cell (N)")
    parser.add_argument("--agreement_samples", type=non_negative_int, default=20,
                        help="reference trials (about 1-2 CPU-s each at the arm stage)")
    parser.add_argument("--envs", type=positive_int, default=2, help="environments (<= 4)")
    parser.add_argument("--targets", type=positive_int, default=2, help="targets per environment")
    parser.add_argument("--grid", type=_parse_grid, default=None, help="COLSxROWS")
    parser.add_argument("--json", action="store_true")
    add_scenario_arguments(parser)
    args = parser.parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    quiet_drake_logging()
    scenario = scenario_from_args(args)
    units, env_jsons = bench_units(scenario, args.envs, args.targets, args.grid, args.trials)
    report = sys.stderr if args.json else sys.stdout
    runs = {}
    for workers in (1, 2):
        agreement = (args.agreement_samples, 0) if workers == 2 else None
        runs[workers] = time_workers(units, env_jsons, workers, agreement)
        r = runs[workers]
        print(f"{workers} worker(s): {r['trials']} trials in {r['trial_s']:.2f} s = "
              f"{r['trials_per_s']:.0f} trials/s (start-up + world builds {r['startup_s']:.1f} "
              f"s, not timed); {r['trials_per_cpu_s']:.0f} trials per worker CPU-second",
              file=report)
    for a, b in zip(runs[1]["results"], runs[2]["results"], strict=True):
        if not np.array_equal(a.heatmap.trial_reason, b.heatmap.trial_reason):
            print("error: 1- and 2-worker outcomes differ", file=sys.stderr)
            return 1
    r2 = runs[2]
    speedup = r2["trials_per_s"] / runs[1]["trials_per_s"]
    print(f"speedup {speedup:.2f}x; fast-vs-reference success agreement "
          f"{r2['agreement']:.3f} (reason {r2['reason_agreement']:.3f}) on "
          f"{r2['agreement_samples']} arm-stage trials ({r2['arm_stage_fraction']:.1%} of all "
          f"trials reach the arm) in {r2['ref_s']:.1f} s", file=report)
    if args.json:
        print(json.dumps({"trials_per_s": {"1": round(runs[1]["trials_per_s"], 1),
                                           "2": round(r2["trials_per_s"], 1)},
                          "speedup": round(speedup, 3), "agreement": round(r2["agreement"], 4),
                          "trials": int(r2["trials"])}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
