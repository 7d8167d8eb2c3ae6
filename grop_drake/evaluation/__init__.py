"""The evaluation harness of the paper's experiments, as library code.

Modules, by concern (each importable on its own):

* :mod:`~.methods`: the method registry (:class:`Method`, :data:`METHODS`);
* :mod:`~.tasks`: evaluation tasks and their seeds (:class:`TaskSpec`, :func:`make_tasks`);
* :mod:`~.context`: a worker's world, renderer and FCN per environment;
* :mod:`~.run`: plan + execute one task (:func:`run_task` -> :class:`RunRecord`), work units;
* :mod:`~.truth`: Monte-Carlo ground truth (difficulty, oracle Psi, goal quality);
* :mod:`~.records`: the typed records (:class:`RunRecord`, :class:`DifficultyRecord`);
* :mod:`~.store`: the resumable result store and the output-folder policy;
* :mod:`~.disjoint`: evaluation environments are not training environments;
* :mod:`~.stats`: summaries, Fig. 3's ellipses, paired intervals (scipy);
* :mod:`~.aggregate`: the studies' aggregates (Fig. 3, Table I, trade-off);
* :mod:`~.study`: one runner for every study (:class:`Study`, :func:`study_main`);
* :mod:`~.sensitivity`: GROP vs. the baselines across world settings, one scenario parameter at
  a time (axes, settings, per-setting tasks and Psi); :mod:`~.sensitivity_results`: its
  results (paired differences against the best baseline, verdicts);
* :mod:`~.calibration`, :mod:`~.calibration_truth`, :mod:`~.calibration_run`: the world
  calibration on the baselines (candidate worlds, score, branch and bound; oracle Psi and the
  work unit; the resumable procedure);
* :mod:`~.selector_probe`: which goal per (target, side) a selector should aim at;
* :mod:`~.paper`: the paper's published numbers.
"""

import importlib

#: Public name -> the submodule that defines it (imported on first use, so that importing
#: one light submodule, e.g. ``evaluation.store``, does not load Drake and torch).
_EXPORTS = {
    "METHODS": "methods", "Method": "methods", "Psi": "methods", "get_method": "methods",
    "method_names": "methods", "DifficultyRecord": "records", "RunRecord": "records",
    "ExecutorSettings": "run", "RunSpec": "run", "run_task": "run",
    "ResultStore": "store", "StudyError": "store", "Study": "study", "StudyPlan": "study",
    "StudySetup": "study", "run_study": "study", "study_main": "study", "TaskSpec": "tasks",
    "make_tasks": "tasks", "CandidateWorld": "calibration", "CalibrationSettings":
    "calibration_run", "calibrate": "calibration_run", "Axis": "sensitivity",
    "Setting": "sensitivity", "make_axes": "sensitivity", "run_sensitivity": "sensitivity",
    "sensitivity_results": "sensitivity_results",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"grop_drake.evaluation.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'grop_drake.evaluation' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
