"""Fig. 4: one task, three targets, GROP (both goal selectors) vs. PETLON vs. DVH side by side.

    python -m experiments.fig4_illustrative --out DIR [--num_candidates 40 --num_envs 30
        --seed 0 --workers 2] [--checkpoint CKPT --train_data DATASET] [--resume | --overwrite]
        [--scenario_file F --scenario_name N --scenario_text YAML]

The task is picked by a fixed rule, not by hand: candidate tasks ``k = 0, 1, ...`` of the
``fig4`` study (evaluation environments, the harness's seeds) are planned and executed with
the methods; the figure shows the first candidate whose GROP, PETLON and DVH side
assignments (target -> side) are pairwise different; if there is none, the first where GROP's
differs from both baselines', then from either; else candidate 0. The outcome is whatever
that task gives.

Each panel: the scene from above (occupancy, banquet table, chairs), the FCN heatmaps of the
three targets overlaid, GROP's task-level feasibility Fea^t of each side printed beside each
target (N: north side, S: south side), the targets (blue stars), the commanded goals (black
crosses), the landings (green dots: unload succeeded, purple circles: failed), the driven
paths; under it the total navigation distance and completion.

Writes ``DIR/fig4_illustrative.png``, ``DIR/results.json`` (the chosen task, per method the
sides, completion, distance, time and the rule's trace) and ``DIR/results.md``.
"""

from __future__ import annotations

import numpy as np

from grop_drake.cli import positive_int
from grop_drake.cli.study import Study, study_main
from grop_drake.evaluation import METHODS, RunRecord, RunSpec, StudyError, StudyPlan, make_tasks
from grop_drake.evaluation.context import Context
from grop_drake.evaluation.report.markdown import markdown_table
from grop_drake.evaluation.run import plan_and_execute, record_of
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.fileio import save_figure

METHODS_SHOWN = ("grop", "grop_sharp", "petlon", "dvh")


def choose_task(records: dict[str, list[RunRecord]], ids: list[int]) -> tuple[int, str]:
    """The rule of the module docstring: ``(task index, which clause picked it)``."""
    for clause in ("pairwise different", "GROP differs from both", "GROP differs from one"):
        for i, k in enumerate(ids):
            g, p, d = (records[m][i].sides for m in ("grop", "petlon", "dvh"))
            if clause == "pairwise different":
                ok = g != p and g != d and p != d
            elif clause == "GROP differs from both":
                ok = g != p and g != d
            else:
                ok = g != p or g != d
            if ok:
                return k, clause
    return ids[0], "fallback: first candidate"


def draw_panel(ax, environment, occupancy, execution, grop_result, grid, targets, title: str,
               footer: str) -> None:
    """One panel of Fig. 4 (see the module docstring)."""
    from grop_drake.visualization.episode import draw_scene, draw_unloads

    draw_scene(ax, environment, occupancy)
    (cx, cy), (lx, ly) = environment.table.center, environment.table.size
    hx, hy = grid.rows * grid.pitch_along / 2, grid.cols * grid.pitch_across / 2
    for name, h in grop_result.heatmaps.items():
        t = h.target
        values = h.fea_m(grid.cell_positions(t))
        ax.imshow(np.ma.masked_less(values.T, 0.02), origin="lower", cmap="RdYlGn", vmin=0.0,
                  vmax=1.0, alpha=0.75, extent=(t[0] - hx, t[0] + hx, t[1] - hy, t[1] + hy),
                  interpolation="nearest", zorder=2)
        fs = [grop_result.side_feasibility.get((name, side)) for side in ("north", "south")]
        text = "\n".join(f"{side[0].upper()} {f:.3f}" for side, f in zip(("north", "south"), fs,
                                                                          strict=True)
                         if f is not None)
        # Beside the target: north value above south value, on a white box.
        ax.text(t[0] + 0.18, t[1] - 0.02, text, ha="left", va="center", fontsize=8, zorder=8,
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", alpha=0.85))
    for a in execution.actions:
        if a.base_path is not None:
            p = np.asarray(a.base_path)
            ax.plot(p[:, 0], p[:, 1], "-", color="0.3", lw=1.0, zorder=3)
    for name, t in targets.items():
        ax.plot(t[0], t[1], "*", color="blue", ms=15, zorder=6)
        ax.annotate(name, (t[0], t[1]), textcoords="offset points", xytext=(-16, 6),
                    color="blue", fontsize=9, zorder=6)
    draw_unloads(ax, execution)
    s = execution.actions[0].start if execution.actions else None
    if s is not None:
        ax.plot(s[0], s[1], "o", color="royalblue", ms=7, zorder=6)
    ax.set_xlim(cx - lx / 2 - 1.4, cx + lx / 2 + 1.4)
    ax.set_ylim(min(cy - ly / 2 - 2.9, -3.3), cy + ly / 2 + 1.6)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=11)
    ax.set_xlabel(footer, fontsize=10)
    ax.tick_params(labelsize=7)


class Fig4(Study):
    name = "fig4"
    module = "experiments.fig4_illustrative"
    figure = "fig4_illustrative.png"
    description = __doc__

    def add_arguments(self, parser) -> None:
        parser.add_argument("--num_candidates", type=positive_int, default=40,
                            help="candidate tasks searched by the rule")
        parser.add_argument("--num_envs", type=positive_int, default=30,
                            help="evaluation environments of the candidates")

    def plan(self, setup, args) -> StudyPlan:
        velocity = float(setup.scenario.navigation.velocity)
        tasks = make_tasks(setup.scenario, args.num_candidates, args.num_envs, setup.seed,
                           self.name)
        runs = [RunSpec(m, velocity) for m in METHODS_SHOWN]
        return StudyPlan(self.name, tasks, runs, {"num_envs": args.num_envs,
                                                  "velocity": velocity})

    def results(self, run, args) -> dict:
        tasks = run.plan.tasks
        ids = [t.index for t in tasks]
        records = {m: [record_of(run.store, k, m) for k in ids] for m in METHODS_SHOWN}
        chosen, clause = choose_task(records, ids)
        task = tasks[chosen]
        # Replay the chosen task here with paths recorded (same seeds, same results).
        setup = run.setup
        context = Context.get(setup.scenario_yaml, task.environment_json, setup.checkpoint,
                              judge=setup.judge)
        evaluator = context.fcn_evaluator()
        self._replays = {}
        for spec in run.plan.runs:
            m, method = spec.method, METHODS[spec.method]
            result, execution, _ = plan_and_execute(
                spec, task, context, evaluator=evaluator if method.uses_fcn else None,
                record_paths=True)
            if abs(execution.completion_rate - records[m][chosen].completion_rate) > 1e-6:
                raise StudyError(f"the replay of task {chosen} ({m}) differs from its record")
            self._replays[m] = (result, execution)
        self._context, self._task = context, task
        grop_result = self._replays["grop"][0]
        return {"experiment": self.name, "task": chosen, "rule": clause,
                "env_index": task.env_index, "env_seed": task.env_seed,
                "targets": {n: list(t) for n, t in zip(task.names, task.targets, strict=True)},
                "side_feasibility": {f"{t}/{s}": round(float(f), 4) for (t, s), f in
                                     sorted(grop_result.side_feasibility.items())},
                "methods": {m: {k: getattr(records[m][chosen], k) for k in
                                ("sides", "order", "completion_rate", "seats", "nav_distance_m",
                                 "time_s", "reasons")} for m in METHODS_SHOWN},
                "candidates": len(ids), "checkpoint_sha256": setup.checkpoint.sha256}

    def plot(self, results, path) -> None:
        from matplotlib.figure import Figure

        _, grid = geometry_from_scenario(self._context.scenario)
        fig = Figure(figsize=(6 * len(METHODS_SHOWN), 5.0), dpi=110)
        axes = fig.subplots(1, len(METHODS_SHOWN))
        grop_result = self._replays["grop"][0]
        for ax, m in zip(axes, METHODS_SHOWN, strict=True):
            _, ex = self._replays[m]
            done = sum(ex.seats.values())
            footer = (f"navigation distance {ex.nav_distance:.1f} m, completion {done}/"
                      f"{len(ex.seats)} ({ex.total_time:.1f} s)")
            draw_panel(ax, self._context.environment, self._context.world.occupancy, ex,
                       grop_result, grid, self._task.target_map(), METHODS[m].label, footer)
        fig.suptitle(f"Fig. 4 (reproduction): task {results['task']} of the fig4 study "
                     f"(evaluation environment {results['env_index']}), picked by the rule: "
                     f"{results['rule']}; heatmaps and side Fea^t from the FCN", fontsize=10)
        fig.tight_layout()
        save_figure(fig, path)

    def rows(self, results) -> list[list[str]]:
        return [[METHODS[m].label, " ".join(f"{t}:{s[0].upper()}" for t, s in
                                            sorted(r["sides"].items())),
                 f"{sum(r['seats'].values())}/{len(r['seats'])}", f"{r['nav_distance_m']:.1f}",
                 f"{r['time_s']:.1f}"] for m, r in results["methods"].items()]

    def markdown(self, results, run, info) -> str:
        return "\n".join([
            "# Fig. 4: illustrative trials", "", f"Command: `{run.setup.command}`", "",
            f"Task {results['task']} of {results['candidates']} candidates (rule: first "
            f"candidate whose side assignments are pairwise different, falling back as "
            f"documented; matched clause: *{results['rule']}*); evaluation environment "
            f"{results['env_index']}; wall time {info['wall_s']:.1f} s.", "",
            "![Fig. 4](fig4_illustrative.png)", "",
            markdown_table(["method", "sides", "completion", "nav distance (m)", "time (s)"],
                           self.rows(results)), "",
            "FCN task-level feasibility per side: " + ", ".join(
                f"{k} {v:.3f}" for k, v in results["side_feasibility"].items()) + ".", ""])

    def summary(self, results) -> list[str]:
        return ["  ".join(r) for r in self.rows(results)]


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the experiment; returns the exit status."""
    return study_main(Fig4(), argv)


if __name__ == "__main__":
    raise SystemExit(main())
