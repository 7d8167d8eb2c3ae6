"""The README's GROP -> executor -> station example runs as printed."""

import contextlib
import io
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _example() -> str:
    text = README.read_text()
    block = text.split("<!-- station-example -->")[1].split("<!-- /station-example -->")[0]
    return block.split("```python")[1].split("```")[0]


def test_the_example_is_short_and_builds_one_diagram():
    code = _example()
    lines = [line for line in code.splitlines() if line.strip()]
    assert len(lines) <= 18, "the README's station example grew"
    assert "builder.Build()" in code and "simulate_episode" in code


@pytest.mark.slow
def test_the_readme_station_example_runs_and_physics_judges_every_seat():
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_example(), str(README), "exec"), namespace)  # noqa: S102
    episode = namespace["episode"]
    assert len(episode.placements) == 3
    assert all(p.status != "pending" for p in episode.placements)
    # Physics judged: at least one seat set, each released object judged where it stands.
    assert any(p.status == "placed" for p in episode.placements)
    assert all(p.position is not None for p in episode.placements if p.release_time is not None)
    assert len(out.getvalue().strip().splitlines()) == 3
