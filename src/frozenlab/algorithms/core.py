"""Compiled pieces every learner shares: the random generator, ε-greedy and greedy choices, one
environment step, the step sizes, the trace, and the greedy-policy checks after each episode.

Everything is a plain ``njit`` function, inlined into the kernel that calls it; state (the
generator's four words, the greedy walk's tags) is passed explicitly and never kept in a global.
``env``, ``params``, ``trace`` and ``work`` are the named tuples of :mod:`.arguments`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model import CONTINUE, FAIL, GOAL
from ..schedules import VISIT_COUNT, schedule_value
from .jit import HELPER

_U5, _U7, _U9, _U17, _U45, _U11 = (np.uint64(5), np.uint64(7), np.uint64(9), np.uint64(17),
                                   np.uint64(45), np.uint64(11))
_U57, _U19, _U53 = np.uint64(57), np.uint64(19), np.uint64(53)
_INV_2_53 = 1.0 / 9007199254740992.0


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


# --------------------------------------------------------------------------- rates and trace
@njit(**HELPER)
def episode_rates(params, ep):
    """ε and α of episode ``ep`` from the encoded schedules (α is the visit-count power for a
    visit-count schedule; :func:`step_size` turns it into the α of each update)."""
    e, a = params.epsilon, params.alpha
    return (schedule_value(e[0], e[1], e[2], e[3], ep),
            schedule_value(a[0], a[1], a[2], a[3], ep))


@njit(**HELPER)
def step_size(params, alpha_ep, work, idx):
    """The α of one update of pair ``idx``: the episode's α, or for a visit-count schedule
    1/n^power where n counts the updates of that pair including this one (so the first is 1,
    and with power 1 Q is the running mean of its targets)."""
    if params.alpha[0] == VISIT_COUNT:
        visits = work.visits
        visits[idx] += 1
        n = float(visits[idx])
        power = params.alpha[1]
        return 1.0 / n if power == 1.0 else 1.0 / n**power
    return alpha_ep


@njit(**HELPER)
def record_episode(trace, ep, end, T, G, alpha_sum, n_updates):
    """Write episode ``ep`` into the trace: how it ended, its moves and undiscounted return, and
    (for a visit-count α only, where the trace keeps it) the mean α of its updates."""
    trace.outcome[ep], trace.length[ep], trace.ret[ep] = end, T, G
    if trace.alpha_mean.shape[0] > 0:
        trace.alpha_mean[ep] = alpha_sum / n_updates if n_updates > 0 else 0.0


# --------------------------------------------------------------------------- greedy checks
# After every episode the kernels record the greedy policy's path length (deterministic models)
# or its exact success probability (stochastic models, every ``check_every`` episodes). A kernel
# keeps two numbers for it, ``(base, dirty)``: the tag base of the last greedy walk, and whether
# an update since then may have changed that walk. It starts them with ``begin_greedy_checks``,
# passes every update of Q to ``note_update`` and ends each episode with ``check_greedy``.

@njit(**HELPER)
def begin_greedy_checks(work):
    """Start of a kernel call: no walk computed yet, every tag cleared (see
    ``greedy_path_length``). Returns the first ``(base, dirty)``: the first episode computes
    the walk."""
    path_tag = work.path_tag
    for s in range(path_tag.shape[0]):
        path_tag[s] = 0
    return 0, True


@njit(**HELPER)
def greedy_path_length(Q, env, path_tag, base):
    """Follow the greedy policy (lowest-action ties) from the start on a deterministic model:
    the number of moves to the goal, or -1 if it falls in a hole or loops. At most n_states
    moves, so the check is cheap.

    Each state the walk meets is tagged ``path_tag[s] = base + a`` with a its greedy action;
    ``base`` is a multiple of nA larger than that of any earlier walk, so a tag >= ``base``
    marks a state of this walk, and ``path_tag[s] - base`` is negative at every state off it.
    A loop is detected by meeting a state tagged by this walk again: the deterministic walk
    cycles forever."""
    nA, K, outcome, next_state = env.n_actions, env.n_outcomes, env.outcome, env.next_state
    s = env.start_state
    steps = 0
    while True:
        if path_tag[s] >= base:
            return -1
        a = greedy_first(Q, s, env)
        path_tag[s] = base + a
        i = (s * nA + a) * K
        steps += 1
        o = outcome[i]
        if o == GOAL:
            return steps
        if o == FAIL:
            return -1
        s = next_state[i]


@njit(**HELPER)
def note_update(dirty, Q, s, a, q_old, env, work, base):
    """After an update of Q(s, a) from ``q_old``: whether the greedy walk of the last
    ``greedy_path_length`` (tagged with ``base``) may have changed (True) or certainly has not
    (False). Once ``dirty``, it stays dirty until the next walk.

    Why skipping the recomputation is then exact: the walk from the start reads Q only through
    ``greedy_first`` at the states on it, so if the lowest-index argmax is unchanged at each of
    them, the walk, and with it its length, is the same. An update of Q(s, a) changes the
    argmax at s only, and only matters if s is on the walk (g = ``path_tag[s] - base`` >= 0,
    the argmax there so far). Only Q(s, a) moved, so with a = g the argmax stays g if Q(s, g)
    did not decrease; with a ≠ g it stays g if Q(s, a) is still below Q(s, g), or equal to it
    with a > g (ties go to the lower index). Otherwise ``greedy_first`` at s decides. Applied
    after every update, this keeps g the argmax at every state on the walk, update by update,
    for as long as it returns False."""
    if dirty:
        return True
    g = work.path_tag[s] - base
    if g < 0:
        return False
    q = Q[s, a]
    if a == g:
        if q >= q_old:
            return False
    else:
        qg = Q[s, g]
        if q < qg or (q == qg and a > g):
            return False
    return greedy_first(Q, s, env) != g


@njit(**HELPER)
def greedy_success_probability(Q, env, x, y, tol, max_sweeps):
    """Exact-to-``tol`` probability that the greedy policy reaches the goal, from the start
    distribution, on a stochastic model: iterate x(s) ← Σ_k p_k · [GOAL] + p_k · x(s'_k)·[CONTINUE]
    from x = 0, which rises monotonically to the absorption probability."""
    nA, K = env.n_actions, env.n_outcomes
    cum_prob, outcome, next_state, start_cum = env.cum_prob, env.outcome, env.next_state, \
        env.start_cum
    nS = x.shape[0]
    for s in range(nS):
        x[s] = 0.0
    for _ in range(max_sweeps):
        delta = 0.0
        for s in range(nS):
            a = greedy_first(Q, s, env)
            base = (s * nA + a) * K
            v = 0.0
            prev_c = 0.0
            for k in range(K):
                c = cum_prob[base + k]
                p = (1.0 if c == np.inf else c) - prev_c
                if p > 0.0:
                    o = outcome[base + k]
                    if o == GOAL:
                        v += p
                    elif o == CONTINUE:
                        v += p * x[next_state[base + k]]
                if c == np.inf:
                    break
                prev_c = c
            y[s] = v
            d = abs(v - x[s])
            if d > delta:
                delta = d
        for s in range(nS):
            x[s] = y[s]
        if delta < tol:
            break
    total = 0.0
    prev = 0.0
    for s in range(nS):
        c = start_cum[s]
        p = (1.0 if c == np.inf else c) - prev
        if p > 0.0:
            total += p * x[s]
        if c == np.inf:
            break
        prev = c
    return total


@njit(**HELPER)
def check_greedy(ep, Q, env, params, trace, work, base, dirty):
    """After episode ``ep``: the greedy path length (deterministic model), or every
    ``check_every`` episodes the greedy success probability (stochastic model; in between the
    last value is carried forward).

    On a deterministic model the walk is recomputed only if ``dirty``: some update of the
    episode may have changed the greedy action at a state on the last walk (see
    ``note_update``). Otherwise the walk is the same, and so is its length: the last one is
    carried forward. (A kernel that does not call ``note_update`` passes ``dirty`` true.)

    Returns the next ``(base, dirty)``: the tag base of the last walk and whether the next
    episode starts dirty. On a stochastic model ``dirty`` stays true, so ``note_update``
    never compares."""
    greedy_len, greedy_success = trace.greedy_length, trace.greedy_success
    if greedy_success.shape[0] == 0:
        if dirty:
            base += env.n_actions
            greedy_len[ep] = greedy_path_length(Q, env, work.path_tag, base)
        else:
            greedy_len[ep] = greedy_len[ep - 1]
        return base, False
    greedy_len[ep] = -1
    if ep % params.check_every == 0 or ep == greedy_success.shape[0] - 1:
        greedy_success[ep] = greedy_success_probability(Q, env, work.x, work.y, 1e-10, 100000)
    else:
        greedy_success[ep] = greedy_success[ep - 1]
    return base, True
