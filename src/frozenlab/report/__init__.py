"""The study's report: Tables 1-6 beside the report's numbers, the figures, the GIFs, the claims
checked one by one, as ``report.md`` and one self-contained ``report.html``.

``build_report(DIR)`` reads a results store (``frozenlab run ... --out DIR``) and writes, under
``DIR/report`` (or ``out``)::

    tables.md  tables.csv  claims.json  report.md  report.html
    figures/fig11_<algorithm>_<lake>_<environment>.png   the report's Figure 11, one seed
    figures/paths_<lake>_<environment>.png               final greedy paths, side by side
    figures/curves_<lake>_<environment>.png              learning curves with 95% bands
    figures/episodes_to_correct_<lake>.png               distributions over seeds
    figures/values_<lake>_<environment>.png              V* and learned values, with arrows
    gifs/<algorithm>_<lake>_<environment>.gif            the final policy's path

Every file is written atomically (a temporary file, then rename), on a thread of its own. The
figures and GIFs are drawn by one process per core, this one among them: worker processes
start first and draw while this process reads the runs (in three passes over the batch files,
where the source has ``load_arrays``, each followed by the jobs it allows) and makes the tables
and claims, then this one draws what is left; the files are the same whichever process drew
them. The building code is in :mod:`frozenlab.report.build`, imported on first use of one of
its names, so that importing this package (or :mod:`frozenlab.report.figures`) does not import
pandas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .build import (
        MemorySource,
        ReportBuild,
        ResultsSource,
        StoreSource,
        build_report,
        choose_settings,
        make_report,
    )

__all__ = ["build_report", "make_report", "choose_settings", "ReportBuild", "ResultsSource",
           "StoreSource", "MemorySource"]


_SUBMODULES = frozenset({"build", "claims", "figures", "html", "reference", "sensitivity",
                         "source", "tables"})


def __getattr__(name: str) -> Any:
    """The names of :mod:`frozenlab.report.build`, imported on first use: importing this
    package (or :mod:`frozenlab.report.figures`) does not import pandas, so ``frozenlab report``
    starts its drawing workers before it imports the rest."""
    if name.startswith("__") or name in _SUBMODULES:  # a submodule is imported, not looked up
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from . import build

    try:
        return getattr(build, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
