"""Following a policy from the start: the one definition of a policy's path and of an episode
of it.

- :func:`policy_path`: the states a deterministic policy visits from the start, moving as
  intended (on a slippery lake: the same lake without slip). The path figures, the GIFs of the
  report, ``frozenlab show --policy`` and ``frozenlab train`` draw this path.
- :func:`policy_episode`: one sampled episode of the policy, stepped by
  :class:`frozenlab.FrozenLakeEnv` itself (so it moves exactly as the env does, slips included).

- :func:`record_policy` and :func:`path_figure`: its pictures (the frames of its path or
  episode, as a GIF; the lake with its path as red arrows), drawn by :mod:`frozenlab.render`.

All take a :class:`TabularModel`, a frozenlab env, any Gymnasium env with ``unwrapped.P``, or a
lake (a built-in name, a file, rows or a :class:`LakeMap`): whatever
:func:`frozenlab.model.resolve_model` takes.
"""

from __future__ import annotations

import numpy as np

from . import render
from .env import FrozenLakeEnv
from .model import TabularModel, resolve_model

__all__ = ["policy_path", "policy_episode", "check_policy", "model_of", "record_policy",
           "path_figure"]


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


# ---------------------------------------------------------------------------- pictures
def record_policy(
    model_or_env,
    policy,
    path=None,
    cell: int = 64,
    *,
    fps: float = 4,
    seed: int | None = 0,
    max_steps: int | None = None,
) -> list[np.ndarray]:
    """Frames of the robot following ``policy`` from the start; writes a GIF if ``path``.

    On a deterministic model the frames follow :func:`~frozenlab.rollout.policy_path` (at most
    ``max_steps`` moves); on a slippery one they are one episode of
    :func:`~frozenlab.rollout.policy_episode`, sampled reproducibly from ``seed``, until it
    ends or ``max_steps`` moves (default: the step limit of the env or model).
    """
    model, own_limit = model_of(model_or_env, "model_or_env")
    lake = render.as_lake(model)
    cell = render.check_cell(cell)
    check_policy(policy, model)
    if model.is_deterministic:
        states = policy_path(model, policy, max_len=max_steps)
    else:
        states = policy_episode(model, policy, seed=seed,
                                max_steps=own_limit if max_steps is None else max_steps)
    frames = [render.lake_frame(lake, robot=s, cell=cell) for s in states]
    if path is not None:
        render.save_gif(frames, path, fps=fps)
    return frames


def path_figure(lake, policy, title: str | None = None):
    """A matplotlib ``Figure`` of the lake with the greedy path of ``policy`` as red arrows (the
    report's path figures). ``lake`` is a lake, a model or an env."""
    from matplotlib.figure import Figure

    model, _ = model_of(lake, "lake")
    lake_map = render.as_lake(model)
    states = policy_path(model, policy)
    img = render.lake_frame(lake_map, robot=None, cell=64, path=states)
    side = 0.45 * max(lake_map.shape) ** 0.5 + 2.5
    fig = Figure(figsize=(side * lake_map.ncols / max(lake_map.shape),
                          side * lake_map.nrows / max(lake_map.shape) + (0.3 if title else 0)))
    ax = fig.add_subplot()
    ax.imshow(img, interpolation="lanczos")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig
