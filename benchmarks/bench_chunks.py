"""What cutting ``train()``'s kernel into parts costs (issue 19).

    python benchmarks/bench_chunks.py [--repeats 7] [--json]

``train()`` runs its kernel in parts of about 0.1 s (``training.CHUNKING``), so that it can report
progress and stop on Ctrl-C. Each workload below is trained with the default parts and in one
call (``CHUNKING`` replaced by a chunking whose first part holds the whole run), one after the
other in each round; the figure is the median over the rounds of the paired ratio (parts over one
call) of the kernel's time (``result.elapsed``: the calls, and the Python between them), and of
the whole ``train()`` call. The short runs are ``frozenlab bench``'s (20,000 episodes on 10x10):
their work fits in the first part, so they are one call either way; the long ones are cut into
tens of parts.

The price of one part is measured directly too: Q-learning on 4x4 (20,000 episodes) cut into
one-episode parts against one call, (parts − one call) / parts, medians over the rounds; over the
default part's 0.1 s it bounds what the parts cost any run longer than one part.

This is a measurement, not a test: numbers depend on the machine and on what else it is doing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from frozenlab import training
from frozenlab.maps import LakeMap
from frozenlab.model import TabularModel
from frozenlab.training import Chunking, train

ONE_CALL = Chunking(first_work=1 << 62)
WORKLOADS = [  # (name, algorithm, lake, slip, episodes)
    ("bench: q_learning 10x10", "q_learning", "10x10", 0.0, 20_000),
    ("bench: mc 10x10", "mc", "10x10", 0.0, 20_000),
    ("q_learning 10x10, long", "q_learning", "10x10", 0.0, 400_000),
    ("sarsa 10x10, long", "sarsa", "10x10", 0.0, 400_000),
    ("mc 10x10, long", "mc", "10x10", 0.0, 200_000),
    ("double_q 4x4, long", "double_q", "4x4", 0.0, 1_000_000),
    ("expected_sarsa 8x8 slip 0.2", "expected_sarsa", "random8", 0.2, 40_000),
]


def _model(lake: str, slip: float) -> TabularModel:
    return TabularModel.from_lake(LakeMap.random(8, seed=0) if lake == "random8" else lake,
                                  slip=slip)


def _run(chunking: Chunking, algorithm: str, model, episodes: int) -> tuple[float, float, int]:
    training.CHUNKING = chunking
    calls = [0]

    def count(done, total):
        calls[0] += 1

    t0 = time.perf_counter()
    result = train(algorithm, model, episodes=episodes, seed=0, progress=count)
    wall = time.perf_counter() - t0
    return result.elapsed, wall, calls[0] - 1  # the first report is the start


def measure(repeats: int) -> list[dict]:
    default = training.CHUNKING
    out = []
    try:
        for name, algorithm, lake, slip, episodes in WORKLOADS:
            model = _model(lake, slip)
            train(algorithm, model, episodes=10, seed=0)  # load (or compile) the kernel
            kernel, whole, parts = [], [], 0
            for _ in range(repeats):
                one = _run(ONE_CALL, algorithm, model, episodes)
                cut = _run(default, algorithm, model, episodes)
                kernel.append(cut[0] / one[0])
                whole.append(cut[1] / one[1])
                parts = cut[2]
            out.append({"workload": name, "episodes": episodes, "parts": parts,
                        "ratio_kernel": statistics.median(kernel),
                        "ratio_train": statistics.median(whole),
                        "ratios_kernel": kernel})
    finally:
        training.CHUNKING = default
    return out


def part_price(repeats: int, episodes: int = 20_000) -> float:
    """Seconds one more kernel call costs (the call, the Python between two parts)."""
    default = training.CHUNKING
    model = TabularModel.from_lake("4x4")
    each = Chunking(first_work=1 << 62, episodes=1)
    prices = []
    try:
        train("q_learning", model, episodes=10, seed=0)
        for _ in range(repeats):
            one = _run(ONE_CALL, "q_learning", model, episodes)
            cut = _run(each, "q_learning", model, episodes)
            prices.append((cut[0] - one[0]) / (cut[2] - one[2]))
    finally:
        training.CHUNKING = default
    return statistics.median(prices)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results = measure(args.repeats)
    price = part_price(args.repeats)
    share = price / training.CHUNKING.seconds
    if args.json:
        print(json.dumps({"workloads": results, "part_seconds": price,
                          "part_share_of_default_part": share}, indent=2))
        return 0
    print(f"medians of {args.repeats} paired ratios, parts (default) over one call")
    print("| workload | episodes | parts | × one call (kernel time) | × one call (train()) |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for r in results:
        print(f"| {r['workload']} | {r['episodes']:,} | {r['parts']} | {r['ratio_kernel']:.3f} | "
              f"{r['ratio_train']:.3f} |")
    print(f"\none more part costs {price * 1e6:.1f} µs: {100 * share:.3f}% of a default part "
          f"({training.CHUNKING.seconds} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
