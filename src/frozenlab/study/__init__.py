"""Studies: TOML files of lakes × environments × algorithms × seeds (:mod:`.config`), the runner
that computes them in batches on local processes or Ray (:mod:`.runner`), and the results store
that keeps finished runs in batched Parquet files (:mod:`.store`)."""

from __future__ import annotations

from .config import Study, StudyError, parse_study, read_study, run_id
from .store import (
    load_curves,
    load_q,
    load_results,
    load_run,
    load_study,
    load_trace,
    run_model,
)

__all__ = ["Study", "StudyError", "read_study", "parse_study", "run_id", "load_results",
           "load_trace", "load_curves", "load_q", "load_study", "load_run", "run_model",
           "run_study", "builtin_study_path"]


def builtin_study_path():
    """The path of the built-in study, ``report.toml`` (the study of ``frozenlab reproduce``)."""
    from importlib import resources

    return resources.files(__name__).joinpath("report.toml")


def run_study(*args, **kwargs):
    """See :func:`frozenlab.study.runner.run_study` (imported lazily: it pulls in the pool)."""
    from .runner import run_study as _run

    return _run(*args, **kwargs)
