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
from .core import env_step, epsilon_greedy, reset_state
from .jit import KERNEL


@njit(**KERNEL)
def sarsa_kernel(env, params, Q, st, books, work):
    """Train ``Q`` in place, episodes ``books.run[0]`` to ``params.episodes`` (or until the
    call's work is done), of SARSA; see :mod:`.arguments` for the arguments."""
    gamma = params.gamma
    # On a stochastic model the exact greedy check is made only when the greedy policy may
    # have changed, which note_update tells after each update.
    stochastic = books.trace.greedy_success.shape[0] > 0
    work_left = books.run[1]
    for ep in range(books.run[0], params.episodes):
        epsilon, alpha_ep = begin_episode(books, params, ep)
        S = reset_state(env, st)
        A = epsilon_greedy(Q, S, env, epsilon, st)
        end = CONTINUE
        T = 0
        while T < params.cut_length:  # noqa: SIM300 (T, the moves so far, is no constant)
            S2, R, o = env_step(env, S, A, st)
            T += 1
            note_reward(books, R)
            alpha = step_size(books, params, alpha_ep, work.visits, S * env.n_actions + A)
            if o != CONTINUE:
                # Terminal: Q(terminal, ·) = 0, so the target is R alone; no A' is drawn.
                q_old = Q[S, A]
                Q[S, A] = q_old + alpha * (R - q_old)
                if stochastic:
                    note_update(books, Q, env, S, A, q_old)
                end = o
                break
            # A' is drawn now and executed in the next iteration (A ← A'). When the episode is
            # about to be cut we still bootstrap from Q(S', A'): the cut is not a terminal state.
            A2 = epsilon_greedy(Q, S2, env, epsilon, st)
            q_old = Q[S, A]
            Q[S, A] = q_old + alpha * (R + gamma * Q[S2, A2] - q_old)
            if stochastic:
                note_update(books, Q, env, S, A, q_old)
            S, A = S2, A2
        record_episode(books, ep, end, T)
        # On a deterministic model the greedy walk is recomputed after every episode
        # (``rewalk``): checking each update with ``note_update``, as Q-learning does, was
        # measured to cost SARSA more than the recomputations it saves (about 5 % slower on
        # both built-in lakes).
        work_left -= T + 1 + check_greedy(books, ep, Q, env, rewalk=True)
        if work_left <= 0:
            end_call(books, ep + 1, work_left)
            return
    end_call(books, params.episodes, work_left)
