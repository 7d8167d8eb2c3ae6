"""The paper's published numbers (Zhang et al., Sec. V), for reports and regression tests."""

from __future__ import annotations

__all__ = ["PAPER_FIG5", "PAPER_FIG5_DECISION", "PAPER_FIG5_UTILITY", "PAPER_TABLE1",
           "PAPER_VELOCITY_NAMES"]

#: Table I: method -> velocity (m/s) -> (completion rate, mean execution time s).
PAPER_TABLE1 = {
    "grop": {0.2: (0.80, 166.16), 0.4: (0.82, 95.42), 0.8: (0.88, 59.56)},
    "petlon": {0.2: (0.63, 166.46), 0.4: (0.63, 93.23), 0.8: (0.63, 56.62)},
    "dvh": {0.2: (0.73, 204.04), 0.4: (0.73, 112.02), 0.8: (0.73, 66.01)},
}
#: Table I's row names.
PAPER_VELOCITY_NAMES = {0.2: "Slow", 0.4: "Medium", 0.8: "Fast"}
#: Fig. 5 (real-robot loading demo): trial -> side -> (feasibility, distance m), at 0.6 m/s.
PAPER_FIG5 = {"T1": {"south": (0.377, 4.5), "east": (0.721, 11.6)},
              "T2": {"south": (0.520, 4.5), "east": (0.721, 11.6)}}
#: Fig. 5's utilities and decisions as printed in the paper.
PAPER_FIG5_UTILITY = {"T1": {"south": 7.6, "east": 9.5}, "T2": {"south": 13.3, "east": 9.5}}
PAPER_FIG5_DECISION = {"T1": "east", "T2": "south"}
