"""Seeing what happened: trial and episode replays in Meshcat, top-down episode figures.

* :mod:`~grop_drake.visualization.replay`: a robot timeline published to Meshcat, markers,
  static HTML;
* :mod:`~grop_drake.visualization.episode`: an executed plan replayed in Meshcat, heatmaps
  drawn as tiles, the top-down PNG of an episode.
"""

from grop_drake.visualization.episode import (
    draw_heatmap,
    episode_timeline,
    heatmap_rgba,
    replay_episode,
    save_top_down_png,
)
from grop_drake.visualization.replay import (
    RobotTimeline,
    mark_point,
    publish_timeline,
    save_static_html,
    trial_timeline,
)

__all__ = ["RobotTimeline", "draw_heatmap", "episode_timeline", "heatmap_rgba", "mark_point",
           "publish_timeline", "replay_episode", "save_static_html", "save_top_down_png",
           "trial_timeline"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["episode", "replay"]
