"""What a stored run costs on disk: bytes per run of the study store, binned and with full traces.

    python benchmarks/bench_store.py [--workers 2]

Stores two studies both ways (``traces = "binned"``, the default, and ``"full"``) with
``run_study`` into new directories: the sweep of ``bench_sweep.py`` (1800 runs on 4x4) and the
built-in ``common`` study (360 runs on 4x4 and 10x10). A run's bytes are its batch files'
(``runs/*.parquet``: Parquet, zstd) over the runs; the runs are cut into about 8 batches per
worker, and a batch compresses as one file, so ``workers`` changes the bytes a little. Prints a
Markdown table, then ``study.json``'s bytes per run and what a sweep of 10⁵ binned runs takes.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bench_sweep import STUDY
from frozenlab.study import builtin_study_path
from frozenlab.study.config import parse_study, read_study
from frozenlab.study.runner import run_study

SWEEP_SEEDS = 200
#: The sweep of 10⁵ runs the last line speaks of.
RUNS = 100_000


def bytes_per_run(study, traces: str, workers: int) -> tuple[float, float]:
    """The batch files' and ``study.json``'s bytes per run of ``study`` stored with ``traces``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        report = run_study(study, out, workers=workers, traces=traces, progress=False)
        runs = sum(f.stat().st_size for f in (out / "runs").glob("*.parquet"))
        return runs / report.runs, (out / "study.json").stat().st_size / report.runs


def lakes(study) -> str:
    """Each lake of ``study`` with its training length, e.g. "4x4, 3,000 episodes"."""
    cells = sorted({(len(c["map"]), c["lake"], c["episodes"]) for c in study.cells})
    return " and ".join(f"{lake}, {episodes:,} episodes" for _, lake, episodes in cells)


def kilobytes(n: float) -> str:
    return f"{n / 1000:.1f} kB" if n < 10_000 else f"{n / 1000:.0f} kB"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    studies = [("the sweep below", parse_study(STUDY.format(seeds=SWEEP_SEEDS))),
               ("the `common` study", read_study(builtin_study_path("common")))]
    print("| runs | binned (default) | full traces |")
    print("| --- | ---: | ---: |")
    binned, books = [], []
    for name, study in studies:
        label = f"{name} ({len(study.runs):,} runs: {lakes(study)})"
        (runs_binned, book), (runs_full, _) = (bytes_per_run(study, t, args.workers)
                                               for t in ("binned", "full"))
        binned.append(runs_binned)
        books.append(book)
        print(f"| {label} | {kilobytes(runs_binned)} | {kilobytes(runs_full)} |")
    print()
    print(f"`study.json` adds {min(books):,.0f}–{max(books):,.0f} bytes a run. A sweep of "
          f"{RUNS:,} binned runs is {RUNS * min(binned) / 1e6:,.0f}–"
          f"{RUNS * max(binned) / 1e6:,.0f} MB, plus {RUNS * min(books) / 1e6:,.0f}–"
          f"{RUNS * max(books) / 1e6:,.0f} MB of `study.json`.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
