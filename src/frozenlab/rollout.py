"""Following a policy from the start: the one definition of a policy's path and of an episode
of it.

- :func:`policy_path`: the states a deterministic policy visits from the start, moving as
  intended (on a slippery lake: the same lake without slip). The path figures, the GIFs of the
  report, ``frozenlab show --policy`` and ``frozenlab train`` draw this path.
- :func:`policy_episode`: one sampled episode of the policy, stepped by
  :class:`frozenlab.FrozenLakeEnv` itself (so it moves exactly as the env does, slips included).

Both take a :class:`TabularModel`, a frozenlab env, any Gymnasium env with ``unwrapped.P``, or a
lake (a built-in name, a file, rows or a :class:`LakeMap`): whatever
:func:`frozenlab.model.resolve_model` takes.
"""

from __future__ import annotations

import numpy as np

from .model import TabularModel, resolve_model

__all__ = ["policy_path", "policy_episode", "check_policy", "model_of"]


def model_of(obj, name: str = "model") -> tuple[TabularModel, int | None]:
    """:func:`frozenlab.model.resolve_model` of ``obj`` (the model and the env's own step limit,
    or None), with an error that names the argument ``name``."""
    return resolve_model(obj, name=name)


def check_policy(policy, model: TabularModel) -> np.ndarray:
    """``policy`` as int64 (S,): one action in 0..A-1 per state of ``model``."""
    n_states, n_actions = model.n_states, model.n_actions
    pi = np.asarray(policy)
    if pi.shape != (n_states,) or not np.issubdtype(pi.dtype, np.integer):
        raise ValueError(
            f"policy: expected {n_states} integer actions (one per state), got an array of "
            f"shape {pi.shape} and type {pi.dtype}"
        )
    if pi.size and (pi.min() < 0 or pi.max() >= n_actions):
        bad = int(np.flatnonzero((pi < 0) | (pi >= n_actions))[0])
        raise ValueError(
            f"policy: state {bad} has action {int(pi[bad])}, expected 0..{n_actions - 1}"
        )
    return pi.astype(np.int64)


def _check_limit(value, name: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name}: expected a positive integer or None, got {value!r}")
    return int(value)


def _moves_are_deterministic(model: TabularModel) -> bool:
    """One outcome of positive probability for every (state, action)."""
    return bool((model.prob > 0).sum(axis=2).max() == 1)


def policy_path(model, policy, max_len: int | None = None) -> list[int]:
    """The states visited following a deterministic ``policy`` from the start.

    Stops on a terminal state (goal or hole), at ``max_len`` moves (default: the number of
    states), or at the first revisit, which is included once at the end so a loop shows (a
    policy that walks into the edge stays put, so its path ends ``[..., s, s]``). On a slippery
    lake the path is the one of intended moves (the same lake without slip). With
    ``actions="valid"`` an invalid action stays in place, as the env's ``step`` does. The start
    is the model's start state (the most likely one, if there are several).

    ``model`` is a :class:`TabularModel`, an env or a lake; ``policy`` one action per state.
    Raises ``ValueError`` for a stochastic model without a lake (there are no intended moves to
    follow).
    """
    model, _ = model_of(model)
    limit = _check_limit(max_len, "max_len")
    if not _moves_are_deterministic(model):
        if model.lake is None:
            raise ValueError(f"model: {model.name} is stochastic; a path needs a deterministic "
                             "model (one outcome per move) or a lake (its intended moves)")
        model = TabularModel.from_lake(model.lake, rewards=model.rewards or "original",
                                       actions=model.actions, slip=0.0)
    pi = check_policy(policy, model)
    masked = model.actions == "valid"
    s = model.start_state
    path, seen = [s], {s}
    for _ in range(model.n_states if limit is None else limit):
        if model.terminal[s]:
            break
        a = pi[s]
        if masked and not model.valid[s, a]:
            s2 = s  # an invalid action: the env's step leaves the robot in place
        else:
            s2 = int(model.next_state[s, a, int(np.argmax(model.prob[s, a]))])
        s = s2
        path.append(s)
        if s in seen:
            break
        seen.add(s)
    return path


def policy_episode(model, policy, *, seed: int | None = 0,
                   max_steps: int | None = None) -> list[int]:
    """The states of one episode of ``policy`` from a sampled start, stepped by
    :class:`frozenlab.FrozenLakeEnv` (reset with ``seed``; ``None``: unseeded) until it ends:
    the goal, a hole, or ``max_steps`` moves (default: the env's own step limit when ``model``
    is an env, else the env's default ``max(100, 2 * states)``).
    """
    from .env import FrozenLakeEnv

    model, own_limit = model_of(model)
    pi = check_policy(policy, model)
    limit = _check_limit(max_steps, "max_steps")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                             or seed < 0):
        raise ValueError(f"seed: expected a non-negative integer or None, got {seed!r}")
    # (None would be FrozenLakeEnv's "no step limit"; without a limit of its own: the default)
    env = FrozenLakeEnv(model=model, max_steps=limit if limit is not None else
                        own_limit if own_limit is not None else "default")
    s, _ = env.reset(seed=None if seed is None else int(seed))
    states = [s]
    while not env.done:
        s = env.step(int(pi[s]))[0]
        states.append(s)
    return states
