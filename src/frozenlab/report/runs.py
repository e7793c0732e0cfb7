"""Reading what the report's figures show of each run (:class:`RunReader`): its final Q table
and greedy policy, its learning curves (from the trace, or a binned store's curves), Figure 11's
columns (stored, or trained again where the store keeps only binned curves), in few reads where
the source can (``load_arrays``); and which run of a cell the per-run figures show
(:func:`representative`)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..defaults import GAMMA
from ..metrics import greedy_correct

__all__ = ["RUN_COLUMNS", "FIG11_COLUMNS", "PARALLEL_STEPS", "RunReader", "representative",
           "study_gamma"]


def representative(rows: pd.DataFrame) -> pd.Series:
    """The median seed by ratio of reaching (the lower of the two middle ones; ties by seed)."""
    ranked = rows.sort_values(["ratio_reaching", "seed"], kind="stable")
    return ranked.iloc[(len(ranked) - 1) // 2]


def study_gamma(rows: pd.DataFrame) -> float:
    """The discount of these runs (the first stated), else the package default."""
    if "gamma" in rows.columns:
        g = pd.to_numeric(rows["gamma"], errors="coerce").dropna()
        if len(g):
            return float(g.iloc[0])
    return GAMMA


def _correct(greedy_length: np.ndarray, greedy_success: np.ndarray | None, row) -> np.ndarray:
    """After each episode: is the greedy policy correct (:func:`frozenlab.metrics.
    greedy_correct`, against the run's optimal success probability, as its summary is)?"""
    optimum = row.get("optimal_success_probability")
    optimum = 1.0 if optimum is None or not math.isfinite(float(optimum)) else float(optimum)
    return greedy_correct(greedy_length, greedy_success, optimum)


def _correct_curve(trace: pd.DataFrame, row) -> np.ndarray:
    """:func:`_correct` of a trace table (whose ``greedy_success`` is all NaN, or absent, for a
    deterministic run: it has none)."""
    success = (trace["greedy_success"].to_numpy() if "greedy_success" in trace.columns
               else None)
    if success is not None and np.isnan(success).all():
        success = None
    return _correct(trace["greedy_length"].to_numpy(), success, row)


def _bin_shares(arrays: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Episodes per bin and the share of them counted in ``curve.<name>`` of a run's stored
    curves (the arithmetic of ``store.load_curves``)."""
    end = arrays["curve.episode"].astype(np.int32)
    counts = np.diff(np.concatenate([[0], end])).astype(np.int32)
    return counts, arrays[f"curve.{name}"] / counts.astype(np.float64)


#: What the report reads of every run (its final Q table, and what its learning curves need),
#: and of each cell's representative run (Figure 11's columns), where the source reads many
#: runs at once (``load_arrays``).
RUN_COLUMNS = ("q", "trace.outcome", "trace.greedy_length", "trace.greedy_success",
                "curve.episode", "curve.reached", "curve.correct")
FIG11_COLUMNS = ("trace.outcome", "trace.length", "trace.return")
#: Figure 11's runs whose trace the store does not keep are trained again on every core when
#: they take more steps than this in all (about 1.5 s on one core here), else in this process
#: (starting a worker takes about 2 s).
PARALLEL_STEPS = 10**8


class RunReader:
    """Per-run reads with the model cached per (lake, environment, slip). Where the source
    offers ``load_arrays`` (many runs' stored arrays in one read per file), :meth:`prefetch`
    reads them first and the other reads use them; else each read asks the source."""

    def __init__(self, source, directory, results):
        self.source, self.directory, self.results = source, directory, results
        self._models = {}
        self._arrays: dict[str, dict] = {}
        self._batched = getattr(source, "load_arrays", None)
        self._recomputing = None  # (run ids to come, the iterator of recompute_traces)
        self._recomputed: dict[str, dict] = {}

    def prefetch(self, run_ids, columns, extra: dict | None = None) -> None:
        """Read ``columns`` of these runs, and ``extra[id]`` of some, at once (if the source
        can)."""
        if self._batched is None:
            return
        for rid, arrays in self._batched(self.directory, list(run_ids), columns,
                                         extra).items():
            self._arrays.setdefault(rid, {}).update(arrays)

    def _read(self, rid, *columns) -> dict | None:
        arrays = self._arrays.get(rid)
        if arrays is not None and all(c in arrays for c in columns):
            return arrays
        return None

    def model(self, row):
        key = (row["lake"], row["environment"], row.get("slip", 0.0))
        if key not in self._models:
            self._models[key] = self.source.run_model(self.directory, row["run_id"])
        return self._models[key]

    def q(self, row) -> np.ndarray:
        arrays = self._read(row["run_id"], "q")
        if arrays is not None:
            return arrays["q"]
        return self.source.load_q(self.directory, row["run_id"])

    def policy(self, row) -> np.ndarray:
        return self.model(row).greedy_policy(self.q(row))

    def recompute(self, rows, workers: int) -> None:
        """Start training again, in this order, those of ``rows`` whose trace the store does not
        keep (where the source can: ``recompute_traces``), on ``workers`` processes if they
        take more than :data:`PARALLEL_STEPS` steps in all; :meth:`figure11_trace` takes them
        as they come. Call after :meth:`prefetch` of ``trace.outcome``."""
        recompute = getattr(self.source, "recompute_traces", None)
        todo = [row for row in rows if (arrays := self._read(row["run_id"], "trace.outcome"))
                is not None and arrays["trace.outcome"] is None]
        if recompute is None or not todo:
            return
        steps = pd.to_numeric(pd.Series([row.get("steps") for row in todo]),
                              errors="coerce").fillna(0).sum()
        ids = [str(row["run_id"]) for row in todo]
        self._recomputing = (set(ids), recompute(self.directory, ids,
                                                 workers if steps > PARALLEL_STEPS else 1))

    def close(self) -> None:
        """Stop a recomputation still running (its workers end at once)."""
        if self._recomputing is not None:
            self._recomputing[1].close()
            self._recomputing = None

    def _recomputed_trace(self, rid: str) -> dict | None:
        if self._recomputing is None or rid not in self._recomputing[0]:
            return None
        waiting, iterator = self._recomputing
        while rid not in self._recomputed:
            got, arrays = next(iterator)
            self._recomputed[got] = arrays
        waiting.discard(rid)
        if not waiting:  # the last one: the iterator ends, and its workers with it
            for _ in iterator:
                pass
            self._recomputing = None
        return self._recomputed.pop(rid)

    def figure11_trace(self, row) -> dict[str, np.ndarray]:
        """The columns Figure 11 draws (``episode``, ``outcome``, ``length``, ``return``), as
        plain arrays (cheap to send to a worker); a trace the store does not keep is
        recomputed (:meth:`recompute`, or by the source's ``load_trace``)."""
        arrays = self._read(row["run_id"], *FIG11_COLUMNS)
        if arrays is not None and arrays["trace.outcome"] is not None:
            n = len(arrays["trace.outcome"])  # copies: views would keep whole files' columns
            return {"episode": np.arange(1, n + 1, dtype=np.int32),
                    **{name: np.array(arrays[f"trace.{name}"]) for name in ("outcome", "length",
                                                                            "return")}}
        recomputed = self._recomputed_trace(str(row["run_id"]))
        if recomputed is not None:
            n = len(recomputed["outcome"])
            return {"episode": np.arange(1, n + 1, dtype=np.int32),
                    **{name: recomputed[name] for name in ("outcome", "length", "return")}}
        trace = self.source.load_trace(self.directory, row["run_id"])
        return {name: trace[name].to_numpy() for name in ("episode", "outcome", "length",
                                                           "return")}

    def curves(self, row) -> tuple[np.ndarray, np.ndarray]:
        """Per episode: reached the goal, greedy policy correct. From the trace; for a run
        stored as binned curves, each episode gets its bin's shares (so a trailing window of
        whole bins gives exactly the windowed ratio at the bins' ends)."""
        arrays = self._read(row["run_id"], *RUN_COLUMNS[1:])
        if arrays is not None:
            if arrays["trace.outcome"] is not None:
                return (arrays["trace.outcome"] == 1,
                        _correct(arrays["trace.greedy_length"], arrays["trace.greedy_success"],
                                 row))
            counts, reached = _bin_shares(arrays, "reached")
            _counts, correct = _bin_shares(arrays, "correct")
            return np.repeat(reached, counts), np.repeat(correct, counts)
        binned = getattr(self.source, "binned_curves", None)
        bins = binned(self.directory, row["run_id"]) if binned is not None else None
        if bins is not None:
            counts = bins["episodes"].to_numpy()
            return (np.repeat(bins["reached"].to_numpy(), counts),
                    np.repeat(bins["correct"].to_numpy(), counts))
        t = self.source.load_trace(self.directory, row["run_id"])
        return t["outcome"].to_numpy() == 1, _correct_curve(t, row)
