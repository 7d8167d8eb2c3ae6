"""Task-level planning: ASP (clingo) programs, the domain's symbols and the planner.

* :mod:`~.symbols`: locations, actions, task plans and the symbol-to-geometry table
  (:data:`GEOMETRY_FUNCTIONS`);
* :mod:`~.description`: :class:`TaskDescription`, a task validated on construction;
* :mod:`~.planner`: :class:`TaskPlanner`, every satisficing plan of a task via clingo.
"""

from grop_drake.task_planning.description import TaskDescription
from grop_drake.task_planning.planner import TaskPlanner
from grop_drake.task_planning.symbols import (
    GEOMETRY_FUNCTIONS,
    IN_HAND,
    LOADING_TABLE,
    ActionPair,
    GeometryBinding,
    Load,
    Location,
    LocationKind,
    Manipulation,
    Navigate,
    TaskDescriptionError,
    TaskPlan,
    Unload,
    UnsatisfiableTaskError,
    geometry_function_name,
)

__all__ = ["GEOMETRY_FUNCTIONS", "IN_HAND", "LOADING_TABLE", "ActionPair", "GeometryBinding",
           "Load", "Location", "LocationKind", "Manipulation", "Navigate", "TaskDescription",
           "TaskDescriptionError", "TaskPlan", "TaskPlanner", "Unload", "UnsatisfiableTaskError",
           "geometry_function_name"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["description", "exact", "optimizer", "planner", "symbols"]
