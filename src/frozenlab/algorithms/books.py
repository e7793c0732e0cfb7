"""The bookkeeping around a kernel's box, on the :class:`.arguments.Books` it is given: what the
trace records of each episode, the mean α of a visit-count schedule, and the greedy-policy checks
after each episode.

A kernel calls :func:`begin_episode` first in each episode, :func:`note_reward` after each move,
:func:`step_size` for the α of each update, :func:`note_update` after an update of Q (the
kernels that skip unchanged greedy walks, and every kernel on a stochastic model), and
:func:`record_episode` and :func:`check_greedy` at the end of the episode; :func:`end_call`
when the call has done its share of work, or its episodes. Every function is a
plain ``njit`` helper inlined into the kernel; what it keeps across calls is in the books'
arrays, never in a global, so a run cut into several calls gives the bits of one call.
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
def end_call(books, next_episode, work_left):
    """Where a kernel call stops: ``books.run`` becomes (the next episode to run, the work
    left), which the caller reads. A kernel keeps the work left in a local variable while it
    runs (each episode takes its moves + 1 units, and each exact check the units
    :func:`check_greedy` returns) and returns when it is used up, after the episode."""
    run = books.run
    if next_episode > run[0]:
        run[0] = next_episode
    run[1] = work_left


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
# or its exact success probability (stochastic models). The books keep ``walk = (base,
# dirty)``: on a deterministic model the tag base of the last greedy walk, and whether an update
# since then may have changed that walk; on a stochastic model the base stays 0, the tags
# (``path_tag``) are the greedy action of every state when it was last compared, and ``dirty``
# says an update since then may have changed one. ``prepare()`` starts them at (0, 1), so the
# first check walks (or compares); ``note_update`` may set ``dirty`` after an update of Q, and
# ``check_greedy`` clears it when it has walked (or compared).

#: On a stochastic model with the default ``check_every`` (0), an exact check is made only
#: while the checks so far have cost at most 1 / CHECK_COST_RATIO of the run's work so far
#: (``check[1]``, the credit, is then >= 0): at most about a fifth of the run's time.
CHECK_COST_RATIO = 4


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
    for as long as the walk stays clean. On a stochastic model every state is "on the walk"
    (base 0, each tag the state's greedy action), so the same test says whether the greedy
    policy may have changed anywhere."""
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
def _slot_probability(cum_prob, i, prev):
    """The probability of outcome slot ``i`` from the cumulative ones (``prev`` is the slot
    before's cumulative value; the last used slot holds +inf, that is 1)."""
    c = cum_prob[i]
    return (1.0 if c == np.inf else c) - prev, c


@njit(**HELPER)
def retag_policy(Q, env, path_tag):
    """Set ``path_tag[s]`` to the greedy action of every state; true if any changed."""
    changed = False
    for s in range(path_tag.shape[0]):
        a = greedy_first(Q, s, env)
        if path_tag[s] != a:
            path_tag[s] = a
            changed = True
    return changed


@njit(**HELPER)
def exact_success(env, books):
    """The exact probability that the greedy policy (``books.path_tag``, one action per state)
    reaches the goal from the start distribution, on a stochastic model: the absorption
    probabilities x = P x + b of its Markov chain (b: the probability of a move into the goal),
    solved directly.

    1. The states from which the policy can reach the goal, R, by a breadth-first search
       backwards from the states with a move into the goal: x = 0 outside R.
    2. On R, (I − P_RR) x = b has one solution (from every state of R the chain leaves R, into
       the goal, with positive probability, so P_RR is transient and I − P_RR is a nonsingular
       M-matrix), which Gaussian elimination without pivoting finds (the pivots of an M-matrix
       stay positive). A move changes the state by at most ``band_width`` (a lake's number of
       columns), so the matrix lies in a band of that half-width and so do its factors: about
       S·w² multiply-adds, where an iteration from x = 0 needs as many sweeps as the chain
       needs steps to be absorbed (millions, for a policy that keeps the robot against a wall
       with a small chance of sliding off). States outside R get the row of the identity.
    """
    nA, K = env.n_actions, env.n_outcomes
    cum_prob, outcome, next_state = env.cum_prob, env.outcome, env.next_state
    pol, x, band, reach = books.path_tag, books.x, books.band, books.reach
    rev_start, rev_from, queue = books.rev_start, books.rev_from, books.queue
    nS = x.shape[0]
    w = books.band_width
    W = 2 * w + 1
    # 1. the policy's moves by target state (counts, offsets, then the sources), and R; the
    # counts are cleared by a test and a store (a plain loop of stores would become a memset,
    # see step 2)
    for s in range(nS + 1):
        if rev_start[s] != 0:
            rev_start[s] = 0
    for s in range(nS):
        base = (s * nA + pol[s]) * K
        prev = 0.0
        for k in range(K):
            p, prev = _slot_probability(cum_prob, base + k, prev)
            if p > 0.0 and outcome[base + k] == CONTINUE:
                rev_start[next_state[base + k] + 1] += 1
            if prev == np.inf:
                break
    for s in range(nS):
        rev_start[s + 1] += rev_start[s]
        queue[s] = rev_start[s]  # the next free place of target s
    tail = 0
    for s in range(nS):
        reach[s] = 0
        base = (s * nA + pol[s]) * K
        prev = 0.0
        for k in range(K):
            p, prev = _slot_probability(cum_prob, base + k, prev)
            if p > 0.0:
                o = outcome[base + k]
                if o == CONTINUE:
                    t = next_state[base + k]
                    rev_from[queue[t]] = s
                    queue[t] += 1
                elif o == GOAL:
                    reach[s] = 1
            if prev == np.inf:
                break
    for s in range(nS):
        if reach[s]:
            queue[tail] = s
            tail += 1
    head = 0
    while head < tail:
        t = queue[head]
        head += 1
        for i in range(rev_start[t], rev_start[t + 1]):
            u = rev_from[i]
            if not reach[u]:
                reach[u] = 1
                queue[tail] = u
                tail += 1
    # 2. the banded system: row s of I − P_RR at band[s·W + (j − s + w)], b in x. Each row
    # is written whole, 1 on the diagonal and 0 elsewhere, then the moves: a loop writing
    # one value would become a memset of the band, whose "rep stosb" (glibc, from 2 kB) was
    # measured to slow the learning after it by more than the whole check costs
    # (benchmarks/README.md, issue 19).
    for s in range(nS):
        row = s * W
        for j in range(W):
            band[row + j] = 1.0 if j == w else 0.0
        x[s] = 0.0
        if not reach[s]:
            continue
        base = (s * nA + pol[s]) * K
        prev = 0.0
        for k in range(K):
            p, prev = _slot_probability(cum_prob, base + k, prev)
            if p > 0.0:
                o = outcome[base + k]
                if o == GOAL:
                    x[s] += p
                elif o == CONTINUE:
                    t = next_state[base + k]
                    if reach[t]:
                        band[row + t - s + w] -= p
            if prev == np.inf:
                break
    # 3. elimination, then back substitution, inside the band (the band index of (row i,
    # column j) is r_i + j with r_i = i·W − i + w); each pivot row is scaled by the pivot's
    # reciprocal, so the diagonal becomes 1
    for k in range(nS):
        rk = k * W - k + w
        last = min(k + w, nS - 1)
        if not reach[k]:
            continue  # a row and a column of the identity: nothing to eliminate
        inv = 1.0 / band[rk + k]
        for j in range(k + 1, last + 1):
            band[rk + j] *= inv
        x[k] *= inv
        for i in range(k + 1, last + 1):
            ri = i * W - i + w
            f = band[ri + k]
            if f != 0.0:
                for j in range(k + 1, last + 1):
                    band[ri + j] -= f * band[rk + j]
                x[i] -= f * x[k]
    for i in range(nS - 1, -1, -1):
        if not reach[i]:
            continue  # x = 0
        ri = i * W - i + w
        v = x[i]
        for j in range(i + 1, min(i + w, nS - 1) + 1):
            v -= band[ri + j] * x[j]
        x[i] = v
    # 4. from the start distribution
    start_cum = env.start_cum
    total = 0.0
    prev = 0.0
    for s in range(nS):
        p, prev = _slot_probability(start_cum, s, prev)
        if p > 0.0:
            total += p * x[s]
        if prev == np.inf:
            break
    return total


@njit(**HELPER)
def check_greedy(books, ep, Q, env, rewalk=False):
    """After episode ``ep``: the greedy path length (deterministic model), or the greedy
    policy's exact success probability (stochastic model).

    On a deterministic model the walk is recomputed only if it is dirty (some update of the
    episode may have changed the greedy action at a state on the last walk, see
    ``note_update``) or ``rewalk`` is true (the kernels that do not call ``note_update`` on a
    deterministic model). Otherwise the walk is the same, and so is its length: the last one
    is carried forward.

    On a stochastic model, when the tags are dirty the greedy action of every state is
    compared with its tag (and the tags updated): ``check[0]`` records that the policy
    changed since the last exact check. The exact check (:func:`exact_success`) is made after
    episode ``ep`` if the policy changed since the last one and the check is due: with
    ``check_every`` k >= 1 at episodes 0, k, 2k, ... (0-based), with ``check_every`` 0 (the
    default) while the credit ``check[1]`` is >= 0 (each episode adds its work, each check
    takes ``CHECK_COST_RATIO`` times its own), and always after the last episode. Otherwise
    the last value is carried forward, which is the exact value whenever the policy has not
    changed since (the value depends on the policy alone). Returns the work units the check
    took (0 without an exact check), which the kernel counts against the call's."""
    trace, walk = books.trace, books.walk
    greedy_len, greedy_success = trace.greedy_length, trace.greedy_success
    if greedy_success.shape[0] == 0:
        if rewalk or walk[1]:
            walk[0] += env.n_actions
            greedy_len[ep] = greedy_path_length(Q, env, books.path_tag, walk[0])
        else:
            greedy_len[ep] = greedy_len[ep - 1]
        walk[1] = 0
        return 0
    greedy_len[ep] = -1
    check = books.check
    check[1] += trace.length[ep] + 1
    if walk[1]:
        if retag_policy(Q, env, books.path_tag):
            check[0] = 1
        walk[1] = 0
    every = books.check_every
    due = (ep == greedy_success.shape[0] - 1 or
           (ep % every == 0 if every > 0 else check[1] >= 0))
    if check[0] and due:
        greedy_success[ep] = exact_success(env, books)
        check[0] = 0
        check[1] -= CHECK_COST_RATIO * books.solve_units
        check[2] += 1
        return books.solve_units
    greedy_success[ep] = greedy_success[ep - 1]
    return 0
