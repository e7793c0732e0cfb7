"""First-visit Monte Carlo control without exploring starts, for ε-soft policies
(Sutton & Barto, section 5.4; the report's Figure 3 without the exploring start).

    Loop for each episode:
        Generate an episode from the start following π (ε-greedy in Q):
            S0, A0, R1, S1, A1, R2, ..., S_{T-1}, A_{T-1}, R_T
        G ← 0
        Loop for each step of episode, t = T-1, T-2, ..., 0:
            G ← γ G + R_{t+1}
            Unless the pair (S_t, A_t) appears in S0, A0, ..., S_{t-1}, A_{t-1}:
                Append G to Returns(S_t, A_t)
                Q(S_t, A_t) ← average(Returns(S_t, A_t))
        (π improves implicitly: it is ε-greedy in the updated Q.)

Departures from the box, and why:
- The average is kept incrementally, Q ← Q + (G − Q)/n: the same number without storing the
  returns. A constant α (or any α schedule) may replace 1/n.
- An episode cut by the step limit has no final return. By default MC still learns from it,
  using the discounted sum of the rewards it did see (a truncated return: biased, but it is how
  the report's MC met long episodes); with ``learn_truncated = False`` such episodes are dropped.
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
def mc_kernel(env, params, Q, st, books, work):
    """Train ``Q`` in place, episodes ``books.run[0]`` to ``params.episodes`` (or until the
    call's work is done), of Monte Carlo control (first-visit unless ``params.first_visit`` is
    false); see :mod:`.arguments` for the arguments."""
    gamma, nA = params.gamma, env.n_actions
    # On a stochastic model the exact greedy check is made only when the greedy policy may
    # have changed, which note_update tells after each update.
    stochastic = books.trace.greedy_success.shape[0] > 0
    ep_states, ep_actions, ep_rewards = work.ep_states, work.ep_actions, work.ep_rewards
    first_time = work.first_time
    work_left = books.run[1]
    for ep in range(books.run[0], params.episodes):
        epsilon, alpha_ep = begin_episode(books, params, ep)
        # ---- generate one episode with the current ε-greedy policy
        S = reset_state(env, st)
        end = CONTINUE
        T = 0
        while T < params.cut_length:  # noqa: SIM300 (T, the moves so far, is no constant)
            A = epsilon_greedy(Q, S, env, epsilon, st)
            S2, R, o = env_step(env, S, A, st)
            ep_states[T], ep_actions[T], ep_rewards[T] = S, A, R
            # First-visit detection: first_time[s*nA + a] holds the time step of the first
            # occurrence of (s, a) in this episode, or -1 if it has not occurred yet. It is set
            # here, on the way forward, so the backward pass can tell in O(1) whether step t is
            # the first visit (t == first_time) instead of scanning S0..S_{t-1}.
            idx = S * nA + A
            if first_time[idx] < 0:
                first_time[idx] = T
            T += 1
            note_reward(books, R)
            if o != CONTINUE:
                end = o
                break
            S = S2
        # ---- one backward pass: G ← γG + R, update only at first visits
        if end != CONTINUE or params.learn_truncated:
            G = 0.0
            for t in range(T - 1, -1, -1):
                G = gamma * G + ep_rewards[t]
                idx = ep_states[t] * nA + ep_actions[t]
                if params.first_visit and first_time[idx] != t:
                    continue  # (S_t, A_t) also occurs earlier: not its first visit
                alpha = step_size(books, params, alpha_ep, work.visits, idx)
                s, a = ep_states[t], ep_actions[t]
                q_old = Q[s, a]
                Q[s, a] = q_old + alpha * (G - q_old)
                if stochastic:
                    note_update(books, Q, env, s, a, q_old)
        # reset the first-visit marks of this episode only: O(T), not O(states × actions)
        for t in range(T):
            first_time[ep_states[t] * nA + ep_actions[t]] = -1
        record_episode(books, ep, end, T)
        # On a deterministic model the greedy walk is recomputed after every episode
        # (``rewalk``): checking each update of the backward pass with ``note_update``, as
        # Q-learning does, was measured to cost about what the recomputations it saves cost
        # (slightly more with the default hyperparameters), so MC keeps the plain recomputation.
        work_left -= T + 1 + check_greedy(books, ep, Q, env, rewalk=True)
        if work_left <= 0:
            end_call(books, ep + 1, work_left)
            return
    end_call(books, params.episodes, work_left)
