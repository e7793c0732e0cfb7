"""Computing runs: one run trained from its resolved config, many on the package's worker pool,
a batch of them as the store's records, and stored runs trained again and checked against their
stored Q tables.

A run is ``frozenlab.train(**train_kwargs(config))`` (see
:func:`frozenlab.study.config.train_kwargs`), so where and with what it runs cannot change its
result: this process, a pool's worker and a Ray task give bit-identical traces, Q tables and
summaries. Who computes many runs holds a :class:`ModelCache`, so the runs on one lake and
environment share one model and the ground truth their summaries need.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Generator, Iterable

import numpy as np

from .._ctrl_c import result_of
from .._pool import process_pool
from ..model import TabularModel
from ..planning import GroundTruth
from ..training import TrainingResult, train
from .config import train_kwargs
from .reader import StoreReader
from .records import StoreError, make_record, stored_trace

__all__ = ["ModelCache", "compute_result", "compute", "compute_batch", "compute_results",
           "warm_up", "recompute_record", "recompute_run", "recompute_traces",
           "check_recomputed", "PRELOAD"]

#: The modules a pool's fork server imports before it forks the workers that compute runs.
PRELOAD = (__name__,)


class ModelCache:
    """The models of the runs computed so far, per (map, rewards, actions, slip), the newest
    ``size`` kept, each with its :class:`~frozenlab.planning.GroundTruth`: a model is built once
    (the arrays ``train`` would build), and value iteration, the optimal success probability
    and each distinct greedy policy's evaluation once, for all the runs of a batch on it."""

    def __init__(self, size: int = 64):
        self.size = size
        self._truths: OrderedDict[tuple, GroundTruth] = OrderedDict()  # each holds its model

    @staticmethod
    def key(config: dict) -> tuple:
        rewards = config["rewards"]
        return (tuple(config["map"]), tuple(rewards) if isinstance(rewards, list) else rewards,
                config["actions"], float(config["slip"]))

    def train_kwargs(self, config: dict) -> dict:
        """:func:`~frozenlab.study.config.train_kwargs` of ``config`` with ``env`` the cached
        model of its lake and environment."""
        key = self.key(config)
        truth = self._truths.get(key)
        if truth is None:
            kwargs = train_kwargs(config)
            model = TabularModel.from_lake(kwargs["env"], rewards=kwargs["rewards"],
                                           actions=kwargs["actions"], slip=kwargs["slip"])
            self._truths[key] = GroundTruth(model)
            while len(self._truths) > self.size:
                self._truths.popitem(last=False)
        else:
            self._truths.move_to_end(key)
            model = truth.model
            kwargs = train_kwargs({**config, "map": model.lake})  # the parsed map, not the rows
        kwargs["env"] = model
        return kwargs

    def truth(self, config: dict) -> GroundTruth:
        """The ground truth of the model of ``config``'s lake and environment (after
        :meth:`train_kwargs` of it): what its runs' summaries are computed with."""
        return self._truths[self.key(config)]


def compute_result(config: dict, models: ModelCache | None = None) -> TrainingResult:
    """Train one run: ``train(**train_kwargs(config))``, on the model ``models`` keeps of its
    lake and environment (without ``models``, one built for this run)."""
    return train(**(train_kwargs(config) if models is None else models.train_kwargs(config)))


def compute(config: dict, traces: str = "binned", models: ModelCache | None = None) -> dict:
    """Train one run and return its store record (:func:`frozenlab.study.records.make_record`)."""
    result = compute_result(config, models)
    return make_record(config, result, traces, None if models is None else models.truth(config))


def compute_batch(configs: list[dict], traces: str = "binned", *,
                  models: ModelCache | None = None) -> list[dict]:
    """The records of a batch of runs, in order, computed here on ``models`` (default: a cache
    for this batch): the task a pool's worker or a Ray task runs; it writes nothing, the
    process that owns the study directory writes the batch file."""
    models = ModelCache() if models is None else models
    return [compute(config, traces, models) for config in configs]


def warm_up(configs: Iterable[dict], models: ModelCache | None = None) -> None:
    """Run every kernel ``configs`` need once, on two episodes, so numba compiles (or loads) it
    here and writes its on-disk cache before any worker needs it."""
    seen = set()
    for config in configs:
        key = (config["algorithm"], config["slip"] > 0, config["alpha"]["kind"] == "visit_count")
        if key in seen:
            continue
        seen.add(key)
        compute_result({**config, "episodes": 2}, models)


def compute_results(configs: list[dict], workers: int = 1
                    ) -> Generator[TrainingResult, None, None]:
    """:func:`compute_result` of each config, in their order: here with ``workers`` 1 (or one
    config), else on a pool of ``min(workers, len(configs))`` processes while this one waits
    (the kernels are compiled or loaded here first, while the workers start). Closing the
    iterator early, or an error, cancels the runs not started and waits for those being
    computed (at most one per worker), so the workers are gone when it returns."""
    if workers <= 1 or len(configs) <= 1:  # each run on its own model, as on the pool
        for config in configs:
            yield compute_result(config)
        return
    procs = min(workers, len(configs))
    pool = process_pool(procs, preload=PRELOAD)
    try:
        warm_up(configs)  # while the pool starts its workers
        futures = [pool.submit(compute_result, config) for config in configs]
        for future in futures:
            yield result_of(future)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def check_recomputed(rid: str, record: dict, result: TrainingResult) -> None:
    """:class:`StoreError` unless ``result``'s Q table has the bits of the stored ``record``'s."""
    if result.q.tobytes() != np.ascontiguousarray(record["q"], dtype=np.float64).tobytes():
        raise StoreError(f"run {rid!r}: recomputed from its config, its Q table differs from "
                         "the stored one (a different frozenlab or numpy?)")


def recompute_record(rid: str, record: dict) -> TrainingResult:
    """Train the stored run ``rid`` (its ``record``) again from its config and return the
    :class:`~frozenlab.TrainingResult`; :class:`StoreError` if its Q table differs from the
    stored one (another frozenlab, numpy or machine gave other bits)."""
    result = compute_result(record["config"])
    check_recomputed(rid, record, result)
    return result


def recompute_run(out, rid: str, reader: StoreReader | None = None) -> TrainingResult:
    """:func:`recompute_record` of the run ``rid`` stored in the study directory ``out``."""
    return recompute_record(rid, (reader or StoreReader()).record(out, rid))


def recompute_traces(out, run_ids: Iterable[str], workers: int = 1,
                     reader: StoreReader | None = None,
                     ) -> Generator[tuple[str, dict[str, np.ndarray | None]], None, None]:
    """:func:`recompute_run` of many runs, on ``workers`` processes (:func:`compute_results`):
    yields ``(run id, arrays)`` in the order of ``run_ids``, the arrays of each run's trace as
    a full store keeps them (the ``trace.<name>`` arrays of ``load_arrays``, named without the
    prefix, in the dtypes of :data:`~frozenlab.study.records.TRACE_ARRAYS`). Each Q table is
    checked against the stored one (:class:`StoreError`); closing the iterator early stops the
    workers."""
    reader = reader or StoreReader()
    ids = [str(rid) for rid in run_ids]
    records = [reader.record(out, rid) for rid in ids]
    results = compute_results([record["config"] for record in records], workers)
    try:
        for rid, record, result in zip(ids, records, results, strict=True):
            check_recomputed(rid, record, result)
            yield rid, stored_trace(result)
    finally:
        results.close()
