"""Study files (YAML -> validated `Study`), the data products, the study runner and the render stage.

    from tippe_bif.study import load_study, run_study, render_study
    study = load_study("studies/paper.yaml")      # StudyError (one-line message) on bad input
    result = run_study(study)                      # computes, writes results/<name>/ atomically
    render_study(study)                            # redraws results/<name>/figures from the stored products

    out = compute_product(TASKS["equilibria"], study, "dry", 0.9)  # one product on its own, in this process

The file format is documented in `tippe_bif.study.schema` and docs/study-format.md; the products and how to
add one in `tippe_bif.study.products`.
"""

from tippe_bif.study.contract import FigureSpec, MissingResult, Product, Results, TaskOutput, compute_product
from tippe_bif.study.loader import OutputFolderError, StudyError, load_study, load_study_text, validate_study_data
from tippe_bif.study.products import PRODUCTS, TASKS
from tippe_bif.study.render import RenderResult, render_study
from tippe_bif.study.runner import (
    ProgressEvent,
    RunResult,
    TaskError,
    check_output,
    plan_tasks,
    run_study,
)
from tippe_bif.study.schema import COMPUTE_ITEMS, Study

__all__ = [
    "COMPUTE_ITEMS",
    "FigureSpec",
    "MissingResult",
    "OutputFolderError",
    "PRODUCTS",
    "Product",
    "ProgressEvent",
    "RenderResult",
    "Results",
    "RunResult",
    "Study",
    "StudyError",
    "TASKS",
    "TaskError",
    "TaskOutput",
    "check_output",
    "compute_product",
    "load_study",
    "load_study_text",
    "plan_tasks",
    "render_study",
    "run_study",
    "validate_study_data",
]
