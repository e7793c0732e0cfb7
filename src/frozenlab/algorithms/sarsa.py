"""SARSA (Sutton & Barto, section 6.4), on-policy TD control with an ε-greedy policy.

    Loop for each episode:
        Initialize S
        Choose A from S using policy derived from Q (ε-greedy)
        Loop for each step of episode:
            Take action A, observe R, S'
            Choose A' from S' using policy derived from Q (ε-greedy)
            Q(S,A) ← Q(S,A) + α [R + γ Q(S',A') − Q(S,A)]
            S ← S'; A ← A'
        until S is terminal

A' is chosen once and then executed in the next step: the action that is bootstrapped from is
the action taken, which is what makes SARSA on-policy.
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
    record_episode,
    record_greedy,
    reset_state,
)
from ._schedule import episode_value, step_size


@njit(**KERNEL)
def sarsa_kernel(env, nA, K, start_state, Q, episodes, max_steps, gamma, eps_sched, alpha_sched,
                 visits, st, check_every, trace, work):
    next_state, cum_prob, reward, outcome, valid, start_cum = env
    t_greedy_len, t_greedy_success = trace[3], trace[4]
    path_tag, x, y = work
    base, _ = forget_greedy_walks(path_tag)
    for ep in range(episodes):
        epsilon = episode_value(eps_sched, ep)
        alpha_ep = episode_value(alpha_sched, ep)
        alpha_sum = 0.0
        S = reset_state(start_state, start_cum, st)
        A = epsilon_greedy(Q, S, nA, valid, epsilon, st)
        G = 0.0
        end = TIMEOUT
        T = 0
        while max_steps > T:
            S2, R, o = env_step(S, A, nA, K, next_state, cum_prob, reward, outcome, st)
            T += 1
            G += R
            alpha = step_size(alpha_sched, alpha_ep, visits, S * nA + A)
            alpha_sum += alpha
            if o != CONTINUE:
                # Terminal: Q(terminal, ·) = 0, so the target is R alone; no A' is drawn.
                Q[S, A] += alpha * (R - Q[S, A])
                end = o
                break
            # A' is drawn now and executed in the next iteration (A ← A'). At the step limit
            # we still bootstrap from Q(S', A'): the cut is not a terminal state.
            A2 = epsilon_greedy(Q, S2, nA, valid, epsilon, st)
            Q[S, A] += alpha * (R + gamma * Q[S2, A2] - Q[S, A])
            S, A = S2, A2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        # The greedy walk is recomputed after every episode (``dirty`` always true): checking each
        # update with ``greedy_may_change``, as Q-learning does, was measured to cost SARSA more
        # than the recomputations it saves (about 5 % slower on both built-in lakes).
        base, _ = record_greedy(
            ep, Q, nA, K, valid, next_state, cum_prob, outcome, start_state, start_cum, path_tag,
            base, True, check_every, t_greedy_len, t_greedy_success, x, y)
