"""grop_drake: GROP (Grounded RObot task and motion Planning) on Drake.

The public API is importable from the package itself, e.g.::

    from grop_drake import LoadScenario, MakeGropStation, FeasibilityPredictor, GropPlanner

Names are resolved on first use (importing ``grop_drake`` alone loads neither Drake nor
torch). Every name listed in ``__all__`` is re-exported from the module that defines it.
"""

import importlib

__version__ = "0.1.0"

#: Public name -> defining module (relative to the package).
_EXPORTS = {
    # World and scenario.
    "Scenario": "scenario", "ScenarioError": "scenario", "LoadScenario": "scenario",
    "dump_scenario": "scenario", "Environment": "scene", "make_environment": "scene",
    "sample_targets": "scene", "TableGeometry": "world", "AddWorld": "world",
    "table_geometry": "world",
    # Drake builders and systems.
    "MakeGropStation": "station", "GropStation": "station", "MakePlanningDiagram": "station",
    "MakeCollisionChecker": "station", "AddMobileManipulator": "robot",
    "AddTopDownCamera": "camera", "MakeTopDownCameraConfig": "camera",
    "TopDownRenderer": "camera", "X_WCamera": "camera", "MakeParser": "resources",
    "AddGropPackage": "resources", "FeasibilityPredictor": "systems",
    "GropPlanner": "systems", "MakeGropPlanningDiagram": "systems",
    "GropPlanningDiagram": "systems",
    # Trials, feasibility and planning.
    "TrialWorld": "trial", "run_trial": "trial", "Heatmap": "feasibility",
    "CollisionQueries": "manipulation.collision",
    "Grop": "planning.grop", "GropResult": "planning.grop",
    "PlannerConfig": "planning.config", "HeatmapGoals": "planning.config",
    "RandomCloseGoals": "planning.config", "PAPER_R": "planning.config",
    "CostModel": "planning.costs", "LocationGeometry": "planning.locations",
    "FcnEvaluator": "planning.evaluators", "FixedEvaluator": "planning.evaluators",
    "GroundTruthEvaluator": "planning.evaluators", "UniformEvaluator": "planning.evaluators",
    "execute_plan": "planning.execution", "ClosedLoopGrop": "planning.replanning",
    "TaskDescription": "task_planning", "TaskPlanner": "task_planning",
    # Learning and evaluation.
    "CheckpointRef": "learning.checkpoint", "CheckpointError": "learning.errors",
    "shipped_checkpoint": "resources", "models_dir": "resources",
    "METHODS": "evaluation.methods", "Method": "evaluation.methods",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"grop_drake.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'grop_drake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
