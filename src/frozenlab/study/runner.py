"""The runner: compute a study's unfinished runs on local worker processes or on Ray.

Each run is ``frozenlab.train(**kwargs)`` with the kwargs its config resolves to (see
:func:`frozenlab.study.config.train_kwargs`), so where it runs cannot change its result: the local
backend and Ray give bit-identical traces and Q tables.

- ``backend="local"``: a ``ProcessPoolExecutor`` of ``workers`` spawned processes (default: every
  core; ``workers=1`` runs in this process). Workers write their run files themselves. Before
  they start, the parent runs every needed kernel once on two episodes, so numba's on-disk cache
  is warm and workers load compiled kernels instead of compiling them each.
- ``backend="ray"``: one Ray task per run on the cluster at ``address`` (or a local Ray started
  with ``workers`` CPUs and stopped afterwards); tasks return their records and the driver writes
  them, so workers need no shared file system (but need frozenlab installed).

Resuming is the normal path: every run whose file is present and passes its checksum is skipped;
a corrupt one is reported and recomputed; runs are computed longest first (episodes × step limit)
so the last ones to finish are short.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from .config import Study, run_id, train_kwargs
from .store import ResultsStore, make_record, write_record

__all__ = ["run_study", "compute", "RunReport", "StudyInterrupted", "BACKENDS"]

BACKENDS = ("local", "ray")


@dataclass
class RunReport:
    """What one invocation of the runner did."""

    out: str
    study: str
    backend: str
    workers: int
    runs: int            # runs in the study (this invocation's seeds)
    skipped: int         # already finished, checksum ok
    computed: int        # computed now (including recomputed corrupt ones)
    recomputed: int      # of which were corrupt files
    steps: int           # environment steps of the runs computed now
    seconds: float       # wall time of the whole invocation
    interrupted: bool = False

    @property
    def steps_per_second(self) -> float | None:
        return self.steps / self.seconds if self.seconds > 0 else None

    def to_dict(self) -> dict:
        return {**asdict(self), "steps_per_second": self.steps_per_second}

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
def compute(config: dict) -> dict:
    """Train one run and return its store record (see :func:`frozenlab.study.store.make_record`)."""
    from ..training import train

    return make_record(config, train(**train_kwargs(config)))


def _local_task(out: str, config: dict) -> tuple[str, int]:
    record = compute(config)
    write_record(out, record)
    return record["run_id"], int(record["summary"]["steps"])


def _ray_task(config: dict) -> dict:
    return compute(config)


def _worker_init() -> None:
    """In each worker: leave Ctrl-C to the parent, and die with it (Linux: PR_SET_PDEATHSIG) so a
    killed runner leaves no orphan computing."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)


def warm_up(configs: list[dict]) -> None:
    """Run every kernel the study needs once, on two episodes, so numba compiles (or loads) it
    here and writes its cache before any worker starts."""
    seen = set()
    for config in configs:
        key = (config["algorithm"], config["slip"] > 0, config["alpha"]["kind"] == "visit_count")
        if key in seen:
            continue
        seen.add(key)
        compute({**config, "episodes": 2})


def _cost(config: dict) -> int:
    return int(config["episodes"]) * int(config["max_steps"])


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


# --------------------------------------------------------------------------- progress
class _Progress:
    """A Rich progress bar (runs done, env steps per second, time left), or nothing."""

    def __init__(self, enabled: bool, total_runs: int, total_cost: int, done: int):
        self.enabled = enabled
        self.total_runs = total_runs
        self.done = done
        self.steps = 0
        self.t0 = time.perf_counter()
        self._bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TaskProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
            TextColumn("{task.fields[runs]} runs"), TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(), TextColumn("elapsed,"), TimeRemainingColumn(),
            TextColumn("left"),
            console=Console(file=sys.stderr), transient=False)
        self._task = self._bar.add_task("study", total=max(1, total_cost),
                                        runs=self._runs(), rate="")
        self._bar.start()

    def _runs(self) -> str:
        return f"{self.done}/{self.total_runs}"

    def advance(self, cost: int, steps: int) -> None:
        self.done += 1
        self.steps += steps
        if self._bar is None:
            return
        elapsed = time.perf_counter() - self.t0
        rate = f"{self.steps / elapsed / 1e6:.1f}M steps/s" if elapsed > 0 else ""
        self._bar.update(self._task, advance=cost, runs=self._runs(), rate=rate)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


# --------------------------------------------------------------------------- the study
def run_study(study: Study, out, *, workers: int | None = None, backend: str = "local",
              address: str | None = None, progress: bool | None = None,
              notice: Callable[[str], None] | None = None) -> RunReport:
    """Compute every unfinished run of ``study`` into the study directory ``out``.

    Args:
        study: a validated :class:`~frozenlab.study.config.Study` (see ``read_study``).
        out: the study directory (created if needed; refused if it holds another study or
            another runner holds its lock).
        workers: worker processes (local) or CPUs of a local Ray (default: every core).
        backend: ``"local"`` or ``"ray"``.
        address: Ray cluster address (``ray`` backend only); default: start a local Ray.
        progress: show the progress bar (default: when stdout and stderr are terminals).
        notice: where one-line notices go (default: stderr), e.g. a corrupt file recomputed.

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
    with ResultsStore(out, study) as store:
        todo, recomputed = [], 0
        for config in runs:
            rid = run_id(config)
            state = store.check(rid)
            if state == "corrupt":
                notice(f"recomputing run {rid}: file was corrupt")
                recomputed += 1
            if state != "done":
                todo.append(config)
        skipped = len(runs) - len(todo)
        todo.sort(key=_cost, reverse=True)  # longest first: a short tail, a good makespan
        report = RunReport(out=str(out), study=study.name, backend=backend, workers=workers,
                           runs=len(runs), skipped=skipped, computed=0, recomputed=recomputed,
                           steps=0, seconds=0.0)
        bar = _Progress(bool(progress) and bool(todo), len(runs), sum(map(_cost, todo)),
                        skipped)
        try:
            if backend == "ray" and todo:
                _run_ray(store, todo, workers, address, bar, report)
            elif workers == 1 or len(todo) <= 1:  # in this process (nothing, if all are done)
                for config in todo:
                    record = compute(config)
                    store.write(record)
                    _done(report, bar, config, int(record["summary"]["steps"]))
            else:
                _run_local(store, todo, workers, bar, report)
        except KeyboardInterrupt:
            report.interrupted = True
            report.seconds = time.perf_counter() - t0
            raise StudyInterrupted(report) from None
        finally:
            bar.close()
    report.seconds = time.perf_counter() - t0
    return report


def _done(report: RunReport, bar: _Progress, config: dict, steps: int) -> None:
    report.computed += 1
    report.steps += steps
    bar.advance(_cost(config), steps)


def _run_local(store: ResultsStore, todo: list[dict], workers: int, bar: _Progress,
               report: RunReport) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    warm_up(todo)
    workers = min(workers, len(todo))
    # Workers are spawned (never forked: numba and threads) while SIGINT is ignored, so they
    # inherit "ignored" through exec and a Ctrl-C during their start-up reaches only the parent.
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    children_before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_init)
    clean = False
    try:
        try:
            pending = {pool.submit(_local_task, str(store.out), config): config
                       for config in todo}
        finally:
            if main_thread:
                signal.signal(signal.SIGINT, previous)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                config = pending.pop(fut)
                _rid, steps = fut.result()
                _done(report, bar, config, steps)
        clean = True
    finally:
        if clean:
            pool.shutdown(wait=True)
        else:  # Ctrl-C or a failed run: stop the workers now, keep what finished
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
             bar: _Progress, report: RunReport) -> None:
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
    if address is None or address == "local":
        warm_up(todo)  # local Ray workers share this machine's numba cache
    task = ray.remote(num_cpus=1)(_ray_task)
    refs = {}
    try:
        refs = {task.remote(config): config for config in todo}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                record = ray.get(ref)
                store.write(record)
                _done(report, bar, refs[ref], int(record["summary"]["steps"]))
    except BaseException:
        for ref in refs:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
