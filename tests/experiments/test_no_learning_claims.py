"""Issue 20's claim, "learned GROP beats the best no-learning method", per world family: the
rival classification, the claims rows and the report lines on hand-made results."""

from experiments import report, report_claims
from grop_drake.evaluation.aggregate import GROUPS, learned_variants, no_learning_rivals
from grop_drake.evaluation.methods import METHODS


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
    assert overall[0] == ("Issue 20 (banquet_tabletop): learned GROP beats the best "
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
    lines = report.no_learning_lines(d)
    assert lines[1].startswith("Does the learning pay?")
    assert "| GROP-sharp | best no-learning | -0.050 [-0.090, -0.010] (PETLON) |" in lines[3]
    assert report.no_learning_lines({"paired_vs_no_learning": {}}) == []
