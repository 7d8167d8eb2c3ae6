"""Ground-truth heatmap time with the fast collision queries vs Drake's checker (reference).

    python -m experiments.bench_collision [--envs 2 --targets 2 --trials 3 --repeats 2] [--json]

Builds both kinds of :class:`~grop_drake.trials.trial.TrialWorld` for the first ``--envs`` Fig. 3
environments (seed 0), then computes the Monte-Carlo heatmaps of ``--targets`` targets per
environment with each, alternating the two ``--repeats`` times in this one process (so both see
the same machine load), and checks that the outcomes are identical. Prints the seconds of each
and their ratio; ``--json`` prints ``{"fast_s": ..., "reference_s": ..., "speedup": ...,
"trials": ..., "identical": ...}``.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    add_scenario_arguments,
    positive_int,
    quiet_drake_logging,
    run_main,
    scenario_from_args,
)
from grop_drake.evaluation.tasks import make_tasks
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.trials.monte_carlo import compute_heatmap
from grop_drake.trials.trial import TrialWorld


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser("python -m experiments.bench_collision", __doc__)
    parser.add_argument("--envs", type=positive_int, default=2, help="environments")
    parser.add_argument("--targets", type=positive_int, default=2,
                        help="targets per environment")
    parser.add_argument("--trials", type=positive_int, default=3, help="trials per cell")
    parser.add_argument("--repeats", type=positive_int, default=2,
                        help="alternations of the two modes")
    parser.add_argument("--json", action="store_true")
    add_scenario_arguments(parser)
    args = parser.parse_args(argv)
    return run_main(lambda: _run(args))


def _run(args) -> int:
    quiet_drake_logging()
    scenario = scenario_from_args(args)
    _, grid = geometry_from_scenario(scenario)
    tasks = make_tasks(scenario, args.envs, args.envs, 0, "fig3")
    jobs = [(t.env_index, np.asarray(y), (t.index, j))
            for t in tasks for j, y in enumerate(t.targets[:args.targets])]
    worlds = {mode: {t.env_index: TrialWorld(scenario, t.environment(),
                                             reference_checks=mode == "reference")
                     for t in tasks} for mode in ("fast", "reference")}
    seconds = {"fast": 0.0, "reference": 0.0}
    outcomes: dict[str, list] = {"fast": [], "reference": []}
    for repeat in range(args.repeats):
        for mode in (("fast", "reference") if repeat % 2 == 0 else ("reference", "fast")):
            start = time.perf_counter()
            runs = [compute_heatmap(worlds[mode][env], y, grid, args.trials, key)
                    for env, y, key in jobs]
            seconds[mode] += time.perf_counter() - start
            outcomes[mode].append([(h.trial_success.copy(), h.trial_reason.copy())
                                   for h in runs])
    identical = all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
                    for fa, ra in zip(outcomes["fast"], outcomes["reference"], strict=True)
                    for a, b in zip(fa, ra, strict=True))
    trials = sum(h[0].size for h in outcomes["fast"][0]) * args.repeats
    speedup = seconds["reference"] / seconds["fast"]
    # Seconds to 4 significant digits, not 4 decimals: on a fast machine the tiny runs take
    # ~1 ms, where 4 decimals left the reported ratio 10 % away from the reported speedup.
    result = {"fast_s": float(f"{seconds['fast']:.4g}"),
              "reference_s": float(f"{seconds['reference']:.4g}"),
              "speedup": round(speedup, 2), "trials": trials, "identical": identical}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{trials} trials per mode: fast {seconds['fast']:.3g} s, reference (Drake's "
              f"checker) {seconds['reference']:.3g} s: {speedup:.2f}x; outcomes "
              f"{'identical' if identical else 'DIFFER'}")
    if not identical:
        print("error: the fast and the reference collision checks gave different outcomes",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
