"""The learners against a plain C loop doing the same Q-learning work, in the same run.

    python benchmarks/bench_c_loop.py [--episodes 200000] [--repeats 5] [--cc cc]

The workload: the 10x10 lake, ε linear 1 → 0.01 over the first half, α linear 0.5 → 0.05 over
all episodes, γ 0.99, a step limit of 200, the per-episode trace and greedy check. The C loop
(``qlearning_loop.c``, built here with the system C compiler, ``-O3 -march=native
-ffp-contract=off``) is Q-learning step for step as the TD-control kernel does it, from the same
seed: the script first checks that its Q table and trace equal ``train()``'s bit for bit, so the
two do the same work. Then, ``repeats`` times (repeat r uses seed r), each learner runs the
workload right after a run of the C loop on the same seed; a learner's ratio is the median over
the repeats of its speed over that C run's (the C loop's own timer and the kernel's, both around
the learning only), so a change in the machine's load between learners moves both sides of a
ratio; the lowest and highest of a learner's ratios are shown beside it (the seeds differ: on
some, Double Q's tables hold subnormal values and it wanders where ties are broken at random),
and each speed shown is the median of its runs. Without a C compiler it says so and exits 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from frozenlab.algorithms import ALGORITHMS, LABELS
from frozenlab.model import TabularModel
from frozenlab.schedules import Schedule
from frozenlab.training import train

HERE = Path(__file__).resolve().parent


def build(cc: str, out_dir: Path) -> Path:
    exe = out_dir / "qlearning_loop"
    cmd = [cc, "-O3", "-march=native", "-ffp-contract=off", "-o", str(exe),
           str(HERE / "qlearning_loop.c"), "-lm"]
    subprocess.run(cmd, check=True)
    return exe


def workload(episodes: int) -> dict:
    return {"gamma": 0.99, "epsilon": Schedule.linear(1.0, 0.01, episodes // 2),
            "alpha": Schedule.linear(0.5, 0.05, episodes), "q_init": 0.0, "max_steps": 200}


def run_c(exe: Path, model: TabularModel, episodes: int, seed: int, work_dir: Path):
    """Run the C loop once: (seconds, q, outcomes, lengths, returns, greedy_lengths)."""
    w = workload(episodes)
    S, A = model.n_states, model.n_actions
    st = np.random.SeedSequence(seed).generate_state(4, np.uint64)
    eps, alpha = w["epsilon"], w["alpha"]
    src, dst = work_dir / "in.bin", work_dir / "out.bin"
    with open(src, "wb") as fh:
        np.array([S, A, episodes, w["max_steps"], model.start_state], np.int64).tofile(fh)
        np.array([w["gamma"], eps.start, eps.end, eps.episodes, alpha.start, alpha.end,
                  alpha.episodes], np.float64).tofile(fh)
        st.tofile(fh)
        np.ascontiguousarray(model.next_state[:, :, 0], np.int64).tofile(fh)
        np.ascontiguousarray(model.reward[:, :, 0], np.float64).tofile(fh)
        np.ascontiguousarray(model.outcome[:, :, 0], np.int8).tofile(fh)
        np.ascontiguousarray(model.valid, np.uint8).tofile(fh)
    subprocess.run([str(exe), str(src), str(dst)], check=True)
    raw = dst.read_bytes()
    off = 0

    def take(dtype, n):
        nonlocal off
        arr = np.frombuffer(raw, dtype=dtype, count=n, offset=off)
        off += arr.nbytes
        return arr

    seconds = float(take(np.float64, 1)[0])
    q = take(np.float64, S * A).reshape(S, A)
    return (seconds, q, take(np.int8, episodes), take(np.int32, episodes),
            take(np.float32, episodes), take(np.int32, episodes))


def run_learner(algorithm: str, model: TabularModel, episodes: int, seed: int):
    return train(algorithm, model, episodes=episodes, seed=seed, **workload(episodes))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"))
    args = ap.parse_args(argv)
    cc = shutil.which(args.cc)
    if cc is None:
        print(f"no C compiler {args.cc!r} on PATH: nothing to compare against")
        return 0
    model = TabularModel.from_lake("10x10")
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        exe = build(cc, tmp_dir)
        # The same work: the C loop's results are the kernel's, bit for bit.
        check_episodes = min(args.episodes, 20_000)
        _, q, outcomes, lengths, returns, greedy = run_c(exe, model, check_episodes, 7, tmp_dir)
        ref = run_learner("q_learning", model, check_episodes, 7)
        same = (np.array_equal(q, ref.q) and np.array_equal(outcomes, ref.outcomes)
                and np.array_equal(lengths, ref.lengths)
                and np.array_equal(returns, ref.returns)
                and np.array_equal(greedy, ref.greedy_lengths))
        if not same:
            print("the C loop and the Q-learning kernel disagree: not the same work",
                  file=sys.stderr)
            return 1
        speeds: dict[str, list[float]] = {"c": [], **{a: [] for a in ALGORITHMS}}
        ratios: dict[str, list[float]] = {a: [] for a in ALGORITHMS}
        for a in ALGORITHMS:
            run_learner(a, model, 200, 0)  # load the kernels
        for r in range(args.repeats):
            for a in ALGORITHMS:
                seconds, *_rest, c_lengths, _r, _g = run_c(exe, model, args.episodes, r, tmp_dir)
                c_speed = int(c_lengths.sum(dtype=np.int64)) / seconds
                res = run_learner(a, model, args.episodes, r)
                speeds["c"].append(c_speed)
                speeds[a].append(res.steps / res.elapsed)
                ratios[a].append(speeds[a][-1] / c_speed)
    c_med = statistics.median(speeds["c"])
    print(f"10x10, {args.episodes:,} episodes, {args.repeats} repeats (seeds 0-"
          f"{args.repeats - 1}); the C loop's results equal the Q-learning kernel's bit for bit")
    print()
    print("| learner | M steps/s | × the C loop | lowest – highest |")
    print("| --- | ---: | ---: | ---: |")
    print(f"| C loop (Q-learning, {Path(cc).name} -O3 -march=native) | {c_med / 1e6:.1f} | 1 | |")
    for a in ALGORITHMS:
        med = statistics.median(speeds[a])
        print(f"| {LABELS[a]} | {med / 1e6:.1f} | {statistics.median(ratios[a]):.2f} | "
              f"{min(ratios[a]):.2f} – {max(ratios[a]):.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
