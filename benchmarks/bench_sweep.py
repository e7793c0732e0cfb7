"""Throughput of a study sweep against the speed of one kernel.

    python benchmarks/bench_sweep.py [--seeds 200] [--workers 2] [--repeats 3] [--json]

The sweep is issue 9's example: the 4x4 lake, Monte Carlo, SARSA and Q-learning, the three
environments of the report (original, reshaped, valid), 200 seeds, 3000 episodes of at most 100
steps, the built-in study's hyperparameters (γ 0.99, ε linear 1 → 0.01 over the first half, α
linear 0.5 → 0.05): 1800 runs. Each repeat runs it with ``run_study`` into a fresh directory
(worker start-up, the store's scan, writes and the summaries included) and reports runs/s and
effective environment steps per second (all runs' steps over the wall time).

The kernel's speed is measured in the same process first: ``train()`` once per (learner,
environment) at seed 0 with the same settings, steps over the time spent inside the kernel.
``ratio`` is the sweep's effective steps/s over that one-kernel speed (2 workers could reach about
2). The CPU time of this process and of the workers it spawned is printed beside the wall time:
on a machine where other work takes cores, wall time × workers exceeds it. Medians over the
repeats. A measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

STUDY = """\
name = "bench-sweep"
seeds = {seeds}
algorithms = ["mc", "sarsa", "q_learning"]
[[lakes]]
map = "4x4"
episodes = 3000
max_steps = 100
[environments]
original = {{ rewards = "original", actions = "all" }}
reshaped = {{ rewards = "reshaped", actions = "all" }}
valid    = {{ rewards = "original", actions = "valid" }}
[hyperparameters.default]
gamma = 0.99
epsilon = {{ kind = "linear", start = 1.0, end = 0.01, episodes = "50%" }}
alpha = {{ kind = "linear", start = 0.5, end = 0.05, episodes = "100%" }}
q_init = 0.0    # every key given: the runs of before, whatever the defaults
check_every = 1
"""


def kernel_steps_per_second(study) -> float:
    """Steps over kernel time of one run per cell (seed 0), in this process."""
    from frozenlab.study.config import train_kwargs
    from frozenlab.training import train

    steps = seconds = 0.0
    for cell in study.cells:
        kwargs = train_kwargs({**cell, "seed": 0})
        train(**{**kwargs, "episodes": 2})  # load the kernel
        result = train(**kwargs)
        steps += result.steps
        seconds += result.elapsed
    return steps / seconds


def _children_cpu() -> float:
    try:
        import resource
    except ImportError:  # not POSIX
        return float("nan")
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(study, workers: int) -> dict:
    from frozenlab.study.runner import run_study

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        out = Path(tmp) / "out"
        t0, cpu0, kids0 = time.perf_counter(), time.process_time(), _children_cpu()
        report = run_study(study, out, workers=workers, progress=False, notice=lambda line: None)
        seconds = time.perf_counter() - t0
        cpu = time.process_time() - cpu0 + _children_cpu() - kids0
        files = list((out / "runs").glob("*.parquet"))
        size = sum(p.stat().st_size for p in (out / "runs").iterdir())
    return {"runs": report.computed, "steps": report.steps, "seconds": seconds, "cpu": cpu,
            "files": len(files), "bytes": size}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    from frozenlab.study.config import parse_study

    study = parse_study(STUDY.format(seeds=args.seeds))
    kernel = kernel_steps_per_second(study)
    rows = [run_once(study, args.workers) for _ in range(args.repeats)]
    seconds = statistics.median(r["seconds"] for r in rows)
    runs, steps = rows[0]["runs"], statistics.median(r["steps"] for r in rows)
    result = {
        "runs": runs, "workers": args.workers, "seconds": seconds,
        "runs_per_second": runs / seconds, "steps_per_second": steps / seconds,
        "kernel_steps_per_second": kernel, "ratio": steps / seconds / kernel,
        "files": rows[0]["files"], "bytes": rows[0]["bytes"],
        "bytes_per_run": rows[0]["bytes"] / max(1, runs),
        "per_run_overhead_ms": (1000 * (seconds - steps / kernel / args.workers) / runs
                                * args.workers),
        "cpu_seconds": statistics.median(r["cpu"] for r in rows),
        "repeats": [r["seconds"] for r in rows],
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{runs} runs on {args.workers} workers, median of {args.repeats}: "
          f"{seconds:.2f} s, {result['runs_per_second']:,.0f} runs/s, "
          f"{result['steps_per_second'] / 1e6:.1f} M steps/s effective")
    print(f"one kernel: {kernel / 1e6:.1f} M steps/s; ratio {result['ratio']:.2f}x; "
          f"overhead {result['per_run_overhead_ms']:.2f} ms per run per worker")
    print(f"CPU time of this process and the workers: {result['cpu_seconds']:.2f} s "
          f"(wall × workers: {seconds * args.workers:.2f} s)")
    print(f"store: {result['files']} files, {result['bytes'] / 1e6:.1f} MB "
          f"({result['bytes_per_run']:,.0f} B per run)")
    print("repeats (s): " + ", ".join(f"{s:.2f}" for s in result["repeats"]), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
