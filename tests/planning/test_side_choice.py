"""A world in which the side choice decides the outcome: feasibility-aware methods beat PETLON.

No chairs; every target lies 0.12 m from the *north* edge of the banquet table. The robot
starts south-west of the table, so the south side is the cheaper drive, but from the south the
targets are out of the arm's reach (the nearest free south pose is > 1.1 m away). A method
that knows the feasibility (GROP and DVH with the Monte-Carlo ground truth as Psi) drives
round to the north; PETLON (cost only) unloads from the south and sets no seat.
"""

import json

import numpy as np
import pytest

from grop_drake.evaluation.context import Context
from grop_drake.evaluation.methods import get_method
from grop_drake.evaluation.run import RunSpec, run_task
from grop_drake.evaluation.tasks import TaskSpec, study_tag
from grop_drake.planning.evaluators import GroundTruthEvaluator
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location
from grop_drake.world.scenario_io import LoadScenario, dump_scenario
from grop_drake.world.scene import Environment
from grop_drake.world.tables import table_geometry
from tests.helpers import SCENARIO_TEXT

#: Three tasks; each shifts the three north-edge targets along the table.
SHIFTS = (0.0, 0.35, -0.3)
NORTH_Y = 0.33  # the table's north edge is at y = 0.45


def _targets(shift):
    return tuple((x + shift, NORTH_Y, 0.75) for x in (-1.5, 0.0, 1.5))


@pytest.fixture(scope="module")
def side_world():
    scenario = LoadScenario(scenario_text=SCENARIO_TEXT)
    env = Environment(seed=0, chairs=(), table=table_geometry(scenario))
    context = Context.get(dump_scenario(scenario), env.to_json(), None)
    tasks = [TaskSpec(k, 0, env.to_json(), _targets(s), (study_tag("side_choice"), 0, k))
             for k, s in enumerate(SHIFTS)]
    oracles = {}
    for task in tasks:
        gt = GroundTruthEvaluator(context.world, trials=1, seed=task.index)
        for t in task.target_map().values():
            gt.heatmap(t)  # computed once, then served from the cache
        oracles[task.index] = gt
    return scenario, context, tasks, oracles


def test_the_world_makes_the_south_side_infeasible_and_cheaper(side_world):
    scenario, context, tasks, oracles = side_world
    world = context.world
    assert scenario.robot_start[1] < -2 and scenario.robot_start[0] < 0  # south-west
    for task in tasks:
        geometry = LocationGeometry(world, task.target_map())
        for name, t in task.target_map().items():
            h = oracles[task.index].heatmap(t)
            south = geometry.region(Location.near(name, "south"))
            north = geometry.region(Location.near(name, "north"))
            assert len(south) > 0 and len(north) > 0
            # Out of reach from every free south pose: the arm reaches at most 1.05 m.
            assert np.linalg.norm(south.xy - t[:2], axis=1).min() > 1.05
            assert h.fea_m(south.xy).max() == 0.0
            assert h.fea_m(north.xy).max() == 1.0
            # The nearest south goal is the shorter drive from the start.
            d = {s: min(world.navigator.distance(world.start, p) for p in r.poses)
                 for s, r in (("south", south), ("north", north))}
            assert d["south"] < d["north"]


def _run(method, task, context, oracle):
    m = get_method(method)
    evaluator = oracle if m.psi.value != "uniform" else None
    return run_task(RunSpec(method, 0.6), task, context, evaluator=evaluator)


def test_feasibility_aware_methods_set_clearly_more_seats_than_petlon(side_world):
    _, context, tasks, oracles = side_world
    seats = {}
    for method in ("grop_oracle", "dvh", "petlon"):
        records = [_run(method, task, context, oracles[task.index]) for task in tasks]
        seats[method] = sum(r.seats_set for r in records)
        sides = [s for r in records for s in r.sides.values()]
        if method == "petlon":
            # Cost only: the cheaper south side for every target, where nothing is reachable.
            assert sides == ["south"] * 9
            assert all(reason != "ok" for r in records for reason in r.reasons.values())
        else:
            # Psi says the south is hopeless (Fea^t 0) and the north certain (Fea^t 1).
            assert sides == ["north"] * 9
            for r in records:
                for fea in r.side_feasibility.values():
                    assert fea == {"south": 0.0, "north": 1.0}
        json.dumps([r.to_json() for r in records], allow_nan=False)  # records stay strict JSON
    assert seats["petlon"] == 0
    # 9 seats in all; landing noise costs some north attempts, but the gap is structural.
    assert seats["grop_oracle"] >= 5 and seats["dvh"] >= 5
    assert min(seats["grop_oracle"], seats["dvh"]) - seats["petlon"] >= 5
