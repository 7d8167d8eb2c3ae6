"""The scale study: every method on whole-table tasks of n objects, with and without capacity.

    python -m experiments.scale_study --out DIR [--tasks 6 --sizes 3,5,8,12,16
        --capacities inf,4 --plan_time_limit 2 --seed 0 --workers 2] [--checkpoint CKPT]
        [--overwrite]

Task ``k`` is a whole-table task (:mod:`grop_drake.evaluation.table_tasks`; nested in n);
every open-loop method plans it with ``search="optimize"`` and executes p* with the task's
landing noise (paired). GROP is also planned by enumeration for n <= 5 without capacity, the
planning-cost curve's reference. Writes ``DIR/records.json`` (one record per task, n, K,
method, search), ``DIR/results.json`` (per n, K, method: completion, execution time, planning
time median and p95, first plan p95, fraction proven), ``DIR/results.md`` and
``DIR/scale.png`` (completion and execution time against n; planning time against n for the
enumerating and the optimising planner).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from grop_drake.cli import (
    ArgumentParser,
    add_judge_argument,
    add_output_arguments,
    add_scenario_arguments,
    plan_seconds,
    positive_int,
    quiet_drake_logging,
    run_main,
    seed_int,
)
from grop_drake.evaluation.report.markdown import markdown_table
from grop_drake.fileio import json_safe, save_figure, write_json, write_text

DEFAULT_SIZES = (3, 5, 8, 12, 16)


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"cannot parse {text!r} (want e.g. 3,5,8)") from None
    if not sizes or any(not 1 <= s <= 16 for s in sizes):
        raise argparse.ArgumentTypeError(f"every size must be in 1..16, got {text!r}")
    return sorted(set(sizes))


def _capacities(text: str) -> list[int | None]:
    out: list[int | None] = []
    for v in (p.strip() for p in text.split(",") if p.strip()):
        if v == "inf":
            out.append(None)
        elif v.isdigit() and int(v) >= 1:
            out.append(int(v))
        else:
            raise argparse.ArgumentTypeError(f"{v!r} is neither a positive int nor inf")
    if not out:
        raise argparse.ArgumentTypeError("none given")
    return out


def build_parser() -> ArgumentParser:
    parser = ArgumentParser("python -m experiments.scale_study", __doc__)
    add_scenario_arguments(parser)
    parser.add_argument("--checkpoint", default=None,
                        help="FCN checkpoint (default: the shipped fcn_small.pt)")
    parser.add_argument("--tasks", type=positive_int, default=6, help="whole-table tasks")
    parser.add_argument("--sizes", type=_sizes, default=list(DEFAULT_SIZES),
                        help="comma-separated numbers of objects (1..16)")
    parser.add_argument("--capacities", type=_capacities, default=[None, 4],
                        help="comma-separated capacities (inf: unlimited)")
    parser.add_argument("--plan_time_limit", type=plan_seconds, default=2.0,
                        help="the optimiser's anytime budget (s)")
    parser.add_argument("--seed", type=seed_int, default=0, help="root seed")
    parser.add_argument("--workers", type=positive_int, default=2, help="worker processes")
    add_judge_argument(parser)
    add_output_arguments(parser, help_out="output folder (see --resume and --overwrite)",
                         default="runs/scale")
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return run_main(lambda: _run(args), interrupted=f"stopped; the finished tasks in {args.out} "
                                                   f"are kept: rerun with --resume to continue")


def _p95(values) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), 95))


def aggregate(records: list[dict]) -> list[dict]:
    """Per (n, K, method, search): means and percentiles over tasks."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault((r["n"], r["capacity"], r["method"], r["search"]), []).append(r)
    rows = []
    for (n, cap, method, search), rs in sorted(groups.items(), key=lambda kv: (
            kv[0][0], kv[0][1] or 10**9, kv[0][2], kv[0][3])):
        plan = [r["planning_s"] for r in rs]
        row = {"n": n, "capacity": cap, "method": method, "search": search, "tasks": len(rs),
               "planning_median_s": statistics.median(plan), "planning_p95_s": _p95(plan)}
        if search == "optimize":
            if all("kinematic_completion" in r for r in rs):
                row["kinematic_completion"] = float(np.mean([r["kinematic_completion"]
                                                             for r in rs]))
            row.update(completion=float(np.mean([r["completion"] for r in rs])),
                       execution_median_s=statistics.median(r["execution_s"] for r in rs),
                       execution_p95_s=_p95([r["execution_s"] for r in rs]),
                       first_plan_p95_s=_p95([r["first_plan_s"] for r in rs]),
                       proved=float(np.mean([r["proved"] for r in rs])))
        rows.append(row)
    return rows


def markdown(rows: list[dict]) -> str:
    body = [[str(r["n"]), "∞" if r["capacity"] is None else str(r["capacity"]), r["method"],
             f"{r['completion']:.2f}", f"{r['execution_median_s']:.0f}",
             f"{r['execution_p95_s']:.0f}", f"{r['planning_median_s']:.2f}",
             f"{r['planning_p95_s']:.2f}", f"{r['first_plan_p95_s']:.2f}", f"{r['proved']:.2f}"]
            for r in rows if r["search"] == "optimize"]
    table = markdown_table(["n", "K", "method", "completion", "exec median s", "exec p95 s",
                            "plan median s", "plan p95 s", "first plan p95 s", "proved"], body)
    curve = [[str(r["n"]), "∞" if r["capacity"] is None else str(r["capacity"]), r["search"],
              f"{r['planning_median_s']:.3f}", f"{r['planning_p95_s']:.3f}"]
             for r in rows if r["method"] == "grop"]
    return (table + "\n\nGROP's planning time, enumerating and optimising planner:\n\n"
            + markdown_table(["n", "K", "search", "median s", "p95 s"], curve) + "\n")


def plot(rows: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from grop_drake.evaluation.methods import METHODS

    caps = sorted({r["capacity"] for r in rows}, key=lambda c: c or 10**9)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for method in dict.fromkeys(r["method"] for r in rows):
        m = METHODS[method]
        for cap, style in zip(caps, ("-", "--", ":"), strict=False):
            rs = [r for r in rows if r["method"] == method and r["capacity"] == cap
                  and r["search"] == "optimize"]
            label = f"{m.label} K={'∞' if cap is None else cap}"
            ns = [r["n"] for r in rs]
            axes[0].plot(ns, [r["completion"] for r in rs], style, color=m.color, marker="o",
                         label=label)
            axes[1].plot(ns, [r["execution_median_s"] for r in rs], style, color=m.color,
                         marker="o")
    for search, style in (("enumerate", "-"), ("optimize", "--")):
        rs = [r for r in rows if r["method"] == "grop" and r["search"] == search
              and r["capacity"] is None]
        axes[2].plot([r["n"] for r in rs], [r["planning_median_s"] for r in rs], style,
                     marker="o", color="tab:red", label=f"GROP {search} (median)")
        axes[2].plot([r["n"] for r in rs], [r["planning_p95_s"] for r in rs], style,
                     marker="x", color="tab:gray", label=f"GROP {search} (p95)")
    axes[0].set(xlabel="objects n", ylabel="completion", title="seats set")
    axes[1].set(xlabel="objects n", ylabel="execution time (s, median)", title="execution")
    axes[2].set(xlabel="objects n", ylabel="planning time (s)", yscale="log",
                title="planning cost (K = ∞)")
    axes[0].legend(fontsize=6, ncol=2)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def argv_of(args) -> list[str]:
    """The study's own options as a command line (for the report)."""
    caps = ",".join("inf" if c is None else str(c) for c in args.capacities)
    return ["--tasks", str(args.tasks), "--sizes", ",".join(map(str, args.sizes)),
            "--capacities", caps, "--plan_time_limit", f"{args.plan_time_limit:g}",
            "--seed", str(args.seed), "--workers", str(args.workers), "--judge", args.judge]


def _run(args) -> int:
    from grop_drake.cli import output_mode, scenario_from_args
    from grop_drake.evaluation.run import ExecutorSettings, run_units
    from grop_drake.evaluation.scale import ScaleUnit, run_scale_records, scale_key
    from grop_drake.evaluation.store import ResultStore, command_line
    from grop_drake.evaluation.table_tasks import table_targets  # noqa: F401 (fail early)
    from grop_drake.learning.checkpoint import CheckpointRef
    from grop_drake.station.physics import make_judge
    from grop_drake.world.scenario_io import dump_scenario, scenario_fingerprint

    from .bench_scale import SCALE_METHODS

    quiet_drake_logging()
    scenario = scenario_from_args(args)
    checkpoint = CheckpointRef.resolve(args.checkpoint, scenario)
    judge = make_judge(args.judge)
    units = [ScaleUnit(dump_scenario(scenario), str(checkpoint.path), args.seed, k,
                       tuple(args.sizes), tuple(args.capacities), tuple(SCALE_METHODS),
                       args.plan_time_limit, judge) for k in range(args.tasks)]
    # Tasks are stored as they finish (records.jsonl), so a killed run keeps them and
    # --resume computes only the rest; the identity refuses a folder of other settings.
    identity = {"experiment": "scale_study", "scenario_sha256": scenario_fingerprint(scenario),
                "checkpoint_sha256": checkpoint.sha256, "seed": args.seed,
                "sizes": list(args.sizes), "capacities": list(args.capacities),
                "plan_time_limit": args.plan_time_limit, "methods": list(SCALE_METHODS),
                **judge.manifest()}
    start = time.perf_counter()
    with ResultStore(args.out, identity, output_mode(args),
                     command_line("experiments.scale_study", argv_of(args))) as store:
        out = store.out_dir
        pending = [u for u in units if scale_key(u.index) not in store]
        run_units(store, pending, ExecutorSettings("process", min(args.workers, 2)),
                  "scale", fn=run_scale_records)
        records = [r for k in range(args.tasks) for r in store.get(scale_key(k))["records"]]
        return _write(args, out, records, time.perf_counter() - start)


def _write(args, out, records: list[dict], wall: float) -> int:
    rows = aggregate(records)
    write_json(out / "records.json", json_safe(records))
    settings = {"tasks": args.tasks, "sizes": args.sizes, "capacities": args.capacities,
                "plan_time_limit": args.plan_time_limit, "seed": args.seed, "judge": args.judge}
    write_json(out / "results.json", json_safe(
        {"experiment": "scale_study", "command": "python -m experiments.scale_study "
         + " ".join(argv_of(args)), "settings": settings, "wall_s": wall,
         "workers": args.workers, "rows": rows}))
    text = (f"Scale study: {args.tasks} whole-table tasks, n in {args.sizes}, K in "
            f"{['inf' if c is None else c for c in args.capacities]}, budget "
            f"{args.plan_time_limit:g} s, {args.workers} workers, {wall / 60:.1f} min.\n\n"
            + markdown(rows))
    write_text(out / "results.md", text)
    plot(rows, out / "scale.png")
    print(text)
    print("wrote", out / "results.md", out / "scale.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
