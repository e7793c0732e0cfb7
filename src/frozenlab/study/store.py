"""The results store: finished runs in batched Parquet files, written atomically, read as pandas.

This module is the store's public face; its rooms are :mod:`.records` (what is kept of a run,
the curves' bins), :mod:`.batches` (the Parquet batch files), :mod:`.reader` (which file holds
a run, the files read kept for the next read), :mod:`.directory` (the study directory: lock,
``study.json``), :mod:`.load` (the ``load_*`` functions) and :mod:`.compute` (runs trained,
and stored runs trained again).

Layout of a study directory ``DIR``::

    DIR/.lock               locked (``filelock``) by the one `frozenlab run` working on DIR
    DIR/study.toml          the study file as given (the latest invocation's)
    DIR/study.json          the resolved study (frozenlab.study/2): lakes, environments, cells
                            (every cell ever run here), seeds, run configs and ids, fingerprint
    DIR/runs/batch-<digest>.parquet   one file per batch of runs (a task), written by the runner

A batch file has one row per run:

- ``run_id``; ``config`` (the run's resolved config as canonical JSON, without the study's
  ``setting`` label: exactly what the run id hashes), ``train_config`` (what
  :func:`frozenlab.train` reported) and ``summary`` (``TrainingResult.summary()``), JSON text;
- ``q``: the final Q table, row-major float64 (``q_actions`` columns);
- ``curve.*``: the learning curves in bins of :func:`bin_width` episodes (at most
  :data:`MAX_BINS` bins): ``curve.episode`` the last episode of each bin (int32), counts of the
  bin's episodes that reached the goal (``curve.reached``), fell into a hole (``curve.fell``)
  and after which the greedy policy was correct (``curve.correct``) or optimal
  (``curve.optimal``), as the summary defines them (:func:`frozenlab.metrics.greedy_correct`,
  ``greedy_optimal``; int32), and the mean length and mean return
  of the bin's episodes (float32). :func:`load_curves` turns them into shares;
- ``trace.*`` (only with ``traces = "full"``; null otherwise): the per-episode trace as
  ``train()`` returned it: ``outcome`` (int8), ``length`` (int32), ``return`` (float32),
  ``greedy_length`` (int32), ``greedy_success`` (float32, stochastic lakes) and ``alpha_mean``
  (float32, visit-count α), each the array's little-endian bytes (files of format
  ``frozenlab.batch/1``, which are still read, kept them as list columns). ε and α are
  recomputed from the config's schedules by the kernels' own schedule function, as
  :class:`~frozenlab.TrainingResult` does;
- ``checksum``: a SHA-256 over all of the row's content (ids, JSON, Q, curves, trace).

A file is written to ``DIR/runs/.batch-<digest>.<pid>.tmp``, flushed, fsync'ed and renamed into
place, so it exists whole or not at all; Parquet page checksums are written too. A file that
cannot be read, or a row whose checksum does not match, makes the file *damaged*: the runner
reports it, deletes it (holding the lock) and recomputes its runs. A run is a pure function of
its config, so a run found in any valid file is done, whichever batch computed it.
"""

from __future__ import annotations

from .batches import FORMAT, META_KEY, READ_FORMATS, RUNS, read_batch, read_run_ids, write_batch
from .compute import recompute_run, recompute_traces
from .config import STUDY_FORMAT, TRACES
from .directory import ResultsStore, load_study
from .load import (
    IDENTITY,
    array_request,
    curves_frame,
    has_trace,
    load_arrays,
    load_curves,
    load_q,
    load_results,
    load_run,
    load_trace,
    run_model,
    stored_config,
)
from .reader import StoreReader
from .records import (
    ARRAY_COLUMNS,
    COLUMNS,
    CURVE_ARRAYS,
    CURVE_COLUMNS,
    MAX_BINS,
    TRACE_ARRAYS,
    CorruptRun,
    StoreError,
    bin_curves,
    bin_width,
    make_record,
    run_config,
)

__all__ = ["load_results", "load_trace", "load_q", "load_curves", "load_arrays", "array_request",
           "load_study", "load_run", "run_model", "stored_config", "has_trace", "curves_frame",
           "recompute_run",
           "recompute_traces", "ResultsStore", "StoreReader", "StoreError", "CorruptRun",
           "make_record", "write_batch", "read_batch", "read_run_ids", "bin_curves", "bin_width",
           "run_config", "COLUMNS", "CURVE_COLUMNS", "CURVE_ARRAYS", "TRACE_ARRAYS",
           "ARRAY_COLUMNS", "IDENTITY", "FORMAT", "READ_FORMATS", "META_KEY", "RUNS",
           "STUDY_FORMAT", "TRACES", "MAX_BINS"]
