"""Environment steps per second of each learner on the 10x10 and 4x4 lakes, with trace recording
on, next to a Gymnasium-tutorial-style baseline (FrozenLake-v1, numpy Q table, Python loop).

    python benchmarks/bench_learners.py [--episodes N] [--repeats R] [--json]

The same as ``frozenlab bench``; the work is :func:`frozenlab.bench.run_benchmark`.
"""

from __future__ import annotations

from frozenlab.bench import baseline_steps_per_second, format_table, main, run_benchmark

__all__ = ["run_benchmark", "baseline_steps_per_second", "format_table", "main"]

if __name__ == "__main__":
    raise SystemExit(main())
