"""The paper's worked example (Sec. V, real-robot trials T1/T2), through GROP's own scoring.

R = 40, cost = distance / 0.6 m/s. T1: south F = 0.377 at 4.5 m -> U = 7.6; east F = 0.721 at
11.6 m -> U = 9.5, so GROP loads from the east. T2 (an obstacle removed): south F = 0.520 ->
U = 13.3, so GROP loads from the south.
"""

import pytest

from grop_drake.planning.costs import CostModel
from grop_drake.planning.scoring import rank_plans, score_plan

R = 40.0
COST = CostModel(velocity=0.6, manipulation="none")


def _score(feasibility: float, distance: float):
    return score_plan([feasibility], [COST.navigation_cost(distance)], R, "sum")


def test_trial_t1_prefers_the_less_efficient_but_more_feasible_east_side():
    south, east = _score(0.377, 4.5), _score(0.721, 11.6)
    assert pytest.approx(7.5) == south.C
    assert pytest.approx(19.3, abs=0.05) == east.C
    assert round(south.U, 1) == 7.6
    assert round(east.U, 1) == 9.5
    assert rank_plans([south, east], "utility")[0] == 1


def test_trial_t2_prefers_the_south_side_once_the_obstacle_is_removed():
    south, east = _score(0.520, 4.5), _score(0.721, 11.6)
    assert round(south.U, 1) == 13.3
    assert rank_plans([south, east], "utility")[0] == 0


def test_baseline_objectives_on_the_same_numbers():
    south, east = _score(0.377, 4.5), _score(0.721, 11.6)
    assert rank_plans([south, east], "cost")[0] == 0  # PETLON: shortest
    assert rank_plans([south, east], "feasibility")[0] == 1  # DVH: most feasible


def test_faster_robots_weigh_feasibility_more():
    """Table I's observation: the same trade-off flips towards feasibility at higher speed."""
    def choice(velocity: float, f_near: float = 0.45, f_far: float = 0.72) -> int:
        cost = CostModel(velocity=velocity, manipulation="none")
        near = score_plan([f_near], [cost.navigation_cost(4.5)], R)
        far = score_plan([f_far], [cost.navigation_cost(11.6)], R)
        return rank_plans([near, far], "utility")[0]

    assert choice(0.2) == 0  # slow: the near side
    assert choice(0.4) == 0
    assert choice(0.8) == 1  # fast: the feasible side
