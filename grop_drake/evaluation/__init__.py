"""The evaluation harness of the paper's experiments, as library code.

Modules, by concern:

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
* :mod:`~.study`: a study's validated inputs, plan and resumable run (:class:`StudySetup`,
  :class:`StudyPlan`, :func:`run_study`; the command-line runner is
  :mod:`grop_drake.cli.study`);
* :mod:`~.paper`: the paper's published numbers;
* :mod:`~.report`: the results report's computed text (markdown helpers, Fig. 3's section
  with the paper's claims checked, the discussion of where and why we differ from the paper;
  the command line is ``experiments.report``).

The particular studies built on it (calibration, sensitivity, selector probe, loading) are
in :mod:`grop_drake.studies`.
"""

from grop_drake.evaluation.methods import METHODS, Method, Psi, get_method, method_names
from grop_drake.evaluation.records import DifficultyRecord, RunRecord
from grop_drake.evaluation.run import ExecutorSettings, RunSpec, run_task
from grop_drake.evaluation.store import ResultStore, StudyError
from grop_drake.evaluation.study import StudyPlan, StudyRun, StudySetup, run_study
from grop_drake.evaluation.tasks import TaskSpec, make_tasks

__all__ = ["METHODS", "DifficultyRecord", "ExecutorSettings", "Method", "Psi", "ResultStore",
           "RunRecord", "RunSpec", "StudyError", "StudyPlan", "StudyRun", "StudySetup", "TaskSpec",
           "get_method", "make_tasks", "method_names", "run_study", "run_task"]
#: The submodules are public too (pdoc documents the submodules that ``__all__`` names).
__all__ += ["aggregate", "context", "disjoint", "methods", "paper", "records",
            "report", "run", "scale", "stats", "store", "study", "table_tasks", "tasks", "truth"]
