"""The tiny studies' numbers equal the pinned ones in tests/golden/ (``python -m tools.golden``).

Completion and mean time per method and group (velocity, R), the chosen side of every target,
and the per-(target, side) Fea^t. A change that is meant to move them regenerates the files
with ``python -m tools.golden --update``; the diff then shows in review.
"""

import json

import pytest

from tools import golden


@pytest.mark.parametrize("study", golden.STUDIES)
def test_tiny_study_matches_its_golden_numbers(study, request, closed_form_checkpoint):
    out, argv = request.getfixturevalue(f"{study}_run")
    pinned = golden.load_golden(study)
    assert pinned["argv_without_paths"] == [a for a in argv if a not in
                                            (str(out), str(closed_form_checkpoint))], \
        f"the tiny {study} study's command line changed; {golden.UPDATE_HINT}"
    problems = golden.check(study, out, closed_form_checkpoint)
    assert not problems, "\n".join(problems)


def test_golden_numbers_are_not_vacuous():
    """The pinned runs contain both outcomes and both sides, so a wrong sign or aggregate
    moves them (and the comparison itself sees a change)."""
    fig3 = golden.load_golden("fig3")["numbers"]
    sides = {s for per_task in fig3["sides"].values() for t in per_task.values()
             for s in t.values()}
    assert sides == {"south", "north"}
    rates = {g["completion_rate"] for m in fig3["by_method"].values() for g in m.values()}
    assert len(rates) > 2 and max(rates) > 0
    gt = [f for t in fig3["tasks"].values() for sides in t["gt_fea_t"].values()
          for f in sides.values()]
    assert max(gt) > 0 and min(gt) < max(gt)
    moved = json.loads(json.dumps(fig3))
    moved["by_method"]["petlon"]["all"]["mean_time_s"] += 0.01
    moved["sides"]["grop"]["0"]["t1"] = "east"
    lines = golden.differences(fig3, moved)
    assert lines == ["by_method.petlon.all.mean_time_s: expected "
                     f"{fig3['by_method']['petlon']['all']['mean_time_s']!r}, got "
                     f"{moved['by_method']['petlon']['all']['mean_time_s']!r}",
                     f"sides.grop.0.t1: expected {fig3['sides']['grop']['0']['t1']!r}, got "
                     "'east'"]


def test_differences_are_exact_for_integers_and_strings_and_tight_for_floats():
    a = {"n": 3, "s": "north", "x": 1.0, "none": None, "list": [1, 2]}
    assert golden.differences(a, {**a, "x": 1.0 + 1.5e-6}) == []  # one unit of the 6th
    assert golden.differences(a, {**a, "x": 1.0 + 3e-6}) == [
        f"x: expected 1.0, got {1.0 + 3e-6!r}"]
    assert golden.differences(a, {**a, "n": 4}) == ["n: expected 3, got 4"]
    assert golden.differences(a, {**a, "s": "south"}) == ["s: expected 'north', got 'south'"]
    assert golden.differences(a, {**a, "none": 0.0}) == ["none: expected None, got 0.0"]
    assert golden.differences(a, {**a, "list": [1]}) == ["list[1]: expected 2, missing now"]
    assert golden.differences(a, {**a, "new": 1}) == ["new: new value 1 (not pinned)"]
