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

What the tables compare with is the study's ``target`` (``"report"``: the ME5406 report's
Tables 1-6, numbered as the report numbers them, and its claims; ``"none"``: nothing), or
``make_report(..., target=...)``; a grid study's tables show one setting per lake and
algorithm, the closest to the target or the best (``setting=``), beside a table of every
setting. The report is written into a folder beside ``out`` and swapped in whole.

Every file is written atomically (a temporary file, then rename), on a thread of its own. The
figures and GIFs are drawing jobs (plain data in, bytes out) run in this process or on the
package's worker pool (``make_report(..., workers=N)``; ``frozenlab report`` uses every core),
which draw while this process reads the runs (in three passes over the batch files, where the
source has ``load_arrays``, each followed by the jobs it allows) and makes the tables and
claims; the files are the same whichever process drew them. Importing this package imports
pandas (the tables); matplotlib comes with the first figure.
"""

from __future__ import annotations

from .build import (
    MemorySource,
    ReportBuild,
    ResultsSource,
    StoreSource,
    build_report,
    choose_settings,
    make_report,
    study_target,
)

__all__ = ["build_report", "make_report", "choose_settings", "study_target", "ReportBuild",
           "ResultsSource", "StoreSource", "MemorySource"]
