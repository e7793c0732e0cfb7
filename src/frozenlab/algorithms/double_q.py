"""Double Q-learning (Sutton & Barto, section 6.7; van Hasselt 2010).

    Loop for each step of episode:
        Choose A from S using the policy ε-greedy in Q1 + Q2
        Take action A, observe R, S'
        With probability 0.5:
            Q1(S,A) ← Q1(S,A) + α [R + γ Q2(S', argmax_a Q1(S',a)) − Q1(S,A)]
        else:
            Q2(S,A) ← Q2(S,A) + α [R + γ Q1(S', argmax_a Q2(S',a)) − Q2(S,A)]

The kernel's ``Q`` is Q1 + Q2 (``work.q1``, ``work.q2``) kept up to date (recomputed at each
update, never accumulated), so the behaviour policy and the greedy checks read one table; the
result reports (Q1 + Q2) / 2. The argmax inside the target breaks ties uniformly at random,
like the behaviour policy (``bootstrap_value``, which draws that random number but skips the
search for the drawn maximiser when the other table agrees at all of them).

The two products of an update go through ``mul_exact`` (:mod:`.exact_product`): the hardware's
product bit for bit, without its slow path for the subnormal values the tables of some seeds
hold.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..model import CONTINUE
from .books import (
    begin_episode,
    check_greedy,
    end_call,
    note_reward,
    note_update,
    record_episode,
    step_size,
)
from .core import env_step, epsilon_greedy, reset_state, rng_below, rng_next, rng_uniform
from .exact_product import bits, mul_exact
from .jit import HELPER, KERNEL


@njit(**HELPER)
def bootstrap_value(QL, QO, s, env, st):
    """``QO[s, greedy_random_tie(QL, s, env, st)]``, drawing the same random numbers (one when
    QL(s, ·) has several maximisers), and skipping the search for the drawn maximiser when QO
    holds the same bits at all of them (the all-zero rows of a table that has learned nothing
    there): then any of them gives the same value.

    One pass over the valid actions, as in ``greedy_random_tie``, finds the maximum of QL(s, ·),
    its first maximiser and how many there are, and whether QO agrees bit for bit at all of
    them."""
    nA, valid = env.n_actions, env.valid
    base = s * nA
    best = -np.inf
    best_a = -1
    count = 0
    same = True
    vb = bits(0.0)
    for a in range(nA):
        if valid[base + a]:
            q = QL[s, a]
            if q > best:
                best, best_a, count, same = q, a, 1, True
                vb = bits(QO[s, a])
            elif q == best:
                count += 1
                if bits(QO[s, a]) != vb:
                    same = False
    if count == 1:
        return QO[s, best_a]
    if same:
        rng_next(st)  # the draw of rng_below(st, count)
        return QO[s, best_a]
    j = rng_below(st, count)
    for a in range(nA):
        if valid[base + a] and QL[s, a] == best:
            if j == 0:
                return QO[s, a]
            j -= 1
    return QO[s, best_a]  # not reached


@njit(**KERNEL)
def double_q_kernel(env, params, Q, st, books, work):
    """Train ``work.q1``, ``work.q2`` and ``Q = q1 + q2`` in place, episodes ``books.run[0]``
    to ``params.episodes`` (or until the call's work is done), of Double Q-learning; see
    :mod:`.arguments` for the arguments."""
    gamma = params.gamma
    Q1, Q2, visits = work.q1, work.q2, work.visits
    nA = env.n_actions
    nSA = Q.shape[0] * nA
    work_left = books.run[1]
    for ep in range(books.run[0], params.episodes):
        epsilon, alpha_ep = begin_episode(books, params, ep)
        S = reset_state(env, st)
        end = CONTINUE
        T = 0
        while T < params.cut_length:  # noqa: SIM300 (T, the moves so far, is no constant)
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            note_reward(books, R)
            # The coin decides which table learns; each table keeps its own visit counts.
            # Products go through mul_exact: the same bits, fast when an operand is tiny.
            if rng_uniform(st) < 0.5:
                alpha = step_size(books, params, alpha_ep, visits, S * nA + A)
                target = R
                if o == CONTINUE:
                    target += mul_exact(gamma, bootstrap_value(Q1, Q2, S2, env, st))
                Q1[S, A] += mul_exact(alpha, target - Q1[S, A])
            else:
                alpha = step_size(books, params, alpha_ep, visits, nSA + S * nA + A)
                target = R
                if o == CONTINUE:
                    target += mul_exact(gamma, bootstrap_value(Q2, Q1, S2, env, st))
                Q2[S, A] += mul_exact(alpha, target - Q2[S, A])
            q_old = Q[S, A]
            q_new = Q1[S, A] + Q2[S, A]
            # Most updates leave Q(S, A) as it was (a table still at 0, or a subnormal value
            # whose α · error rounds to 0); with the same bits the greedy action at S is the
            # same, so note_update is not asked.
            if bits(q_new) != bits(q_old):
                Q[S, A] = q_new
                note_update(books, Q, env, S, A, q_old)
            if o != CONTINUE:
                end = o
                break
            S = S2
        record_episode(books, ep, end, T)
        work_left -= T + 1 + check_greedy(books, ep, Q, env)
        if work_left <= 0:
            end_call(books, ep + 1, work_left)
            return
    end_call(books, params.episodes, work_left)
