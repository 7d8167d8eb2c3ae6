"""Two goal-rivals evaluations that differ only in the FCN checkpoint, paired goal by goal.

    python -m experiments.goal_rivals_pair --base runs/rivals_eval --other runs/rivals_shift \\
        --prefix shift_ --out runs/rivals_pair [--overwrite]

Both runs must be ``goal_rivals --mode evaluate`` on the same tasks, seeds and trials (every
selector that reads no FCN must agree exactly, the check that the draws are the same). The
other run's FCN selectors join the base run's under ``--prefix``; the report gives every FCN
selector's mean true success with its paired, task-clustered difference to the refined IRM
(``BEST_NO_LEARNING``, the best no-learning selector) and to the base checkpoint's same
selector, overall and per (target, side) class. Writes DIR/results.json and DIR/results.md. Library:
grop_drake.studies.rival_pairs.
"""

from __future__ import annotations

from grop_drake.cli import ArgumentParser, UserError, add_output_arguments, claim_output, run_main
from grop_drake.evaluation.report.markdown import ci, fmt, markdown_table

MODULE = "experiments.goal_rivals_pair"
CLASSES = ("all", "own_interior", "far_side", "end_seat")


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    add_output_arguments(p, help_out="output folder (a new or empty one)", resume=False)
    p.add_argument("--base", required=True, help="goal_rivals evaluate folder (reference)")
    p.add_argument("--other", required=True, help="the same evaluation, another checkpoint")
    p.add_argument("--prefix", default="other_",
                   help="prefix of the other run's FCN selectors (default other_)")
    return p


def markdown(out: dict) -> str:
    lines = [f"# Goal rivals, two checkpoints paired: `{out['other']}` vs `{out['base']}`", "",
             f"World: {out['world']}; {out['sides']} (target, side) pairs of {out['tasks']} "
             f"tasks, {out['trials']} trials per goal, the same draws in both runs. Paired "
             f"differences with task-clustered 95 % intervals.", ""]
    for cls in CLASSES:
        rows = []
        for name, base_name in out["rows"]:
            entry = out["table"][name].get(cls)
            if entry is None:
                continue
            vs_base = out["vs_base"].get(name, {}).get(cls)
            rows.append([f"`{name}`", fmt(entry["truth"]["mean"], 3),
                         ci(entry[f"minus_{out['reference']}"]),
                         ci(vs_base) if base_name else "-"])
        lines += [f"## {cls.replace('_', ' ')}", "",
                  markdown_table(["selector", "truth", f"− `{out['reference']}`",
                                  "− base checkpoint's same rule"], rows), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def body() -> int:
        from grop_drake.evaluation.store import read_records, write_json, write_text
        from grop_drake.studies.goal_rivals import BEST_NO_LEARNING, evaluate_selectors
        from grop_drake.studies.rival_pairs import pair_runs, read_evaluation

        if not args.prefix or not args.prefix.replace("_", "").isalnum():
            raise UserError(f"--prefix: letters, digits and _ only, got {args.prefix!r}")
        base_result, other_result = read_evaluation(args.base), read_evaluation(args.other)
        base = list(read_records(args.base).values())
        other = list(read_records(args.other).values())
        psi_of = base_result["psi_of"]
        merged = pair_runs(base, other, psi_of, args.prefix)
        fcn = [n for n, p in psi_of.items() if p == "fcn"]
        rows = [(n, None) for n in fcn] + [(args.prefix + n, n) for n in fcn
                                            if n in other_result["psi_of"]]
        rows += [(n, None) for n in (BEST_NO_LEARNING, "irm_argmax", "mc10_argmax",
                                     "standoff") if n in psi_of]
        vs_irm = evaluate_selectors(merged, BEST_NO_LEARNING)
        vs_base = {}
        for name, base_name in rows:
            if base_name:
                diff = evaluate_selectors(merged, base_name)[name]
                vs_base[name] = {c: v[f"minus_{base_name}"] for c, v in diff.items()}
        out_dir = claim_output(args.out, args)
        result = {"base": args.base, "other": args.other, "prefix": args.prefix,
                  "reference": BEST_NO_LEARNING,
                  "world": base_result.get("world"), "tasks": len(merged),
                  "trials": base_result.get("trials"),
                  "sides": sum(len(r["sides"]) for r in merged), "rows": rows,
                  # per selector and class: truth and minus_<reference> (paired)
                  "table": {n: vs_irm[n] for n, _ in rows},
                  "vs_base": vs_base}
        write_json(out_dir / "results.json", result)
        text = markdown(result)
        write_text(out_dir / "results.md", text)
        print(text)
        return 0

    return run_main(body)


if __name__ == "__main__":
    raise SystemExit(main())
