"""Expected SARSA (Sutton & Barto, section 6.6): the SARSA target with Q(S',A') replaced by its
expectation under the ε-greedy policy,

    Q(S,A) ← Q(S,A) + α [R + γ Σ_a π(a|S') Q(S',a) − Q(S,A)].

Under ε-greedy with uniform tie-breaking over the m valid actions, every maximiser has value
max Q(S',·), so Σ_a π(a|S') Q(S',a) = ε · mean_valid Q(S',·) + (1 − ε) · max_valid Q(S',·).
"""

from __future__ import annotations

from numba import njit

from ._core import (
    CONTINUE,
    HELPER,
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


@njit(**HELPER)
def expected_value(Q, s, nA, valid, epsilon):
    base = s * nA
    total = 0.0
    m = 0
    for a in range(nA):
        if valid[base + a]:
            total += Q[s, a]
            m += 1
    return epsilon * (total / m) + (1.0 - epsilon) * max_valid(Q, s, nA, valid)


@njit(**KERNEL)
def expected_sarsa_kernel(env, nA, K, start_state, Q, episodes, max_steps, gamma, eps_sched,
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
        G = 0.0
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
                target = R + gamma * expected_value(Q, S2, nA, valid, epsilon)
            else:
                target = R  # terminal: no bootstrap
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
