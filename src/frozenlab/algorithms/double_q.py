"""Double Q-learning (Sutton & Barto, section 6.7; van Hasselt 2010).

    Loop for each step of episode:
        Choose A from S using the policy ε-greedy in Q1 + Q2
        Take action A, observe R, S'
        With probability 0.5:
            Q1(S,A) ← Q1(S,A) + α [R + γ Q2(S', argmax_a Q1(S',a)) − Q1(S,A)]
        else:
            Q2(S,A) ← Q2(S,A) + α [R + γ Q1(S', argmax_a Q2(S',a)) − Q2(S,A)]

``Q`` passed in is Q1 + Q2 kept up to date (recomputed at each update, never accumulated), so
the behaviour policy and the greedy checks read one table; the result reports (Q1 + Q2) / 2.
The argmax inside the target breaks ties uniformly at random, like the behaviour policy.
"""

from __future__ import annotations

from numba import njit

from ._core import (
    CONTINUE,
    KERNEL,
    TIMEOUT,
    env_step,
    epsilon_greedy,
    forget_greedy_walks,
    greedy_may_change,
    greedy_random_tie,
    record_episode,
    record_greedy,
    reset_state,
    rng_uniform,
)
from ._schedule import episode_value, step_size


@njit(**KERNEL)
def double_q_kernel(env, nA, K, start_state, Q, Q1, Q2, episodes, max_steps, gamma, eps_sched,
                    alpha_sched, visits, st, check_every, trace, work):
    next_state, cum_prob, reward, outcome, valid, start_cum = env
    t_greedy_len, t_greedy_success = trace[3], trace[4]
    path_tag, x, y = work
    base, dirty = forget_greedy_walks(path_tag)
    nSA = Q.shape[0] * nA
    for ep in range(episodes):
        epsilon = episode_value(eps_sched, ep)
        alpha_ep = episode_value(alpha_sched, ep)
        alpha_sum = 0.0
        S = reset_state(start_state, start_cum, st)
        G = 0.0
        end = TIMEOUT
        T = 0
        while max_steps > T:
            A = epsilon_greedy(Q, S, nA, valid, epsilon, st)
            S2, R, o = env_step(S, A, nA, K, next_state, cum_prob, reward, outcome, st)
            T += 1
            G += R
            # The coin decides which table learns; each table keeps its own visit counts.
            if rng_uniform(st) < 0.5:
                alpha = step_size(alpha_sched, alpha_ep, visits, S * nA + A)
                target = R
                if o == CONTINUE:
                    target += gamma * Q2[S2, greedy_random_tie(Q1, S2, nA, valid, st)]
                Q1[S, A] += alpha * (target - Q1[S, A])
            else:
                alpha = step_size(alpha_sched, alpha_ep, visits, nSA + S * nA + A)
                target = R
                if o == CONTINUE:
                    target += gamma * Q1[S2, greedy_random_tie(Q2, S2, nA, valid, st)]
                Q2[S, A] += alpha * (target - Q2[S, A])
            alpha_sum += alpha
            q_old = Q[S, A]
            Q[S, A] = Q1[S, A] + Q2[S, A]
            if not dirty:
                dirty = greedy_may_change(Q, S, A, q_old, nA, valid, path_tag, base)
            if o != CONTINUE:
                end = o
                break
            S = S2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        base, dirty = record_greedy(
            ep, Q, nA, K, valid, next_state, cum_prob, outcome, start_state, start_cum, path_tag,
            base, dirty, check_every, t_greedy_len, t_greedy_success, x, y)
