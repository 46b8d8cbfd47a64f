"""Study files (YAML -> validated `Study`), atomic output, and the study runner.

    from tippe_bif.study import load_study, run_study
    study = load_study("studies/paper.yaml")      # StudyError (one-line message) on bad input
    result = run_study(study)                      # writes results/<name>/ atomically

The file format is documented in `tippe_bif.study.schema` and docs/study-format.md.
"""

from tippe_bif.study.loader import OutputFolderError, StudyError, load_study, load_study_text, validate_study_data
from tippe_bif.study.runner import (
    TASKS,
    PhysicsUnavailable,
    ProgressEvent,
    RunResult,
    TaskError,
    TaskOutput,
    TaskSpec,
    check_output,
    plan_tasks,
    run_study,
)
from tippe_bif.study.schema import COMPUTE_ITEMS, Study

__all__ = [
    "COMPUTE_ITEMS",
    "OutputFolderError",
    "PhysicsUnavailable",
    "ProgressEvent",
    "RunResult",
    "Study",
    "StudyError",
    "TASKS",
    "TaskError",
    "TaskOutput",
    "TaskSpec",
    "check_output",
    "load_study",
    "load_study_text",
    "plan_tasks",
    "run_study",
    "validate_study_data",
]
