"""Where the report reads its results from: a small protocol over a study directory.

The report needs five things from a study: the table of finished runs (one row per run: ``run_id``,
``lake``, ``environment``, ``algorithm``, ``seed``, the hyperparameters and every key of
``TrainingResult.summary()``), each run's per-episode trace, its final Q table, its model and
its config (for the ``frozenlab train`` line that reproduces it).
:class:`StoreSource` reads them from a results store written by ``frozenlab run``;
:class:`MemorySource` holds :class:`~frozenlab.TrainingResult` objects in memory (for notebooks and
tests).

A source may also offer ``binned_curves(directory, run_id)``: the run's learning curves in bins
(``frozenlab.study.store.load_curves``) when it keeps no per-episode trace, else None. The
report draws the learning curves of such runs from the bins, and Figure 11 (one run per cell)
from the trace :meth:`StoreSource.load_trace` recomputes from the run's config.

And ``load_arrays(directory, run_ids, columns)``: many runs' stored arrays at once, as
``frozenlab.study.store.load_arrays`` returns them ({run id: {column: array or None}};
columns ``q``, ``curve.<name>``, ``trace.<name>``). The report then reads each run's Q table
and learning curves, and Figure 11's columns, from one call each instead of a call per run.

And ``recompute_traces(directory, run_ids, workers)``: the traces of runs kept as binned
curves, trained again on ``workers`` processes, as ``(run id, arrays)`` in order
(``frozenlab.study.store.recompute_traces``). The report recomputes Figure 11's runs so when
they are long enough to be worth starting processes for.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd

from ..study import store
from ..study_dir import check_study_dir

if TYPE_CHECKING:
    from ..model import TabularModel
    from ..training import TrainingResult

__all__ = ["ResultsSource", "StoreSource", "MemorySource", "trace_frame", "open_source"]

#: Columns of a trace, as ``load_trace`` returns them.
TRACE_COLUMNS = ("episode", "outcome", "length", "return", "greedy_length", "greedy_success",
                 "epsilon", "alpha")


@runtime_checkable
class ResultsSource(Protocol):
    """The five reads the report makes (the contract of ``frozenlab.study.store``)."""

    def load_results(self, directory) -> pd.DataFrame: ...

    def run_config(self, directory, run_id) -> dict: ...

    def load_trace(self, directory, run_id) -> pd.DataFrame: ...

    def load_q(self, directory, run_id) -> np.ndarray: ...

    def run_model(self, directory, run_id) -> TabularModel: ...


class StoreSource:
    """The results store of ``frozenlab run`` (``frozenlab.study.store``), read through one
    :class:`~frozenlab.study.store.StoreReader` this source holds: which batch file keeps each
    run is found once, not at every read."""

    def __init__(self):
        self.reader = store.StoreReader()

    def load_results(self, directory) -> pd.DataFrame:
        return store.load_results(directory)

    def load_trace(self, directory, run_id) -> pd.DataFrame:
        """The stored trace (``traces = "full"``), or for a run kept as binned curves the trace
        recomputed from its config (checked against its stored Q table)."""
        return store.load_trace(directory, run_id, recompute=True, reader=self.reader)

    def binned_curves(self, directory, run_id) -> pd.DataFrame | None:
        """The run's binned curves if its per-episode trace is not stored, else None."""
        if store.has_trace(directory, run_id, reader=self.reader):
            return None
        return store.load_curves(directory, run_id, reader=self.reader)

    def load_q(self, directory, run_id) -> np.ndarray:
        return np.asarray(store.load_q(directory, run_id, reader=self.reader))

    def load_arrays(self, directory, run_ids, columns, extra=None) -> dict[str, dict[str, Any]]:
        """:func:`frozenlab.study.store.load_arrays`: one read per batch file, these columns
        only (Parquet page checksums checked)."""
        return store.load_arrays(directory, run_ids, columns, extra, reader=self.reader)

    def recompute_traces(self, directory, run_ids, workers: int = 1):
        """:func:`frozenlab.study.store.recompute_traces`."""
        return store.recompute_traces(directory, run_ids, workers, reader=self.reader)

    def run_model(self, directory, run_id) -> TabularModel:
        return store.run_model(directory, run_id, reader=self.reader)

    def run_config(self, directory, run_id) -> dict:
        """The run's stored config (``frozenlab.study.store.stored_config``)."""
        return store.stored_config(directory, run_id, reader=self.reader)


def trace_frame(result) -> pd.DataFrame:
    """A :class:`~frozenlab.TrainingResult`'s per-episode arrays as a trace table."""
    n = result.episodes
    greedy_success = (result.greedy_success.astype(float) if result.greedy_success is not None
                      else np.full(n, math.nan))
    return pd.DataFrame({
        "episode": np.arange(1, n + 1),
        "outcome": result.outcomes.astype(np.int8),
        "length": result.lengths.astype(np.int32),
        "return": result.returns.astype(float),
        "greedy_length": result.greedy_lengths.astype(np.int32),
        "greedy_success": greedy_success,
        "epsilon": result.epsilons.astype(float),
        "alpha": result.alphas.astype(float),
    })


class MemorySource:
    """Results held in memory: ``add(result, lake=, environment=)`` for each training run.

    The directory argument of the reads is ignored; one source is one study.
    """

    def __init__(self):
        self._runs: dict[str, TrainingResult] = {}
        self._rows: list[dict] = []

    def add(self, result, *, lake: str, environment: str, run_id: str | None = None) -> str:
        run_id = run_id or f"{result.algorithm}-{lake}-{environment}-{result.config['seed']}"
        if run_id in self._runs:
            raise ValueError(f"run_id {run_id!r}: already added")
        self._runs[run_id] = result
        row: dict[str, Any] = {"run_id": run_id, "lake": lake, "environment": environment}
        summary = result.summary()
        row.update(summary)
        row.update({"algorithm": result.algorithm, "seed": int(result.config["seed"]),
                    "episodes": result.episodes, "gamma": result.config["gamma"],
                    "max_steps": result.config["max_steps"], "slip": result.config["slip"]})
        self._rows.append(row)
        return run_id

    def load_results(self, directory=None) -> pd.DataFrame:
        return pd.DataFrame(self._rows)

    def _run(self, run_id) -> TrainingResult:
        try:
            return self._runs[run_id]
        except KeyError:
            raise ValueError(f"run_id {run_id!r}: no such run") from None

    def load_trace(self, directory, run_id) -> pd.DataFrame:
        return trace_frame(self._run(run_id))

    def load_q(self, directory, run_id) -> np.ndarray:
        return np.asarray(self._run(run_id).q)

    def load_arrays(self, directory, run_ids, columns, extra=None) -> dict[str, dict[str, Any]]:
        """The arrays ``store.load_arrays`` would read had the runs been stored with full
        traces: ``q``, ``trace.<name>`` (the result's own arrays, in the store's dtypes) and
        ``curve.<name>`` (``store.bin_curves``); ``extra``: more columns for some runs."""
        ids, common, more = store.array_request(run_ids, columns, extra)
        found = {}
        for rid in ids:
            result = self._run(rid)
            columns = list(dict.fromkeys([*common, *more.get(rid, ())]))
            arrays: dict[str, Any] = {}
            trace: dict[str, Any] = {
                "outcome": result.outcomes, "length": result.lengths, "return": result.returns,
                "greedy_length": result.greedy_lengths, "greedy_success": result.greedy_success,
                "alpha_mean": result.alpha_means}
            curves = (store.bin_curves(result) if any(c.startswith("curve.") for c in columns)
                      else {})
            for column in columns:
                group, _, name = column.partition(".")
                if column == "q":
                    arrays[column] = np.asarray(result.q, dtype=np.float64)
                elif group == "trace":
                    a = trace[name]
                    arrays[column] = (None if a is None else
                                      np.asarray(a, dtype=dict(store.TRACE_ARRAYS)[name]))
                else:
                    arrays[column] = curves[name]
            found[rid] = arrays
        return found

    def run_model(self, directory, run_id) -> TabularModel:
        return self._run(run_id).model

    def run_config(self, directory, run_id) -> dict:
        """The run's :attr:`~frozenlab.TrainingResult.config`, ``train()``'s."""
        return dict(self._run(run_id).config)


def open_source(directory, source: ResultsSource | None = None
                ) -> tuple[pd.DataFrame, ResultsSource]:
    """The results table of ``directory`` and the source to read its runs from, or a
    ``ValueError`` a user can act on (missing directory, not a study, no finished runs)."""
    if source is None:
        source = StoreSource()
        check_study_dir(directory)
    try:
        results = source.load_results(directory)
    except ValueError as exc:  # the store's own message names the directory and the problem
        raise ValueError(str(exc)) from None
    except (OSError, KeyError, LookupError) as exc:
        raise ValueError(f"study directory {str(directory)!r}: cannot read results "
                         f"({exc.__class__.__name__}: {exc})") from None
    if results is None or len(results) == 0:
        raise ValueError(f"study directory {str(directory)!r} holds no finished runs "
                         "(run 'frozenlab run STUDY.toml --out DIR' first)")
    missing = [c for c in ("run_id", "lake", "environment", "algorithm", "seed",
                           "ratio_reaching") if c not in results.columns]
    if missing:
        raise ValueError(f"study directory {str(directory)!r}: results lack the column(s) "
                         f"{', '.join(missing)}")
    return results.reset_index(drop=True), source
