"""Studies: the source study's cases, user study files, running them, validation, inverse design.

Modules: :mod:`~ringfold.studies.study` (studies, cases, jobs and runs as data),
:mod:`~ringfold.studies.catalog` (the source study's cases, SPEC 6),
:mod:`~ringfold.studies.spec_file` (TOML/YAML study files), :mod:`~ringfold.studies.runner`
(parallel, cached, resumable runs), :mod:`~ringfold.studies.validation` (computed against
reference values), :mod:`~ringfold.studies.inverse` (the curvature of straight-line loops
and of the smallest packing). Reports are :mod:`ringfold.report`.
"""

from .catalog import (BUILTIN_STUDIES, DOUBLE_LAYER_CASES, REPORTED_FE, SPEC_SINGLE_LAYER_CASES, builtin_study,
                      clamp_to_admissible)
from .runner import run_jobs, run_studies, run_study
from .spec_file import load_study_spec, study_from_dict
from .study import (DEFAULT_NODES_PER_LAYER, DEFAULT_WORKERS, FoldJob, JobOutcome, JobSource, Study, StudyCase,
                    StudyProgress, StudyRun, StudySpecError)

__all__ = [
    "BUILTIN_STUDIES",
    "DEFAULT_NODES_PER_LAYER",
    "DEFAULT_WORKERS",
    "DOUBLE_LAYER_CASES",
    "REPORTED_FE",
    "SPEC_SINGLE_LAYER_CASES",
    "FoldJob",
    "JobOutcome",
    "JobSource",
    "Study",
    "StudyCase",
    "StudyProgress",
    "StudyRun",
    "StudySpecError",
    "builtin_study",
    "clamp_to_admissible",
    "load_study_spec",
    "run_jobs",
    "run_studies",
    "run_study",
    "study_from_dict",
]
