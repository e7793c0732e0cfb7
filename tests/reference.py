"""Plain-Python reference learners, written from the Sutton & Barto boxes independently of the
kernels, consuming the same random stream (xoshiro256** seeded by SeedSequence) in the same
order. Kernel and reference must agree bit for bit: the kernels are then exactly the boxes.

Slow on purpose: readable, no numba, no shared code with frozenlab.algorithms.
"""

from __future__ import annotations

import math

import numpy as np

MASK = (1 << 64) - 1


class Xoshiro:
    """xoshiro256** (Blackman & Vigna 2018), Python integers."""

    def __init__(self, seed: int):
        self.s = [int(v) for v in np.random.SeedSequence(seed).generate_state(4, np.uint64)]

    def next(self) -> int:
        s0, s1, s2, s3 = self.s
        x = (s1 * 5) & MASK
        result = ((((x << 7) | (x >> 57)) & MASK) * 9) & MASK
        t = (s1 << 17) & MASK
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        s3 = ((s3 << 45) | (s3 >> 19)) & MASK
        self.s = [s0, s1, s2, s3]
        return result

    def uniform(self) -> float:
        return (self.next() >> 11) * (1.0 / 9007199254740992.0)

    def below(self, n: int) -> int:
        return int(self.uniform() * n)


def linear(start, end, n, k):
    return end if k >= n else start + (end - start) * (k / n)


class Lake:
    """The model read through its public arrays only."""

    def __init__(self, model):
        self.m = model
        self.A = model.n_actions

    def valid(self, s):
        return [a for a in range(self.A) if self.m.valid[s, a]]

    def step(self, s, a, rng):
        n = int(self.m.n_outcomes[s, a])
        k = 0
        if self.m.max_outcomes > 1:
            cum = np.cumsum(self.m.prob[s, a, :n])
            cum[-1] = math.inf
            u = rng.uniform()
            while u >= cum[k]:
                k += 1
        return (int(self.m.next_state[s, a, k]), float(self.m.reward[s, a, k]),
                int(self.m.outcome[s, a, k]))

    def greedy_random(self, Q, s, rng):
        acts = self.valid(s)
        best = max(Q[s, a] for a in acts)
        ties = [a for a in acts if Q[s, a] == best]
        return ties[0] if len(ties) == 1 else ties[rng.below(len(ties))]

    def eps_greedy(self, Q, s, eps, rng):
        if eps > 0 and rng.uniform() < eps:
            acts = self.valid(s)
            return acts[rng.below(len(acts))]
        return self.greedy_random(Q, s, rng)

    def greedy_path_length(self, Q):
        """Moves of the lowest-action greedy walk to the goal, -1 for a hole or a loop."""
        s, seen, steps = self.m.start_state, set(), 0
        while s not in seen:
            seen.add(s)
            acts = self.valid(s)
            a = max(acts, key=lambda b: (Q[s, b], -b))
            steps += 1
            o = int(self.m.outcome[s, a, 0])
            if o == 1:
                return steps
            if o == 2:
                return -1
            s = int(self.m.next_state[s, a, 0])
        return -1


def run(algorithm, model, *, episodes, seed, gamma, eps, alpha, max_steps, first_visit=True):
    """eps and alpha: (start, end, n) linear schedules. Returns Q, outcomes, lengths, greedy."""
    lake = Lake(model)
    rng = Xoshiro(seed)
    S, A = model.n_states, model.n_actions
    Q = np.zeros((S, A))
    Q1, Q2 = np.zeros((S, A)), np.zeros((S, A))
    outcomes, lengths, greedy = [], [], []
    for ep in range(episodes):
        e = linear(*eps, ep)
        al = linear(*alpha, ep)
        s = model.start_state
        T, end = 0, 0
        if algorithm == "sarsa":
            a = lake.eps_greedy(Q, s, e, rng)
            while max_steps > T:
                s2, r, o = lake.step(s, a, rng)
                T += 1
                if o:
                    Q[s, a] += al * (r - Q[s, a])
                    end = o
                    break
                a2 = lake.eps_greedy(Q, s2, e, rng)
                Q[s, a] += al * (r + gamma * Q[s2, a2] - Q[s, a])
                s, a = s2, a2
        elif algorithm in ("q_learning", "expected_sarsa"):
            while max_steps > T:
                a = lake.eps_greedy(Q, s, e, rng)
                s2, r, o = lake.step(s, a, rng)
                T += 1
                if o:
                    target = r
                else:
                    vals = [Q[s2, b] for b in lake.valid(s2)]
                    if algorithm == "q_learning":
                        target = r + gamma * max(vals)
                    else:
                        target = r + gamma * (e * (sum(vals) / len(vals)) + (1 - e) * max(vals))
                Q[s, a] += al * (target - Q[s, a])
                if o:
                    end = o
                    break
                s = s2
        elif algorithm == "double_q":
            while max_steps > T:
                a = lake.eps_greedy(Q, s, e, rng)
                s2, r, o = lake.step(s, a, rng)
                T += 1
                if rng.uniform() < 0.5:
                    target = r if o else r + gamma * Q2[s2, lake.greedy_random(Q1, s2, rng)]
                    Q1[s, a] += al * (target - Q1[s, a])
                else:
                    target = r if o else r + gamma * Q1[s2, lake.greedy_random(Q2, s2, rng)]
                    Q2[s, a] += al * (target - Q2[s, a])
                Q[s, a] = Q1[s, a] + Q2[s, a]
                if o:
                    end = o
                    break
                s = s2
        elif algorithm == "mc":
            episode = []
            while max_steps > T:
                a = lake.eps_greedy(Q, s, e, rng)
                s2, r, o = lake.step(s, a, rng)
                episode.append((s, a, r))
                T += 1
                if o:
                    end = o
                    break
                s = s2
            G = 0.0
            for t in range(len(episode) - 1, -1, -1):
                st, at, rt = episode[t]
                G = gamma * G + rt
                # "Unless the pair (S_t, A_t) appears in S_0, A_0, ..., S_{t-1}, A_{t-1}"
                if first_visit and any((x[0], x[1]) == (st, at) for x in episode[:t]):
                    continue
                Q[st, at] += al * (G - Q[st, at])
        else:
            raise ValueError(algorithm)
        outcomes.append(end)
        lengths.append(T)
        greedy.append(lake.greedy_path_length(Q))
    if algorithm == "double_q":
        Q = Q / 2
    return Q, np.array(outcomes), np.array(lengths), np.array(greedy)
