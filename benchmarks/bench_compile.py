"""How long the first use of a learner takes: numba compiling its kernel, or loading it from the
cache on disk.

    python benchmarks/bench_compile.py [--repeats 3]

Each measurement is a new Python process that imports frozenlab and then times ``train()`` of
two episodes on the 10x10 lake for each learner of the row, one after the other: the first call
of a kernel compiles it, or loads it from numba's cache. "compile" runs with an empty cache
(``NUMBA_CACHE_DIR`` a new temporary folder), "load" in another process with the cache that
compile left. Rows: each learner alone, the three that ``frozenlab reproduce`` uses, all five.
Prints the medians of ``repeats`` such pairs of processes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from frozenlab.algorithms import ALGORITHMS, LABELS

#: What each process runs: the learners given, timed together after the import.
CHILD = """
import json, sys, time
from frozenlab import train
t0 = time.perf_counter()
for algorithm in sys.argv[1].split(","):
    train(algorithm, "10x10", episodes=2, seed=0)
print(json.dumps(time.perf_counter() - t0))
"""

#: The learners of the built-in study (src/frozenlab/study/report.toml).
REPRODUCE = ("mc", "sarsa", "q_learning")


def first_use(algorithms: tuple[str, ...], cache: str) -> float:
    """Seconds of the learners' first ``train()`` calls in a new process using ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    done = subprocess.run([sys.executable, "-c", CHILD, ",".join(algorithms)], env=env,
                          check=True, capture_output=True, text=True)
    return float(json.loads(done.stdout.strip().splitlines()[-1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f"--repeats: expected at least 1, got {args.repeats}")
    rows = [(LABELS[a], (a,)) for a in ALGORITHMS]
    rows += [("the three of frozenlab reproduce", REPRODUCE), ("all five", tuple(ALGORITHMS))]
    width = max(len(label) for label, _ in rows)
    print(f"{'first use (10x10)':<{width}} {'compile':>8} {'load':>6}")
    for label, algorithms in rows:
        compiled, loaded = [], []
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as cache:
                compiled.append(first_use(algorithms, cache))
                loaded.append(first_use(algorithms, cache))
        print(f"{label:<{width}} {statistics.median(compiled):>7.1f}s "
              f"{statistics.median(loaded):>5.2f}s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
