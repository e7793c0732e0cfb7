"""The Gymnasium environment: :class:`FrozenLakeEnv` steps on a :class:`TabularModel`.

The dynamics live in the model (built once); ``step`` reads them (with ``actions="valid"``, an
invalid action stays in place) and ``P`` shows them in Gymnasium's toy-text form. Registered on
``import frozenlab`` as ``frozenlab/FrozenLake-v0`` and a few variants (see :data:`VARIANTS`).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from . import render as draw
from .maps import LakeMap
from .model import (
    ACTION_NAMES,
    CONTINUE,
    FAIL,
    GOAL,
    Rewards,
    TabularModel,
)
from .step_limit import StepLimit, check_step_limit, default_max_steps
from .window import LakeWindow

__all__ = ["FrozenLakeEnv", "register_envs", "VARIANTS", "ENTRY_POINT"]

ENTRY_POINT = "frozenlab.env:FrozenLakeEnv"

#: Registered ids and their keyword arguments (on top of the defaults).
VARIANTS: dict[str, dict] = {
    "frozenlab/FrozenLake-v0": {},
    "frozenlab/FrozenLake10x10-v0": {"map": "10x10"},
    "frozenlab/FrozenLakeReshaped-v0": {"rewards": "reshaped"},
    "frozenlab/FrozenLakeValid-v0": {"actions": "valid"},
    "frozenlab/FrozenLakeSlippery-v0": {"slip": 2.0 / 3.0},
}

_DEFAULTS = {"map": "4x4", "rewards": "original", "actions": "all", "slip": 0.0}


class FrozenLakeEnv(gym.Env):
    """
    A robot glides on a frozen lake from the start to a frisbee without falling into a hole.

    ## Description
    The lake is a grid of tiles: ``S`` start, ``F`` frozen ice, ``H`` hole, ``G`` goal (the
    frisbee). The robot starts on ``S`` (top-left on the built-in maps) and the episode ends when
    it reaches ``G`` or falls into a hole. A move off the grid leaves it in place. The built-in
    ``"4x4"`` map is the report's Figure 1 (Gymnasium's 4x4 map); ``"10x10"`` has 25 holes and a
    shortest path of 18 moves. With ``slip > 0`` the ice is slippery as Gymnasium's: the robot
    moves as asked with probability ``1 - slip`` and to either perpendicular side with
    ``slip / 2`` each.

    The dynamics are a :class:`frozenlab.TabularModel` (``env.unwrapped.model``), the same
    arrays the learners and the planner use. ``env.unwrapped.P`` is the transition table in
    the form of Gymnasium's toy-text envs, ``P[s][a] = [(prob, next_state, reward,
    terminated), ...]``, of exactly what ``step`` does (computed on first use); on the 4x4 map
    it equals Gymnasium's ``FrozenLake-v1`` table with ``reward_schedule=(1, -1, 0)``.

    ## Action Space
    ``Discrete(4)``, as Gymnasium's FrozenLake: 0 left, 1 down, 2 right, 3 up.

    With ``actions="valid"`` (the report's valid-action environment) only the moves that keep
    the robot on the grid are valid in each state: ``info["action_mask"]`` gives them. As in
    Gymnasium's Taxi, ``step`` accepts every action of the space: an invalid action (a move off
    the grid) leaves the robot where it is, as an ordinary step of the environment, on a
    slippery lake too: it gets the step reward (0 with ``rewards="original"``, -0.01 with
    ``"reshaped"``), it counts toward the step limit (truncation), it never ends the episode,
    and ``info["invalid_action"]`` is ``True``. The action space is the plain ``Discrete(4)``,
    so ``action_space.sample()`` draws any of the four actions;
    ``action_space.sample(mask=info["action_mask"])`` draws a valid one. The learners and the
    planner take only valid actions.

    Anything outside the action space (``4``, ``-1``, ``1.0``, ...) raises ``ValueError``.

    ## Observation Space
    ``Discrete(rows * cols)``: the robot's tile as ``row * ncols + col``.

    ## Starting State
    The ``S`` tile (state 0 on the built-in maps), sampled from ``model.start``.

    ## Rewards
    - ``rewards="original"``: +1 at the goal, -1 in a hole, 0 otherwise (the report's).
    - ``rewards="reshaped"``: +10 at the goal, -1 in a hole, -0.01 for every other move.
    - ``rewards=(goal, hole, step)``: any three numbers.

    ## Episode End
    - Termination: the robot falls into a hole or reaches the goal.
    - Truncation: after ``max_steps`` steps (default ``max(100, 2 * states)``: 100 on 4x4, 200
      on 10x10). The env applies this limit itself, so its registered specs have
      ``max_episode_steps=None``; ``gym.make(..., max_episode_steps=N)`` adds Gymnasium's
      ``TimeLimit`` on top (the shorter limit wins). A terminating step is never also truncated.
    - ``max_steps=None`` is the report's protocol: no step limit, an episode ends only at the
      goal or in a hole. Only the safety cap ``step_cap`` (default 10⁵ steps,
      :data:`frozenlab.step_limit.DEFAULT_STEP_CAP`) truncates it, so that a policy bumping into a
      wall forever still ends; ``frozenlab.train`` on such an env trains under the same protocol
      and counts those episodes as cut.

    Stepping again after the episode ended, without ``reset()``, raises
    ``gymnasium.error.ResetNeeded``.

    ## Information
    ``reset()`` and ``step()`` return a dict with
    - ``prob``: the probability of the transition taken (1 on a non-slippery lake), as
      Gymnasium's FrozenLake;
    - ``action_mask`` (``actions="valid"`` only): ``np.int8`` of shape (4,), 1 for each action
      allowed in the new state; a fresh array on every call, as Taxi's;
    - ``invalid_action`` (``step()`` with ``actions="valid"`` only): ``True`` if the action
      taken was not valid in the state it was taken from (the robot stayed in place).

    ## Arguments
    ```python
    import gymnasium as gym
    import frozenlab

    gym.make("frozenlab/FrozenLake-v0", map="4x4", rewards="original", actions="all",
             slip=0.0, render_mode=None, max_steps="default", step_cap=None)
    ```
    - ``map``: a built-in name (``"4x4"``, ``"10x10"``), a map file, rows of ``S/F/H/G`` or a
      :class:`frozenlab.LakeMap`.
    - ``rewards``: ``"original"``, ``"reshaped"`` or ``(goal, hole, step)``.
    - ``actions``: ``"all"`` or ``"valid"``.
    - ``slip``: probability of sliding sideways, in [0, 1] (Gymnasium's slippery lake is
      ``2/3``).
    - ``render_mode``: ``None``, ``"rgb_array"`` (the report's picture), ``"ansi"`` (text) or
      ``"human"`` (a tkinter window at ``render_fps`` frames a second).
    - ``max_steps``: the env's own step limit: an integer, ``"default"`` (the default above) or
      ``None`` (no step limit, truncated only by ``step_cap``; ``"none"`` is accepted too).
    - ``step_cap``: with ``max_steps=None`` only, the steps after which an episode is truncated
      (default 10⁵). ``env.unwrapped.max_steps`` is the limit (None without one) and
      ``env.unwrapped.step_cap`` the cap (None with a limit).
    - ``model``: instead of the four above, a ready :class:`frozenlab.TabularModel` (for example
      ``TabularModel.from_gymnasium(gym.make("Taxi-v4"))``; rendering needs a model with a lake).
    - ``cell``: pixels per tile side in ``rgb_array`` and ``human`` modes (64).

    Registered variants: ``frozenlab/FrozenLake-v0`` (4x4), ``frozenlab/FrozenLake10x10-v0``,
    ``frozenlab/FrozenLakeReshaped-v0``, ``frozenlab/FrozenLakeValid-v0`` and
    ``frozenlab/FrozenLakeSlippery-v0`` (``slip=2/3``).

    ## Version History
    * v0: initial version; dynamics equal Gymnasium's ``FrozenLake-v1`` with
      ``reward_schedule=(1, -1, 0)`` (and ``is_slippery=True`` for ``slip=2/3``).
    """

    metadata = {"render_modes": ["human", "ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        map: str | LakeMap | list[str] = "4x4",  # noqa: A002 - the study files' name for it
        rewards: Rewards = "original",
        actions: str = "all",
        slip: float = 0.0,
        render_mode: str | None = None,
        max_steps: int | str | None = "default",
        *,
        model: TabularModel | None = None,
        cell: int = 64,
        step_cap: int | None = None,
    ):
        if model is not None:
            given = {"map": map, "rewards": rewards, "actions": actions, "slip": slip}
            clash = [k for k, v in given.items() if v != _DEFAULTS[k]]
            if clash:
                named = ", ".join(f"{k}=" for k in clash)
                raise ValueError(f"model: give either model= or {named}, not both")
            if not isinstance(model, TabularModel):
                raise ValueError(f"model: expected a TabularModel, got {type(model).__name__}")
        else:
            model = TabularModel.from_lake(LakeMap.resolve(map), rewards=rewards,
                                           actions=actions, slip=slip)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        if render_mode is not None and model.lake is None:
            raise ValueError(f"render_mode: {model.name} has no lake map to draw; "
                             "use render_mode=None")
        limit, cap = check_step_limit(max_steps, step_cap,
                                      default=StepLimit(default_max_steps(model.n_states)))
        self.model = model
        self.lake = model.lake
        self.max_steps = limit  # None: the report's protocol, truncated only by the cap
        self.step_cap = cap
        # Truncation after this many steps: the limit, or else the cap (one is always set).
        self._limit = limit if limit is not None else int(cap or 0)
        self.render_mode = render_mode
        self.cell = draw.check_cell(cell)
        self.masked = model.actions == "valid"
        self.observation_space = spaces.Discrete(model.n_states)
        self.action_space = spaces.Discrete(model.n_actions)
        # What step does is the model: its outcomes (an action not offered in valid mode stays
        # in place) and the cumulative probabilities the kernels sample from, the last used slot
        # guarded with +inf so that a uniform draw u in [0, 1) always selects an outcome:
        # outcome k is the first with cum[k] > u, exactly Gymnasium's categorical_sample.
        self._next_state, self._prob, self._reward, self._outcome, self._n_outcomes = (
            model.next_state, model.prob, model.reward, model.outcome, model.n_outcomes)
        arrays = model.kernel_arrays
        self._cum = arrays[1].reshape(model.prob.shape)
        self._start_cum = arrays[6]

        self.s: int | None = None
        self.lastaction: int | None = None
        self.steps = 0
        self.done = False
        self._last_outcome = CONTINUE
        self.trajectory: list[int] = []  # states of the current episode, for GIFs
        self._window = None

    # ------------------------------------------------------------------ masks
    def valid_actions(self, state: int | None = None) -> np.ndarray:
        """The actions allowed in ``state`` (default: the current state), ascending."""
        s = self._state_arg(state)
        return np.flatnonzero(self.model.valid[s])

    def action_mask(self, state: int | None = None) -> np.ndarray:
        """``np.int8`` (A,): 1 for each action allowed in ``state`` (default: current)."""
        return self.model.valid[self._state_arg(state)].astype(np.int8)

    def _state_arg(self, state) -> int:
        if state is None:
            if self.s is None:
                return self.model.start_state
            return self.s
        if isinstance(state, bool) or not isinstance(state, int | np.integer) or not (
            0 <= state < self.model.n_states
        ):
            raise ValueError(f"state: expected 0..{self.model.n_states - 1}, got {state!r}")
        return int(state)

    @cached_property
    def P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:  # noqa: N802
        """The transition table of ``step`` in Gymnasium's toy-text form,
        ``P[s][a] = [(prob, next_state, reward, terminated), ...]`` (outcomes in the model's
        order; terminal states keep their absorbing self-loop of reward 0). With
        ``actions="valid"`` an invalid action in a non-terminal state is
        ``[(1.0, s, step_reward, False)]``. Built on first use."""
        return self.model.to_gymnasium_P()

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.s = int(np.searchsorted(self._start_cum, self.np_random.random(), side="right"))
        self.lastaction = None
        self.steps = 0
        self.done = False
        self._last_outcome = CONTINUE
        self.trajectory = [self.s]
        if self.render_mode == "human":
            self.render()
        return self.s, self._info(1.0)

    def step(self, action):
        if self.s is None:
            raise ResetNeeded("step() called before reset(); call reset() first")
        if self.done:
            raise ResetNeeded(
                f"step() called after the episode ended in state {self.s} "
                f"({self._describe(self.s)}); call reset() first"
            )
        s = self.s
        a = self._check_action(action, s)
        k = int(np.searchsorted(self._cum[s, a], self.np_random.random(), side="right"))
        p = float(self._prob[s, a, k])
        reward = float(self._reward[s, a, k])
        self._last_outcome = int(self._outcome[s, a, k])
        terminated = self._last_outcome != CONTINUE
        self.s = int(self._next_state[s, a, k])
        self.lastaction = a
        self.steps += 1
        truncated = not terminated and self.steps >= self._limit
        self.done = terminated or truncated
        self.trajectory.append(self.s)
        if self.render_mode == "human":
            self.render()
        info = self._info(p)
        if self.masked:
            info["invalid_action"] = not bool(self.model.valid[s, a])
        return self.s, reward, terminated, truncated, info

    def _check_action(self, action, s: int) -> int:
        """``action`` as an int, or a ValueError naming the current state ``s``."""
        n = self.model.n_actions
        names = ACTION_NAMES if n == len(ACTION_NAMES) else None
        ok = not isinstance(action, bool) and (
            isinstance(action, int | np.integer)
            or (isinstance(action, np.ndarray) and action.shape == ()
                and np.issubdtype(action.dtype, np.integer))
        )
        if not ok or not 0 <= int(action) < n:
            what = "0 left, 1 down, 2 right, 3 up" if names else f"an integer 0..{n - 1}"
            raise ValueError(f"action {action!r}: not in the action space Discrete({n}) "
                             f"(expected {what}); state {s} ({self._describe(s)})")
        return int(action)

    def _describe(self, s: int) -> str:
        if self.lake is None:
            return f"{self.model.name}"
        r, c = divmod(s, self.lake.ncols)
        tile = {"S": "start", "F": "ice", "H": "a hole", "G": "the goal"}[self.lake.rows[r][c]]
        return f"row {r}, column {c}, {tile}"

    def _info(self, p: float) -> dict[str, Any]:
        info: dict[str, Any] = {"prob": p}
        if self.masked:
            info["action_mask"] = self.action_mask()
        return info

    @property
    def outcome(self) -> str | None:
        """How the episode stands: ``None`` while running, then ``"goal"``, ``"hole"`` (a
        terminal failure: ``"fail"`` on a model without a lake) or ``"timeout"`` (truncated: the
        step limit, or the cap when there is none)."""
        if not self.done:
            return None
        if self._last_outcome == GOAL:
            return "goal"
        if self._last_outcome == FAIL:
            return "hole" if self.lake is not None else "fail"
        return "timeout"

    # ------------------------------------------------------------------ pictures
    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, e.g. "
                'gym.make("frozenlab/FrozenLake-v0", render_mode="rgb_array")'
            )
            return None
        robot = self.model.start_state if self.s is None else self.s
        if self.render_mode == "ansi":
            return draw.lake_text(self.lake, robot=robot, last_action=self.lastaction)
        if self.render_mode == "rgb_array":
            return draw.lake_frame(self.lake, robot=robot, cell=self.cell)
        # human
        if self._window is None:
            self._window = LakeWindow(self.lake, cell=self.cell, title=self._title(),
                                      fps=self.metadata["render_fps"])
        self._window.show(robot, title=self._title())
        return None

    def _title(self) -> str:
        text = f"frozenlab — step {self.steps}"
        if self.lastaction is not None and self.lastaction < len(ACTION_NAMES):
            text += f" ({ACTION_NAMES[self.lastaction]})"
        if self.outcome:
            text += f" — {self.outcome}"
        return text

    def close(self):
        if self._window is not None:
            self._window.close()
            self._window = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_window"] = None  # a window does not travel; it reopens on the next render
        return state


def register_envs() -> list[str]:
    """Register every id of :data:`VARIANTS` that is not registered yet; return those added."""
    added = []
    for env_id, kwargs in VARIANTS.items():
        if env_id in gym.registry:
            continue
        gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs),
                     max_episode_steps=None)
        added.append(env_id)
    return added
