"""The runner: compute a study's unfinished runs in batches, on local processes or on Ray, and
write each batch's file from this process (:mod:`.compute` says what a run is).

- Unfinished runs go longest first (episodes × step limit) and are cut into batches
  (:func:`make_batches`): about 8 per worker, at most 1000 runs each (fewer with full traces,
  so a batch stays well under 64 MB in memory). A batch is one task and one Parquet file.
- ``backend="local"``: with ``workers`` W ≥ 2, W − 1 processes of the package's pool
  (:func:`frozenlab._pool.process_pool`) plus this process compute the batches (this one starts
  at once, while the others start). Workers return their batches' records and this process
  writes every batch file, so only the process that holds the directory's lock writes into
  it. Before the pool gets work, this process runs every needed kernel on two episodes, so
  numba's on-disk cache is warm and the workers load compiled kernels instead of compiling
  them each. ``workers=1`` runs everything here.
- ``backend="ray"``: one Ray task per batch on the cluster at ``address`` (or a local Ray
  started with ``workers`` CPUs and stopped afterwards); tasks return their records and the
  driver writes them, so workers need no shared file system (but need frozenlab installed).

Stopping: an error in a task cancels the batches not started; Ctrl-C does too, and waits for
those the workers are computing and keeps their runs (a second Ctrl-C ends the workers and
drops them), then :class:`StudyInterrupted` says how many runs are kept. A ``kill -9`` of
this process stops every write at once (a file it was writing stays a ``.tmp``, swept up
on resume): the workers write nothing, and end when they see their parent gone.

Resuming is the normal path: every run found in a batch file that passes its checksums is
skipped; a damaged file is reported, deleted and its runs recomputed.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
import socket
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from .._ctrl_c import held, result_of, wait
from .._pool import WorkerPool, process_pool
from .._system import available_cores
from ..progress import MODES, Progress
from ..step_limit import DEFAULT_STEP_CAP
from ..training import TRACE_BYTES_PER_EPISODE
from .compute import PRELOAD, ModelCache, compute_batch, warm_up
from .config import TRACES, Study, run_id
from .directory import ResultsStore

__all__ = ["run_study", "make_batches", "RunReport", "StudyInterrupted", "BACKENDS"]

BACKENDS = ("local", "ray")
#: Batches per worker (load balance against per-task overhead) and runs per batch at most.
BATCHES_PER_WORKER = 8
MAX_BATCH = 1000
#: A batch with full traces holds at most about this many bytes of trace.
MAX_BATCH_TRACE_BYTES = 64 * 2**20


@dataclass
class RunReport:
    """What one invocation of the runner did."""

    out: str
    study: str
    backend: str
    workers: int
    runs: int            # runs in the study (this invocation's cells and seeds)
    skipped: int         # already finished, checksum ok
    computed: int        # computed now (including recomputed damaged ones)
    recomputed: int      # of which were in damaged files
    steps: int           # environment steps of the runs computed now
    seconds: float       # wall time of the whole invocation
    batches: int = 0     # batch files written now
    traces: str = "binned"
    interrupted: bool = False

    @property
    def steps_per_second(self) -> float | None:
        return self.steps / self.seconds if self.seconds > 0 else None

    @property
    def runs_per_second(self) -> float | None:
        return self.computed / self.seconds if self.seconds > 0 else None

    def to_dict(self) -> dict:
        return {**asdict(self), "steps_per_second": self.steps_per_second,
                "runs_per_second": self.runs_per_second}

    def text(self) -> str:
        rate = self.steps_per_second
        return (f"{self.runs} runs of study {self.study!r} in {self.out}: {self.computed} computed"
                f" ({self.recomputed} recomputed), {self.skipped} already done; "
                f"{self.steps:,} env steps in {self.seconds:.1f} s"
                + (f" ({rate:,.0f} steps/s)" if rate and self.steps else ""))


class StudyInterrupted(Exception):
    """Ctrl-C during a study; finished runs are kept. ``report`` says how far it got."""

    def __init__(self, report: RunReport):
        self.report = report
        super().__init__(
            f"interrupted: {report.skipped + report.computed} of {report.runs} runs finished and "
            f"kept in {report.out}; rerun the same command to resume")


# --------------------------------------------------------------------------- batches
def _steps(records: list[dict]) -> int:
    return sum(int(r["summary"]["steps"]) for r in records)


def _cost(config: dict) -> int:
    """A bound on the run's steps: episodes × step limit (without a limit, its cap)."""
    limit = config.get("max_steps") or config.get("step_cap") or DEFAULT_STEP_CAP
    return int(config["episodes"]) * int(limit)


def make_batches(todo: list[dict], workers: int, traces: str = "binned") -> list[list[dict]]:
    """Cut ``todo`` (in its order) into consecutive batches: about
    :data:`BATCHES_PER_WORKER` per worker, at most :data:`MAX_BATCH` runs each and, with full
    traces, at most about :data:`MAX_BATCH_TRACE_BYTES` of trace each."""
    if not todo:
        return []
    size = min(MAX_BATCH, max(1, math.ceil(len(todo) / (BATCHES_PER_WORKER * max(1, workers)))))
    batches: list[list[dict]] = []
    current: list[dict] = []
    trace_bytes = 0
    for config in todo:
        nbytes = TRACE_BYTES_PER_EPISODE * int(config["episodes"]) if traces == "full" else 0
        if current and (len(current) >= size or trace_bytes + nbytes > MAX_BATCH_TRACE_BYTES):
            batches.append(current)
            current, trace_bytes = [], 0
        current.append(config)
        trace_bytes += nbytes
    batches.append(current)
    return batches


def default_workers() -> int:
    """Every core this process may run on."""
    return available_cores()


# --------------------------------------------------------------------------- progress
def _progress_mode(progress) -> str:
    """``run_study``'s ``progress`` as a :class:`~frozenlab.progress.Progress` mode: True the
    bar, False nothing, None the bar on a terminal and plain lines elsewhere (``"auto"``), or a
    mode by name."""
    if progress is None:
        return "auto"
    if isinstance(progress, bool):
        return "bar" if progress else "off"
    if progress not in MODES:
        raise ValueError(f"progress: expected true, false, none or one of {', '.join(MODES)}, "
                         f"got {progress!r}")
    return progress


# --------------------------------------------------------------------------- the study
def run_study(study: Study, out, *, workers: int | None = None, backend: str = "local",
              address: str | None = None, progress: bool | str | None = None,
              notice: Callable[[str], None] | None = None,
              traces: str | None = None, progress_label: str = "study") -> RunReport:
    """Compute every unfinished run of ``study`` into the study directory ``out``.

    Args:
        study: a validated :class:`~frozenlab.study.config.Study` (see ``read_study``).
        out: the study directory (created if needed; refused if it holds another study or
            another runner holds its lock; a study grown by new grid values or seeds computes
            only the new runs).
        workers: processes computing (local: this one and ``workers - 1`` spawned) or CPUs of
            a local Ray (default: every core); the runs are cut into about 8 batches per
            worker (with ``address`` and no ``workers``: per CPU of the cluster).
        backend: ``"local"`` or ``"ray"``.
        address: Ray cluster address (``ray`` backend only); default: start a local Ray.
        progress: how to show the progress on stderr (:class:`frozenlab.progress.Progress`):
            True a bar, False nothing, None (the default) a bar when stderr is a terminal and
            else a plain line at each tenth of the runs or every 30 s (none in the first 2 s),
            such as ``frozenlab run: 1200/8352 runs (14%), 41 s, about 4 min left``; or a
            mode by name (``"bar"``, ``"lines"``, ``"off"``, ``"auto"``).
        notice: where one-line notices go (default: stderr), e.g. a damaged file recomputed.
        traces: ``"binned"`` (summaries, Q and binned curves) or ``"full"`` (also every
            episode's trace); default: the study's ``traces`` (``"binned"``). Runs already
            stored keep what they were stored with.
        progress_label: what the progress bar and lines are labelled with (the command line
            passes ``"frozenlab run"`` or ``"frozenlab reproduce"``).

    Raises :class:`StudyInterrupted` on Ctrl-C (finished runs kept) and
    :class:`~frozenlab.study.store.StoreError` for an unusable directory.
    """
    t0 = time.perf_counter()
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError("address: only for the ray backend")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    traces = traces if traces is not None else getattr(study, "traces", "binned")
    if traces not in TRACES:
        raise ValueError(f"traces: expected one of {', '.join(TRACES)}, got {traces!r}")
    cluster_cpus = backend == "ray" and bool(address) and workers is None
    workers = workers or default_workers()
    if backend == "ray" and address:
        _check_reachable(address)  # fail fast, before anything is written

    def _stderr_notice(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    if notice is None:
        notice = _stderr_notice
    mode = _progress_mode(progress)

    runs = study.runs
    with ResultsStore(out, study, traces) as store:
        done, damaged = store.scan(notice)
        ids = [run_id(c) for c in runs]
        todo = [c for c, rid in zip(runs, ids, strict=True) if rid not in done]
        recomputed = sum(rid in damaged for rid in ids if rid not in done)
        skipped = len(runs) - len(todo)
        todo.sort(key=_cost, reverse=True)  # longest first: a short tail, a good makespan
        report = RunReport(out=str(out), study=study.name, backend=backend, workers=workers,
                           runs=len(runs), skipped=skipped, computed=0, recomputed=recomputed,
                           steps=0, seconds=0.0, traces=traces)
        bar = Progress(progress_label, len(runs), "runs", done=skipped,
                       mode=mode if todo else "off", bar_after=0.0, rate=True)
        bar.update(skipped)  # the work starts
        models = ModelCache()  # the models of the runs this process computes
        try:
            if backend == "ray" and todo:
                _run_ray(store, todo, workers, address, traces, bar, report, cluster_cpus,
                         models)
            else:
                batches = make_batches(todo, workers, traces)
                if workers == 1 or len(batches) <= 1:  # in this process (nothing, if all done)
                    for batch in batches:
                        _here(store, batch, traces, models, bar, report)
                else:
                    _run_local(store, batches, workers, traces, models, bar, report,
                               notice)
        except KeyboardInterrupt:
            report.interrupted = True
            report.seconds = time.perf_counter() - t0
            raise StudyInterrupted(report) from None
        finally:
            bar.close()
    report.seconds = time.perf_counter() - t0
    return report


def _done(report: RunReport, bar: Progress, store: ResultsStore, records: list[dict]) -> None:
    """Write a batch's file and count its runs, as one step for Ctrl-C
    (:func:`frozenlab._ctrl_c.held`): the runs the interruption's message says are kept are the
    ones on disk."""
    with held():
        store.write(records)
        report.computed += len(records)
        report.steps += _steps(records)
        report.batches += 1
    bar.advance(len(records))


def _here(store: ResultsStore, batch: list[dict], traces: str, models: ModelCache,
          bar: Progress, report: RunReport) -> None:
    _done(report, bar, store, compute_batch(batch, traces, models=models))


def _run_local(store: ResultsStore, batches: list[list[dict]], workers: int, traces: str,
               models: ModelCache, bar: Progress, report: RunReport,
               notice: Callable[[str], None]) -> None:
    """The batches on ``workers - 1`` processes of the pool and this one: each worker kept one
    batch ahead, this process taking the shortest batches left; every batch file written
    here. Leaving by an exception cancels the batches not started; after a Ctrl-C the running
    ones are waited for and their runs kept (:func:`_stop`)."""
    procs = min(workers - 1, len(batches) - 1)
    pool = process_pool(procs, preload=PRELOAD)
    pending: set = set()
    try:
        warm_up((c for batch in batches for c in batch), models)
        queue = deque(batches)
        while queue or pending:
            while queue and len(pending) < 2 * procs:
                pending.add(pool.submit(compute_batch, queue.popleft(), traces))
            if queue:
                _here(store, queue.pop(), traces, models, bar, report)
                ready, _ = wait(pending, timeout=0)
            else:
                ready, _ = wait(pending)
            for future in ready:
                pending.discard(future)
                _done(report, bar, store, result_of(future))
    except KeyboardInterrupt:
        _stop(pool, pending, store, bar, report, notice)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _stop(pool: WorkerPool, pending: set, store: ResultsStore, bar: Progress, report: RunReport,
          notice: Callable[[str], None]) -> None:
    """After a Ctrl-C: cancel the batches not started, and wait for those the workers have
    (they ignore Ctrl-C) to keep their runs, saying so in one notice; then let the pool end
    (a worker still starting starts and ends). A second Ctrl-C at any point of this ends the
    workers at once (:meth:`~frozenlab._pool.WorkerPool.terminate`) and drops their runs.
    Every call into :mod:`concurrent.futures` here holds a Ctrl-C until it returns
    (:mod:`frozenlab._ctrl_c`), the pool's shutdown among them."""
    try:
        with held():  # cancel() fails once a batch has started
            running = {f for f in pending if not f.cancel()}
            left = sum(not f.done() for f in running)
        if left:
            notice(f"frozenlab run: stopping: waiting for the {left} "
                   f"batch{'es' if left > 1 else ''} of runs the workers have started, to keep "
                   f"them (Ctrl-C again to drop them)")
        while running:
            done, running = wait(running)
            for future in done:
                with held():
                    records = None if future.exception() is not None else future.result()
                if records is not None:
                    _done(report, bar, store, records)
        pool.shutdown(wait=True, cancel_futures=True)
    except KeyboardInterrupt:
        pool.terminate()


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) Ray address nothing listens on, at once:
    Ray's own client would retry for minutes."""
    m = re.fullmatch(r"(?:ray://)?\[?([^\[\]/]+?)\]?:(\d+)", address.strip())
    if m is None:  # "auto", "local" and the like: let Ray resolve them
        return
    host, port = m.group(1), int(m.group(2))
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(f"backend ray: cannot reach Ray at {address!r} "
                         f"({exc.strerror or exc.__class__.__name__})") from None


def _ray_task(configs: list[dict], traces: str) -> list[dict]:
    """A Ray task: :func:`~frozenlab.study.compute.compute_batch` (its two arguments only, as
    Ray's typing of a remote function counts them)."""
    return compute_batch(configs, traces)


def _run_ray(store: ResultsStore, todo: list[dict], workers: int, address: str | None,
             traces: str, bar: Progress, report: RunReport, cluster_cpus: bool,
             models: ModelCache) -> None:
    try:
        import ray
    except ModuleNotFoundError:
        raise ValueError("backend ray: Ray is not installed (pip install 'frozenlab[ray]')") \
            from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = dict(include_dashboard=False, logging_level=logging.ERROR,
                                      log_to_driver=False)
        try:
            if address:
                ray.init(address=address, **kwargs)
            else:
                ray.init(num_cpus=workers, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"at {address!r}" if address else "locally"
            raise ValueError(f"backend ray: cannot start or reach Ray {where} ({exc})") from None
        started = True
    refs = {}
    try:
        if address is None or address == "local":
            warm_up(todo, models)  # local Ray workers share this machine's numba cache
        if cluster_cpus:  # an existing cluster and no --workers: batch for all of its CPUs
            workers = max(1, int(ray.cluster_resources().get("CPU", workers)))
            report.workers = workers
        batches = make_batches(todo, workers, traces)
        task = ray.remote(num_cpus=1)(_ray_task)
        refs = {task.remote(batch, traces): batch for batch in batches}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                _done(report, bar, store, ray.get(ref))
    except BaseException:
        for ref in refs:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
