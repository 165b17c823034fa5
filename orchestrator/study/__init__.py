"""Studies: one scene, many parameter values, run on a local pool or a dask cluster."""

from orchestrator.study.definition import Study, load_study
from orchestrator.study.runner import StudyResult, count_reused, is_transient, run_study

__all__ = ["Study", "StudyResult", "count_reused", "is_transient", "load_study", "run_study"]
