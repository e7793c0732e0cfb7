"""How big a lake frozenlab handles: time to generate, build, solve and train, and memory.

    python benchmarks/bench_scale.py [--sizes 50 100 200 300]

Prints one row per size: generation, model build, value iteration (γ = 0.99), exact policy
evaluation, Q-learning speed (2000 episodes of at most 4·side steps), model bytes per
state-action, trace bytes per episode.
Medians of 3 repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time

from frozenlab import LakeMap, TabularModel, evaluate_policy, train, value_iteration
from frozenlab.training import TRACE_BYTES_PER_EPISODE


def _median_time(fn, *args, repeats=3, **kwargs):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200, 300])
    args = ap.parse_args(argv)
    train("q_learning", "4x4", episodes=10, seed=0)  # load the kernels once
    print(f"{'lake':>9} {'states':>7} {'generate':>9} {'build':>7} {'solve':>7} {'evaluate':>9} "
          f"{'train':>11} {'B/(s,a)':>8} {'B/episode':>9}")
    for n in args.sizes:
        t_gen, lake = _median_time(LakeMap.random, n, 0.25, seed=1)
        t_build, model = _median_time(TabularModel.from_lake, lake)
        t_vi, sol = _median_time(value_iteration, model, 0.99)
        t_ev, _ = _median_time(evaluate_policy, model, sol.policy, 0.99)
        t_tr, run = _median_time(train, "q_learning", model, episodes=2000, seed=0,
                                 max_steps=4 * n)
        per_sa = sum(getattr(model, k).nbytes for k in
                     ("next_state", "prob", "reward", "outcome", "n_outcomes", "valid"))
        per_sa /= model.n_states * model.n_actions
        print(f"{n:>4}x{n:<4} {model.n_states:>7} {t_gen:>8.2f}s {t_build:>6.2f}s {t_vi:>6.2f}s "
              f"{t_ev:>8.2f}s {run.steps / run.elapsed / 1e6:>6.1f} M/s {per_sa:>8.0f} "
              f"{TRACE_BYTES_PER_EPISODE:>9}")


if __name__ == "__main__":
    main()
