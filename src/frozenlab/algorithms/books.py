"""The bookkeeping around a kernel's box, on the :class:`.arguments.Books` it is given: what the
trace records of each episode, the mean α of a visit-count schedule, and the greedy-policy checks
after each episode.

A kernel calls :func:`begin_episode` first in each episode, :func:`note_reward` after each move,
:func:`step_size` for the α of each update, :func:`note_update` after an update of Q (the
kernels that skip unchanged greedy walks), and :func:`record_episode` and :func:`check_greedy`
at the end of the episode. Every function is a plain ``njit`` helper inlined into the kernel;
what it keeps across calls is in the books' arrays, never in a global.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model import CONTINUE, FAIL, GOAL
from ..schedules import VISIT_COUNT
from .core import episode_rates, greedy_first
from .jit import HELPER


# --------------------------------------------------------------------------- the episode
@njit(**HELPER)
def begin_episode(books, params, ep):
    """Start episode ``ep``: its tallies at zero; returns its ε and α (see
    :func:`.core.episode_rates`)."""
    tally = books.tally
    tally[0], tally[1], tally[2] = 0.0, 0.0, 0.0
    return episode_rates(params, ep)


@njit(**HELPER)
def note_reward(books, reward):
    """Add a move's reward to the episode's undiscounted return."""
    books.tally[0] += reward


@njit(**HELPER)
def step_size(books, params, alpha_ep, visits, idx):
    """The α of one update of pair ``idx``: the episode's α, or for a visit-count schedule
    1/n^power where n counts the updates of that pair including this one (so the first is 1,
    and with power 1 Q is the running mean of its targets); ``visits`` holds the counts. A
    visit-count α is also tallied, for the episode's mean α in the trace."""
    if params.alpha[0] == VISIT_COUNT:
        visits[idx] += 1
        n = float(visits[idx])
        power = params.alpha[1]
        alpha = 1.0 / n if power == 1.0 else 1.0 / n**power
        tally = books.tally
        tally[1] += alpha
        tally[2] += 1.0
        return alpha
    return alpha_ep


@njit(**HELPER)
def record_episode(books, ep, end, T):
    """Write episode ``ep`` into the trace: how it ended, its moves and undiscounted return, and
    (for a visit-count α only, where the trace keeps it) the mean α of its updates."""
    trace, tally = books.trace, books.tally
    trace.outcome[ep], trace.length[ep], trace.ret[ep] = end, T, tally[0]
    if trace.alpha_mean.shape[0] > 0:
        n_updates = tally[2]
        trace.alpha_mean[ep] = tally[1] / n_updates if n_updates > 0 else 0.0


# --------------------------------------------------------------------------- greedy checks
# After every episode the kernels record the greedy policy's path length (deterministic models)
# or its exact success probability (stochastic models, every ``check_every`` episodes). The
# books keep ``walk = (base, dirty)``: the tag base of the last greedy walk, and whether an
# update since then may have changed that walk. ``prepare()`` starts them at (0, 1), so the
# first check walks; ``note_update`` may set ``dirty`` after an update of Q, and
# ``check_greedy`` clears it when it has walked.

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
def note_update(books, Q, env, s, a, q_old):
    """After an update of Q(s, a) from ``q_old``: mark the books' last greedy walk dirty if
    the update may have changed it (it stays dirty until the next walk), and leave it clean if
    it certainly has not.

    Why skipping the recomputation is then exact: the walk from the start reads Q only through
    ``greedy_first`` at the states on it, so if the lowest-index argmax is unchanged at each of
    them, the walk, and with it its length, is the same. An update of Q(s, a) changes the
    argmax at s only, and only matters if s is on the walk (g = ``path_tag[s] - base`` >= 0,
    the argmax there so far). Only Q(s, a) moved, so with a = g the argmax stays g if Q(s, g)
    did not decrease; with a ≠ g it stays g if Q(s, a) is still below Q(s, g), or equal to it
    with a > g (ties go to the lower index). Otherwise ``greedy_first`` at s decides. Applied
    after every update, this keeps g the argmax at every state on the walk, update by update,
    for as long as the walk stays clean."""
    walk = books.walk
    if walk[1]:
        return
    g = books.path_tag[s] - walk[0]
    if g < 0:
        return
    q = Q[s, a]
    if a == g:
        if q >= q_old:
            return
    else:
        qg = Q[s, g]
        if q < qg or (q == qg and a > g):
            return
    if greedy_first(Q, s, env) != g:
        walk[1] = 1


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
def check_greedy(books, ep, Q, env, rewalk=False):
    """After episode ``ep``: the greedy path length (deterministic model), or every
    ``check_every`` episodes the greedy success probability (stochastic model; in between the
    last value is carried forward).

    On a deterministic model the walk is recomputed only if it is dirty (some update of the
    episode may have changed the greedy action at a state on the last walk, see
    ``note_update``) or ``rewalk`` is true (the kernels that do not call ``note_update``).
    Otherwise the walk is the same, and so is its length: the last one is carried forward. On
    a stochastic model the walk stays dirty, so ``note_update`` never compares."""
    trace, walk = books.trace, books.walk
    greedy_len, greedy_success = trace.greedy_length, trace.greedy_success
    if greedy_success.shape[0] == 0:
        if rewalk or walk[1]:
            walk[0] += env.n_actions
            greedy_len[ep] = greedy_path_length(Q, env, books.path_tag, walk[0])
        else:
            greedy_len[ep] = greedy_len[ep - 1]
        walk[1] = 0
        return
    greedy_len[ep] = -1
    if ep % books.check_every == 0 or ep == greedy_success.shape[0] - 1:
        greedy_success[ep] = greedy_success_probability(Q, env, books.x, books.y, 1e-10, 100000)
    else:
        greedy_success[ep] = greedy_success[ep - 1]
    walk[1] = 1
