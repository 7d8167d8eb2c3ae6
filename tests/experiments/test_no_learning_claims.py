"""The claim "learned GROP beats the best no-learning method", per world family: the
rival classification, the claims rows and the report lines on hand-made results."""

import json

import pytest

from experiments import report_claims
from grop_drake.evaluation.aggregate import GROUPS, learned_variants, no_learning_rivals
from grop_drake.evaluation.methods import METHODS
from grop_drake.evaluation.report.fig3 import no_learning_lines


def test_rivals_are_the_deployable_methods_without_a_learned_psi():
    names = list(METHODS)
    rivals = no_learning_rivals(names)
    for m in ("satisficing", "petlon", "dvh", "fcn_planning", "grop_oracle", "grop",
              "grop_sharp"):
        assert m not in rivals
    assert rivals == ["grop_irm", "petlon_standoff"]
    for m in rivals:
        assert not METHODS[m].uses_fcn and not METHODS[m].baseline
    assert learned_variants(names)[:2] == ["grop", "grop_sharp"]
    assert "grop_oracle" not in learned_variants(names)
    assert "grop_irm" not in learned_variants(names)


def _d(mean, lo, hi):
    return {"mean": mean, "ci95": [lo, hi], "n": 10}


def _entry(rival_means):
    """A hand-made paired_vs_no_learning entry; rivals are taken from the registry's
    baselines' names only as labels (the rows read METHODS for the display name)."""
    entry = {}
    for r, (m, lo, hi) in rival_means.items():
        entry[r] = {g: {"completion_rate": _d(m, lo, hi), "time_s": _d(-1.0, -2.0, 0.0)}
                    for g in (*GROUPS, "all")}
    best = max(rival_means, key=lambda r: -rival_means[r][0])
    entry["best_no_learning"] = {g: {"method": best, **entry[best][g]}
                                 for g in (*GROUPS, "all")}
    return entry


def test_claim_rows_name_the_family_and_the_best_rival():
    # "petlon" and "dvh" stand in for rival names: only their labels are read here.
    d = {"settings": {"scenario_name": "banquet_tabletop"},
         "paired_vs_no_learning": {"grop_sharp": _entry({"petlon": (0.05, 0.01, 0.09),
                                                         "dvh": (0.02, -0.01, 0.05)})}}
    rows = report_claims.no_learning_claims(d)
    overall, per_group = rows
    assert overall[0] == ("Learning pays (banquet_tabletop): learned GROP beats the best "
                          "no-learning method overall")
    assert overall[1] == "GROP-sharp"
    # The best rival is the one with the smallest advantage (DVH): unresolved.
    assert overall[2] == "**no** (unresolved)"
    assert overall[3].startswith("vs best (DVH) +0.020 [-0.010, +0.050]; vs PETLON +0.050")
    assert per_group[2] == "**no**"
    d["paired_vs_no_learning"]["grop_sharp"] = _entry({"petlon": (0.05, 0.01, 0.09)})
    assert report_claims.no_learning_claims(d)[0][2] == "yes"
    d["paired_vs_no_learning"]["grop_sharp"] = _entry({"petlon": (-0.05, -0.09, -0.01)})
    assert report_claims.no_learning_claims(d)[0][2] == "**no** (reversed)"
    # Runs made before the family existed are the default world's.
    assert report_claims.family({"settings": {}}) == "banquet"
    lines = no_learning_lines(d)
    assert lines[1].startswith("Does the learning pay?")
    assert "| GROP-sharp | best no-learning | -0.050 [-0.090, -0.010] (PETLON) |" in lines[3]
    assert no_learning_lines({"paired_vs_no_learning": {}}) == []


@pytest.mark.slow
def test_fig3_pairs_learned_variants_with_the_rivals(closed_form_checkpoint, tmp_path):
    """A tiny Fig. 3 in the clutter family with the rivals: ``paired_vs_no_learning`` is the
    per-task difference of the records, and the best rival is the one with the highest mean
    completion of the group."""
    from experiments import fig3_methods
    from tests.helpers import fig3_argv
    from tools.golden import read_records

    out = tmp_path / "run"
    argv = fig3_argv(out, closed_form_checkpoint, "--methods",
                     "grop_sharp,dvh,grop_irm,petlon_standoff", "--scenario_name",
                     "banquet_tabletop")
    assert fig3_methods.main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["settings"]["scenario_name"] == "banquet_tabletop"
    assert res["world"]["tabletop"] == {"glass_probability": 0.8, "centrepieces": [2, 4]}
    records = read_records(out)
    tasks = sorted(int(k.split("/")[1]) for k in records if k.startswith("difficulty/"))
    entry = res["paired_vs_no_learning"]["grop_sharp"]
    assert set(entry) == {"grop_irm", "petlon_standoff", "best_no_learning"}
    for r in ("grop_irm", "petlon_standoff"):
        d = [records[f"run/{k}/grop_sharp"]["completion_rate"]
             - records[f"run/{k}/{r}"]["completion_rate"] for k in tasks]
        assert entry[r]["all"]["completion_rate"]["mean"] == pytest.approx(
            sum(d) / len(d), abs=5.1e-5)
    cr = {r: res["by_method"][r]["all"]["completion_rate"] for r in ("grop_irm",
                                                                     "petlon_standoff")}
    best = entry["best_no_learning"]["all"]
    assert cr[best["method"]] == max(cr.values())
    assert best["completion_rate"] == entry[best["method"]]["all"]["completion_rate"]
    # The claims name the family.
    rows = report_claims.claims_section({}, (), [res])
    assert any("Learning pays (banquet_tabletop): learned GROP beats" in line for line in rows)
