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
like the behaviour policy.
"""

from __future__ import annotations

from numba import njit

from ._core import (
    CONTINUE,
    KERNEL,
    begin_greedy_checks,
    check_greedy,
    env_step,
    episode_rates,
    epsilon_greedy,
    greedy_random_tie,
    note_update,
    record_episode,
    reset_state,
    rng_uniform,
    step_size,
)


@njit(**KERNEL)
def double_q_kernel(env, params, Q, st, trace, work):
    """Train ``work.q1``, ``work.q2`` and ``Q = q1 + q2`` in place for ``params.episodes``
    episodes of Double Q-learning; see :mod:`._call` for the arguments."""
    gamma = params.gamma
    Q1, Q2 = work.q1, work.q2
    nA = env.n_actions
    nSA = Q.shape[0] * nA
    base, dirty = begin_greedy_checks(work)
    for ep in range(params.episodes):
        epsilon, alpha_ep = episode_rates(params, ep)
        alpha_sum = 0.0
        S = reset_state(env, st)
        G = 0.0
        end = CONTINUE
        T = 0
        while params.max_steps > T:
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            G += R
            # The coin decides which table learns; each table keeps its own visit counts.
            if rng_uniform(st) < 0.5:
                alpha = step_size(params, alpha_ep, work, S * nA + A)
                target = R
                if o == CONTINUE:
                    target += gamma * Q2[S2, greedy_random_tie(Q1, S2, env, st)]
                Q1[S, A] += alpha * (target - Q1[S, A])
            else:
                alpha = step_size(params, alpha_ep, work, nSA + S * nA + A)
                target = R
                if o == CONTINUE:
                    target += gamma * Q1[S2, greedy_random_tie(Q2, S2, env, st)]
                Q2[S, A] += alpha * (target - Q2[S, A])
            alpha_sum += alpha
            q_old = Q[S, A]
            Q[S, A] = Q1[S, A] + Q2[S, A]
            dirty = note_update(dirty, Q, S, A, q_old, env, work, base)
            if o != CONTINUE:
                end = o
                break
            S = S2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        base, dirty = check_greedy(ep, Q, env, params, trace, work, base, dirty)
