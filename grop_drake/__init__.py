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
    "Scenario": "world.scenario", "ScenarioError": "world.scenario",
    "LoadScenario": "world.scenario", "dump_scenario": "world.scenario",
    "Environment": "world.scene", "make_environment": "world.scene",
    "sample_targets": "world.scene",
    "TableGeometry": "world.tables", "AddWorld": "world.tables", "table_geometry": "world.tables",
    "MakeGropStation": "world.station", "GropStation": "world.station",
    "MakePlanningDiagram": "world.station", "MakeCollisionChecker": "world.station",
    "AddMobileManipulator": "world.robot",
    "AddTopDownCamera": "world.camera", "MakeTopDownCameraConfig": "world.camera",
    "TopDownRenderer": "world.camera", "X_WCamera": "world.camera",
    "MakeParser": "resources", "AddGropPackage": "resources", "shipped_checkpoint": "resources",
    "models_dir": "resources",
    "FeasibilityPredictor": "systems", "GropPlanner": "systems",
    "MakeGropPlanningDiagram": "systems", "GropPlanningDiagram": "systems",
    "TrialWorld": "trials.trial", "run_trial": "trials.trial",
    "Heatmap": "feasibility.heatmap",
    "CollisionQueries": "manipulation.collision",
    "Grop": "planning.grop", "GropResult": "planning.grop",
    "PlannerConfig": "planning.config", "HeatmapGoals": "planning.config",
    "RandomCloseGoals": "planning.config", "PAPER_R": "planning.config",
    "StandoffGoals": "planning.config", "IrmEvaluator": "planning.reachability",
    "CostModel": "planning.costs",
    "LocationGeometry": "planning.locations",
    "FcnEvaluator": "planning.evaluators", "FixedEvaluator": "planning.evaluators",
    "GroundTruthEvaluator": "planning.evaluators", "UniformEvaluator": "planning.evaluators",
    "execute_plan": "planning.execution",
    "ClosedLoopGrop": "planning.replanning",
    "TaskDescription": "task_planning", "TaskPlanner": "task_planning",
    "CheckpointRef": "learning.checkpoint",
    "CheckpointError": "learning.errors",
    "METHODS": "evaluation.methods", "Method": "evaluation.methods",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"grop_drake.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'grop_drake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
