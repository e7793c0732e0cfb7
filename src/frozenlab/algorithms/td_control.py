"""Q-learning and Expected SARSA (Sutton & Barto, sections 6.5 and 6.6): off-policy TD control
with an ε-greedy behaviour, one kernel whose target is the only difference.

    Loop for each episode:
        Initialize S
        Loop for each step of episode:
            Choose A from S using policy derived from Q (ε-greedy)
            Take action A, observe R, S'
            Q(S,A) ← Q(S,A) + α [R + γ max_a Q(S',a) − Q(S,A)]              (Q-learning)
            Q(S,A) ← Q(S,A) + α [R + γ Σ_a π(a|S') Q(S',a) − Q(S,A)]        (Expected SARSA)
            S ← S'
        until S is terminal

``params.target`` picks the target (``TARGET_MAX`` or ``TARGET_EXPECTED``); under ε-greedy the
expectation is ε · mean_valid Q(S',·) + (1 − ε) · max_valid Q(S',·) (see ``expected_value``).
"""

from __future__ import annotations

from numba import njit

from .arguments import TARGET_EXPECTED
from .core import (
    CONTINUE,
    begin_greedy_checks,
    check_greedy,
    env_step,
    episode_rates,
    epsilon_greedy,
    expected_value,
    max_valid,
    note_update,
    record_episode,
    reset_state,
    step_size,
)
from .jit import KERNEL


@njit(**KERNEL)
def td_control_kernel(env, params, Q, st, trace, work):
    """Train ``Q`` in place for ``params.episodes`` episodes of Q-learning (``params.target ==
    TARGET_MAX``) or Expected SARSA (``TARGET_EXPECTED``); see :mod:`.arguments` for the
    arguments."""
    gamma = params.gamma
    expected = params.target == TARGET_EXPECTED
    base, dirty = begin_greedy_checks(work)
    for ep in range(params.episodes):
        epsilon, alpha_ep = episode_rates(params, ep)
        alpha_sum = 0.0
        S = reset_state(env, st)
        G = 0.0  # undiscounted return of the episode, for the trace
        end = CONTINUE  # unless a terminal move ends it, the step limit cuts the episode
        T = 0
        while params.max_steps > T:
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            G += R
            alpha = step_size(params, alpha_ep, work, S * env.n_actions + A)
            alpha_sum += alpha
            target = R
            if o == CONTINUE:
                # Not terminal: bootstrap from S'. This holds also for the last step before the
                # step limit: a time-limit cut is not a terminal state.
                if expected:
                    target += gamma * expected_value(Q, S2, env, epsilon)
                else:
                    target += gamma * max_valid(Q, S2, env)
            # Terminal (goal or hole): no bootstrap, the value of a terminal state is 0.
            q_old = Q[S, A]
            Q[S, A] = q_old + alpha * (target - q_old)
            dirty = note_update(dirty, Q, S, A, q_old, env, work, base)
            if o != CONTINUE:
                end = o
                break
            S = S2
        record_episode(trace, ep, end, T, G, alpha_sum, T)  # one update per move
        base, dirty = check_greedy(ep, Q, env, params, trace, work, base, dirty)
