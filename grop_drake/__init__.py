"""grop_drake: GROP (Grounded RObot task and motion Planning) on Drake.

The public API is importable from the package itself, e.g.::

    from grop_drake import LoadScenario, MakeGropStation, FeasibilityPredictor, GropPlanner

Those names are resolved on first use (importing ``grop_drake`` alone loads neither Drake nor
torch), each from the module below, which documents it:

* the world: `grop_drake.world.scenario.Scenario`, `grop_drake.world.scenario.ScenarioError`,
  `grop_drake.world.scenario_io.LoadScenario`, `grop_drake.world.scenario_io.dump_scenario`,
  `grop_drake.world.scene.Environment`, `grop_drake.world.scene.make_environment`,
  `grop_drake.world.scene.sample_targets`, `grop_drake.world.tables.TableGeometry`,
  `grop_drake.world.tables.AddWorld`, `grop_drake.world.tables.table_geometry`,
  `grop_drake.world.planning_model.MakePlanningDiagram`,
  `grop_drake.world.planning_model.MakeCollisionChecker`,
  `grop_drake.world.robot.AddMobileManipulator`, `grop_drake.world.camera.AddTopDownCamera`,
  `grop_drake.world.camera.MakeTopDownCameraConfig`, `grop_drake.world.camera.TopDownRenderer`,
  `grop_drake.world.camera.X_WCamera`;
* the package's files: `grop_drake.resources.MakeParser`, `grop_drake.resources.AddGropPackage`,
  `grop_drake.resources.shipped_checkpoint`, `grop_drake.resources.models_dir`;
* the station: `grop_drake.station.MakeGropStation`, `grop_drake.station.GropStation`,
  `grop_drake.station.PlanExecutor`, `grop_drake.station.ExecutionProgram`,
  `grop_drake.station.MakeExecutionDiagram`, `grop_drake.station.simulate_episode`,
  `grop_drake.station.PhysicsTrialWorld`, `grop_drake.station.run_physics_trial`;
* who judges an attempt: `grop_drake.trials.judge.Judge`, `grop_drake.trials.judge.KINEMATIC`,
  `grop_drake.station.PhysicsJudge`,
  `grop_drake.station.make_judge`;
* the Drake systems: `grop_drake.systems.FeasibilityPredictor`, `grop_drake.systems.GropPlanner`,
  `grop_drake.systems.MakeGropPlanningDiagram`, `grop_drake.systems.GropPlanningDiagram`;
* trials and feasibility: `grop_drake.trials.trial.TrialWorld`,
  `grop_drake.trials.trial.run_trial`, `grop_drake.feasibility.heatmap.Heatmap`,
  `grop_drake.manipulation.collision.CollisionQueries`;
* planning: `grop_drake.planning.grop.Grop`, `grop_drake.planning.plans.GropResult`,
  `grop_drake.planning.config.PlannerConfig`, `grop_drake.planning.config.HeatmapGoals`,
  `grop_drake.planning.config.RandomCloseGoals`, `grop_drake.planning.config.StandoffGoals`,
  `grop_drake.planning.config.PAPER_R`, `grop_drake.planning.reachability.IrmEvaluator`,
  `grop_drake.planning.costs.CostModel`, `grop_drake.planning.locations.LocationGeometry`,
  `grop_drake.planning.evaluators.FcnEvaluator`, `grop_drake.planning.evaluators.FixedEvaluator`,
  `grop_drake.planning.evaluators.GroundTruthEvaluator`,
  `grop_drake.planning.evaluators.UniformEvaluator`,
  `grop_drake.planning.execution.execute_plan`, `grop_drake.planning.replanning.ClosedLoopGrop`,
  `grop_drake.task_planning.TaskDescription`, `grop_drake.task_planning.TaskPlanner`;
* Psi's checkpoints: `grop_drake.learning.checkpoint.CheckpointRef`,
  `grop_drake.learning.errors.CheckpointError`;
* the evaluated methods: `grop_drake.evaluation.methods.METHODS`,
  `grop_drake.evaluation.methods.Method`.

``__all__`` lists the package's public modules, not those names: pdoc documents a package's
submodules only when its ``__all__`` names them, and it resolves ``__all__`` entries in the
module's namespace, where lazy names are not until first use (so listing them gave "does not
resolve" warnings and no submodule pages). ``python -m tools.check_api_docs`` keeps both lists
honest.
"""

import importlib

__version__ = "0.1.0"

#: Public name -> defining module (relative to the package).
_EXPORTS = {
    "Scenario": "world.scenario", "ScenarioError": "world.scenario",
    "LoadScenario": "world.scenario_io", "dump_scenario": "world.scenario_io",
    "Environment": "world.scene", "make_environment": "world.scene",
    "sample_targets": "world.scene",
    "TableGeometry": "world.tables", "AddWorld": "world.tables", "table_geometry": "world.tables",
    "MakePlanningDiagram": "world.planning_model",
    "MakeCollisionChecker": "world.planning_model",
    "MakeGropStation": "station", "GropStation": "station", "PlanExecutor": "station",
    "ExecutionProgram": "station", "MakeExecutionDiagram": "station",
    "simulate_episode": "station", "PhysicsTrialWorld": "station",
    "run_physics_trial": "station", "PhysicsJudge": "station", "make_judge": "station",
    "KINEMATIC": "trials.judge", "Judge": "trials.judge",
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
    "Grop": "planning.grop", "GropResult": "planning.plans",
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

#: The public modules (``grop_drake.experiments`` and ``grop_drake.models``, the CLIs and the
#: SDF files installed into the wheel, are not API).
__all__ = ["cli", "dataset", "demo", "errors", "evaluation", "feasibility", "fileio", "learning",
           "lifecycle", "manipulation", "parallel", "planning", "resources", "studies",
           "station", "systems", "task_planning", "trials", "view", "visualization", "world"]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"grop_drake.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'grop_drake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
