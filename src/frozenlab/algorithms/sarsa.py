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

from .core import (
    CONTINUE,
    begin_greedy_checks,
    check_greedy,
    env_step,
    episode_rates,
    epsilon_greedy,
    record_episode,
    reset_state,
    step_size,
)
from .jit import KERNEL


@njit(**KERNEL)
def sarsa_kernel(env, params, Q, st, trace, work):
    """Train ``Q`` in place for ``params.episodes`` episodes of SARSA; see :mod:`.arguments` for the
    arguments."""
    gamma = params.gamma
    base, _ = begin_greedy_checks(work)
    for ep in range(params.episodes):
        epsilon, alpha_ep = episode_rates(params, ep)
        alpha_sum = 0.0
        S = reset_state(env, st)
        A = epsilon_greedy(Q, S, env, epsilon, st)
        G = 0.0
        end = CONTINUE
        T = 0
        while params.max_steps > T:
            S2, R, o = env_step(env, S, A, st)
            T += 1
            G += R
            alpha = step_size(params, alpha_ep, work, S * env.n_actions + A)
            alpha_sum += alpha
            if o != CONTINUE:
                # Terminal: Q(terminal, ·) = 0, so the target is R alone; no A' is drawn.
                Q[S, A] += alpha * (R - Q[S, A])
                end = o
                break
            # A' is drawn now and executed in the next iteration (A ← A'). At the step limit
            # we still bootstrap from Q(S', A'): the cut is not a terminal state.
            A2 = epsilon_greedy(Q, S2, env, epsilon, st)
            Q[S, A] += alpha * (R + gamma * Q[S2, A2] - Q[S, A])
            S, A = S2, A2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        # The greedy walk is recomputed after every episode (``dirty`` always true): checking each
        # update with ``note_update``, as Q-learning does, was measured to cost SARSA more than
        # the recomputations it saves (about 5 % slower on both built-in lakes).
        base, _ = check_greedy(ep, Q, env, params, trace, work, base, True)
