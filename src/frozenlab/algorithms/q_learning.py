"""Q-learning (Sutton & Barto, section 6.5), off-policy TD control with an ε-greedy behaviour.

    Loop for each episode:
        Initialize S
        Loop for each step of episode:
            Choose A from S using policy derived from Q (ε-greedy)
            Take action A, observe R, S'
            Q(S,A) ← Q(S,A) + α [R + γ max_a Q(S',a) − Q(S,A)]
            S ← S'
        until S is terminal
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
    max_valid,
    record_episode,
    record_greedy,
    reset_state,
)
from ._schedule import episode_value, step_size


@njit(**KERNEL)
def q_learning_kernel(env, nA, K, start_state, Q, episodes, max_steps, gamma, eps_sched,
                      alpha_sched, visits, st, check_every, trace, work):
    next_state, cum_prob, reward, outcome, valid, start_cum = env
    t_greedy_len, t_greedy_success = trace[3], trace[4]
    path_tag, x, y = work
    base, dirty = forget_greedy_walks(path_tag)
    for ep in range(episodes):
        epsilon = episode_value(eps_sched, ep)
        alpha_ep = episode_value(alpha_sched, ep)
        alpha_sum = 0.0
        S = reset_state(start_state, start_cum, st)
        G = 0.0  # undiscounted return of the episode, for the trace
        end = TIMEOUT
        T = 0
        while max_steps > T:
            A = epsilon_greedy(Q, S, nA, valid, epsilon, st)
            S2, R, o = env_step(S, A, nA, K, next_state, cum_prob, reward, outcome, st)
            T += 1
            G += R
            alpha = step_size(alpha_sched, alpha_ep, visits, S * nA + A)
            alpha_sum += alpha
            if o == CONTINUE:
                # Not terminal: bootstrap from the best valid action in S'. This holds also for
                # the last step before the step limit: a time-limit cut is not a terminal state.
                target = R + gamma * max_valid(Q, S2, nA, valid)
            else:
                # Terminal (goal or hole): no bootstrap, the value of a terminal state is 0.
                target = R
            q_old = Q[S, A]
            Q[S, A] = q_old + alpha * (target - q_old)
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
