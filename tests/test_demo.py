"""The demo entry point (plan, execute, save the episode) and the planning benchmark."""

import json

import pytest

from grop_drake import demo


@pytest.fixture(scope="module")
def checkpoint(tiny_checkpoint):
    return tiny_checkpoint


def test_demo_plans_executes_and_writes_the_episode(checkpoint, tmp_path, capsys):
    out = tmp_path / "demo"
    assert demo.main(["--checkpoint", str(checkpoint), "--out", str(out), "--seed", "1",
                      "--execution", "kinematic"]) == 0
    text = capsys.readouterr().out
    assert "48 task plans (grop); top 10:" in text
    assert "rank  plan       F    C [s]    U [s]" in text  # units in every table
    assert "cost s dist m arm s" in text
    assert "completion" in text and "ExecutionResult(grop" in text
    html = (out / "episode.html").read_text()
    assert len(html) > 100_000 and "animation" in html.lower()
    assert (out / "episode.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["num_plans"] == 48 and summary["method"] == "grop"
    assert set(summary["seats"]) == {"t1", "t2", "t3"}
    assert summary["completion_rate"] == pytest.approx(
        sum(summary["seats"].values()) / 3)
    # Same seed, same outcome.
    again = tmp_path / "again"
    assert demo.main(["--checkpoint", str(checkpoint), "--out", str(again), "--seed", "1",
                      "--execution", "kinematic",
                      "--no_html"]) == 0
    assert json.loads((again / "summary.json").read_text())["best"] == summary["best"]


def test_demo_reports_a_missing_or_corrupt_checkpoint(tmp_path, capsys):
    assert demo.main(["--checkpoint", str(tmp_path / "nope.pt"), "--out",
                      str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "checkpoint not found" in err and "nope.pt" in err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00" * 64)
    assert demo.main(["--checkpoint", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "cannot load checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_demo_help_documents_the_defaults(capsys):
    with pytest.raises(SystemExit):
        demo.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default: demo_out" in text and "fcn_small.pt" in text
    assert "--scenario_file" in text and "--seed" in text


@pytest.mark.slow
def test_bench_planning_json(checkpoint, capsys):
    from experiments import bench_planning

    assert bench_planning.main(["--checkpoint", str(checkpoint), "--repeats", "1",
                                "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(summary["median_s"]) == {"grop", "grop_sharp", "petlon", "dvh", "satisficing",
                                        "fcn_planning", "grop_refined", "grop_irm",
                                        "petlon_standoff"}
    assert set(summary["median_incl_fcn_s"]) == set(summary["median_s"])
    # A planning call takes about 0.3 s; 5 s means something broke (e.g. regions rebuilt for
    # every plan instead of once per (target, side)).
    assert all(0 < v < 5.0 for v in summary["median_s"].values()), summary["median_s"]
    assert summary["num_plans"] == 48


@pytest.mark.slow
def test_demo_executes_in_closed_loop_and_saves_the_plan_first(tmp_path, capsys):
    """The default demo: p* executed in closed loop by the station, physics judging, recorded
    in Meshcat; the plan is on disk before execution, one progress line per pair."""
    out = tmp_path / "sim"
    assert demo.main(["--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "simulated (closed loop): EpisodeResult(" in text
    assert text.index("plan.json") < text.index("pair 1/")
    plan = json.loads((out / "plan.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["execution"] == "simulated" and len(plan["pairs"]) >= 2
    placements = summary["simulated"]["placements"]
    assert set(placements) == set(summary["seats"])
    for name, p in placements.items():
        assert summary["seats"][name] == (p["status"] == "placed" and not p["contacts"])
    html = (out / "episode.html").read_text()
    assert len(html) > 100_000 and "animation" in html.lower()


def test_demo_r_is_the_success_bonus_of_the_plan_it_picks(checkpoint, tmp_path):
    """--R is wired into U = R*F - C (the plan is what this checks: it executes by the
    kinematic replay; the physics execution is the test above's)."""
    for R in (0.0, 500.0):
        out = tmp_path / f"R{R:g}"
        assert demo.main(["--checkpoint", str(checkpoint), "--out", str(out), "--seed", "1",
                          "--no_html", "--R", str(R), "--execution", "kinematic"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        best = summary["best"]
        assert summary["R"] == R
        assert best["U"] == pytest.approx(R * best["F"] - best["C"], abs=1e-6)
