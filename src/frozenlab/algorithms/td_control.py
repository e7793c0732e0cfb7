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

from ..model import CONTINUE
from .arguments import TARGET_EXPECTED
from .books import (
    begin_episode,
    check_greedy,
    end_call,
    note_reward,
    note_update,
    record_episode,
    step_size,
)
from .core import env_step, epsilon_greedy, expected_value, max_valid, reset_state
from .jit import KERNEL


@njit(**KERNEL)
def td_control_kernel(env, params, Q, st, books, work):
    """Train ``Q`` in place, episodes ``books.run[0]`` to ``params.episodes`` (or until the
    call's work is done), of Q-learning (``params.target == TARGET_MAX``) or Expected SARSA
    (``TARGET_EXPECTED``); see :mod:`.arguments` for the arguments."""
    gamma = params.gamma
    expected = params.target == TARGET_EXPECTED
    work_left = books.run[1]
    for ep in range(books.run[0], params.episodes):
        epsilon, alpha_ep = begin_episode(books, params, ep)
        S = reset_state(env, st)
        end = CONTINUE  # unless a terminal move ends it, the episode is cut
        T = 0
        while T < params.cut_length:  # noqa: SIM300 (T, the moves so far, is no constant)
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            note_reward(books, R)
            alpha = step_size(books, params, alpha_ep, work.visits, S * env.n_actions + A)
            target = R
            if o == CONTINUE:
                # Not terminal: bootstrap from S'. This holds also for the last move before the
                # episode is cut: a time-limit cut is not a terminal state.
                if expected:
                    target += gamma * expected_value(Q, S2, env, epsilon)
                else:
                    target += gamma * max_valid(Q, S2, env)
            # Terminal (goal or hole): no bootstrap, the value of a terminal state is 0.
            q_old = Q[S, A]
            Q[S, A] = q_old + alpha * (target - q_old)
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
