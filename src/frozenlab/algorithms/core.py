"""Compiled pieces of every learner's box: the random generator, ε-greedy and greedy choices,
one environment step, and the episode's ε and α (the bookkeeping around the box is in
:mod:`.books`).

Everything is a plain ``njit`` function, inlined into the kernel that calls it; state (the
generator's four words) is passed explicitly and never kept in a global. ``env`` and ``params``
are the named tuples of :mod:`.arguments`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .. import schedules
from .jit import HELPER

_U5, _U7, _U9, _U17, _U45, _U11 = (np.uint64(5), np.uint64(7), np.uint64(9), np.uint64(17),
                                   np.uint64(45), np.uint64(11))
_U57, _U19, _U53 = np.uint64(57), np.uint64(19), np.uint64(53)
_INV_2_53 = 1.0 / 9007199254740992.0

#: The schedules' formula (:func:`frozenlab.schedules.schedule_value`), compiled: called, not
#: inlined, by :func:`episode_rates` twice an episode. ``Schedule.values`` computes the same
#: values in NumPy.
schedule_value = njit(cache=True)(schedules.schedule_value)


# --------------------------------------------------------------------------- random numbers
@njit(**HELPER)
def rng_next(st):
    """xoshiro256** (Blackman & Vigna): the next 64 random bits; ``st`` holds four uint64."""
    s0, s1, s2, s3 = st[0], st[1], st[2], st[3]
    x = s1 * _U5
    result = ((x << _U7) | (x >> _U57)) * _U9
    t = s1 << _U17
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = (s3 << _U45) | (s3 >> _U19)
    st[0], st[1], st[2], st[3] = s0, s1, s2, s3
    return result


@njit(**HELPER)
def rng_uniform(st):
    """A float uniform on [0, 1) from the top 53 bits."""
    return float(np.int64(rng_next(st) >> _U11)) * _INV_2_53


@njit(**HELPER)
def rng_below(st, n):
    """An integer uniform on {0, ..., n - 1} (n is tiny here, so flooring u·n is unbiased to
    within 2⁻⁵³ · n)."""
    return int(rng_uniform(st) * n)


# --------------------------------------------------------------------------- choosing actions
@njit(**HELPER)
def greedy_random_tie(Q, s, env, st):
    """An action maximising Q(s, ·) over the valid actions, ties broken uniformly at random.

    One pass finds the maximum and counts how many valid actions attain it (exact float
    equality: ties are real ties, e.g. the all-zero initial table). With one maximiser no random
    number is drawn; with ``count`` of them we draw j uniform in {0..count-1} and return the
    j-th maximiser in action order.
    """
    nA, valid = env.n_actions, env.valid
    base = s * nA
    best = -np.inf
    best_a = -1
    count = 0
    for a in range(nA):
        if valid[base + a]:
            q = Q[s, a]
            if q > best:
                best, best_a, count = q, a, 1
            elif q == best:
                count += 1
    if count == 1:
        return best_a
    j = rng_below(st, count)
    for a in range(nA):
        if valid[base + a] and Q[s, a] == best:
            if j == 0:
                return a
            j -= 1
    return best_a  # not reached


@njit(**HELPER)
def greedy_first(Q, s, env):
    """The greedy action with ties broken towards the lowest action number (np.argmax's rule),
    over valid actions. Used by every *check* of the greedy policy so checks are deterministic
    and agree with ``TrainingResult.greedy_policy()``."""
    nA, valid = env.n_actions, env.valid
    base = s * nA
    best = -np.inf
    best_a = 0
    for a in range(nA):
        if valid[base + a] and Q[s, a] > best:
            best, best_a = Q[s, a], a
    return best_a


@njit(**HELPER)
def epsilon_greedy(Q, s, env, epsilon, st):
    """With probability ε an exploratory action, uniform over the valid actions (so the greedy
    action too may be drawn, as in the report's eq. 1); otherwise the greedy action with random
    tie-breaking. A uniform u is drawn only when ε > 0; u < ε means explore."""
    if epsilon > 0.0 and rng_uniform(st) < epsilon:
        nA, valid = env.n_actions, env.valid
        base = s * nA
        n_valid = 0
        for a in range(nA):
            if valid[base + a]:
                n_valid += 1
        j = rng_below(st, n_valid)
        for a in range(nA):
            if valid[base + a]:
                if j == 0:
                    return a
                j -= 1
    return greedy_random_tie(Q, s, env, st)


@njit(**HELPER)
def max_valid(Q, s, env):
    """max over valid actions of Q(s, ·): the Q-learning bootstrap."""
    nA, valid = env.n_actions, env.valid
    base = s * nA
    best = -np.inf
    for a in range(nA):
        if valid[base + a] and Q[s, a] > best:
            best = Q[s, a]
    return best


@njit(**HELPER)
def expected_value(Q, s, env, epsilon):
    """Σ_a π(a|s) Q(s, a) under ε-greedy with uniform tie-breaking over the m valid actions:
    every maximiser has value max Q(s, ·), so it is ε · mean_valid Q(s, ·) + (1 − ε) · max."""
    nA, valid = env.n_actions, env.valid
    base = s * nA
    total = 0.0
    m = 0
    for a in range(nA):
        if valid[base + a]:
            total += Q[s, a]
            m += 1
    return epsilon * (total / m) + (1.0 - epsilon) * max_valid(Q, s, env)


# --------------------------------------------------------------------------- the environment
@njit(**HELPER)
def reset_state(env, st):
    """The start state: fixed on a lake; drawn from the start distribution otherwise (Taxi)."""
    if env.start_state >= 0:
        return env.start_state
    start_cum = env.start_cum
    u = rng_uniform(st)
    s = 0
    while u >= start_cum[s]:
        s += 1
    return s


@njit(**HELPER)
def env_step(env, s, a, st):
    """Sample one outcome of action a in state s: ``(next state, reward, outcome)``. With one
    outcome slot (a deterministic lake) no random number is drawn; otherwise u ~ U[0, 1) picks
    the first slot whose cumulative probability exceeds u (the last used slot holds +inf, so one
    always does)."""
    K = env.n_outcomes
    i = (s * env.n_actions + a) * K
    if K > 1:
        cum_prob = env.cum_prob
        u = rng_uniform(st)
        while u >= cum_prob[i]:
            i += 1
    return env.next_state[i], env.reward[i], env.outcome[i]


# --------------------------------------------------------------------------- rates
@njit(**HELPER)
def episode_rates(params, ep):
    """ε and α of episode ``ep`` from the encoded schedules (α is the visit-count power for a
    visit-count schedule; :func:`.books.step_size` turns it into the α of each update)."""
    e, a = params.epsilon, params.alpha
    return (schedule_value(e[0], e[1], e[2], e[3], ep),
            schedule_value(a[0], a[1], a[2], a[3], ep))
