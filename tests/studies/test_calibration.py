"""World calibration (grop_drake.studies.calibration.candidates*, experiments.calibrate_world): the
candidate worlds, their stages and seeds, the score and its clustered errors, the branch and
bound, and a tiny end-to-end run that resumes to identical bytes."""

import json
import math

import numpy as np
import pytest

from experiments import calibrate_world, selector_probe
from grop_drake.evaluation.records import RunRecord
from grop_drake.studies.calibration.candidates import (
    BASE_SCENARIO,
    BASELINE_WORLD,
    CALIBRATION_METHODS,
    PAPER_TARGETS,
    CalibrationError,
    CandidateWorld,
    branch_and_bound,
    calibration_environment_seed,
    stage_worlds,
    summarize_candidate,
)
from grop_drake.studies.calibration.oracle import CalibrationRecord
from grop_drake.studies.selector_probe import evaluate_selectors, selectors
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario, dump_scenario

SEAT_05 = BASELINE_WORLD.replace(placement="seats", sigma_xy=0.05)
#: The world the research run chose (the shipped ``banquet`` at r = 0.85 m).
CHOSEN = SEAT_05.replace(edge_offset_range=(0.20, 0.45))


def _fields(s):
    return (s.targets.placement, s.targets.edge_margin, list(s.targets.edge_offset_range),
            s.environment.min_chairs, s.environment.max_chairs,
            list(s.environment.edge_gap_range), s.noise.sigma_xy, s.baselines.reach_radius)


# ------------------------------------------------------------------------------ worlds
def test_candidate_scenarios_load_validate_and_are_explicit():
    worlds = [*stage_worlds("A"), *stage_worlds("B", SEAT_05)]
    uniform_b = stage_worlds("B", stage_worlds("A")[0])
    assert len({w.id for w in [*worlds, *uniform_b]}) == 4 + 5 + 5
    for w in uniform_b:
        assert _fields(LoadScenario(scenario_name=BASE_SCENARIO, scenario_text=w.scenario_text(
            1.0))) == (w.placement, w.edge_margin, list(w.edge_offset_range), w.chairs[0],
                       w.chairs[1], list(w.gap), w.sigma_xy, 1.0)
    for w in worlds:
        s = w.scenario(0.95)
        assert _fields(s) == (w.placement, w.edge_margin, list(w.edge_offset_range),
                              w.chairs[0], w.chairs[1], list(w.gap), w.sigma_xy, 0.95)
        # Written out in full: on top of another base (the calibrated `banquet`, which differs
        # from banquet_original in placement, sigma_xy and reach) it is the same world.
        text = w.scenario_text(0.95)
        assert dump_scenario(LoadScenario(scenario_name="banquet", scenario_text=text)) == \
            dump_scenario(LoadScenario(scenario_name=BASE_SCENARIO, scenario_text=text))
    # The baseline world is banquet_original (but for the offsets the uniform rule never reads).
    base = BASELINE_WORLD.scenario()
    original = LoadScenario(scenario_name=BASE_SCENARIO)
    original.targets.edge_offset_range = list(BASELINE_WORLD.edge_offset_range)
    assert dump_scenario(base) == dump_scenario(original)
    # The shipped default world is the research run's choice, a stage-B world.
    assert CHOSEN in stage_worlds("B", SEAT_05)
    assert dump_scenario(CHOSEN.scenario(0.85)) == dump_scenario(LoadScenario())
    assert CandidateWorld.from_json(json.loads(json.dumps(CHOSEN.to_json()))) == CHOSEN
    assert CHOSEN.scenario().baselines.reach_radius == original.baselines.reach_radius
    # A candidate is valid exactly when its scenario is (one validation, the Scenario's).
    for bad in ({"placement": "seat"}, {"chairs": (6, 2)}, {"sigma_xy": math.nan},
                {"edge_margin": "wide"}):
        with pytest.raises(ScenarioError, match="candidate world"):
            BASELINE_WORLD.replace(**bad)
    with pytest.raises(CalibrationError, match=r"gap must be \[low, high\]"):
        BASELINE_WORLD.replace(gap=(0.3,))


def test_stage_worlds_change_one_thing_around_the_best():
    a = stage_worlds("A")
    assert [(w.placement, w.sigma_xy) for w in a] == [
        ("uniform", 0.05), ("uniform", 0.10), ("seats", 0.05), ("seats", 0.10)]
    assert all(w.replace(placement="uniform", sigma_xy=0.10) == BASELINE_WORLD for w in a)
    for best, varied in ((SEAT_05, "edge_offset_range"), (a[1], "edge_margin")):
        b = stage_worlds("B", best)
        assert best not in b and len(b) == 5
        changed = [[k for k in w.to_json() if w.to_json()[k] != best.to_json()[k]] for w in b]
        assert changed == [["chairs"], ["chairs"], ["gap"], [varied], [varied]]
    with pytest.raises(CalibrationError):
        stage_worlds("B")
    with pytest.raises(CalibrationError):
        stage_worlds("C", SEAT_05)


def test_a_world_round_trips_through_its_scenario():
    """from_scenario reads back every field a candidate writes (what the incumbent relies on)."""
    for w in (*stage_worlds("A"), *stage_worlds("B", SEAT_05)):
        assert CandidateWorld.from_scenario(w.scenario(0.85)) == w
    assert CandidateWorld.from_scenario(LoadScenario()).placement == "seats"


def test_calibration_seeds_are_their_own_namespace():
    from grop_drake.dataset.collect import environment_seed
    from grop_drake.evaluation.tasks import eval_environment_seed, make_tasks

    calib = {calibration_environment_seed(7000, e) for e in range(50)}
    assert len(calib) == 50
    assert not calib & {eval_environment_seed(s, e) for s in (0, 1000, 7000) for e in range(50)}
    assert not calib & {environment_seed(s, e) for s in range(64) for e in range(100)}
    scenario = CHOSEN.scenario()
    tasks = make_tasks(scenario, 2, 2, 7000, "calibrate_world",
                       env_seed=calibration_environment_seed)
    assert [t.env_seed for t in tasks] == [calibration_environment_seed(7000, e)
                                           for e in (0, 1)]
    default = make_tasks(scenario, 1, 1, 7000, "calibrate_world")
    assert default[0].env_seed == eval_environment_seed(7000, 0)


# ------------------------------------------------------------------------------ scoring
def _run(method: str, completion: float, time_s: float) -> RunRecord:
    return RunRecord(task=0, env_index=0, method=method, velocity=0.6, R=40.0,
                     completion_rate=completion, seats_set=0, time_s=time_s,
                     nav_distance_m=0.0, arm_time_s=0.0, sides={}, order=[], F=0.0, C=0.0,
                     U=0.0, unload_fea={}, side_feasibility={}, side_distance_m={},
                     far_sides=0, seats={}, reasons={}, replans=1, attempts=[],
                     planning_s=0.0)


def test_summary_score_and_clustered_errors():
    assert PAPER_TARGETS == {"petlon": 0.63, "dvh": 0.73} and CALIBRATION_METHODS == (
        "petlon", "dvh")
    rows = [(0, 1.0, 1.0), (0, 0.0, 1.0), (1, 1 / 3, 2 / 3), (1, 1 / 3, 1 / 3)]
    recs = [CalibrationRecord(k, e, 0.85, "oracle", _run("petlon", p, 1.0),
                              _run("dvh", d, 2.0 + k), {}) for k, (e, p, d) in enumerate(rows)]
    s = summarize_candidate(recs)
    assert s.petlon.mean == pytest.approx(5 / 12) and s.dvh.mean == pytest.approx(0.75)
    assert s.score == pytest.approx(abs(5 / 12 - 0.63) + abs(0.75 - 0.73))
    assert s.bound == pytest.approx(abs(5 / 12 - 0.63)) and s.bound <= s.score
    assert s.petlon.se_env == pytest.approx(np.std([0.5, 1 / 3], ddof=1) / np.sqrt(2))
    assert s.petlon.se_task == pytest.approx(np.std([1, 0, 1 / 3, 1 / 3], ddof=1) / 2)
    assert s.dvh.time_s == pytest.approx(3.5) and (s.petlon.envs, s.petlon.tasks) == (2, 4)
    assert s.dvh_minus_petlon.mean == pytest.approx(0.75 - 5 / 12)
    screen = [CalibrationRecord(r.task, r.env_index, r.radius, "petlon", r.petlon, None, {})
              for r in recs]
    only = summarize_candidate(screen)
    assert only.score is None and only.dvh is None and only.bound == pytest.approx(s.bound)
    one_env = summarize_candidate(recs[:2])
    assert one_env.petlon.se_env is None and one_env.petlon.se_task is not None
    json.dumps(one_env.to_json(), allow_nan=False)


def _candidate(world, petlon, dvh, se):
    from grop_drake.studies.calibration.candidates import (
        CandidateResult,
        CandidateSummary,
        MethodStats,
    )

    def stats(m):
        return MethodStats(m, se, se, 320, 40)

    score = abs(petlon - 0.63) + abs(dvh - 0.73)
    return CandidateResult("A", world, 0.85, CandidateSummary(
        stats(petlon), abs(petlon - 0.63), stats(dvh), stats(dvh - petlon), score), "scored")


def test_the_incumbent_is_replaced_only_beyond_the_noise():
    from grop_drake.studies.calibration.candidates import REPLACE_Z, decide

    inc = _candidate(SEAT_05, 0.55, 0.75, 0.02)      # score 0.10
    near = _candidate(BASELINE_WORLD, 0.57, 0.75, 0.02)  # score 0.08: within the noise
    far = _candidate(BASELINE_WORLD, 0.63, 0.74, 0.02)   # score 0.01: far better
    se = np.sqrt(4 * 0.02 ** 2)
    d = decide(inc, near)
    assert (d.incumbent, d.best) == (inc.id, near.id) and not d.replace
    assert d.difference == pytest.approx(0.02) and d.se == pytest.approx(se)
    d = decide(inc, far)
    assert d.replace and d.difference == pytest.approx(0.09) and REPLACE_Z * se < 0.09
    assert not decide(inc, inc).replace
    assert decide(None, near).replace and not decide(inc, None).replace
    json.dumps(d.to_json(), allow_nan=False)


def test_branch_and_bound_skips_exactly_the_worlds_that_provably_lose():
    rng = np.random.default_rng(0)
    for trial in range(200):
        n = int(rng.integers(1, 9))
        bounds = {f"w{i}": float(rng.choice([0.05, 0.1, 0.2, 0.3]) if trial % 2 else
                                 rng.uniform(0, 0.5)) for i in range(n)}
        scores = {w: b + float(rng.choice([0.0, rng.uniform(0, 0.4)])) for w, b in bounds.items()}
        calls = []

        def score(w, calls=calls, scores=scores):
            calls.append(w)
            return scores[w]

        sel = branch_and_bound(bounds, score, budget=n)
        best = min(scores.values())
        assert sel.best_score == best  # never misses the best world
        assert list(sel.scored) == calls and not sel.over_budget
        # Skipped: exactly the worlds whose bound reaches the best score (they cannot beat it).
        assert set(sel.pruned) == {w for w in bounds if w not in calls}
        assert all(bounds[w] >= best for w in sel.pruned)
        assert all(w in calls for w in bounds if bounds[w] < best)
        # Taken in bound order, ties in the given order.
        assert calls == sorted(calls, key=lambda w: (bounds[w], int(w[1:])))
    bounds = {"a": 0.10, "b": 0.05, "c": 0.05, "d": 0.30, "e": 0.20}
    scores = {"a": 0.25, "b": 0.40, "c": 0.15, "d": 0.30, "e": 0.20}
    sel = branch_and_bound(bounds, scores.__getitem__, budget=10)
    assert sel.scored == ("b", "c", "a") and sel.pruned == ("e", "d")
    assert sel.best_score == 0.15
    sel = branch_and_bound(bounds, scores.__getitem__, budget=1)
    assert sel.scored == ("b",) and sel.over_budget == ("c", "a", "e", "d") and not sel.pruned
    sel = branch_and_bound(bounds, scores.__getitem__, budget=0)
    assert sel.scored == () and sel.best_score == math.inf and len(sel.over_budget) == 5
    # A bound equal to the best score cannot beat it: that world is never scored.
    sel = branch_and_bound({"a": 0.1, "b": 0.2}, {"a": 0.2}.__getitem__, budget=5)
    assert sel.scored == ("a",) and sel.pruned == ("b",)
    with pytest.raises(ValueError, match="below its bound"):
        branch_and_bound({"a": 0.3}, lambda w: 0.1, budget=1)


# ------------------------------------------------------------------------------ end to end
TINY = ["--num_envs", "2", "--tasks_per_env", "1", "--gt_trials", "1", "--gt_cutoff", "0.9",
        "--radii", "0.85", "--stages", "A", "--dvh_worlds", "1", "--executor", "serial",
        "--quiet"]


def _strict(path):
    def no_constants(name):
        raise ValueError(f"{path.name} holds {name}")

    return json.loads(path.read_text(), parse_constant=no_constants)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("calib") / "run"
    assert calibrate_world.main(["--out", str(out), *TINY]) == 0
    return out


@pytest.mark.slow
def test_tiny_run_writes_results(tiny):
    res = _strict(tiny / "results.json")
    cands = res["candidates"]
    # Screen A's four worlds, then the incumbent (the shipped default world, not one of A's).
    assert len(cands) == 5 and [c["stage"] for c in cands] == ["A"] * 4 + ["incumbent"]
    assert CandidateWorld.from_json(cands[-1]["world"]) == \
        CandidateWorld.from_scenario(LoadScenario())
    assert res["settings"]["radii"] == [0.85] and res["settings"]["stages"] == ["A"]
    incumbent = cands[-1]["id"].split("@")[0]
    # The branch and bound's one world (budget 1), then the incumbent if that was another.
    scored_worlds = res["scored_worlds"]
    assert incumbent in scored_worlds and len(scored_worlds) in (1, 2)
    assert len(scored_worlds) == 1 or scored_worlds[-1] == incumbent
    assert len(res["scored_worlds"]) + len(res["pruned_worlds"]) + \
        len(res["over_budget_worlds"]) == 5
    scored = [c for c in cands if c["status"] == "scored"]
    assert {c["id"].split("@")[0] for c in scored} == set(res["scored_worlds"])
    for c in cands:
        s = c["summary"]
        assert s["petlon"]["tasks"] == 2 and s["petlon"]["envs"] == 2
        assert s["bound"] == pytest.approx(abs(s["petlon"]["mean"] - 0.63))
        assert (s["score"] is not None) == (c["status"] == "scored")
        if s["score"] is not None:
            assert s["score"] == pytest.approx(s["bound"] + abs(s["dvh"]["mean"] - 0.73))
        # The reported world is loadable as it stands in the report.
        assert _fields(LoadScenario(scenario_name=c["scenario_name"],
                                    scenario_text=c["scenario_text"]))[-1] == c["radius"]
    # The scored world was the one with the smallest bound (ties: screening order).
    bounds = {}
    for c in cands:
        wid = c["id"].split("@")[0]
        bounds[wid] = min(bounds.get(wid, math.inf), c["summary"]["bound"])
    assert scored_worlds[0] == min(bounds, key=bounds.get)
    assert res["best"] == res["ranked"][0] and res["best"].split("@")[0] in res["scored_worlds"]
    assert res["best_score"] == min(c["summary"]["score"] for c in scored)
    md = (tiny / "results.md").read_text()
    assert md.count("\n| A | `") == 4 and md.count("\n| incumbent | `") == 1
    assert f"Best: `{res['best']}`" in md
    assert "--scenario_name banquet_original --scenario_text" in md
    decision = res["decision"]
    assert decision["incumbent"] == cands[-1]["id"] and decision["best"] == res["best"]
    assert "\nDecision: " in md and (decision["best"] != decision["incumbent"]) == \
        (decision["difference"] is not None and decision["difference"] > 0)
    info = _strict(tiny / "run_info.json")["invocations"]
    # One unit per (world, task): the screen's and the incumbent's 5 x 2, each scored world's 2.
    assert info[0]["units_computed"] == 5 * 2 + 2 * len(scored_worlds)


@pytest.mark.slow
def test_tiny_run_records_are_the_harness_runs(tiny):
    """PETLON reads no Psi (screen and full records agree), and a radius is exactly the
    candidate scenario's ``baselines.reach_radius`` (run_task on that world agrees)."""
    from grop_drake.evaluation.context import Context
    from grop_drake.evaluation.run import RunSpec, run_task
    from grop_drake.evaluation.tasks import make_tasks

    res = _strict(tiny / "results.json")
    records = {}
    for line in (tiny / "records.jsonl").read_text().splitlines():
        item = json.loads(line)
        records[item["key"]] = CalibrationRecord.from_json(item["data"])
    wid = res["scored_worlds"][0]
    for task in (0, 1):
        screen, full = records[f"{wid}/petlon/{task}/0.850"], records[f"{wid}/oracle/{task}/0.850"]
        a, b = screen.petlon.to_json(), full.petlon.to_json()
        a.pop("planning_s"), b.pop("planning_s")
        assert a == b and screen.dvh is None and full.dvh.method == "dvh"
        assert set(full.side_fea) == {"t1", "t2", "t3"}
    cand = next(c for c in res["candidates"] if c["id"] == f"{wid}@0.85")
    world = CandidateWorld.from_json(cand["world"])
    scenario = world.scenario(0.85)
    task = make_tasks(scenario, 2, 2, 7000, "calibrate_world",
                      env_seed=calibration_environment_seed)[1]
    context = Context.get(dump_scenario(scenario), task.environment_json, None)
    ref = run_task(RunSpec("petlon", 0.6), task, context)
    got = records[f"{wid}/petlon/1/0.850"].petlon
    assert (ref.completion_rate, ref.sides, ref.time_s, ref.reasons) == \
        (got.completion_rate, got.sides, got.time_s, got.reasons)


@pytest.mark.slow
def test_tiny_run_resumes_to_identical_bytes(tiny):
    before = (tiny / "results.json").read_bytes()
    assert calibrate_world.main(["--out", str(tiny), *TINY, "--resume"]) == 0
    assert (tiny / "results.json").read_bytes() == before
    assert _strict(tiny / "run_info.json")["invocations"][-1]["units_computed"] == 0
    # A lost record (an interrupted run) is recomputed to the same result (a screen record of
    # a world that was not scored: a scored world's full record would stand in for it).
    scored = _strict(tiny / "results.json")["scored_worlds"][0]
    path = tiny / "records.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    lost = next(i for i, line in enumerate(lines)
                if "/petlon/1/0.850" in line and scored not in line)
    path.write_text("".join(lines[:lost] + lines[lost + 1:]))
    assert calibrate_world.main(["--out", str(tiny), *TINY, "--resume"]) == 0
    assert (tiny / "results.json").read_bytes() == before
    assert _strict(tiny / "run_info.json")["invocations"][-1]["units_computed"] == 1


def _exit(argv, capsys) -> tuple[int, str]:
    try:
        status = calibrate_world.main(argv)
    except SystemExit as e:
        status = e.code
    err = capsys.readouterr().err.strip()
    return status, err


@pytest.mark.parametrize("flags", [
    ["--seed", "3"], ["--num_envs", "0"], ["--radii", "0.85,x"], ["--stages", "B"],
    ["--gt_cutoff", "-1"], ["--rerun_fcn", "abc@0.85"], ["--checkpoint", "x.pt"],
    ["--resume", "--overwrite"]])
def test_bad_flags_exit_2_with_one_line(flags, tmp_path, capsys):
    status, err = _exit(["--out", str(tmp_path / "o"), *flags], capsys)
    assert status == 2 and len(err.splitlines()) == 1 and "error" in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_bad_use_of_a_finished_run_exits_2_with_one_line(tiny, tmp_path, capsys):
    res = _strict(tiny / "results.json")
    before = (tiny / "records.jsonl").read_bytes()
    unscored = next(c["id"] for c in res["candidates"] if c["status"] != "scored")
    for argv, says in [
        (["--out", str(tiny), *TINY], "--resume"),
        (["--out", str(tiny), *TINY, "--resume", "--gt_trials", "2"], "another configuration"),
        (["--out", str(tiny), *TINY, "--rerun_fcn", "nope@0.85", "--checkpoint", "x.pt"],
         "no candidate"),
        (["--out", str(tmp_path / "none"), *TINY, "--rerun_fcn", unscored, "--checkpoint",
          "x.pt"], "run the calibration into --out first")]:
        status, err = _exit(argv, capsys)
        assert status == 2 and len(err.splitlines()) == 1 and says in err, err
    assert (tiny / "records.jsonl").read_bytes() == before


# ------------------------------------------------------------------------------ selector probe
def _side(h, truth, d):
    n = len(h)
    return {"h": h, "d": d, "truth": truth, "truth_a": truth, "truth_b": truth,
            "h_blur0.05": h, "h_blur0.10": list(np.convolve(h, [0.25, 0.5, 0.25], "same"))[:n]}


def test_selectors_are_distributions_with_the_expected_mass():
    side = _side([0.0, 0.2, 0.9, 0.4, 0.0], [0.0, 0.1, 0.8, 0.6, 0.0],
                 [0.5, 0.7, 0.9, 1.0, 1.3])
    sel = selectors(side, 0.95)
    assert len(sel) == 1 + 4 + 2 + 1 + 2
    for name, p in sel.items():
        assert p.sum() == pytest.approx(1.0) and np.all(p >= 0), name
    assert sel["argmax_h"][2] == 1.0
    assert sel["uniform_disc_0.95"] == pytest.approx([1 / 3, 1 / 3, 1 / 3, 0, 0])
    h = np.array(side["h"])
    assert sel["smp_h"] @ h == pytest.approx((h ** 2).sum() / h.sum())  # Eq. 4's expectation
    assert sel["smp_h^8"] @ h > sel["smp_h^2"] @ h > sel["smp_h"] @ h
    assert sel["top3_uniform"] == pytest.approx([0, 1 / 3, 1 / 3, 1 / 3, 0])
    assert selectors(side, 0.1)["uniform_disc_0.10"][0] == 1.0  # none close: the nearest
    result = evaluate_selectors([{"sides": [side, _side([0.0, 0.0], [0.0, 0.0],
                                                        [0.6, 0.7])]}], 0.95)
    s = result["selectors"]
    assert result["sides"] == 2 and result["sides_with_success"] == 1
    assert s["argmax_h"]["truth_pos"] == pytest.approx(0.8)
    assert s["argmax_h"]["truth_all"] == pytest.approx(0.4)
    assert s["best_cell_gt (in-sample)"]["truth_pos"] == pytest.approx(0.8)
    assert s["argmax_h"]["abs_err_pos"] == pytest.approx(0.1)
    assert s["argmax_h"]["truth_pos_se"] is None
    json.dumps(result, allow_nan=False)


@pytest.mark.parametrize("flags", [["--seed", "3"], ["--trials", "5"], ["--num_tasks", "0"]])
def test_selector_probe_bad_flags_exit_2_with_one_line(flags, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        selector_probe.main(["--out", str(tmp_path / "o"), *flags])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "error" in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_report_renders_the_calibration(tiny, tmp_path):
    """experiments.report's calibration section: every candidate in rank order, the chosen one
    in bold with its loadable scenario."""
    from experiments import report

    res = _strict(tiny / "results.json")
    doc = tmp_path / "results.md"
    assert report.main(["--runs", str(tiny), "--out", str(doc)]) == 0
    text = doc.read_text()
    section = text[text.index("## How the world was calibrated"):]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "@" in line]
    assert [r.split(" | ")[0].strip("| *") for r in rows] == res["ranked"]
    best = next(c for c in res["candidates"] if c["id"] == res["best"])
    assert f"| **{best['id']}** |" in section
    assert f"--scenario_text \"{best['scenario_text']}\"" in section
    assert f"| {best['summary']['petlon']['mean']:.3f} |" in rows[0]
    assert "\nDecision: " in section and "Chosen:" not in section
