"""The results report's computed text (grop_drake.evaluation.report) on hand-made results,
numbers written out; ``experiments.report`` re-exports it."""

from experiments import report as report_cli
from grop_drake.evaluation import report
from grop_drake.evaluation.aggregate import GROUPS
from grop_drake.evaluation.report.markdown import yes_no

#: Completion rate, mean time (s) per method, the same in every difficulty group.
LEVELS = {"grop": (0.45, 30.0), "petlon": (0.40, 20.0), "dvh": (0.50, 40.0),
          "fcn_planning": (0.60, 31.0)}


def _fig3() -> dict:
    by_method = {m: {g: {"completion_rate": c, "mean_time_s": t} for g in (*GROUPS, "all")}
                 for m, (c, t) in LEVELS.items()}
    by_method["grop"]["all"].update(gt_goal_fea=0.3, gt_side_fea=0.5, north_fraction=0.25)
    by_method["fcn_planning"]["all"].update(gt_goal_fea=0.2, gt_side_fea=0.5)
    by_method["petlon"]["all"]["north_fraction"] = 0.0
    paired = {m: {"all": {"completion_rate": {"mean": 0.45 - c, "ci95": [0.45 - c - 0.01,
                                                                          0.45 - c + 0.01]},
                          "time_s": {"mean": 30.0 - t}}}
              for m, (c, t) in LEVELS.items() if m != "grop"}
    return {"methods": list(LEVELS), "by_method": by_method, "paired_vs_grop": paired,
            "groups": {g: {"tasks": 2, "area_m2_min": 0.0, "area_m2_max": 1.0} for g in GROUPS},
            "tasks": {"count": 6}, "settings": {"trials": 3},
            "diagnostics": {"gt_best_side_fea_mean": 0.7, "area_m2": {"zero_area_tasks": 1},
                            "fcn_fea_t_vs_gt": {"pairs": 12, "mae": 0.2, "bias": -0.1,
                                                "corr": 0.5, "side_choice_agreement": 0.75}}}


def test_fig3_section_checks_the_papers_claims():
    lines = report.fig3_section(_fig3())
    claims = lines[lines.index("The paper's claims, checked on our numbers (GROP vs. the "
                               "paper's four baselines):") + 2]
    # FCN-Planning completes more than GROP; GROP is faster than DVH, 1.5x PETLON's time.
    assert "| all | **no** (best: FCN-Planning) | yes | **no** (1.50x) |" in claims
    paired = lines[lines.index("Paired differences over the same tasks and landing noise, "
                               "GROP minus method (all tasks):") + 2]
    assert "| DVH | -0.050 | [-0.060, -0.040] | -10.0 s |" in paired
    assert lines[-1].startswith("Psi on the evaluation tasks: FCN Fea^t vs. ground truth over "
                                "12 (target, side) pairs: MAE 0.200, bias -0.100")
    assert yes_no(True) == "yes" and yes_no(False) == "**no**"


def test_discussion_is_computed_from_the_runs():
    table1 = {"velocities": [0.2, 0.8], "methods": ["grop"],
              "grop_highest_completion": {"0.2": True, "0.8": False},
              "by_method": {m: {"0.2": {"mean_time_s": 100.0, "far_side_fraction": 0.1},
                                "0.8": {"mean_time_s": 50.0, "far_side_fraction": f}}
                            for m, f in (("grop", 0.4), ("petlon", 0.0))},
              "paper": {"grop": {"0.2": {"mean_time_s": 200.0}, "0.8": None}}}
    tradeoff = {"velocities": [0.4], "R": [10, 80],
                "by_velocity": {"0.4": {"grop_R_dominating": ["80"],
                                        "grop": {"80": {"completion_rate": 0.7}},
                                        "baselines": {"dvh": {"completion_rate": 0.6}}}}}
    loading = {"decide": "mc", "decisions": {"T1": "east", "T2": "south"},
               "trials": {"T1": {"estimators": {"fcn": {"decision": "south"}}}}}
    out = report.discussion({"fig3": _fig3(), "table1": table1, "tradeoff": tradeoff,
                             "loading_demo": loading})
    text = "\n".join(out)
    assert out[0].startswith("- **Ranking.** Over all Fig. 3 tasks the completion order is "
                             "FCN-Planning 0.600 > DVH 0.500 > GROP 0.450 > PETLON 0.400. "
                             "Paired GROP differences: vs. FCN-Planning -0.150 (resolved)")
    assert "(GROP 0.450 over all tasks) are far below the paper's 0.6-0.9." in out[1]
    assert "So in our reproduction the heatmap-weighted goal does not beat" in text
    # A negative bias underestimates feasibility: GROP is pushed towards PETLON.
    assert "an underestimate makes feasibility worth less than R = 40 intends" in text
    assert "GROP is 1.50x PETLON's time and 0.75x DVH's" in text
    assert ("GROP has the highest completion at 1 of 2 velocities in the Table I environment "
            "(paper: all three). GROP's far-side fraction rises with velocity (0.10, 0.40; "
            "PETLON 0.10, 0.00)") in text
    assert "Our execution times are 0.50x the paper's on average" in text
    assert ("v = 0.4: R=80. Larger R moves GROP along a completion-vs-time curve towards DVH; "
            "R = 40 is one point of it. At v = 0.4 m/s the largest R gives 0.700 vs. DVH's "
            "0.600.") in text
    assert "decides T1 east and T2 south (paper: east, south); the FCN" in text
    assert "decides T1 south and T2 None." in text
    # Without any run: only the simulator paragraph, pointing at the notes for the noise.
    alone = report.discussion({})
    assert len(alone) == 1 and "Landing noise is Gaussian (see BUILD-notes.md," in alone[0]


def test_the_command_line_reexports_the_computed_sections():
    for name in ("discussion", "fig3_section", "no_learning_lines"):
        assert getattr(report_cli, name) is getattr(report, name)
