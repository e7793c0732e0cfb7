"""The evidence for the defaults of ``frozenlab.train``: a small sweep of candidate rules.

    python benchmarks/defaults_evidence.py [--seeds 10] [--workers 1] [--candidates A,B]
                                           [--algorithms sarsa,q_learning] [--json FILE]
                                           [--first-seed 0] [--lengths 3000,20000]
    python benchmarks/defaults_evidence.py --mc-probe [--seeds 3]
    python benchmarks/defaults_evidence.py --slippery [--seeds 10] [--workers 2]

Each candidate is a rule that gives γ, ε, α and the initial value of Q from the number of
training episodes N. Every candidate trains every learner on both built-in lakes (4x4 for 3000
episodes, 10x10 for 20 000, the calibration sweep's shorter lengths) in the three environments
of the report (``original``: rewards +1/-1/0, all actions; ``reshaped``: +10/-1/-0.01 a step;
``valid``: the original reward, only the actions that stay on the lake), with seeds 0 … n-1 and
the default step limit. A run counts when its final greedy policy is correct
(``summary()["found_correct"]``: it reaches the goal, and has since some episode up to the end).

The table printed has one row per (candidate, learner), one column per (lake, environment),
each cell the number of seeds with a correct policy; the last column is the worst cell. The
chosen defaults (:func:`frozenlab.defaults.train_defaults`) are the candidate
``chosen``; docs/defaults.md holds the command and its output. A measurement, not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor

LAKES = {"4x4": 3000, "10x10": 20_000}
ENVIRONMENTS = {"original": ("original", "all"), "reshaped": ("reshaped", "all"),
                "valid": ("original", "valid")}
TD = ["sarsa", "q_learning", "expected_sarsa", "double_q"]


def _linear_eps(share: float):
    return lambda n: f"linear:1:0.01:{max(1, int(n * share))}"


def _linear_alpha(n: int) -> str:
    return f"linear:0.5:0.05:{max(1, n)}"


#: name → (γ, ε of N, α of N, q_init). "today" is the rule before this sweep.
CANDIDATES = {
    "today": (0.99, _linear_eps(0.5), _linear_alpha, 0.0),
    "today_q1": (0.99, _linear_eps(0.5), _linear_alpha, 1.0),
    "eps10": (0.99, _linear_eps(0.1), _linear_alpha, 0.0),
    "a0.2": (0.99, _linear_eps(0.5), lambda n: "0.2", 0.0),
    "a0.2_q1": (0.99, _linear_eps(0.5), lambda n: "0.2", 1.0),
    "a0.1_q1": (0.99, _linear_eps(0.5), lambda n: "0.1", 1.0),
    "a0.5_q1": (0.99, _linear_eps(0.5), lambda n: "0.5", 1.0),
    "eps10_a0.2_q1": (0.99, _linear_eps(0.1), lambda n: "0.2", 1.0),
    "g1_a0.2_q1": (1.0, _linear_eps(0.5), lambda n: "0.2", 1.0),
    "g999_a0.2_q1": (0.999, _linear_eps(0.5), lambda n: "0.2", 1.0),
    "eps25_a0.1_q1": (0.99, _linear_eps(0.25), lambda n: "0.1", 1.0),
    "eps10_a0.1_q1": (0.99, _linear_eps(0.1), lambda n: "0.1", 1.0),
    "a0.05_q1": (0.99, _linear_eps(0.5), lambda n: "0.05", 1.0),
    "g999_a0.1_q1": (0.999, _linear_eps(0.5), lambda n: "0.1", 1.0),
    "g999_eps10_a0.1_q1": (0.999, _linear_eps(0.1), lambda n: "0.1", 1.0),
    "g999_eps25_a0.1_q1": (0.999, _linear_eps(0.25), lambda n: "0.1", 1.0),
    "g999_eps10_a0.2_q1": (0.999, _linear_eps(0.1), lambda n: "0.2", 1.0),
    "a0.05_q1_cap10k": (0.99, lambda n: f"linear:1:0.01:{max(1, min(n // 2, 10_000))}",
                        lambda n: "0.05", 1.0),
}


def hyperparameters(candidate: str, episodes: int) -> dict:
    """The keyword arguments of ``train`` that candidate ``candidate`` gives for ``episodes``;
    ``chosen`` is :func:`frozenlab.defaults.train_defaults` itself."""
    if candidate == "chosen":
        from frozenlab.defaults import train_defaults

        return train_defaults("sarsa", episodes)
    gamma, eps, alpha, q_init = CANDIDATES[candidate]
    return {"gamma": gamma, "epsilon": eps(episodes), "alpha": alpha(episodes),
            "q_init": q_init}


def one_run(job: tuple) -> tuple:
    """``(job, found_correct, ratio_reaching)`` of one training run
    ``job = (candidate, algorithm, lake, environment, seed, episodes)``."""
    from frozenlab import train

    candidate, algorithm, lake, environment, seed, episodes = job
    rewards, actions = ENVIRONMENTS[environment]
    hp = hyperparameters(candidate, episodes)
    summary = train(algorithm, lake, episodes=episodes, seed=seed, rewards=rewards,
                    actions=actions, **hp).summary()
    return job, bool(summary["found_correct"]), float(summary["ratio_reaching"])


def sweep(candidates, algorithms, seeds: int, workers: int, first_seed: int = 0,
          lengths: dict | None = None) -> dict:
    """``{(candidate, algorithm, lake, environment): [found_correct per seed]}`` over seeds
    ``first_seed`` … ``first_seed + seeds - 1``, each lake trained for ``lengths[lake]``
    episodes (default :data:`LAKES`)."""
    lengths = LAKES if lengths is None else lengths
    jobs = [(c, a, lake, env, s, lengths[lake]) for c in candidates for a in algorithms
            for lake in LAKES for env in ENVIRONMENTS
            for s in range(first_seed, first_seed + seeds)]
    out: dict = {}
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(one_run, jobs, chunksize=8))
    else:
        results = [one_run(j) for j in jobs]
    for (c, a, lake, env, _seed, _n), found, _ in sorted(results):
        out.setdefault((c, a, lake, env), []).append(found)
    return out


def table(results: dict, candidates, algorithms, seeds: int) -> str:
    """The Markdown table described in the module docstring."""
    cols = [(lake, env) for lake in LAKES for env in ENVIRONMENTS]
    head = ["candidate", "learner"] + [f"{lake} {env}" for lake, env in cols] + ["worst"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * 2 + " ---: |" * (len(cols) + 1)]
    for c in candidates:
        for a in algorithms:
            counts = [sum(results[(c, a, lake, env)]) for lake, env in cols]
            lines.append("| " + " | ".join([c, a] + [str(k) for k in counts] +
                                           [f"{min(counts)}/{seeds}"]) + " |")
    return "\n".join(lines)


def mc_probe(seeds: int, lengths=(20_000, 100_000)) -> str:
    """Monte Carlo on the 10x10 lake, original reward: the seeds with a correct policy and the
    mean ratio of reaching for each of 36 settings (γ 0.9/0.99/1; ε linear over 50% or 10%,
    0.1, exponential 0.9995; α 0.05 with Q starting at 1, visit count, linear 0.5 → 0.05) at
    each length, as a Markdown table."""
    from frozenlab import train

    lines = ["| episodes | γ | ε | α, q_init | correct | mean ratio of reaching |",
             "| ---: | ---: | --- | --- | ---: | ---: |"]
    for n in lengths:
        for gamma in (0.9, 0.99, 1.0):
            for eps in (f"linear:1:0.01:{n // 2}", f"linear:1:0.01:{n // 10}", "0.1",
                        "exponential:1:0.9995:0.01"):
                for alpha, q_init in (("0.05", 1.0), ("visit_count", 0.0),
                                      (f"linear:0.5:0.05:{n}", 0.0)):
                    runs = [train("mc", "10x10", episodes=n, seed=s, gamma=gamma, epsilon=eps,
                                  alpha=alpha, q_init=q_init).summary() for s in range(seeds)]
                    found = sum(bool(r["found_correct"]) for r in runs)
                    reach = sum(r["ratio_reaching"] for r in runs) / seeds
                    lines.append(f"| {n:,} | {gamma:g} | {eps} | {alpha}, {q_init:g} | "
                                 f"{found}/{seeds} | {reach:.4f} |")
    return "\n".join(lines)


#: The slippery lakes of ``--slippery``, as (map, slip, episodes): Gymnasium's slipperiness
#: (``is_slippery``: the intended move a third of the time, so slip 2/3) and a lighter 0.2, on
#: 4x4 and Gymnasium's 8x8, at ``frozenlab train``'s default length and at a longer one.
SLIPPERY = [("4x4", 0.2, 3000), ("4x4", 0.2, 20_000), ("4x4", 2 / 3, 3000),
            ("8x8", 0.2, 20_000), ("8x8", 0.2, 100_000), ("8x8", 2 / 3, 20_000)]
ALL = ["mc", *TD]


def one_slippery_run(job: tuple) -> tuple:
    """``(job, pct_of_optimal_value, share of cut episodes)`` of one run of the chosen
    defaults, ``job = (algorithm, map, slip, episodes, seed)``."""
    from frozenlab import train
    from frozenlab.defaults import train_defaults

    algorithm, lake, slip, episodes, seed = job
    summary = train(algorithm, lake, episodes=episodes, seed=seed, slip=slip,
                    **train_defaults(algorithm, episodes)).summary()
    return job, float(summary["pct_of_optimal_value"]), summary["episodes_cut"] / episodes


def slippery(seeds: int, workers: int) -> str:
    """The chosen defaults on the :data:`SLIPPERY` lakes, every learner, seeds 0 … n-1: per
    (lake, slip, episodes) and learner, the value of the start under the final greedy policy
    as a percentage of the optimal value (γ 0.99, the original reward: what the learners
    maximise; median over the seeds, and the lowest), and the seeds at 90% or more, as a
    Markdown table."""
    import statistics

    jobs = [(a, lake, slip, n, s) for lake, slip, n in SLIPPERY for a in ALL
            for s in range(seeds)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(one_slippery_run, jobs, chunksize=4))
    else:
        results = [one_slippery_run(j) for j in jobs]
    pct: dict = {}
    for (a, lake, slip, n, _s), p, _cut in results:
        pct.setdefault((lake, slip, n), {}).setdefault(a, []).append(p)
    head = ["lake", "slip", "episodes", *ALL]
    lines = ["| " + " | ".join(head) + " |", "| --- | ---: | ---: |" + " ---: |" * len(ALL)]
    for lake, slip, n in SLIPPERY:
        cells = []
        for a in ALL:
            v = pct[(lake, slip, n)][a]
            cells.append(f"{statistics.median(v):.1f} ({min(v):.1f}; "
                         f"{sum(x >= 90 for x in v)}/{len(v)})")
        lines.append(f"| {lake} | {slip:.3g} | {n:,} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--candidates", default=",".join([*CANDIDATES, "chosen"]))
    p.add_argument("--algorithms", default=",".join(TD))
    p.add_argument("--first-seed", type=int, default=0, help="seeds start here (default 0)")
    p.add_argument("--lengths", default="3000,20000",
                   help="episodes on 4x4 and on 10x10 (default 3000,20000)")
    p.add_argument("--json", default=None, help="also write the per-seed results here")
    p.add_argument("--mc-probe", action="store_true",
                   help="instead: Monte Carlo on 10x10 over 36 settings (see mc_probe)")
    p.add_argument("--slippery", action="store_true",
                   help="instead: the chosen defaults on slippery lakes (see slippery)")
    args = p.parse_args(argv)
    if args.slippery:
        t0 = time.perf_counter()
        print(slippery(args.seeds, args.workers))
        print(f"\n{len(SLIPPERY) * len(ALL) * args.seeds} runs, "
              f"{time.perf_counter() - t0:.0f} s", file=sys.stderr)
        return 0
    if args.mc_probe:
        print(mc_probe(args.seeds))
        return 0
    candidates = [c for c in args.candidates.split(",") if c]
    unknown = [c for c in candidates if c not in CANDIDATES and c != "chosen"]
    if unknown:
        p.error(f"--candidates: unknown {', '.join(unknown)}, expected some of "
                f"{', '.join([*CANDIDATES, 'chosen'])}")
    if args.seeds < 1:
        p.error(f"--seeds: expected an integer >= 1, got {args.seeds}")
    try:
        lengths = dict(zip(LAKES, (int(v) for v in args.lengths.split(",")), strict=True))
    except ValueError:
        p.error(f"--lengths: expected two integers N4x4,N10x10, got {args.lengths!r}")
    if min(lengths.values()) < 1:
        p.error(f"--lengths: expected integers >= 1, got {args.lengths!r}")
    algorithms = [a for a in args.algorithms.split(",") if a]
    t0 = time.perf_counter()
    results = sweep(candidates, algorithms, args.seeds, args.workers, args.first_seed, lengths)
    print(table(results, candidates, algorithms, args.seeds))
    print(f"\n{len(results) * args.seeds} runs, {time.perf_counter() - t0:.0f} s",
          file=sys.stderr)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([[*k, v] for k, v in sorted(results.items())], fh)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
