"""Two groups of goal-rivals evaluations (training draws: seeds, sizes), compared by their means.

    python -m experiments.goal_rivals_draws --group 1x runs/rivals_a runs/rivals_a_s1 \\
        --group 3x runs/rivals_b runs/rivals_b_s1 --out runs/draws [--selector fcn_refined]

Every run is a ``goal_rivals --mode evaluate`` on the same tasks, seeds and trials with its
own checkpoint (the selectors that read no FCN must agree exactly: the same draws). Per run,
the selector's paired difference to the best no-learning selector (the refined IRM); per group
its mean and standard deviation (the training noise); and the second group's mean minus the
first's with a Welch 95 % interval (two runs or more in each group). Writes DIR/results.json
and DIR/results.md. Library: grop_drake.studies.rival_pairs.compare_draws.
"""

from __future__ import annotations

from grop_drake.cli import ArgumentParser, UserError, add_output_arguments, claim_output, run_main
from grop_drake.evaluation.report.markdown import ci, fmt, markdown_table

MODULE = "experiments.goal_rivals_draws"


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    add_output_arguments(p, help_out="output folder (a new or empty one)", resume=False)
    p.add_argument("--group", nargs="+", action="append", required=True,
                   metavar=("NAME", "RUN"),
                   help="a group's name and its goal_rivals evaluate folders (give two groups)")
    p.add_argument("--selector", default="fcn_refined",
                   help="the FCN selector compared (default fcn_refined)")
    return p


def markdown(out: dict) -> str:
    c = out["comparison"]
    rows = [[f"`{g['name']}`", f"`{run}`", f"{v:+.4f}"]
            for g in out["groups"] for run, v in zip(g["runs"], g["values"], strict=True)]
    summary = [[f"`{g['name']}`", str(len(g["runs"])), f"{g['mean']:+.4f}", fmt(g["sd"], 4)]
               for g in out["groups"]]
    a, b = (g["name"] for g in out["groups"])
    interval = (ci({"mean": c["difference"], "ci95": c["ci95"]}, 4) + " (Welch 95 %)"
                if c["ci95"] else f"{c['difference']:+.4f} (one run in a group: no interval)")
    return "\n".join([
        f"# Goal rivals, training draws compared: `{c['selector']}` − `{c['reference']}`", "",
        "Each run's paired, task-clustered mean difference over all (target, side) pairs; "
        "the runs share every draw (the selectors that read no FCN agree exactly).", "",
        markdown_table(["group", "run", f"{c['selector']} − {c['reference']}"], rows), "",
        markdown_table(["group", "runs", "mean", "sd (training noise)"], summary), "",
        f"`{b}` − `{a}`: {interval}.", ""])


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def body() -> int:
        from grop_drake.evaluation.store import write_json, write_text
        from grop_drake.studies.rival_pairs import compare_draws, read_evaluation

        groups = {}
        for name, *runs in args.group:
            if not runs:
                raise UserError(f"--group {name}: name at least one run folder after the name")
            if name in groups:
                raise UserError(f"--group {name} is given twice")
            groups[name] = [(run, read_evaluation(run)) for run in runs]
        found, comparison = compare_draws(groups, args.selector)
        out_dir = claim_output(args.out, args)
        result = {"groups": [{"name": g.name, "runs": list(g.runs), "values": list(g.values),
                              "mean": g.mean, "sd": g.sd} for g in found],
                  "comparison": comparison}
        write_json(out_dir / "results.json", result)
        text = markdown(result)
        write_text(out_dir / "results.md", text)
        print(text)
        return 0

    return run_main(body)


if __name__ == "__main__":
    raise SystemExit(main())
