"""Fig. 5's real-robot loading demo, in simulation (trials T1 and T2).

    python -m experiments.loading_demo --out DIR [--json] [--paper_values]
        [--trials 20 --decide mc|fcn --executions 20 --seed 0 --workers 2]
        [--checkpoint CKPT] [--scenario_file F --scenario_name loading_demo_t1
        --t2_scenario_name loading_demo_t2 --scenario_text YAML]

An object sits on a small table (scenarios ``loading_demo_t1`` / ``loading_demo_t2``, world
``models/sdf/loading_demo.dmd.yaml``) with two loading sides: *south*, near the robot's start
in the south-west, and *east*, behind two walls (a long detour). In T1 a box
(``obstacle_box.sdf``, ``loading_demo_obstacle.dmd.yaml``) stands near the south side; T2 is
the same scene without it. Deviation from the paper: there the arm robot on the table
placed the object onto the mobile base; here the mobile manipulator itself reaches the object
from its base pose, so "loading from a side" is the same navigate-and-manipulate trial as an
unload (:func:`grop_drake.trial.run_trial` at the object).

For each trial and side: the side's candidate base poses are the label-grid cells around the
object on that side (south: below the table's south edge; east: beyond its east edge), free
in the inflated map and facing the object. Load feasibility Fea^t (Eq. 4, N = 100 samples)
comes from two heatmaps of the object's neighbourhood: the FCN's prediction from the
top-down image above the object -- out of distribution, the network was trained on banquet
scenes only -- and Monte-Carlo ground truth (``--trials`` trials per cell). The goal x' is
Smp(l', h); the cost is the geodesic drive from the start to x' at 0.6 m/s (no
manipulation cost, as in the paper's example); U = 40 F - C through the planner's own
``score_plan`` over the task planner's two plans (one object, loading sides south and east,
goal in hand). The decision uses ``--decide`` (default ``mc``, the ground truth, because the
FCN is out of distribution here); both are printed. The decided goal is then executed
``--executions`` times with landing noise (empirical success rate; the first execution is
"the" trial).

``--paper_values`` instead reproduces the published arithmetic (T1: south 0.377, 4.5 m ->
U 7.6; east 0.721, 11.6 m -> U 9.5 -> east; T2: south 0.520 -> U 13.3 -> south) through
``score_plan``/``rank_plans``. ``--json`` prints each trial's per-side feasibility, cost,
utility and the decision as one JSON object on stdout.

Writes ``DIR/results.json``, ``DIR/results.md`` and ``DIR/loading_demo.png``
(``DIR/paper_values.json`` with ``--paper_values``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments import common as C

#: The object on the table (world [x, y, z]): near the table's south-east corner.
OBJECT = (0.4, -0.12, 0.75)
#: The object table (matches loading_demo.dmd.yaml's object_table).
TABLE = {"center": (0.0, 0.0), "size": (1.2, 0.6), "top_z": 0.75}
#: The T1 obstacle's centre (matches loading_demo_obstacle.dmd.yaml) and size.
OBSTACLE = ((0.15, -1.05), (0.4, 0.4))
SIDES = ("south", "east")
VELOCITY = 0.6
#: The paper's Fig. 5 numbers: trial -> side -> (feasibility, distance m).
PAPER = {"T1": {"south": (0.377, 4.5), "east": (0.721, 11.6)},
         "T2": {"south": (0.520, 4.5), "east": (0.721, 11.6)}}
PAPER_UTILITY = {"T1": {"south": 7.6, "east": 9.5}, "T2": {"south": 13.3, "east": 9.5}}
PAPER_DECISION = {"T1": "east", "T2": "south"}
_LOAD_TAG = 0x10AD
_STUDY = "loading_demo"


def loading_task():
    """The task description: one object on the table, loading sides south and east, goal in
    the robot's hand (2 satisficing plans)."""
    from grop_drake.task_planning.planner import IN_HAND, TaskDescription

    return TaskDescription(objects=("o1",), goals={"o1": IN_HAND}, targets=(),
                           loading_sides=SIDES)


def score_plans(side_values: dict[str, tuple[float, float]], R: float = C.PAPER_R) -> dict:
    """Scores the task planner's plans with ``score_plan`` and ranks them.

    Args:
        side_values: Side -> (Fea^t, cost in s).
        R: Success bonus.

    Returns:
        ``{"sides": {side: {"feasibility", "cost", "utility"}}, "decision": side,
        "plans": [side per plan, best first]}``.
    """
    from grop_drake.planning.grop import rank_plans, score_plan
    from grop_drake.task_planning.planner import TaskPlanner

    plans = TaskPlanner().plan(loading_task())
    sides, scores = [], []
    for plan in plans:
        (pair,) = plan.pairs
        side = pair.location.side
        f, c = side_values[side]
        sides.append(side)
        scores.append(score_plan([f], [c], R))
    order = rank_plans(scores, "utility")
    return {"sides": {s: {"feasibility": round(sc.F, 4), "cost": round(sc.C, 3),
                          "utility": round(sc.U, 3)} for s, sc in zip(sides, scores,
                                                                       strict=True)},
            "decision": sides[order[0]], "plans": [sides[i] for i in order]}


def paper_values(R: float = C.PAPER_R, velocity: float = VELOCITY) -> dict:
    """The published arithmetic of Fig. 5 through the planner's ``score_plan``."""
    out = {}
    for trial, sides in PAPER.items():
        values = {s: (f, d / velocity) for s, (f, d) in sides.items()}
        scored = score_plans(values, R)
        for s, (_, d) in sides.items():
            scored["sides"][s]["distance_m"] = d
        scored["paper_utility"] = PAPER_UTILITY[trial]
        scored["paper_decision"] = PAPER_DECISION[trial]
        out[trial] = scored
    return out


def demo_environment():
    """The loading demo's environment: no chairs, the object table as the table."""
    from grop_drake.scene import Environment as Env
    from grop_drake.scene import TableGeometry

    return Env(0, (), TableGeometry(TABLE["center"], TABLE["size"], TABLE["top_z"]))


def loading_regions(world, target: np.ndarray) -> dict[str, np.ndarray]:
    """Side -> (M, 3) candidate base poses: free label cells on that side, facing the object."""
    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.trial import facing_heading

    _, grid = geometry_from_scenario(world.scenario)
    xy = grid.cell_positions(target).reshape(-1, 2)
    table = world.environment.table
    ymin = table.center[1] - table.half[1]
    xmax = table.center[0] + table.half[0]
    occ = world.occupancy
    inside = occ.grid.inside(xy)
    ij = np.clip(occ.grid.to_index(xy), 0, [occ.grid.nx - 1, occ.grid.ny - 1])
    free = inside & ~occ.inflated[ij[:, 0], ij[:, 1]]
    masks = {"south": (xy[:, 1] < ymin) & free, "east": (xy[:, 0] > xmax) & (xy[:, 1] >= ymin)
             & free}
    return {s: np.array([[p[0], p[1], facing_heading(p, target)] for p in xy[m]]).reshape(-1, 3)
            for s, m in masks.items()}


@dataclass(frozen=True)
class TrialUnit:
    """Plain-data work unit: one demo trial (T1 or T2)."""

    name: str
    index: int
    scenario_yaml: str
    checkpoint: str | None
    checkpoint_sha256: str | None
    trials: int
    executions: int
    seed: int
    R: float


def run_trial_unit(unit: TrialUnit) -> list[tuple[str, dict]]:
    """Worker entry point: evaluates, decides and executes one demo trial."""
    from grop_drake.dataset.collect import compute_heatmap
    from grop_drake.feasibility import Heatmap, fea_t, fea_t_expected, smp
    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.planning.costs import CostModel
    from grop_drake.trial import facing_heading, run_trial

    env_json = demo_environment().to_json()
    context = C.Context.get(unit.scenario_yaml, env_json, unit.checkpoint,
                            unit.checkpoint_sha256)
    world = context.world
    target = np.asarray(OBJECT, dtype=float)
    image_geometry, grid = geometry_from_scenario(context.scenario)
    regions = loading_regions(world, target)
    labels = compute_heatmap(world, target, grid, unit.trials, (_LOAD_TAG, unit.seed,
                                                                unit.index))
    heatmaps = {"mc": Heatmap.from_label_grid(labels.label, grid, image_geometry, target)}
    if unit.checkpoint is not None:
        heatmaps["fcn"] = context.fcn_evaluator().heatmap(target)
    cost_model = CostModel(velocity=VELOCITY, manipulation="none")
    flags = {s: np.asarray(p, dtype=float) for s, p in context.scenario.loading_poses.items()}
    out = {"name": unit.name, "trials_per_cell": unit.trials, "regions": {
        s: len(r) for s, r in regions.items()}, "flag_distance_m": {
        s: round(float(world.navigator.distance(world.start, flags[s])), 3)
        for s in SIDES if s in flags}, "estimators": {},
        "mc_label": np.round(labels.label.astype(float), 4).tolist()}
    for e, h in heatmaps.items():
        values, goals, info = {}, {}, {}
        for k, side in enumerate(SIDES):
            region = regions[side]
            if len(region) == 0:
                values[side] = (0.0, float("inf"))
                continue
            rng = np.random.default_rng(np.random.SeedSequence((_LOAD_TAG, unit.seed,
                                                                unit.index, k, 1)))
            f = fea_t(h, region[:, :2], 100, rng)
            xy = smp(h, region[:, :2], 1, np.random.default_rng(np.random.SeedSequence(
                (_LOAD_TAG, unit.seed, unit.index, k, 2))))[0]
            goal = np.array([xy[0], xy[1], facing_heading(xy, target)])
            d = float(world.navigator.distance(world.start, goal))
            values[side] = (f, cost_model.navigation_cost(d))
            goals[side] = goal
            info[side] = {"fea_t_expected": round(fea_t_expected(h, region[:, :2]), 4),
                          "distance_m": round(d, 3), "goal": [round(float(v), 4) for v in goal],
                          "max_fea_m": round(float(h.fea_m(region[:, :2]).max()), 4)}
        scored = score_plans(values, unit.R)
        for side in SIDES:
            scored["sides"][side].update(info.get(side, {}))
        decision = scored["decision"]
        if decision in goals:
            runs = []
            for j in range(unit.executions):
                o = run_trial(world, target, goals[decision],
                             (_LOAD_TAG, unit.seed, unit.index, 7, j))
                runs.append(bool(o.success))
            scored["executed"] = {"first_success": runs[0] if runs else None,
                                  "success_rate": round(float(np.mean(runs)), 4) if runs
                                  else None, "executions": len(runs)}
        out["estimators"][e] = scored
    return [(f"trial/{unit.name}", out)]


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(prog="python -m experiments.loading_demo",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    C.add_common_arguments(parser)
    parser.add_argument("--t2_scenario_name", default="loading_demo_t2",
                        help="scenario of trial T2 (default loading_demo_t2); "
                             "--scenario_name is T1's (default loading_demo_t1)")
    parser.add_argument("--trials", type=int, default=20,
                        help="Monte-Carlo trials per label cell (default 20)")
    parser.add_argument("--executions", type=int, default=20,
                        help="noisy executions of the decided goal (default 20)")
    parser.add_argument("--decide", choices=("mc", "fcn"), default="mc",
                        help="heatmap the decision uses (default mc: ground truth; the FCN "
                             "is out of distribution here)")
    parser.add_argument("--R", type=float, default=C.PAPER_R, help="success bonus (default 40)")
    parser.add_argument("--json", action="store_true",
                        help="print each trial's per-side values and decision as JSON")
    parser.add_argument("--paper_values", action="store_true",
                        help="reproduce the paper's published arithmetic instead")
    return parser


def _scenarios(args) -> dict[str, object]:
    from grop_drake.scenario import LoadScenario, ScenarioError

    names = {"T1": args.scenario_name or "loading_demo_t1", "T2": args.t2_scenario_name}
    try:
        return {t: LoadScenario(filename=args.scenario_file, scenario_name=n,
                                scenario_text=args.scenario_text) for t, n in names.items()}
    except ScenarioError as e:
        raise C.ExperimentError(f"scenario: {e}") from e


def plot(results: dict, scenarios: dict, path) -> None:
    """Two panels (T1, T2): scene, ground-truth heatmap, flags, start, decision."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from grop_drake.image_geometry import geometry_from_scenario
    from grop_drake.parallel import cached_trial_world
    from grop_drake.scenario import dump_scenario

    fig = Figure(figsize=(13, 5.5), dpi=110)
    axes = fig.subplots(1, 2)
    target = np.asarray(OBJECT)
    for ax, (trial, scenario) in zip(axes, scenarios.items(), strict=True):
        world = cached_trial_world(dump_scenario(scenario), demo_environment().to_json())
        g = world.occupancy.grid
        ax.imshow(world.occupancy.occupied.T, origin="lower", cmap="Greys", alpha=0.4,
                  extent=(g.x0, g.x0 + g.nx * g.resolution, g.y0, g.y0 + g.ny * g.resolution),
                  interpolation="nearest")
        r = results["trials"][trial]
        decide = results["decide"]
        est = r["estimators"][decide]
        (ox, oy), (sx, sy) = OBSTACLE
        ax.add_patch(Rectangle((ox - sx / 2 - 0.05, oy - sy / 2 - 0.05), sx + 0.1, sy + 0.1,
                               fill=False, ec="green", lw=2.0,
                               ls="-" if trial == "T1" else ":"))
        _, grid = geometry_from_scenario(scenario)
        label = np.asarray(r["mc_label"], dtype=float)
        hx, hy = grid.rows * grid.pitch_along / 2, grid.cols * grid.pitch_across / 2
        ax.imshow(np.ma.masked_less(label.T, 0.02), origin="lower", cmap="RdYlGn", vmin=0,
                  vmax=1, alpha=0.8, extent=(target[0] - hx, target[0] + hx,
                                             target[1] - hy, target[1] + hy), zorder=2)
        ax.plot(target[0], target[1], "s", color="darkorange", ms=9, mec="k", zorder=6)
        start = world.start
        ax.plot(start[0], start[1], "o", color="royalblue", ms=9, zorder=6)
        for side in SIDES:
            flag = scenario.loading_poses.get(side)
            s = est["sides"][side]
            if flag is not None:
                ax.plot(flag[0], flag[1], "^", color="red", ms=11, zorder=6)
            goal = s.get("goal")
            text = (f"{side}: F={s['feasibility']:.3f} C={s['cost']:.1f} U={s['utility']:.1f}")
            if goal is not None:
                ax.plot(goal[0], goal[1], "x", color="k", ms=8, zorder=7)
                route = world.navigator.plan(start, np.asarray(goal))
                if route is not None and side == est["decision"]:
                    p = np.asarray(route.waypoints)
                    ax.plot(p[:, 0], p[:, 1], "-", color="royalblue", lw=1.5, zorder=4)
            ax.text(0.02, 0.97 - 0.06 * SIDES.index(side), text, transform=ax.transAxes,
                    fontsize=9, va="top", bbox=dict(fc="white", ec="none", alpha=0.8))
        ax.set_title(f"{trial}: decision {est['decision']} (ground truth heatmap shown; "
                     f"decided with {decide})", fontsize=10)
        ax.set_xlim(-4.6, 4.6)
        ax.set_ylim(-4.6, 3.1)
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path)


def main(argv: list[str] | None = None) -> int:
    """Runs the demo (or prints the paper's arithmetic); returns the exit status."""
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    if args.paper_values:
        values = paper_values(args.R)
        out.mkdir(parents=True, exist_ok=True)
        C.write_json(out / "paper_values.json", values)
        if args.json:
            print(json.dumps(values, sort_keys=True))
        else:
            for trial, v in values.items():
                for s, d in v["sides"].items():
                    print(f"{trial} {s:>5}: F={d['feasibility']:.3f} d={d['distance_m']:.1f} m "
                          f"C={d['cost']:.2f} U={d['utility']:.2f} "
                          f"(paper U {v['paper_utility'][s]})")
                print(f"{trial} decision: {v['decision']} (paper: {v['paper_decision']})")
        return 0
    if args.trials < 1 or args.executions < 0:
        print("error: --trials >= 1 and --executions >= 0", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        scenarios = _scenarios(args)
        from grop_drake.scenario import dump_scenario

        setup = C.Setup.from_args(argparse.Namespace(
            **{**vars(args), "scenario_name": args.scenario_name or "loading_demo_t1"}))
        yamls = {t: dump_scenario(s) for t, s in scenarios.items()}
        identity = setup.identity(_STUDY, trials=args.trials, executions=args.executions,
                                  R=args.R, scenarios={t: hashlib.sha256(y.encode()).hexdigest()
                                                       for t, y in yamls.items()})
        store = C.ResultStore(out, identity)
        units = [TrialUnit(t, i, yamls[t], setup.checkpoint, setup.checkpoint_sha256,
                           args.trials, args.executions, args.seed, args.R)
                 for i, t in enumerate(scenarios) if f"trial/{t}" not in store]
        setup.run(store, units, _STUDY, fn=run_trial_unit)
    except C.ExperimentError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    trials = {t: store.get(f"trial/{t}") for t in scenarios}
    results = {"experiment": _STUDY, "decide": args.decide, "object": list(OBJECT),
               "velocity": VELOCITY, "R": args.R, "paper": paper_values(args.R),
               "trials": {t: {k: v for k, v in r.items() if k != "mc_label"}
                          for t, r in trials.items()},
               "decisions": {t: r["estimators"][args.decide]["decision"]
                             for t, r in trials.items() if args.decide in r["estimators"]},
               "checkpoint_sha256": setup.checkpoint_sha256}
    C.write_json(out / "results.json", results)
    plot({"trials": trials, "decide": args.decide}, scenarios, out / "loading_demo.png")
    command = C.command_line("experiments.loading_demo", argv)
    info = C.record_run_info(out, command, time.perf_counter() - start, len(units),
                           setup.run_info())
    md = ["# Loading demo (paper Fig. 5) in simulation", "", f"Command: `{command}`", "",
          f"Object at {OBJECT[:2]}, R = {args.R:g}, cost = drive / {VELOCITY} m/s, "
          f"{args.trials} Monte-Carlo trials per cell, decision with **{args.decide}**, "
          f"wall time {info['wall_s']:.1f} s.", "", "![loading demo](loading_demo.png)", ""]
    rows = []
    for t, r in trials.items():
        for e, est in r["estimators"].items():
            for s in SIDES:
                d = est["sides"][s]
                p = PAPER[t][s]
                rows.append([t, e, s, f"{d['feasibility']:.3f}", f"{d.get('distance_m', 0):.1f}",
                             f"{d['cost']:.1f}", f"{d['utility']:.1f}",
                             f"{p[0]:.3f} / {p[1]:.1f} / {PAPER_UTILITY[t][s]}"])
            ex = est.get("executed", {})
            rows.append([t, e, "**decision**", f"**{est['decision']}**", "", "",
                         f"exec {ex.get('success_rate', '-')}",
                         f"paper: {PAPER_DECISION[t]}"])
    md += [C.markdown_table(["trial", "Psi", "side", "Fea^t", "drive (m)", "C (s)", "U",
                            "paper F / d / U"], rows), ""]
    md += ["Paper arithmetic through `score_plan`: " + "; ".join(
        f"{t}: " + ", ".join(f"{s} U={v['sides'][s]['utility']:.2f}" for s in SIDES) +
        f" -> {v['decision']}" for t, v in results["paper"].items()) + ".", ""]
    C.write_text(out / "results.md", "\n".join(md))
    if args.json:
        print(json.dumps({t: {e: {"sides": est["sides"], "decision": est["decision"]}
                              for e, est in r["estimators"].items()}
                          for t, r in results["trials"].items()}, sort_keys=True))
    else:
        for t, r in trials.items():
            for e, est in r["estimators"].items():
                for s in SIDES:
                    d = est["sides"][s]
                    print(f"{t} [{e:>3}] {s:>5}: F={d['feasibility']:.3f} C={d['cost']:.2f} "
                          f"U={d['utility']:.2f}")
                mark = " <- used" if e == args.decide else ""
                print(f"{t} [{e:>3}] decision: {est['decision']}{mark}  "
                      f"(executed: {est.get('executed')})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
