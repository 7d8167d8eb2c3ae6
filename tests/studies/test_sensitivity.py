"""The sensitivity study, tiny and real: schema, paired differences recomputed from the records,
byte-identical resume, shared records of shared settings, one-line errors."""

import json
import math

import numpy as np
import pytest
from scipy import stats

from experiments import sensitivity
from grop_drake.evaluation.study import StudySetup
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.planning.config import PAPER_R
from grop_drake.studies.sensitivity.axes import (
    MethodGroups,
    make_axes,
    plan_sensitivity,
    split_methods,
)
from grop_drake.studies.sensitivity.results import VERDICTS, verdict
from grop_drake.world.scenario_io import LoadScenario, scenario_fingerprint

SIGMAS = (0.05, 0.10)
METHODS = ("grop", "petlon")
#: The rivals' tiny run: a variant, a baseline and both no-learning rivals.
RIVAL_METHODS = ("grop", "petlon", "petlon_standoff", "grop_irm")


@pytest.fixture(scope="module")
def study(tiny_checkpoint, tmp_path_factory):
    """2 tasks in 1 environment, the noise axis at two sigmas (each with its own checkpoint
    flag: the tiny one), GROP and PETLON."""
    out = tmp_path_factory.mktemp("sens") / "run"
    ck = str(tiny_checkpoint)
    argv = ["--out", str(out), "--axes", "noise", "--noise_sigmas", "0.05,0.10",
            "--noise_checkpoints", f"{ck},{ck}", "--methods", ",".join(METHODS),
            "--num_tasks", "2", "--num_envs", "1", "--checkpoint", ck, "--executor", "serial",
            "--workers", "1", "--quiet"]
    assert sensitivity.main(argv) == 0
    return out, argv, ck


def _strict(text: str):
    def bad(name):
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=bad)


def _records(out) -> dict:
    lines = (out / "records.jsonl").read_text().splitlines()
    return {item["key"]: item["data"] for item in map(json.loads, lines)}


def _paired(x, y) -> tuple[float, float, float]:
    """Mean and paired-t 95% interval of x - y, computed here from scratch."""
    d = np.asarray(x, float) - np.asarray(y, float)
    m = float(d.mean())
    if d.size < 2 or np.allclose(d, d[0]):
        return m, m, m
    half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
    return m, m - half, m + half


@pytest.mark.slow
def test_schema_and_paired_differences_recomputed_from_records(study):
    out, _, ck = study
    for name in ("results.json", "results.md", "sensitivity.png", "records.jsonl",
                 "config.json", "run_info.json"):
        assert (out / name).is_file(), name
    assert (out / "sensitivity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = _strict((out / "results.json").read_text())
    assert res["axis_order"] == ["noise"] and res["variants"] == ["grop"]
    assert res["baselines"] == ["petlon"] and res["disjointness"]["disjoint"] is True
    ck_sha = CheckpointRef.from_path(ck).sha256
    records = _records(out)
    # Two settings x two tasks x two methods; no setting shares a configuration here.
    assert len(records) == 8
    settings = res["axes"]["noise"]["settings"]
    assert [s["label"] for s in settings] == ["0.05", "0.10"]
    assert [s["base"] for s in settings] == [True, False]
    for sigma, s in zip(SIGMAS, settings, strict=True):
        sha = scenario_fingerprint(LoadScenario(scenario_text=f"{{noise: {{sigma_xy: {sigma}}}}}"))
        assert s["scenario_sha256"] == sha
        assert s["checkpoint"] == {"path": "fcn.pt", "sha256": ck_sha, "own": True}
        assert s["tasks"] == 2 and s["envs"] == 1
        # Record keys: scenario digest, plus the checkpoint's for the FCN methods.
        suffix = {"grop": f"@{sha[:12]}+{ck_sha[:12]}", "petlon": f"@{sha[:12]}"}
        rec = {m: [records[f"run/{k}/{m}{suffix[m]}"] for k in range(2)] for m in METHODS}
        for m in METHODS:
            assert all(r["method"] == m for r in rec[m])
            bm = s["by_method"][m]
            assert bm["tasks"] == 2
            assert bm["completion_rate"] == pytest.approx(
                np.mean([r["completion_rate"] for r in rec[m]]), abs=1e-4)
            assert bm["mean_time_s"] == pytest.approx(
                np.mean([r["time_s"] for r in rec[m]]), abs=1e-3)
        p = s["paired"]["grop"]
        assert s["best_baseline"] == "petlon" and p["best_baseline"]["baseline"] == "petlon"
        for field, key in (("completion_rate", "completion_rate"), ("time_s", "time_s")):
            got = p["vs"]["petlon"][field]
            m, lo, hi = _paired([r[key] for r in rec["grop"]], [r[key] for r in rec["petlon"]])
            assert got["n"] == 2
            assert got["mean"] == pytest.approx(m, abs=1e-4)
            assert got["ci95"] == pytest.approx([lo, hi], abs=1e-4)
            assert p["best_baseline"][field] == got
        assert p["verdict"] == verdict(p["best_baseline"]["completion_rate"])
    # The execution noise is paired across settings: same seeds, sigma scales the draws.
    assert records[f"run/0/petlon@{settings[0]['scenario_sha256'][:12]}"]["sides"] == \
        records[f"run/0/petlon@{settings[1]['scenario_sha256'][:12]}"]["sides"]
    md = (out / "results.md").read_text()
    summary = res["axes"]["noise"]["summary"]["grop"]
    assert summary in md and "GROP minus the best baseline" in summary
    assert "`fcn.pt`" in md and "biased downwards" in md and "disjoint = True" in md


@pytest.mark.slow
def test_resume_gives_identical_bytes_and_computes_nothing(study):
    out, argv, _ = study
    before = (out / "results.json").read_bytes()
    lines = (out / "records.jsonl").read_bytes()
    assert sensitivity.main([*argv, "--resume"]) == 0
    assert (out / "results.json").read_bytes() == before
    assert (out / "records.jsonl").read_bytes() == lines
    runs = json.loads((out / "run_info.json").read_text())["invocations"]
    assert [r["units_computed"] for r in runs] == [4, 0]


@pytest.mark.slow
def test_shared_settings_share_records(study):
    """The study's world on another axis has the same record labels; GROP ignores the
    baselines' reach, so its records are shared across the reach settings, PETLON's are not."""
    out, _, ck = study
    res = json.loads((out / "results.json").read_text())
    base = res["axes"]["noise"]["settings"][0]["record_labels"]
    scenario = LoadScenario()
    ref = CheckpointRef.from_path(ck)
    setup = StudySetup(scenario, "", ref, 0, out, "resume", None, None, "")
    plan = plan_sensitivity(setup, make_axes(["reach"], reach_radii=[0.85, 1.05]), METHODS,
                            2, 1, R=PAPER_R)
    at85, at105 = plan.conditions
    assert at85.base and not at105.base
    assert {m: at85.run_label(m) for m in METHODS} == base
    assert at105.run_label("grop") == at85.run_label("grop")
    assert at105.run_label("petlon") != at85.run_label("petlon")
    assert [t.targets for t in at85.tasks] == [t.targets for t in at105.tasks]


def test_verdict_reads_the_interval():
    assert verdict({"mean": 0.1, "ci95": [0.01, 0.2], "n": 30}) == "holds"
    assert verdict({"mean": -0.1, "ci95": [-0.2, -0.01], "n": 30}) == "reverses"
    assert verdict({"mean": 0.1, "ci95": [-0.01, 0.2], "n": 30}) == "unresolved"
    assert verdict({"mean": 0.3, "ci95": [0.3, 0.3], "n": 1}) == "unresolved"
    assert verdict({"mean": None, "ci95": None, "n": 0}) in VERDICTS


@pytest.mark.parametrize("flags, needle", [
    (["--axes", "noise,bogus"], "bogus"),
    (["--chair_ranges", "5-3"], "MIN-MAX"),
])
def test_bad_flags_exit_2_with_one_line(tmp_path, capsys, flags, needle):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as e:
        sensitivity.main(["--out", str(out), *flags])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and err.endswith("(see --help)"), err
    assert not out.exists()


@pytest.mark.slow
def test_bad_inputs_exit_2_with_one_line_and_leave_nothing(study, tmp_path, capsys):
    _, _, ck = study
    out = tmp_path / "never"
    common = ["--out", str(out), "--checkpoint", ck, "--num_tasks", "1", "--num_envs", "1",
              "--quiet", "--axes", "noise"]
    cases = [(["--noise_checkpoints", ck], "one checkpoint per --noise_sigmas"),
             (["--methods", "grop,grop_sharp"], "one GROP variant and one baseline"),
             (["--noise_sigmas", "0.05,0.05"], "must be unique"),
             (["--noise_checkpoints", f"{ck},{tmp_path / 'missing.pt'}", "--noise_sigmas",
               "0.05,0.1"], "setting '0.10'")]
    for flags, needle in cases:
        assert sensitivity.main([*common, *flags]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("error: ") and needle in err, err
        assert not out.exists()


@pytest.mark.slow
def test_report_renders_the_study(study, tmp_path):
    """experiments.report's sensitivity section: one row per setting with that setting's best
    baseline, each variant's interval and verdict as in results.json."""
    from experiments import report

    out = study[0]
    res = _strict((out / "results.json").read_text())
    doc = tmp_path / "docs" / "results.md"
    assert report.main(["--runs", str(out), "--out", str(doc)]) == 0
    text = doc.read_text()
    head = "## Beyond the paper: where GROP's advantage holds (sensitivity)"
    assert head in text
    section = text[text.index(head):text.index("## Where we differ")]
    for s in res["axes"]["noise"]["settings"]:
        p = s["paired"]["grop"]
        d = p["best_baseline"]["completion_rate"]
        lo, hi = d["ci95"]
        row = next(line for line in section.splitlines()
                   if line.startswith(f"| {s['label']}"))
        assert f"{d['mean']:+.3f} [{lo:+.3f}, {hi:+.3f}] {p['verdict']}" in row
        assert f"PETLON ({s['by_method']['petlon']['completion_rate']:.3f})" in row
    assert res["axes"]["noise"]["summary"]["grop"] in section
    assert (doc.parent / "figures" / "sensitivity.png").is_file()


# ------------------------------------------------------------------------------ rivals
def test_split_methods_accepts_the_no_learning_rivals():
    groups = split_methods(["grop_irm", "grop", "petlon", "petlon_standoff", "grop_sharp"])
    assert groups == MethodGroups(("grop", "grop_sharp"), ("petlon",),
                                  ("grop_irm", "petlon_standoff"))
    assert split_methods(["grop", "petlon"]).no_learning == ()
    with pytest.raises(ValueError, match="one GROP variant and one baseline"):
        split_methods(["grop", "grop_irm"])  # a rival is no baseline
    with pytest.raises(ValueError, match="ground-truth"):
        split_methods(["grop", "petlon", "grop_oracle"])


@pytest.fixture(scope="module")
def rivals_study(tiny_checkpoint, tmp_path_factory):
    """2 tasks in 1 environment at two reach settings: GROP, PETLON and both rivals, with a
    cache folder for the IRM's nodes."""
    root = tmp_path_factory.mktemp("sens_rivals")
    out, cache = root / "run", root / "cache"
    ck = str(tiny_checkpoint)
    argv = ["--out", str(out), "--axes", "reach", "--reach_radii", "0.85,1.05",
            "--methods", ",".join(RIVAL_METHODS), "--num_tasks", "2", "--num_envs", "1",
            "--checkpoint", ck, "--cache_dir", str(cache), "--executor", "serial",
            "--workers", "1", "--quiet"]
    assert sensitivity.main(argv) == 0
    return out, cache


@pytest.mark.slow
def test_a_run_with_rivals_reports_each_variant_against_the_best_rival(rivals_study):
    out, cache = rivals_study
    res = _strict((out / "results.json").read_text())
    assert res["variants"] == ["grop"] and res["baselines"] == ["petlon"]
    assert res["no_learning"] == ["petlon_standoff", "grop_irm"]
    records = _records(out)
    settings = res["axes"]["reach"]["settings"]
    # The rivals read no baselines section: like GROP, one record per task for both radii.
    for m in ("grop", "petlon_standoff", "grop_irm"):
        assert settings[0]["record_labels"][m] == settings[1]["record_labels"][m]
    assert settings[0]["record_labels"]["petlon"] != settings[1]["record_labels"]["petlon"]
    assert len(records) == 2 * (3 + 2)
    for s in settings:
        rec = {m: [records[f"run/{k}/{s['record_labels'][m]}"] for k in range(2)]
               for m in RIVAL_METHODS}
        for m in RIVAL_METHODS:
            assert all(r["method"] == m for r in rec[m])
            assert s["by_method"][m]["completion_rate"] == pytest.approx(
                np.mean([r["completion_rate"] for r in rec[m]]), abs=1e-4)
        # GROP-IRM planned with the IRM Psi (its records carry Fea^t), PETLON-standoff with
        # the uniform one (no Fea^t recorded).
        assert all(r["side_feasibility"] for r in rec["grop_irm"])
        assert not any(r["side_feasibility"] for r in rec["petlon_standoff"])
        rivals = ["petlon_standoff", "grop_irm"]
        best = max(rivals, key=lambda r: (s["by_method"][r]["completion_rate"],
                                          -rivals.index(r)))
        assert s["best_no_learning"] == best
        p = s["paired_vs_no_learning"]["grop"]
        for r in rivals:
            for field in ("completion_rate", "time_s"):
                got = p["vs"][r][field]
                m, lo, hi = _paired([x[field] for x in rec["grop"]],
                                    [x[field] for x in rec[r]])
                assert got["n"] == 2 and got["mean"] == pytest.approx(m, abs=1e-4)
                assert got["ci95"] == pytest.approx([lo, hi], abs=1e-4)
        assert p["best_no_learning"] == {"method": best, **p["vs"][best]}
        assert p["verdict"] == verdict(p["best_no_learning"]["completion_rate"])
        # The baseline comparison is as without rivals.
        assert s["paired"]["grop"]["best_baseline"]["baseline"] == "petlon"
    md = (out / "results.md").read_text()
    summary = res["axes"]["reach"]["summary_no_learning"]["grop"]
    assert "GROP minus the best no-learning rival" in summary and summary in md
    assert "Does the learning pay?" in md and "GROP-IRM" in md
    # The IRM's nodes were kept in the cache folder.
    assert list((cache / "irm_nodes").glob("*.npz"))


@pytest.mark.slow
def test_without_rivals_the_results_say_so(study):
    out = study[0]
    res = _strict((out / "results.json").read_text())
    assert res["no_learning"] == []
    for s in res["axes"]["noise"]["settings"]:
        assert s["best_no_learning"] is None and s["paired_vs_no_learning"] == {}
    assert res["axes"]["noise"]["summary_no_learning"] == {}
    assert "Does the learning pay?" not in (out / "results.md").read_text()
