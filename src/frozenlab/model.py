"""The MDP as arrays: one source of truth for the env, the learners and the planner.

For every (state, action) a :class:`TabularModel` holds up to ``K`` outcomes, each a next state,
a probability, a reward and an outcome kind (``CONTINUE``, ``GOAL`` or ``FAIL``: a terminal
outcome that is not the goal, such as a hole). Terminal states keep Gymnasium's convention of one
self-loop of probability 1, reward 0, flagged terminal; no learner ever acts from them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .maps import LakeMap

__all__ = [
    "TabularModel",
    "REWARD_SCHEMES",
    "CONTINUE",
    "GOAL",
    "FAIL",
    "LEFT",
    "DOWN",
    "RIGHT",
    "UP",
    "ACTION_NAMES",
    "resolve_rewards",
    "resolve_model",
    "Rewards",
]

LEFT, DOWN, RIGHT, UP = 0, 1, 2, 3
ACTION_NAMES = ("left", "down", "right", "up")
#: (row, col) displacement of each action, in Gymnasium's order.
MOVES = ((0, -1), (1, 0), (0, 1), (-1, 0))

#: Outcome of one transition, and of an episode (the outcome of its last move): ``CONTINUE``
#: (not terminal; as an episode's outcome, the step limit cut it), ``GOAL`` (the frisbee) or
#: ``FAIL`` (a hole). The only definition: kernels, metrics and reports import these.
CONTINUE, GOAL, FAIL = 0, 1, 2
#: State kinds, shared with the outcome codes: 0 ordinary, 1 goal, 2 hole / failure.
ICE, GOAL_STATE, HOLE = 0, 1, 2

#: Reward schemes as (goal, hole, step).
REWARD_SCHEMES: dict[str, tuple[float, float, float]] = {
    "original": (1.0, -1.0, 0.0),
    "reshaped": (10.0, -1.0, -0.01),
}
ACTION_SETS = ("all", "valid")

#: A reward argument: a scheme name from :data:`REWARD_SCHEMES` or ``(goal, hole, step)``.
Rewards = str | tuple[float, float, float]


def resolve_rewards(rewards) -> tuple[float, float, float]:
    """``"original"``, ``"reshaped"``, a ``(goal, hole, step)`` triple of finite numbers, or the
    triple as text, ``"GOAL,HOLE,STEP"`` (as ``--rewards`` takes it: ``"10,-1,-0.01"``)."""
    if isinstance(rewards, str) and "," in rewards:
        try:
            triple = tuple(float(part) for part in rewards.split(","))
        except ValueError:
            triple = ()
        if len(triple) == 3 and all(math.isfinite(v) for v in triple):
            return triple  # type: ignore[return-value]
        raise ValueError(f"rewards: expected 'original', 'reshaped' or three finite numbers "
                         f"GOAL,HOLE,STEP, got {rewards!r}")
    if isinstance(rewards, str):
        try:
            return REWARD_SCHEMES[rewards]
        except KeyError:
            raise ValueError(
                f"rewards: unknown scheme {rewards!r}, expected 'original', 'reshaped' "
                "or (goal, hole, step)"
            ) from None
    if (
        isinstance(rewards, Sequence)
        and len(rewards) == 3
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in rewards)
        and all(math.isfinite(v) for v in rewards)
    ):
        return tuple(float(v) for v in rewards)  # type: ignore[return-value]
    raise ValueError(
        f"rewards: expected 'original', 'reshaped' or (goal, hole, step) finite numbers, "
        f"got {rewards!r}"
    )


def _check_slip(slip) -> float:
    if isinstance(slip, bool) or not isinstance(slip, int | float) or not 0.0 <= slip <= 1.0:
        raise ValueError(f"slip: expected a probability in [0, 1], got {slip!r}")
    return float(slip)


@dataclass(frozen=True, eq=False)
class TabularModel:
    """A finite episodic MDP held as arrays of shape (states, actions, outcomes).

    Attributes:
        next_state: int64 (S, A, K) next state of each outcome.
        prob: float64 (S, A, K) probability of each outcome (0 for unused slots).
        reward: float64 (S, A, K) reward of each outcome.
        outcome: int8 (S, A, K) ``CONTINUE``, ``GOAL`` or ``FAIL``.
        n_outcomes: int64 (S, A) number of used outcome slots.
        valid: bool (S, A) the actions offered in each state.
        start: float64 (S,) the start-state distribution.
        state_kind: int8 (S,) ``ICE``, ``GOAL_STATE`` or ``HOLE`` (terminal kinds).
        lake: the :class:`LakeMap` it was built from, if any.
    """

    next_state: np.ndarray
    prob: np.ndarray
    reward: np.ndarray
    outcome: np.ndarray
    n_outcomes: np.ndarray
    valid: np.ndarray
    start: np.ndarray
    state_kind: np.ndarray
    lake: LakeMap | None = None
    rewards: tuple[float, float, float] | None = None
    actions: str = "all"
    slip: float = 0.0
    name: str = "model"
    shape: tuple[int, int] | None = field(default=None)

    def __post_init__(self):
        for name in ("next_state", "prob", "reward", "outcome", "n_outcomes", "valid", "start",
                     "state_kind"):
            getattr(self, name).setflags(write=False)

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_lake(
        cls,
        lake: LakeMap | str | Sequence[str],
        rewards: Rewards = "original",
        actions: str = "all",
        slip: float = 0.0,
    ) -> TabularModel:
        """The frozen lake MDP.

        Args:
            lake: a :class:`LakeMap`, a built-in name, a file path or rows.
            rewards: ``"original"`` (+1 goal, -1 hole, 0 otherwise), ``"reshaped"`` (+10, -1,
                -0.01 a step) or any ``(goal, hole, step)``.
            actions: ``"all"`` or ``"valid"`` (only the moves that keep the robot on the grid
                are offered, ``valid``; an action not offered leaves the robot in place with
                the step reward, on a slippery lake too).
            slip: probability of sliding to one of the two perpendicular directions (half each),
                as Gymnasium's slippery lake (its default ``success_rate=1/3`` is ``slip=2/3``).
        """
        lake = LakeMap.resolve(lake)
        goal_r, hole_r, step_r = resolve_rewards(rewards)
        if actions not in ACTION_SETS:
            raise ValueError(f"actions: expected 'all' or 'valid', got {actions!r}")
        slip = _check_slip(slip)
        nrows, ncols = lake.shape
        S, A = nrows * ncols, 4
        K = 1 if slip == 0.0 else 3
        grid = lake.grid
        kind = np.zeros(S, dtype=np.int8)
        kind[(grid == "G").ravel()] = GOAL_STATE
        kind[(grid == "H").ravel()] = HOLE

        next_state = np.zeros((S, A, K), dtype=np.int64)
        prob = np.zeros((S, A, K))
        reward = np.zeros((S, A, K))
        outcome = np.zeros((S, A, K), dtype=np.int8)
        n_outcomes = np.zeros((S, A), dtype=np.int64)
        valid = np.zeros((S, A), dtype=bool)

        def move(r, c, a):
            dr, dc = MOVES[a]
            nr, nc = r + dr, c + dc
            if 0 <= nr < nrows and 0 <= nc < ncols:
                return nr, nc, True
            return r, c, False  # off the grid: stay in place

        for r in range(nrows):
            for c in range(ncols):
                s = r * ncols + c
                for a in range(A):
                    valid[s, a] = move(r, c, a)[2]
                    if kind[s] != ICE:  # terminal: Gymnasium's absorbing self-loop
                        next_state[s, a, 0], prob[s, a, 0] = s, 1.0
                        outcome[s, a, 0] = kind[s]
                        n_outcomes[s, a] = 1
                        continue
                    if actions == "valid" and not valid[s, a]:
                        # Not offered here; taken anyway (the env accepts every action), the
                        # robot stays in place, an ordinary step even on a slippery lake.
                        next_state[s, a, 0], prob[s, a, 0], reward[s, a, 0] = s, 1.0, step_r
                        n_outcomes[s, a] = 1
                        continue
                    # Gymnasium's order of outcomes: (a - 1) % 4, a, (a + 1) % 4.
                    dirs = [(a, 1.0)] if K == 1 else [
                        ((a - 1) % 4, slip / 2), (a, 1.0 - slip), ((a + 1) % 4, slip / 2)
                    ]
                    for k, (b, p) in enumerate(dirs):
                        nr, nc, _ = move(r, c, b)
                        s2 = nr * ncols + nc
                        next_state[s, a, k], prob[s, a, k] = s2, p
                        outcome[s, a, k] = kind[s2]  # ICE->CONTINUE, GOAL->GOAL, HOLE->FAIL
                        reward[s, a, k] = {ICE: step_r, GOAL_STATE: goal_r, HOLE: hole_r}[
                            int(kind[s2])
                        ]
                    n_outcomes[s, a] = K
        if actions == "all":
            valid[:] = True
        start = np.zeros(S)
        start[lake.state(*lake.start)] = 1.0
        label = f"lake {nrows}x{ncols}"
        return cls(next_state, prob, reward, outcome, n_outcomes, valid, start, kind, lake=lake,
                   rewards=(goal_r, hole_r, step_r), actions=actions, slip=slip, name=label,
                   shape=(nrows, ncols))

    @classmethod
    def from_gymnasium(cls, env) -> TabularModel:
        """The model of any Gymnasium env whose ``unwrapped.P`` is a transition table
        ``P[s][a] = [(prob, next_state, reward, terminated), ...]`` (FrozenLake-v1,
        CliffWalking-v1, Taxi-v4, ...). A terminal outcome is a ``GOAL`` when it lands on a
        ``G`` tile (FrozenLake) or, without a map, when its reward is positive; otherwise ``FAIL``.
        """
        base = getattr(env, "unwrapped", env)
        P = getattr(base, "P", None)
        if not isinstance(P, dict) or not P:
            raise ValueError(
                f"env: {type(base).__name__} has no transition table unwrapped.P "
                "(expected P[s][a] = [(prob, next_state, reward, terminated), ...])"
            )
        S, A = int(base.observation_space.n), int(base.action_space.n)
        K = max(len(P[s][a]) for s in range(S) for a in range(A))
        desc = getattr(base, "desc", None)
        lake = None
        if desc is not None:
            rows = ["".join(ch.decode() if isinstance(ch, bytes) else str(ch) for ch in row)
                    for row in np.asarray(desc)]
            try:
                lake = LakeMap.parse(rows)
            except ValueError:  # a picture that is not a lake (Taxi's map)
                lake = None
        next_state = np.zeros((S, A, K), dtype=np.int64)
        prob = np.zeros((S, A, K))
        reward = np.zeros((S, A, K))
        outcome = np.zeros((S, A, K), dtype=np.int8)
        n_outcomes = np.zeros((S, A), dtype=np.int64)
        kind = np.zeros(S, dtype=np.int8)
        lake_kind = None
        if lake is not None:
            g = lake.grid.ravel()
            lake_kind = np.where(g == "G", GOAL_STATE, np.where(g == "H", HOLE, ICE))
            kind[:] = lake_kind
        for s in range(S):
            for a in range(A):
                entries = P[s][a]
                n_outcomes[s, a] = len(entries)
                for k, (p, s2, r, done) in enumerate(entries):
                    next_state[s, a, k], prob[s, a, k], reward[s, a, k] = s2, p, r
                    if done:
                        if lake_kind is not None:
                            outcome[s, a, k] = GOAL if lake_kind[s2] == GOAL_STATE else FAIL
                        else:
                            outcome[s, a, k] = GOAL
        start = np.asarray(getattr(base, "initial_state_distrib", None), dtype=float)
        if start.ndim != 1 or start.shape[0] != S:
            _, _ = base.reset(seed=0)
            start = np.zeros(S)
            start[int(base.s)] = 1.0
        valid = np.ones((S, A), dtype=bool)
        spec = getattr(base, "spec", None)
        name = spec.id if spec is not None else type(base).__name__
        shape = lake.shape if lake is not None else None
        return cls(next_state, prob, reward, outcome, n_outcomes, valid, start, kind, lake=lake,
                   rewards=None, actions="all", slip=0.0, name=name, shape=shape)

    # ----------------------------------------------------------------- views
    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def max_outcomes(self) -> int:
        return self.next_state.shape[2]

    @cached_property
    def is_deterministic(self) -> bool:
        """One outcome per (state, action) and one start state."""
        live = self.prob > 0
        return bool(live.sum(axis=2).max() == 1 and (self.start > 0).sum() == 1)

    @property
    def start_state(self) -> int:
        """The most likely start state (the start, on a lake)."""
        return int(np.argmax(self.start))

    @cached_property
    def terminal(self) -> np.ndarray:
        """bool (S,): goal and hole states."""
        return self.state_kind != ICE

    def valid_actions(self, state: int) -> np.ndarray:
        """The actions offered in ``state``, ascending."""
        return np.flatnonzero(self.valid[state])

    def offered_q(self, q: np.ndarray) -> np.ndarray:
        """``q`` (S, A) over the offered actions only: -inf where an action is not offered, so
        a max or an argmax over actions sees only the moves the robot is offered."""
        return np.where(self.valid, np.asarray(q, dtype=float), -np.inf)

    def greedy_policy(self, q: np.ndarray) -> np.ndarray:
        """The greedy action of every state over the offered actions, ties to the lowest action
        (as ``numpy.argmax``): the rule of every greedy check, in the kernels and here."""
        return np.argmax(self.offered_q(q), axis=1)

    def to_gymnasium_P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        """The transition table in Gymnasium's ``P[s][a]`` format."""
        P = {}
        for s in range(self.n_states):
            P[s] = {}
            for a in range(self.n_actions):
                P[s][a] = [
                    (float(self.prob[s, a, k]), int(self.next_state[s, a, k]),
                     float(self.reward[s, a, k]), bool(self.outcome[s, a, k] != CONTINUE))
                    for k in range(int(self.n_outcomes[s, a]))
                ]
        return P

    @cached_property
    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """Flat contiguous arrays for the numba kernels:
        ``(next_state, cum_prob, reward, outcome, n_outcomes, valid, start_cum)``, the first four
        indexed by ``(s * A + a) * K + k``, the next two by ``s * A + a``."""
        cum = np.cumsum(self.prob, axis=2)
        # Guard the last used slot so a uniform draw u in [0, 1) always lands.
        for s, a in zip(*np.nonzero(self.n_outcomes), strict=True):
            cum[s, a, self.n_outcomes[s, a] - 1 :] = np.inf
        start_cum = np.cumsum(self.start)
        start_cum[np.flatnonzero(self.start > 0)[-1] :] = np.inf
        return (
            np.ascontiguousarray(self.next_state.ravel(), dtype=np.int64),
            np.ascontiguousarray(cum.ravel(), dtype=np.float64),
            np.ascontiguousarray(self.reward.ravel(), dtype=np.float64),
            np.ascontiguousarray(self.outcome.ravel(), dtype=np.int8),
            np.ascontiguousarray(self.n_outcomes.ravel(), dtype=np.int64),
            np.ascontiguousarray(self.valid.ravel(), dtype=np.bool_),
            np.ascontiguousarray(start_cum, dtype=np.float64),
        )

    def __repr__(self) -> str:
        extra = f", rewards={self.rewards}" if self.rewards else ""
        return (f"TabularModel({self.name}: {self.n_states} states, {self.n_actions} actions"
                f"{extra}, actions={self.actions!r}, slip={self.slip})")


def resolve_model(env, rewards: Rewards = "original", actions: str = "all", slip: float = 0.0, *,
                  name: str = "env") -> tuple[TabularModel, int | None]:
    """The model behind ``env`` and the env's own step limit if it has one (else None).

    ``env`` may be a :class:`TabularModel`, a map name or file, rows, a :class:`LakeMap`, a
    frozenlab env, or any Gymnasium env with ``unwrapped.P``. ``rewards``, ``actions`` and
    ``slip`` apply only when a lake is given (a ready model or env carries its own). The one
    place that turns "something with dynamics" into a model: training, planning and drawing all
    call it. ``name`` is the argument's name in error messages.
    """
    if isinstance(env, TabularModel):
        return env, None
    if isinstance(env, LakeMap | str | list | tuple):
        return TabularModel.from_lake(env, rewards=rewards, actions=actions, slip=slip), None
    base = getattr(env, "unwrapped", None)
    if base is None:
        raise ValueError(f"{name}: expected a map name, a LakeMap, a TabularModel or a Gymnasium "
                         f"env, got {type(env).__name__}")
    model = getattr(base, "model", None)
    limit = None
    spec = getattr(env, "spec", None)
    if spec is not None and spec.max_episode_steps:
        limit = int(spec.max_episode_steps)
    own = getattr(base, "max_steps", None)
    if isinstance(own, int):
        limit = own if limit is None else min(limit, own)
    if isinstance(model, TabularModel):
        return model, limit
    if not hasattr(base, "P"):
        raise ValueError(f"{name}: {type(base).__name__} has no tabular model (no unwrapped.P)")
    return TabularModel.from_gymnasium(base), limit
