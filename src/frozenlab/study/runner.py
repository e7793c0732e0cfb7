"""The runner: compute a study's unfinished runs in batches, on local processes or on Ray.

Each run is ``frozenlab.train(**kwargs)`` with the kwargs its config resolves to (see
:func:`frozenlab.study.config.train_kwargs`), on a model built once per (lake, environment) in
each process (:func:`compute_result`), so where and with what it runs cannot change its result:
the local backend and Ray give bit-identical traces, Q tables and summaries.

- Unfinished runs go longest first (episodes × step limit) and are cut into batches
  (:func:`make_batches`): about 8 per worker, at most 1000 runs each (fewer with full traces,
  so a batch stays well under 64 MB in memory). A batch is one task and one Parquet file.
- ``backend="local"``: with ``workers`` W ≥ 2, W − 1 spawned processes plus this process
  compute the batches (this one starts at once, while the others import); each writes its own
  batch files. Before the pool gets work, this process runs every needed kernel on two
  episodes, so numba's on-disk cache is warm and the workers load compiled kernels instead of
  compiling them each. ``workers=1`` runs everything here.
- ``backend="ray"``: one Ray task per batch on the cluster at ``address`` (or a local Ray
  started with ``workers`` CPUs and stopped afterwards); tasks return their records and the
  driver writes them, so workers need no shared file system (but need frozenlab installed).

Resuming is the normal path: every run found in a batch file that passes its checksums is
skipped; a damaged file is reported, deleted and its runs recomputed.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Generator
from dataclasses import asdict, dataclass
from typing import Any

from .._system import available_cores
from .config import Study, run_id, train_kwargs
from .store import TRACES, ResultsStore, make_record, write_batch

__all__ = ["run_study", "compute", "compute_result", "compute_results", "make_batches",
           "RunReport", "StudyInterrupted", "BACKENDS"]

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


# --------------------------------------------------------------------------- one run
#: Models built in this process, per (map, rewards, actions, slip): a worker builds each once.
_MODELS: OrderedDict[tuple, Any] = OrderedDict()
_MODEL_CACHE_SIZE = 64


def _model_key(config: dict) -> tuple:
    rewards = config["rewards"]
    return (tuple(config["map"]), tuple(rewards) if isinstance(rewards, list) else rewards,
            config["actions"], float(config["slip"]))


def compute_result(config: dict):
    """Train one run: ``train(**train_kwargs(config))`` on this process's cached model of the
    run's lake and environment (built once per (map, rewards, actions, slip): the same arrays
    ``train`` would build; the model also keeps the ground truth its summaries need, see
    :mod:`frozenlab.planning`)."""
    from ..model import TabularModel
    from ..training import train

    key = _model_key(config)
    model = _MODELS.get(key)
    if model is None:
        kwargs = train_kwargs(config)
        model = TabularModel.from_lake(kwargs["env"], rewards=kwargs["rewards"],
                                       actions=kwargs["actions"], slip=kwargs["slip"])
        _MODELS[key] = model
        while len(_MODELS) > _MODEL_CACHE_SIZE:
            _MODELS.popitem(last=False)
    else:
        _MODELS.move_to_end(key)
        kwargs = train_kwargs({**config, "map": model.lake})  # the parsed map, not the rows
    kwargs["env"] = model
    return train(**kwargs)


def compute(config: dict, traces: str = "binned") -> dict:
    """Train one run and return its store record (see :func:`frozenlab.study.store.make_record`)."""
    return make_record(config, compute_result(config), traces)


def _steps(records: list[dict]) -> int:
    return sum(int(r["summary"]["steps"]) for r in records)


def _local_task(out: str, configs: list[dict], traces: str) -> tuple[int, int]:
    records = [compute(config, traces) for config in configs]
    write_batch(out, records)
    return len(records), _steps(records)


def _ray_task(configs: list[dict], traces: str) -> list[dict]:
    return [compute(config, traces) for config in configs]


def _worker_init() -> None:
    """In each worker: leave Ctrl-C to the parent, die with it (Linux: PR_SET_PDEATHSIG) so a
    killed runner leaves no orphan computing, and import what the tasks need now, while the
    parent is still warming up."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)
    import pyarrow.parquet  # noqa: F401

    from .. import training  # noqa: F401


def _ping() -> int:
    return os.getpid()


def warm_up(configs: list[dict]) -> None:
    """Run every kernel the study needs once, on two episodes, so numba compiles (or loads) it
    here and writes its cache before any worker needs it."""
    seen = set()
    for config in configs:
        key = (config["algorithm"], config["slip"] > 0, config["alpha"]["kind"] == "visit_count")
        if key in seen:
            continue
        seen.add(key)
        compute_result({**config, "episodes": 2})


def _cost(config: dict) -> int:
    """A bound on the run's steps: episodes × step limit (without a limit, its cap)."""
    limit = config.get("max_steps") or config.get("step_cap") or 100_000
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
        nbytes = 13 * int(config["episodes"]) if traces == "full" else 0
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
class _Progress:
    """A Rich progress bar: runs done out of the total, runs per second, time left; or nothing."""

    def __init__(self, enabled: bool, total_runs: int, done: int):
        self.total_runs = total_runs
        self.done = done
        self.start_done = done
        self.t0 = time.perf_counter()
        self._bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("runs,"), TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
            TextColumn("elapsed,"), TimeRemainingColumn(), TextColumn("left"),
            console=Console(file=sys.stderr), transient=False)
        self._task = self._bar.add_task("study", total=max(1, total_runs), completed=done,
                                        rate="")
        self._bar.start()

    def advance(self, runs: int) -> None:
        self.done += runs
        if self._bar is None:
            return
        elapsed = time.perf_counter() - self.t0
        new = self.done - self.start_done
        rate = f"{new / elapsed:,.0f} runs/s," if elapsed > 0 else ""
        self._bar.update(self._task, advance=runs, rate=rate)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


# --------------------------------------------------------------------------- the study
def run_study(study: Study, out, *, workers: int | None = None, backend: str = "local",
              address: str | None = None, progress: bool | None = None,
              notice: Callable[[str], None] | None = None,
              traces: str | None = None) -> RunReport:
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
        progress: show the progress bar (default: when stdout and stderr are terminals).
        notice: where one-line notices go (default: stderr), e.g. a damaged file recomputed.
        traces: ``"binned"`` (summaries, Q and binned curves) or ``"full"`` (also every
            episode's trace); default: the study's ``traces`` (``"binned"``). Runs already
            stored keep what they were stored with.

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
    if progress is None:
        progress = sys.stdout.isatty() and sys.stderr.isatty()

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
        bar = _Progress(bool(progress) and bool(todo), len(runs), skipped)
        try:
            if backend == "ray" and todo:
                _run_ray(store, todo, workers, address, traces, bar, report, cluster_cpus)
            else:
                batches = make_batches(todo, workers, traces)
                if workers == 1 or len(batches) <= 1:  # in this process (nothing, if all done)
                    for batch in batches:
                        _here(store, batch, traces, bar, report)
                else:
                    _run_local(store, batches, workers, traces, bar, report)
        except KeyboardInterrupt:
            report.interrupted = True
            report.seconds = time.perf_counter() - t0
            raise StudyInterrupted(report) from None
        finally:
            bar.close()
    report.seconds = time.perf_counter() - t0
    return report


def _done(report: RunReport, bar: _Progress, runs: int, steps: int) -> None:
    report.computed += runs
    report.steps += steps
    report.batches += 1
    bar.advance(runs)


def _here(store: ResultsStore, batch: list[dict], traces: str, bar: _Progress,
          report: RunReport) -> None:
    records = [compute(config, traces) for config in batch]
    store.write(records)
    _done(report, bar, len(records), _steps(records))


@contextlib.contextmanager
def _pool(procs: int):
    """``procs`` spawned worker processes (:func:`_worker_init`), as a
    ``ProcessPoolExecutor``: never forked (numba and threads), and started while SIGINT is
    ignored, so they inherit "ignored" through exec and a Ctrl-C during their start-up reaches
    only this process. Leaving the block normally waits for their tasks; leaving it by an
    exception (Ctrl-C, a failed task) stops them at once."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    try:
        children_before = set(multiprocessing.active_children())
        pool = ProcessPoolExecutor(max_workers=procs,
                                   mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_init)
        pings = [pool.submit(_ping) for _ in range(procs)]  # start them importing now
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
    clean = False
    try:
        yield pool
        for ping in pings:
            ping.result()
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:  # stop the workers now
            # The pool's workers are the child processes started since it was made (the
            # executor has no public call that kills its workers before Python 3.14's
            # kill_workers()); each is a multiprocessing.Process, killed and joined by its own
            # handle, so a pid reused after a worker was reaped is never signalled.
            processes = [p for p in multiprocessing.active_children()
                         if p not in children_before]
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in processes:
                with contextlib.suppress(Exception):
                    proc.kill()
            for proc in processes:
                with contextlib.suppress(Exception):
                    proc.join(5)


def _run_local(store: ResultsStore, batches: list[list[dict]], workers: int, traces: str,
               bar: _Progress, report: RunReport) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    procs = min(workers - 1, len(batches) - 1)
    with _pool(procs) as pool:
        warm_up([c for batch in batches for c in batch])
        queue = deque(batches)
        pending: dict = {}
        out = str(store.out)
        while queue or pending:
            # keep each worker one batch ahead; this process takes the shortest batches left
            while queue and len(pending) < 2 * procs:
                batch = queue.popleft()
                pending[pool.submit(_local_task, out, batch, traces)] = batch
            if queue:
                _here(store, queue.pop(), traces, bar, report)
                ready = [f for f in pending if f.done()]
            else:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in ready:
                pending.pop(fut)
                runs, steps = fut.result()
                _done(report, bar, runs, steps)


def compute_results(configs: list[dict], workers: int = 1) -> Generator:
    """:func:`compute_result` of each config, in their order: here with ``workers`` 1 (or one
    config), else on ``min(workers, len(configs))`` spawned processes while this one waits (a
    run's result does not depend on where it ran; the kernels are compiled or loaded here
    first, as :func:`run_study` does). Closing the iterator early, or an error, stops the
    workers at once."""
    if workers <= 1 or len(configs) <= 1:
        for config in configs:
            yield compute_result(config)
        return
    with _pool(min(workers, len(configs))) as pool:
        warm_up(configs)  # compiled here once (or loaded), while the workers import
        futures = [pool.submit(compute_result, config) for config in configs]
        for future in futures:
            yield future.result()


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) Ray address nothing listens on, at once:
    Ray's own client would retry for minutes."""
    import re
    import socket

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


def _run_ray(store: ResultsStore, todo: list[dict], workers: int, address: str | None,
             traces: str, bar: _Progress, report: RunReport, cluster_cpus: bool = False) -> None:
    import logging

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
            warm_up(todo)  # local Ray workers share this machine's numba cache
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
                records = ray.get(ref)
                store.write(records)
                _done(report, bar, len(records), _steps(records))
    except BaseException:
        for ref in refs:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
