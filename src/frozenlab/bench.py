"""Speed of the learners: environment steps per second, side by side with a Gymnasium baseline.

For each lake (10x10, 4x4, then Gymnasium's 8x8 with slip 0.2) and each learner,
:func:`run_benchmark` trains with the default hyperparameters and full trace recording (outcome,
length, return and the greedy check after every episode: the walk on a deterministic lake, the
exact success probability within its budget on the slippery one), ``repeats`` times with seeds 0,
1, ..., after one short warm-up run that compiles (or loads) the kernel. Speed is
``result.steps / result.elapsed``: the steps the kernel took over the time spent inside it. The
whole ``train()`` call (validation, allocation, kernel) is timed too (``steps_per_second_wall``).
Every figure is the median over the repeats.

The baseline is what the Gymnasium tutorials write: ``gymnasium.make("FrozenLake-v1", desc=<the
same rows>, is_slippery=False, reward_schedule=(1, -1, 0))`` (on the slippery lake
``is_slippery=True, success_rate=0.8``: the same slip of 0.2, half to each side; the wrappers
``make`` adds included),
a numpy Q table, a Python loop, ε-greedy with random tie-breaking by
``rng.choice(np.flatnonzero(q == q.max()))`` and the Q-learning update, with the same γ, ε and α
schedules and step limit as ``train()``. It is slow, so it runs only ``baseline_steps`` steps per
repeat. ``ratio`` is a learner's median speed over the baseline's median speed.

This is a measurement, not a test: numbers depend on the machine and on what else it is doing.
"""

from __future__ import annotations

import json as _json
import platform
import statistics
import sys
import time

import numpy as np

from .algorithms import ALGORITHMS, LABELS, canonical

__all__ = ["run_benchmark", "baseline_steps_per_second", "format_table", "main", "lake_spec",
           "DEFAULT_MAPS"]

#: The lakes measured: built-in map names, and ``"<name> slip <p>"`` for a slippery one.
DEFAULT_MAPS = ("10x10", "4x4", "8x8 slip 0.2")


def lake_spec(text: str) -> tuple[str, float]:
    """A lake of the benchmark, ``"10x10"`` or ``"8x8 slip 0.2"``, as (built-in map name,
    slip); a ValueError naming the text for anything else."""
    parts = str(text).split()
    slip = 0.0
    if len(parts) == 3 and parts[1] == "slip":
        try:
            slip = float(parts[2])
        except ValueError:
            slip = -1.0
    elif len(parts) != 1:
        slip = -1.0
    if not 0.0 <= slip < 1.0:
        raise ValueError(f"lake {text!r}: expected a built-in map name, or NAME slip P with P "
                         "in [0, 1), such as '8x8 slip 0.2'")
    from .maps import LakeMap

    LakeMap.builtin(parts[0])  # a MapError (ValueError) for an unknown name
    return parts[0], slip


def baseline_steps_per_second(map_name: str = "10x10", steps: int = 30_000, seed: int = 0,
                              episodes: int = 20_000, slip: float = 0.0) -> tuple[float, int]:
    """Steps per second of the tutorial-style Gymnasium Q-learning loop on ``map_name`` (with
    ``slip``: Gymnasium's slippery lake with ``success_rate = 1 - slip``), over at least
    ``steps`` environment steps (whole episodes). Returns ``(steps_per_second, steps)``.

    The schedules are those ``train()`` would use for ``episodes`` episodes, read episode by
    episode while the loop runs, so the baseline behaves as the first episodes of such a run.
    """
    import gymnasium
    from gymnasium.spaces import Discrete

    from .defaults import train_defaults
    from .maps import LakeMap
    from .step_limit import default_max_steps

    lake = LakeMap.builtin(map_name)
    rows = list(lake.rows)
    n_states = len(rows) * len(rows[0])
    max_steps = default_max_steps(n_states)
    hp = train_defaults("q_learning", episodes)
    gamma = hp["gamma"]
    eps = hp["epsilon"].values(episodes)
    alpha = hp["alpha"].values(episodes)
    slippery = {"is_slippery": True, "success_rate": 1.0 - slip} if slip else \
        {"is_slippery": False}
    env = gymnasium.make("FrozenLake-v1", desc=rows, reward_schedule=(1, -1, 0),
                         max_episode_steps=max_steps, **slippery)
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, Discrete) or not isinstance(act_space, Discrete):
        raise TypeError("FrozenLake-v1: expected discrete observation and action spaces")
    rng = np.random.default_rng(seed)
    q_table = np.full((int(obs_space.n), int(act_space.n)), float(hp["q_init"]))
    n_actions = int(act_space.n)
    total = 0
    ep = 0
    t0 = time.perf_counter()
    while total < steps:
        e, a_ = eps[min(ep, episodes - 1)], alpha[min(ep, episodes - 1)]
        state, _ = env.reset(seed=seed if ep == 0 else None)
        done = False
        while not done:
            if rng.random() < e:
                action = int(rng.integers(n_actions))
            else:
                q = q_table[state]
                action = int(rng.choice(np.flatnonzero(q == q.max())))
            new_state, reward, terminated, truncated, _ = env.step(action)
            target = reward + gamma * np.max(q_table[new_state]) * (not terminated)
            q_table[state, action] += a_ * (target - q_table[state, action])
            state = new_state
            total += 1
            done = terminated or truncated
        ep += 1
    elapsed = time.perf_counter() - t0
    env.close()
    return total / elapsed, total


def _learner_speed(algorithm: str, map_name: str, episodes: int, seed: int, slip: float = 0.0
                   ) -> tuple[float, float, int]:
    from .training import train

    t0 = time.perf_counter()
    result = train(algorithm, map_name, episodes=episodes, seed=seed, slip=slip)
    wall = time.perf_counter() - t0
    return result.steps / result.elapsed, result.steps / wall, result.steps


def run_benchmark(episodes: int = 20_000, repeats: int = 5, algorithms=None, json: bool = False,
                  *, maps=DEFAULT_MAPS, baseline_steps: int = 30_000, output=None,
                  quiet: bool = False) -> dict:
    """Measure every learner and the baseline on each lake; return the numbers as a dict.

    Args:
        episodes: training episodes per learner run (>= 1).
        repeats: timed runs per learner and per baseline (>= 1); figures are medians.
        algorithms: learner names (default: all five, in the registry's order).
        json: print the result as JSON instead of a table.
        maps: the lakes to measure (:func:`lake_spec`; default :data:`DEFAULT_MAPS`:
            10x10, 4x4, and Gymnasium's 8x8 with slip 0.2).
        baseline_steps: environment steps per baseline repeat (>= 1).
        output: where to print (default standard output).
        quiet: print nothing.

    Returns ``{"episodes", "repeats", "baseline_steps", "platform", "maps": {lake: {"map",
    "slip", "baseline": {"steps_per_second", "steps_per_second_range" (the slowest and the
    fastest repeat), "steps", "label"}, "learners": {algorithm: {"steps_per_second",
    "steps_per_second_wall", "steps", "ratio", "label"}}}}}`` (``lake`` as given, e.g.
    ``"8x8 slip 0.2"``), speeds in environment steps per second.
    """
    for name, value in (("episodes", episodes), ("repeats", repeats),
                        ("baseline_steps", baseline_steps)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: expected an integer >= 1, got {value!r}")
    algs = list(ALGORITHMS) if algorithms is None else [canonical(a) for a in algorithms]
    if not algs:
        raise ValueError("algorithms: expected at least one learner")
    specs = {m: lake_spec(m) for m in maps}  # a ValueError before any work
    import numba

    out = {"episodes": episodes, "repeats": repeats, "baseline_steps": baseline_steps,
           "platform": {"python": platform.python_version(), "numba": numba.__version__,
                        "numpy": np.__version__, "machine": platform.machine(),
                        "processor": _cpu_name()},
           "maps": {}}
    for label, (map_name, slip) in specs.items():
        base = [baseline_steps_per_second(map_name, baseline_steps, seed=r, episodes=episodes,
                                          slip=slip)
                for r in range(repeats)]
        base_sps = statistics.median(b[0] for b in base)
        entry = {"map": map_name, "slip": slip,
                 "baseline": {"steps_per_second": base_sps,
                              "steps_per_second_range": [min(b[0] for b in base),
                                                         max(b[0] for b in base)],
                              "steps": int(statistics.median(b[1] for b in base)),
                              "label": "Gymnasium FrozenLake-v1 + numpy Q-learning (Python loop)"
                              + (f", slip {slip:g}" if slip else "")},
                 "learners": {}}
        for alg in algs:
            _learner_speed(alg, map_name, min(episodes, 200), 0, slip)  # compile or load it
            runs = [_learner_speed(alg, map_name, episodes, r, slip) for r in range(repeats)]
            sps = statistics.median(r[0] for r in runs)
            entry["learners"][alg] = {
                "label": LABELS[alg],
                "steps_per_second": sps,
                "steps_per_second_wall": statistics.median(r[1] for r in runs),
                "steps": int(statistics.median(r[2] for r in runs)),
                "ratio": sps / base_sps,
            }
        out["maps"][label] = entry
    if not quiet:
        stream = sys.stdout if output is None else output
        if json:
            print(_json.dumps(out, indent=2), file=stream)
        else:
            print(format_table(out), file=stream)
    return out


def format_table(result: dict) -> str:
    """The result of :func:`run_benchmark` as a Markdown table."""
    lines = [f"episodes per run: {result['episodes']}, medians over {result['repeats']} "
             f"repeats; baseline: {result['baseline_steps']} steps per repeat",
             "",
             "| lake | learner | M steps/s (kernel) | M steps/s (whole train()) | × baseline |",
             "| --- | --- | ---: | ---: | ---: |"]
    for map_name, entry in result["maps"].items():
        for alg, row in entry["learners"].items():
            lines.append(f"| {map_name} | {alg} | {row['steps_per_second'] / 1e6:.1f} | "
                         f"{row['steps_per_second_wall'] / 1e6:.1f} | {row['ratio']:,.0f} |")
        b = entry["baseline"]["steps_per_second"]
        lines.append(f"| {map_name} | Gymnasium baseline | {b / 1e6:.3f} | {b / 1e6:.3f} | 1 |")
    return "\n".join(lines)


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv: list[str] | None = None) -> int:
    """``python -m frozenlab.bench`` / ``python benchmarks/bench_learners.py``."""
    import argparse

    parser = argparse.ArgumentParser(description="Environment steps per second of each learner "
                                     "next to a Gymnasium-tutorial baseline.")
    parser.add_argument("--episodes", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline-steps", type=int, default=30_000)
    parser.add_argument("--algorithms", nargs="*", default=None)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    run_benchmark(args.episodes, args.repeats, args.algorithms, args.json,
                  baseline_steps=args.baseline_steps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
