"""The exact greedy check's price on a slippery lake (issue 19).

    python benchmarks/bench_slippery.py [--algorithms expected_sarsa ...] [--episodes 4000]
                                        [--repeats 7] [--size 8] [--baseline OLD/src] [--json]

Issue 19's example: Expected SARSA on the random 8x8 lake ``LakeMap.random(8, seed=0)`` with slip
0.2, 4000 episodes, the default hyperparameters, seed 0 (``--size N``: the random N×N lake of
seed 0 instead; 4 is the built-in 4x4). Each learner is timed with

- ``default``: ``check_every`` None, the exact check after the episodes in which the greedy
  policy changed, while the checks have cost at most a quarter of the learning's work;
- ``every change``: ``check_every=1``, after every episode in which it changed;
- ``check_every=100``: at episodes 0, 100, 200, ... when it changed;
- ``no check``: ``check_every`` = the episodes: at the first and the last episode only,

in rounds (one run of each per round, so that a change in the machine's load falls on all of
them), and the figures are medians over the rounds of the kernel's time (``result.elapsed``, the
time of the calls that learn; the summary's exact solves afterwards are not in it). Ratios are
over ``no check``. The same variants' ratios differ from one process to the next by up to
about 15% (where the arrays fall in memory, stable within a process), so ``--processes N``
(default 5) measures in N processes, one after the other, and prints the medians over the
processes of each figure (a ratio: the median of the processes' ratios, with their range).

The price of one check in a run (``--price``, and beside the table): the learner runs one
episode per kernel call with ``check_every=100``, and each call is timed; the price is the
median, over the calls that made a check, of their time less that of a call without one of
the same number of moves (a line fitted to those), in µs and in units of work (an episode's
moves plus one, at the time a unit takes in ``no check``), beside the units the cost model
gives a check (``algorithms.arguments.solve_units``). A check every 100 episodes finds its
code and data out of the processor's caches, so it costs about twice what checks in a loop
cost; the budget counts each check at that price.

``--resolution N`` instead compares, for N seeds of each learner, ``episodes_to_correct`` (and
``correct_late``) of the default with those of checking after every change (the exact
values): how many runs agree, and the largest difference (``--gamma``, ``--alpha``,
``--epsilon``: a setting under which the runs find a correct policy; the defaults seldom do on
a slippery lake).

``--baseline OLD/src`` also times the default of another source tree (before issue 19: the
iterative check every ``episodes // 1000`` episodes) in a subprocess in each round, and prints
its median and its ratio to this tree's default.

This is a measurement, not a test: numbers depend on the machine and on what else it is doing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from frozenlab.algorithms import ALGORITHMS, canonical
from frozenlab.algorithms.arguments import band_width, solve_units
from frozenlab.maps import LakeMap
from frozenlab.model import TabularModel
from frozenlab.training import train

SLIP = 0.2


def lake_of(size: int) -> LakeMap:
    return LakeMap.builtin("4x4") if size == 4 else LakeMap.random(size, seed=0)

_OLD = """
import json, sys, time
import frozenlab
from frozenlab.maps import LakeMap
algorithm, episodes, seed, size = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
lake = LakeMap.builtin("4x4") if size == 4 else LakeMap.random(size, seed=0)
r = frozenlab.train(algorithm, lake, episodes=episodes, seed=seed, slip=0.2)
print(json.dumps({"elapsed": r.elapsed, "steps": r.steps}))
"""


def check_price(algorithm: str, size: int = 8, episodes: int = 4000, seed: int = 0,
                every: int = 100) -> float:
    """Seconds one exact check adds to the episode after which it is made, in a run checking
    every ``every`` episodes: two copies of the run go episode by episode, one kernel call an
    episode, one checking every ``every`` episodes and one only after the first and the last
    (they learn the same: a check changes nothing else); the price is the median, over the
    episodes the first checked, of the difference of the two calls' times."""
    import numpy as np

    from frozenlab.algorithms.arguments import prepare
    from frozenlab.algorithms.kernels import run
    from frozenlab.defaults import train_defaults
    from frozenlab.schedules import Schedule
    from frozenlab.step_limit import default_max_steps

    model = TabularModel.from_lake(lake_of(size), slip=SLIP)
    d = train_defaults(algorithm, episodes)
    copies = []
    for check_every in (every, episodes):
        q = np.zeros((model.n_states, model.n_actions))
        q[~model.terminal] = d["q_init"]
        env, params, books, work = prepare(
            algorithm, model, q, episodes=episodes,
            cut_length=default_max_steps(model.n_states), gamma=d["gamma"],
            epsilon=Schedule.coerce(d["epsilon"], "epsilon"),
            alpha=Schedule.coerce(d["alpha"], "alpha"), check_every=check_every)
        rng = np.random.SeedSequence(seed).generate_state(4, np.uint64)
        run(algorithm, env, params._replace(episodes=0), q, rng, books, work)
        copies.append((env, params, q, rng, books, work))
    differences = []
    for ep in range(1, episodes - 1):
        times = []
        for env, params, q, rng, books, work in copies:
            books.run[0], books.run[1] = ep if ep > 1 else 0, 1 << 62
            before = int(books.check[2])
            t0 = time.perf_counter_ns()
            run(algorithm, env, params._replace(episodes=ep + 1), q, rng, books, work)
            times.append((time.perf_counter_ns() - t0, int(books.check[2]) - before))
        (checked, n), (plain, m) = times
        if ep > 1 and n == 1 and m == 0:
            differences.append(checked - plain)
    return float(np.median(differences)) * 1e-9


def _variants(episodes: int) -> dict[str, int | None]:
    return {"default": None, "every change": 1, "check_every=100": 100, "no check": episodes}


def measure(algorithm: str, episodes: int, repeats: int, seed: int, baseline: str | None,
            size: int = 8) -> dict:
    model = TabularModel.from_lake(lake_of(size), slip=SLIP)
    variants = _variants(episodes)
    train(algorithm, model, episodes=20, seed=seed)  # load (or compile) the kernel
    times: dict[str, list[float]] = {name: [] for name in variants}
    checks: dict[str, int | None] = {}
    steps = 0
    old: list[float] = []
    for _ in range(repeats):
        for name, every in variants.items():
            result = train(algorithm, model, episodes=episodes, seed=seed, check_every=every)
            times[name].append(result.elapsed)
            checks[name] = result.greedy_checks
            steps = result.steps
        if baseline:
            env = {**os.environ, "PYTHONPATH": baseline}
            done = subprocess.run([sys.executable, "-c", _OLD, algorithm, str(episodes),
                                   str(seed), str(size)], capture_output=True, text=True,
                                  env=env, check=True)
            old.append(json.loads(done.stdout.strip().splitlines()[-1])["elapsed"])
    median = {name: statistics.median(t) for name, t in times.items()}
    none = median["no check"]
    units = steps + episodes
    price = check_price(algorithm, size, episodes, seed)
    out = {
        "algorithm": algorithm, "size": size, "episodes": episodes, "repeats": repeats,
        "steps": steps,
        "seconds": median, "checks": checks,
        "ratio": {name: median[name] / none for name in variants},
        "check_seconds": price, "check_units": price / (none / units),
        "check_units_model": solve_units(model.n_states, band_width(model),
                                         model.max_outcomes),
    }
    if baseline:
        out["baseline"] = {"src": baseline, "seconds": statistics.median(old),
                           "ratio_to_default": statistics.median(old) / median["default"]}
    return out


def resolution(algorithm: str, episodes: int, seeds: int, size: int = 8, **hyper) -> dict:
    """``episodes_to_correct`` and ``correct_late`` of the default against checking every
    change, over ``seeds`` seeds (``hyper``: ``train()``'s γ, α, ε, if given)."""
    model = TabularModel.from_lake(lake_of(size), slip=SLIP)
    same = found = 0
    largest, late = 0, 0.0
    checks = []
    for seed in range(seeds):
        a = train(algorithm, model, episodes=episodes, seed=seed, **hyper)
        b = train(algorithm, model, episodes=episodes, seed=seed, check_every=1, **hyper)
        sa, sb = a.summary(), b.summary()
        x, y = sa["episodes_to_correct"], sb["episodes_to_correct"]
        same += x == y
        found += y is not None
        if x is not None and y is not None:
            largest = max(largest, abs(x - y))
        elif x != y:
            largest = max(largest, episodes)
        late = max(late, abs(sa["correct_late"] - sb["correct_late"]))
        checks.append((a.greedy_checks, b.greedy_checks))
    return {"algorithm": algorithm, "size": size, "episodes": episodes, "seeds": seeds,
            "same_episodes_to_correct": same, "found_correct": found,
            "largest_difference": largest, "largest_correct_late_difference": late,
            "checks": checks}


def in_processes(argv: list[str], processes: int) -> list[dict]:
    """This benchmark run ``processes`` times in processes of their own (``argv`` and
    ``--json``), combined: per learner the medians over the processes of the seconds, of each
    ratio and of the check's price, and each ratio's range."""
    runs = []
    for _ in range(processes):
        done = subprocess.run([sys.executable, __file__, *argv, "--processes", "1", "--json"],
                              capture_output=True, text=True, check=True)
        runs.append(json.loads(done.stdout))
    combined = []
    for i, first in enumerate(runs[0]):
        each = [run[i] for run in runs]
        out = dict(first)
        out["processes"] = processes
        out["seconds"] = {k: statistics.median(r["seconds"][k] for r in each)
                          for k in first["seconds"]}
        out["ratio"] = {k: statistics.median(r["ratio"][k] for r in each) for k in first["ratio"]}
        out["ratio_range"] = {k: (min(r["ratio"][k] for r in each),
                                  max(r["ratio"][k] for r in each)) for k in first["ratio"]}
        for key in ("check_seconds", "check_units"):
            out[key] = statistics.median(r[key] for r in each)
        if "baseline" in first:
            out["baseline"] = dict(first["baseline"])
            for key in ("seconds", "ratio_to_default"):
                out["baseline"][key] = statistics.median(r["baseline"][key] for r in each)
        combined.append(out)
    return combined


def text(results: list[dict]) -> str:
    size = results[0]["size"]
    name = "the 4x4 lake" if size == 4 else f"random {size}x{size} lake (LakeMap.random({size}, " \
        "seed=0))"
    lines = [f"{name}, slip {SLIP}, "
             f"{results[0]['episodes']:,} episodes, seed 0, default hyperparameters; medians of "
             f"{results[0]['repeats']} rounds" + (
                 f" in each of {results[0]['processes']} processes, medians over them"
                 if results[0].get("processes", 1) > 1 else "") + ", kernel time", "",
             "| learner | check | seconds | × no check | exact checks |",
             "| --- | --- | ---: | ---: | ---: |"]
    for r in results:
        for name, seconds in r["seconds"].items():
            ratio = f"{r['ratio'][name]:.2f}"
            if "ratio_range" in r and name != "no check":
                lo, hi = r["ratio_range"][name]
                ratio += f" ({lo:.2f}–{hi:.2f})"
            lines.append(f"| {r['algorithm']} | {name} | {seconds:.3f} | {ratio} | "
                         f"{r['checks'][name]:,} |")
        if "baseline" in r:
            b = r["baseline"]
            lines.append(f"| {r['algorithm']} | default of {b['src']} | {b['seconds']:.3f} | "
                         f"{b['seconds'] / r['seconds']['no check']:.2f} | |")
    lines.append("")
    for r in results:
        line = (f"{r['algorithm']}: a check in a run costs about {r['check_seconds'] * 1e6:.1f} "
                f"µs, {r['check_units']:,.0f} units of work (the cost model: "
                f"{r['check_units_model']:,})")
        if "baseline" in r:
            line += f"; the baseline's default took {r['baseline']['ratio_to_default']:,.1f}x " \
                    "this default's time"
        lines.append(line)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithms", nargs="*", default=["expected_sarsa"],
                        help=f"learners (any of {', '.join(ALGORITHMS)}, or 'all')")
    parser.add_argument("--episodes", type=int, default=4000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=8, help="the random NxN lake (4: 4x4)")
    parser.add_argument("--baseline", default=None, help="another tree's src, timed alike")
    parser.add_argument("--price", action="store_true",
                        help="only the price of a check in a run, in µs")
    parser.add_argument("--resolution", type=int, default=0, metavar="SEEDS",
                        help="compare episodes_to_correct with checking every change instead")
    parser.add_argument("--gamma", type=float, default=None, help="with --resolution")
    parser.add_argument("--alpha", default=None, help="with --resolution")
    parser.add_argument("--epsilon", default=None, help="with --resolution")
    parser.add_argument("--processes", type=int, default=5,
                        help="measure in this many processes and combine (default 5)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    algorithms = list(ALGORITHMS) if args.algorithms == ["all"] else \
        [canonical(a) for a in args.algorithms]
    t0 = time.perf_counter()
    if args.price:
        model = TabularModel.from_lake(lake_of(args.size), slip=SLIP)
        units = solve_units(model.n_states, band_width(model), model.max_outcomes)
        for a in algorithms:
            prices = [check_price(a, args.size, args.episodes, args.seed)
                      for _ in range(args.repeats)]
            print(f"{a} ({args.size}x{args.size}): a check in a run costs "
                  f"{statistics.median(prices) * 1e6:.1f} µs (median of {args.repeats}; "
                  f"{min(prices) * 1e6:.1f}-{max(prices) * 1e6:.1f}); the cost model: "
                  f"{units:,} units")
        return 0
    if args.resolution:
        hyper = {k: v for k, v in (("gamma", args.gamma), ("alpha", args.alpha),
                                   ("epsilon", args.epsilon)) if v is not None}
        found = [resolution(a, args.episodes, args.resolution, args.size, **hyper)
                 for a in algorithms]
        if args.json:
            print(json.dumps(found, indent=2))
            return 0
        for r in found:
            default = sum(c for c, _ in r["checks"])
            every = sum(c for _, c in r["checks"])
            print(f"{r['algorithm']} ({r['size']}x{r['size']}, {r['episodes']:,} episodes): "
                  f"episodes_to_correct the same in {r['same_episodes_to_correct']} of "
                  f"{r['seeds']} seeds ({r['found_correct']} found a correct policy), largest "
                  f"difference {r['largest_difference']:,} episodes; correct_late within "
                  f"{r['largest_correct_late_difference']:.4f}; checks {default:,} against "
                  f"{every:,}")
        return 0
    if args.processes > 1:
        forward = ["--algorithms", *algorithms, "--episodes", str(args.episodes), "--repeats",
                   str(args.repeats), "--seed", str(args.seed), "--size", str(args.size)]
        if args.baseline:
            forward += ["--baseline", args.baseline]
        results = in_processes(forward, args.processes)
    else:
        results = [measure(a, args.episodes, args.repeats, args.seed, args.baseline, args.size)
                   for a in algorithms]
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(text(results))
        print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
