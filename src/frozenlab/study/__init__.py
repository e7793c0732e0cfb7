"""Studies: TOML files of lakes × environments × algorithms × seeds (:mod:`.config`), the runner
that computes them in batches on local processes or Ray (:mod:`.runner`, :mod:`.compute`), and
the results store that keeps finished runs in batched Parquet files (:mod:`.store` and the
modules it names)."""

from __future__ import annotations

from .config import Study, StudyError, parse_study, read_study, run_id
from .runner import run_study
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
           "run_study", "builtin_study_path", "BUILTIN_STUDIES"]


#: The studies shipped with the package, by name (``frozenlab run NAME``,
#: ``frozenlab reproduce --study NAME``): ``report`` (each method at the setting fitted to the
#: report's tables, under its protocol; the default of ``frozenlab reproduce``), ``common`` (one
#: common setting for every method: the fair comparison), ``calibration`` (the sweep the
#: fitted settings come from) and ``lakes`` (the fitted settings on the 4x4 and 10x10 lakes and,
#: with the 10x10 ones, on 20 random 10x10 lakes with 25% holes: do the claims hold on other
#: maps?).
BUILTIN_STUDIES = ("report", "common", "calibration", "lakes")


def builtin_study_path(name: str = "report"):
    """The path (an ``importlib.resources`` traversable) of the built-in study ``name``, one of
    :data:`BUILTIN_STUDIES`; ``ValueError`` for another name."""
    from importlib import resources

    if name not in BUILTIN_STUDIES:
        raise ValueError(f"built-in study {name!r}: expected one of {', '.join(BUILTIN_STUDIES)}")
    return resources.files(__name__).joinpath(f"{name}.toml")
