"""What the results store keeps of one run (a *record*), and the stored learning curves' bins.

A record is a plain dict of JSON-ready values and numpy arrays, so it pickles small from a
worker to the process that writes it: ``run_id``, ``config`` (the run's resolved config without
its ``setting`` label: what the id hashes), ``train_config`` and ``summary`` (what
:func:`frozenlab.train` reported), ``q`` (the final Q table), ``curves`` (the binned curves,
:data:`CURVE_ARRAYS`) and ``trace`` (the per-episode arrays, :data:`TRACE_ARRAYS`, or None for a
run kept as binned curves). :func:`checksum` is the SHA-256 a batch file keeps of each row.
The layout of the files is described in :mod:`frozenlab.study.store`.
"""

from __future__ import annotations

import hashlib

import numpy as np

from ..metrics import greedy_correct, greedy_optimal
from .config import TRACES, canonical_json, run_id

__all__ = ["run_config", "bin_width", "bin_curves", "make_record", "stored_trace", "checksum",
           "StoreError", "CorruptRun", "MAX_BINS", "COLUMNS", "TRACE_ARRAYS", "CURVE_ARRAYS",
           "CURVE_COLUMNS", "JSON_FIELDS", "ARRAY_DTYPES", "ARRAY_COLUMNS"]

#: Learning curves keep at most this many bins per run.
MAX_BINS = 200
#: Columns of :func:`frozenlab.study.store.load_trace`, and their dtypes, in order.
COLUMNS = (("episode", np.int32), ("outcome", np.int8), ("length", np.int32),
           ("return", np.float32), ("greedy_length", np.int32), ("greedy_success", np.float32),
           ("epsilon", np.float64), ("alpha", np.float64))
#: Per-episode arrays a full trace stores (``None`` where a run has no such column).
TRACE_ARRAYS = (("outcome", np.int8), ("length", np.int32), ("return", np.float32),
                ("greedy_length", np.int32), ("greedy_success", np.float32),
                ("alpha_mean", np.float32))
#: Per-bin arrays of the binned curves.
CURVE_ARRAYS = (("episode", np.int32), ("reached", np.int32), ("fell", np.int32),
                ("correct", np.int32), ("optimal", np.int32), ("length", np.float32),
                ("return", np.float32))
#: Columns of :func:`frozenlab.study.store.load_curves`.
CURVE_COLUMNS = ("episode", "episodes", "reached", "fell", "cut", "length", "return", "correct",
                 "optimal")
#: The parts of a record stored as JSON text.
JSON_FIELDS = ("config", "train_config", "summary")
#: The stored arrays ``load_arrays`` reads, and their dtypes: the final Q table, each curve
#: column (``curve.<name>``) and each trace column (``trace.<name>``).
ARRAY_DTYPES = {"q": np.dtype(np.float64),
                **{f"curve.{name}": np.dtype(dtype) for name, dtype in CURVE_ARRAYS},
                **{f"trace.{name}": np.dtype(dtype) for name, dtype in TRACE_ARRAYS}}
ARRAY_COLUMNS = tuple(ARRAY_DTYPES)


class StoreError(ValueError):
    """A study directory that cannot be used (another study's, locked, unwritable, damaged)."""


class CorruptRun(ValueError):
    """A batch file that cannot be read or fails its checksum."""


def run_config(config: dict) -> dict:
    """The part of a run's config that defines it (and that its id hashes): without the study's
    ``setting`` label, which may change when grid axes are added."""
    return {k: v for k, v in config.items() if k != "setting"}


def bin_width(episodes: int) -> int:
    """Episodes per bin of the stored curves: ``ceil(episodes / MAX_BINS)``; bin k holds
    episodes ``k·w + 1 .. min((k + 1)·w, episodes)``."""
    return max(1, -(-int(episodes) // MAX_BINS))


def bin_curves(result, summary: dict | None = None) -> dict[str, np.ndarray]:
    """The binned learning curves of a :class:`~frozenlab.TrainingResult`, from its trace and
    its summary's optimum and shortest path: per bin, its last episode, the counts of its
    episodes that reached the goal, fell into a hole and after which the greedy policy was
    correct or optimal (:func:`frozenlab.metrics.greedy_correct`, ``greedy_optimal``: the
    summary's definitions), and the mean length and return of its episodes."""
    summary = result.summary() if summary is None else summary
    n = int(result.episodes)
    w = bin_width(n)
    starts = np.arange(0, n, w)
    ends = np.minimum(starts + w, n)
    counts = (ends - starts).astype(np.float64)
    outcomes = np.asarray(result.outcomes)
    success = (None if result.greedy_success is None
               else np.asarray(result.greedy_success, dtype=np.float32))
    optimum = summary.get("optimal_success_probability")
    optimum = 1.0 if optimum is None else float(optimum)
    correct = greedy_correct(result.greedy_lengths, success, optimum)
    optimal = greedy_optimal(result.greedy_lengths, summary.get("shortest_path_length"),
                             success, optimum)

    def count(mask) -> np.ndarray:
        return np.add.reduceat(mask.astype(np.int32), starts).astype(np.int32)

    def mean(values) -> np.ndarray:
        return (np.add.reduceat(np.asarray(values, dtype=np.float64), starts) / counts
                ).astype(np.float32)

    return {"episode": ends.astype(np.int32), "reached": count(outcomes == 1),
            "fell": count(outcomes == 2), "correct": count(correct), "optimal": count(optimal),
            "length": mean(result.lengths), "return": mean(result.returns)}


def stored_trace(result) -> dict:
    """A :class:`~frozenlab.TrainingResult`'s per-episode arrays as a full store keeps them:
    the names and dtypes of :data:`TRACE_ARRAYS` (None where the run has no such array)."""
    arrays = {"outcome": result.outcomes, "length": result.lengths, "return": result.returns,
              "greedy_length": result.greedy_lengths, "greedy_success": result.greedy_success,
              "alpha_mean": result.alpha_means}
    return {name: None if arrays[name] is None else np.ascontiguousarray(arrays[name], dtype=dtype)
            for name, dtype in TRACE_ARRAYS}


def make_record(config: dict, result, traces: str = "binned", truth=None) -> dict:
    """What the store keeps of one run: its config, ``train()``'s config and summary (computed
    with ``truth``, the :class:`~frozenlab.planning.GroundTruth` of its model when the caller
    keeps one), the final Q table, the binned curves and (``traces="full"``) the trace: plain
    arrays and JSON-ready values, so it pickles small."""
    if traces not in TRACES:
        raise ValueError(f"traces: expected one of {', '.join(TRACES)}, got {traces!r}")
    config = run_config(config)
    summary = result.summary(truth)
    trace = stored_trace(result) if traces == "full" else None
    return {"run_id": run_id(config), "config": config, "train_config": result.config,
            "summary": summary, "q": np.ascontiguousarray(result.q, dtype=np.float64),
            "curves": bin_curves(result, summary), "trace": trace}


def checksum(record: dict, texts: dict[str, str] | None = None) -> str:
    """The SHA-256 of all of a record's content (id, JSON, Q, curves, trace); ``texts``: its
    :data:`JSON_FIELDS` as the JSON text already made of them (else made here)."""
    h = hashlib.sha256()
    h.update(f"run_id:{record['run_id']};".encode())
    for key in JSON_FIELDS:
        text = texts[key] if texts is not None else canonical_json(record[key])
        h.update(f"{key}:".encode() + text.encode() + b";")
    q = record["q"]
    h.update(f"q:{q.shape};".encode() + np.ascontiguousarray(q, dtype="<f8").tobytes())
    for group, spec in (("curves", CURVE_ARRAYS), ("trace", TRACE_ARRAYS)):
        arrays = record[group]
        if arrays is None:
            h.update(f"{group}:none;".encode())
            continue
        for name, dtype in spec:
            a = arrays[name]
            if a is None:
                h.update(f"{group}.{name}:none;".encode())
                continue
            dt = np.dtype(dtype).newbyteorder("<")
            h.update(f"{group}.{name}:{dt.str}:{a.shape[0]};".encode())
            h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    return h.hexdigest()
