"""Nothing downloads at run time: no drake_models URI anywhere; an empty cache stays empty."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Spelled in two parts so that this guard does not match itself.
FORBIDDEN = "package://" + "drake_models"


def test_no_file_refers_to_drake_models():
    for path in list(ROOT.glob("models/**/*")) + list(ROOT.glob("grop_drake/**/*.py")):
        if path.is_file():
            assert FORBIDDEN not in path.read_text(errors="ignore"), path


def test_scene_trial_and_render_leave_an_empty_cache_empty(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    code = (
        "import numpy as np\n"
        "from grop_drake.world.scenario_io import LoadScenario\n"
        "from grop_drake.world.scene import make_environment\n"
        "from grop_drake.trials.trial import TrialWorld, run_trial\n"
        "from grop_drake.world.camera import TopDownRenderer\n"
        "from grop_drake.station import MakeGropStation\n"
        "s = LoadScenario(); e = make_environment(s, 0)\n"
        "w = TrialWorld(s, e); run_trial(w, [0.3, -0.2], [0.3, -0.95, 1.57], 0)\n"
        "TopDownRenderer(s, e).render([0.3, -0.2, 0.75]); MakeGropStation(s, e)\n"
        "print('done')\n"
    )
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), HOME=str(tmp_path),
               DRAKE_ALLOW_NETWORK="meshcat:package_map",
               MESA_SHADER_CACHE_DISABLE="true")  # GL shader cache is no download
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "done" in out.stdout
    assert list(cache.rglob("*")) == []
