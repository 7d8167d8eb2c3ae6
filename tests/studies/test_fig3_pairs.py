"""Two Fig. 3 runs paired task by task (here one run against itself: the same tasks)."""

import numpy as np
import pytest

from experiments import fig3_pairs
from grop_drake.evaluation.records import RunRecord
from grop_drake.evaluation.store import StudyError, read_records
from grop_drake.studies.fig3_pairs import pair_runs


def test_pairs_are_task_by_task_differences(fig3_run, tmp_path, capsys):
    out, _ = fig3_run
    r = pair_runs([((out, "grop"), (out, "petlon")), ((out, "grop"), (out, "grop"))])
    first, same = r["pairs"]
    records = {k: RunRecord.from_json(v) for k, v in read_records(out).items()
               if k.startswith("run/")}
    d = [records[f"run/{t}/grop"].completion_rate - records[f"run/{t}/petlon"].completion_rate
         for t in range(3)]
    assert first["tasks"] == 3 and first["completion_rate"]["mean"] == round(np.mean(d), 4)
    assert same["completion_rate"] == {"mean": 0.0, "ci95": [0.0, 0.0], "n": 3}
    assert "kinematic_completion_rate" not in first  # a kinematic run has one verdict
    with pytest.raises(StudyError, match="astar"):
        pair_runs([((out, "grop"), (out, "astar"))])
    target = tmp_path / "pairs.json"
    assert fig3_pairs.main(["--pair", f"{out}:grop", f"{out}:petlon", "--out",
                            str(target)]) == 0
    assert "completion" in capsys.readouterr().out and target.is_file()
