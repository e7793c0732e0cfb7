"""The kernels' arguments: what they are, and how :func:`prepare` builds them for a run.

Every kernel has one signature, ``kernel(env, params, q, rng, books, work)``:

- ``env`` (:class:`Env`): the model, flattened (read only);
- ``params`` (:class:`Params`): the run's numbers (episodes, the length at which an episode is
  cut, γ, encoded schedules);
- ``q``: the (S, A) float64 table, learned in place;
- ``rng``: the four uint64 words of the xoshiro256** generator, advanced in place;
- ``books`` (:class:`Books`): the bookkeeping outside the learner's box: the :class:`Trace` it
  writes (one entry per episode), the running episode's tallies, the greedy checks' state and
  the call's own range (:attr:`Books.run`: the episode it starts at, the work it may do);
- ``work`` (:class:`Work`): what the box itself keeps: visit counts (for α = 1/n), Double Q's
  two tables, Monte Carlo's episode buffers.

They are named tuples of arrays and numbers, so a kernel holds no numba object (and needs no
reference counting): numba compiles a field access to a load, so a kernel reads ``env.valid``
or ``books.trace.length[ep]`` at the speed of a positional argument. Fields a learner does not
use hold empty arrays. :func:`prepare` builds all four for a run; :func:`.kernels.run` calls the
kernel. This module imports no numba: the package imports it without compiling anything.

A run may be cut into several calls (``training.train()`` does, so that it can report progress
and be interrupted): everything a kernel carries from one episode to the next is in ``q``,
``rng``, ``books`` and ``work``, so calls that continue where the last one stopped give the
bits of one call. A call runs episodes ``books.run[0]`` up to ``params.episodes`` and stops
early, after a whole episode, once it has done ``books.run[1]`` units of work (an episode's
moves plus one; an exact greedy check, :attr:`Books.solve_units`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..model import CONTINUE, TabularModel
from ..schedules import Schedule

__all__ = ["Env", "Params", "Trace", "Books", "Work", "TARGET_MAX", "TARGET_EXPECTED", "prepare",
           "band_width", "solve_units", "CHECK_FIXED_UNITS", "OPS_PER_UNIT"]

#: TD control targets (``Params.target``): Q-learning's max over valid actions, or Expected
#: SARSA's expectation under the ε-greedy policy.
TARGET_MAX, TARGET_EXPECTED = 0, 1


class Env(NamedTuple):
    """The model as the kernels read it (see :attr:`TabularModel.kernel_arrays`). Outcome ``k``
    of action ``a`` in state ``s`` sits at index ``(s * n_actions + a) * n_outcomes + k``;
    ``valid`` is indexed by ``s * n_actions + a``."""

    next_state: np.ndarray  # int64
    cum_prob: np.ndarray  # float64, cumulative over k; the last used slot holds +inf
    reward: np.ndarray  # float64
    outcome: np.ndarray  # int8: CONTINUE, GOAL or FAIL
    valid: np.ndarray  # bool
    start_cum: np.ndarray  # float64 (S,): cumulative start distribution, +inf at the end
    n_actions: int
    n_outcomes: int  # K, outcome slots per (s, a); 1 on a deterministic model
    start_state: int  # the fixed start state, or -1 to draw it from start_cum


class Params(NamedTuple):
    """The numbers of one run."""

    episodes: int
    cut_length: int  # an episode still running after this many moves is cut (the step limit,
    # or the safety cap of a run without one)
    gamma: float
    epsilon: tuple  # Schedule.encode(): (kind, a, b, c)
    alpha: tuple
    first_visit: bool  # Monte Carlo only
    learn_truncated: bool  # Monte Carlo only
    target: int  # TD control only: TARGET_MAX or TARGET_EXPECTED


class Trace(NamedTuple):
    """Per-episode outputs, index ``ep`` = episode ``ep + 1``."""

    outcome: np.ndarray  # int8: GOAL, FAIL, or CONTINUE when the episode was cut
    length: np.ndarray  # int32 moves
    ret: np.ndarray  # float32 undiscounted return
    greedy_length: np.ndarray  # int32 moves of the greedy policy to the goal, -1 if it fails
    greedy_success: np.ndarray  # float32, stochastic models only (else empty)
    alpha_mean: np.ndarray  # float32 mean α of the episode's updates, visit-count α only


class Books(NamedTuple):
    """A kernel's bookkeeping, kept outside its box (see :mod:`.books`): preallocated arrays,
    written in place."""

    trace: Trace
    tally: np.ndarray  # float64 (3,): the running episode's undiscounted return, and (for a
    # visit-count α) the sum of its updates' α and their number
    run: np.ndarray  # int64 (2,): the next episode to run, and the work units this call may
    # do; the caller sets both before a call, the kernel both when it returns (books.end_call)
    walk: np.ndarray  # int64 (2,): the tag base of the last greedy walk, and 1 while an update
    # since then may have changed it (books.check_greedy)
    path_tag: np.ndarray  # int64 (S,): tags of the greedy walks (books.greedy_path_length); on
    # a stochastic model, the greedy action of every state when it was last compared
    check: np.ndarray  # int64 (3,), stochastic models: 1 while the greedy policy may differ from
    # the one last checked exactly, the checks' credit in work units, and the number of exact
    # checks made (books.check_greedy)
    x: np.ndarray  # float64 (S,): the exact check's right-hand side, then its solution
    band: np.ndarray  # float64 (S·(2·band_width + 1),): the exact check's banded matrix
    reach: np.ndarray  # int64 (S,): 1 where the greedy policy can reach the goal
    rev_start: np.ndarray  # int64 (S + 1,): the greedy policy's moves, by target state
    rev_from: np.ndarray  # int64 (S·K,)
    queue: np.ndarray  # int64 (S,)
    band_width: int  # the largest |s' − s| of a move that does not end the episode
    solve_units: int  # work units of one exact check
    check_every: int  # stochastic models: check at episodes 0, k, 2k, ... (k >= 1), or when the
    # credit allows (0, the default: books.check_greedy)


class Work(NamedTuple):
    """What a learner's box keeps across episodes and its scratch space; a learner's unused
    fields are empty."""

    visits: np.ndarray  # int64 updates per (s, a) (Double Q: per table, 2·S·A)
    q1: np.ndarray  # float64 (S, A): Double Q's two tables
    q2: np.ndarray
    ep_states: np.ndarray  # int64 (cut_length,): Monte Carlo's episode
    ep_actions: np.ndarray
    ep_rewards: np.ndarray  # float64
    first_time: np.ndarray  # int64 (S·A,): time of the first visit of (s, a) in the episode, or -1


def _encode(schedule: Schedule) -> tuple:
    kind, a, b, c = schedule.encode()
    return int(kind), float(a), float(b), float(c)


def band_width(model: TabularModel) -> int:
    """The largest distance |s' − s| between a state and a state its moves may lead to without
    ending the episode: the half-width of the band in which the exact check's matrix lies
    (the number of columns of a lake, whose states are numbered row by row)."""
    moves = (model.prob > 0) & (model.outcome == CONTINUE)
    if not moves.any():
        return 0
    s = np.broadcast_to(np.arange(model.n_states)[:, None, None], moves.shape)
    return int(np.abs(model.next_state[moves] - s[moves]).max())


def solve_units(n_states: int, width: int, n_outcomes: int) -> int:
    """The work units of one exact greedy check on a model of ``n_states`` states, band
    half-width ``width`` and ``n_outcomes`` outcome slots: :data:`CHECK_FIXED_UNITS`, and the
    elimination's S·w² multiply-adds and the assembly's S·(2w + 1 + 4K) steps at
    :data:`OPS_PER_UNIT` of them a unit (a unit is about one environment step of a kernel)."""
    ops = n_states * (width * width + 2 * width + 1 + 4 * n_outcomes)
    return CHECK_FIXED_UNITS + -(-ops // OPS_PER_UNIT)


#: The calibration of :func:`solve_units`, from the time a check adds to the episode after
#: which it is made, in a run (``benchmarks/bench_slippery.py --price``: a check every 100
#: episodes, whose code and data the learning between two checks has pushed out of the
#: processor's caches and branch predictor, so that it costs about twice what checks in a
#: loop do): about 8 µs on the 4x4 lake with slip 0.2, 18-26 µs on a random 8x8 lake, 23-52 µs
#: on 10x10 and 49-53 µs on 16x16, over the five learners, where an environment step took
#: 80-150 ns. A fixed part, and a part that grows more slowly than S·w² (much of the band
#: stays zero): the units below (137, 472, 932 and 4916 units) are at least the measured price
#: on each of these lakes, so the budget of :data:`.books.CHECK_COST_RATIO` holds.
CHECK_FIXED_UNITS = 100
OPS_PER_UNIT = 16


def prepare(algorithm: str, model: TabularModel, q: np.ndarray, *, episodes: int, cut_length: int,
            gamma: float, epsilon: Schedule, alpha: Schedule, check_every: int,
            first_visit: bool = True, learn_truncated: bool = True
            ) -> tuple[Env, Params, Books, Work]:
    """The kernel arguments of one run of ``algorithm`` (a canonical name) on ``model``, with
    ``q`` the initial table (Double Q splits it into two halves). The books start the greedy
    checks afresh (no walk yet: the first check walks); a kernel call continues them, so the
    same arguments may be passed to several calls (``train()`` first calls with no episode,
    then runs the episodes in calls of bounded work). ``books.run`` starts at episode 0 with no
    bound on the work. ``check_every`` 0 lets the credit decide when a stochastic model's
    greedy policy is checked exactly (:func:`.books.check_greedy`)."""
    S, A, K = model.n_states, model.n_actions, model.max_outcomes
    next_state, cum_prob, reward, outcome, _n_outcomes, valid, start_cum = model.kernel_arrays
    env = Env(next_state=next_state, cum_prob=cum_prob, reward=reward, outcome=outcome,
              valid=valid, start_cum=start_cum, n_actions=A, n_outcomes=K,
              # A fixed start (every lake) is passed as a state; only a distribution is sampled.
              start_state=model.start_state if np.count_nonzero(model.start) == 1 else -1)
    params = Params(episodes=episodes, cut_length=cut_length, gamma=float(gamma),
                    epsilon=_encode(epsilon), alpha=_encode(alpha), first_visit=bool(first_visit),
                    learn_truncated=bool(learn_truncated),
                    target=TARGET_EXPECTED if algorithm == "expected_sarsa" else TARGET_MAX)
    stochastic = not model.is_deterministic
    trace = Trace(
        outcome=np.zeros(episodes, dtype=np.int8),
        length=np.zeros(episodes, dtype=np.int32),
        ret=np.zeros(episodes, dtype=np.float32),
        greedy_length=np.zeros(episodes, dtype=np.int32),
        greedy_success=np.zeros(episodes if stochastic else 0, dtype=np.float32),
        alpha_mean=np.zeros(episodes if alpha.kind == "visit_count" else 0, dtype=np.float32),
    )
    width = band_width(model) if stochastic else 0
    n_exact = S if stochastic else 0  # the exact check's arrays, on stochastic models only
    books = Books(trace=trace, tally=np.zeros(3),
                  run=np.array([0, np.iinfo(np.int64).max], dtype=np.int64),
                  walk=np.array([0, 1], dtype=np.int64), path_tag=np.zeros(S, dtype=np.int64),
                  check=np.array([1, 0, 0], dtype=np.int64), x=np.zeros(n_exact),
                  band=np.zeros(n_exact * (2 * width + 1)),
                  reach=np.zeros(n_exact, dtype=np.int64),
                  rev_start=np.zeros(n_exact + 1 if stochastic else 0, dtype=np.int64),
                  rev_from=np.zeros(n_exact * K, dtype=np.int64),
                  queue=np.zeros(n_exact, dtype=np.int64), band_width=width,
                  solve_units=solve_units(S, width, K) if stochastic else 0,
                  check_every=check_every)
    double = algorithm == "double_q"
    mc = algorithm == "mc"
    empty_i, empty_f = np.zeros(0, dtype=np.int64), np.zeros(0)
    work = Work(
        visits=np.zeros(S * A * (2 if double else 1), dtype=np.int64),
        # each table starts at half of q_init; the kernel keeps q = q1 + q2
        q1=q / 2 if double else np.zeros((0, 0)), q2=q / 2 if double else np.zeros((0, 0)),
        ep_states=np.zeros(cut_length, dtype=np.int64) if mc else empty_i,
        ep_actions=np.zeros(cut_length, dtype=np.int64) if mc else empty_i,
        ep_rewards=np.zeros(cut_length) if mc else empty_f,
        first_time=np.full(S * A, -1, dtype=np.int64) if mc else empty_i,
    )
    return env, params, books, work
