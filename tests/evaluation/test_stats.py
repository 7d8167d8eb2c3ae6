"""The studies' statistics (grop_drake.evaluation.stats) on hand-made records, numbers written
out."""

import math

import numpy as np
import pytest

from grop_drake.evaluation.records import RunRecord
from grop_drake.evaluation.stats import (
    chunk_means,
    covariance_ellipse,
    mean_or_none,
    paired_difference,
    summarize,
)


def _record(completion: float, time_s: float | None, seats_set: int, nav: float = 1.0,
            task: int = 0) -> RunRecord:
    seats = {f"t{i + 1}": i < seats_set for i in range(3)}
    return RunRecord(task=task, env_index=0, method="m", velocity=0.6, R=40.0,
                     completion_rate=completion, seats_set=seats_set, time_s=time_s,
                     nav_distance_m=nav, arm_time_s=0.0, sides={}, order=[], F=None, C=None,
                     U=None, unload_fea={}, side_feasibility={}, side_distance_m={},
                     far_sides=0, seats=seats, reasons={}, replans=1, attempts=[],
                     planning_s=0.0)


def test_summarize_is_the_mean_over_tasks():
    rs = [_record(0.0, 10.0, 0, 1.0), _record(1 / 3, 20.0, 1, 2.0), _record(1.0, 60.0, 3, 3.0)]
    s = summarize(rs)
    # Means (not medians: 1/3 and 20 s), population standard deviations.
    assert s["completion_rate"] == 0.4444  # 4/9
    assert s["completion_std"] == 0.4157  # sqrt(((4/9)^2 + (1/9)^2 + (5/9)^2) / 3)
    assert s["mean_time_s"] == 30.0
    assert s["time_std_s"] == 21.602  # sqrt((400 + 100 + 900) / 3)
    assert s["mean_nav_distance_m"] == 2.0
    assert (s["tasks"], s["seats_set"], s["seats"]) == (3, 4, 9)
    # A non-finite time (stored as None) is left out of the time mean only.
    t = summarize([_record(0.0, 10.0, 0), _record(1.0, None, 3)])
    assert t["mean_time_s"] == 10.0 and t["completion_rate"] == 0.5
    assert mean_or_none([None, 1.0, 2.0]) == 1.5 and mean_or_none([None]) is None


def test_paired_difference_and_its_t_interval():
    a = [_record(c, 1.0, 0) for c in (1 / 3, 2 / 3, 1.0)]
    b = [_record(c, 1.0, 0) for c in (0.0, 2 / 3, 1 / 3)]
    d = paired_difference(a, b, lambda r: r.completion_rate)
    # Differences 1/3, 0, 2/3: mean 1/3, sample sd 1/3, t(0.975, 2 dof) = 4.302653:
    # 1/3 -+ 4.302653 / (3 sqrt 3).
    half = 4.302653 / (3 * math.sqrt(3))
    assert d["n"] == 3 and d["mean"] == 0.3333
    assert d["ci95"] == [round(1 / 3 - half, 4), round(1 / 3 + half, 4)]
    same = paired_difference(a, a, lambda r: r.completion_rate)
    assert same == {"mean": 0.0, "ci95": [0.0, 0.0], "n": 3}
    assert paired_difference([], [], lambda r: 0.0) == {"mean": None, "ci95": None, "n": 0}
    with pytest.raises(ValueError, match="differ in length"):
        paired_difference(a, b[:2], lambda r: r.completion_rate)


def test_chunk_means_and_ellipse():
    rs = [_record(c, t, 0) for c, t in ((0.0, 10.0), (1.0, 20.0), (0.5, 30.0), (0.5, 50.0),
                                        (1.0, 70.0))]
    # Chunks of 2: [0, 1], [2, 3], [4] (a last chunk of half the size is kept).
    np.testing.assert_allclose(chunk_means(rs, 2), [[15.0, 0.5], [40.0, 0.5], [70.0, 1.0]])
    # Chunks of 3: [0, 1, 2], [3, 4] kept (2 >= 1.5).
    np.testing.assert_allclose(chunk_means(rs, 3), [[20.0, 0.5], [60.0, 0.75]])
    assert chunk_means(rs[:4], 3).shape == (1, 2)  # [3] alone (1 < 1.5) is dropped
    center, w, h, angle = covariance_ellipse(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))
    # Covariance [[1, 1], [1, 1]]: axes 2 sqrt(2) and 0 along the diagonal.
    np.testing.assert_allclose(center, [1.0, 1.0])
    assert w == pytest.approx(2 * math.sqrt(2)) and h == pytest.approx(0.0, abs=1e-7)
    assert angle % 180 == pytest.approx(45.0)
    assert covariance_ellipse(np.array([[3.0, 4.0]]))[1:] == (0.0, 0.0, 0.0)


def test_select_psi_gives_each_method_its_own_heatmaps():
    """One rule for every planner call site: a method plans with its own Psi, or the call
    fails naming the missing one (the scale study once planned GROP-IRM with uniform Psi)."""
    import pytest

    from grop_drake.evaluation.methods import METHODS, Psi, select_psi

    sources = {Psi.LEARNED: object(), Psi.UNIFORM: object(), Psi.IRM: object(),
               Psi.ORACLE: object()}
    kwargs = dict(learned=sources[Psi.LEARNED], uniform=sources[Psi.UNIFORM],
                  irm=sources[Psi.IRM], oracle=sources[Psi.ORACLE])
    for method in METHODS.values():
        assert select_psi(method, **kwargs) is sources[method.psi]
    with pytest.raises(ValueError, match="grop_irm.*irm Psi"):
        select_psi(METHODS["grop_irm"], learned=sources[Psi.LEARNED],
                   uniform=sources[Psi.UNIFORM])
