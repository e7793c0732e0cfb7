"""The step limit of an episode: one type, :class:`StepLimit`, and its one reader,
:func:`check_step_limit`.

An episode has either a step limit, ``max_steps`` N (it is cut after N moves), or none
(``max_steps`` None, the report's protocol: it ends only at the goal or in a hole), and then the
safety cap ``step_cap`` cuts an episode that never ends (a policy bumping into a wall forever).
Such an episode is counted as *cut* (``ratio_cut``, ``episodes_cut`` in the summary), never
silently. ``train()``, :class:`frozenlab.env.FrozenLakeEnv`, the study reader and ``frozenlab
train`` all read their ``max_steps`` and ``step_cap`` with :func:`check_step_limit`, so the
accepted values, the bounds and the error lines are the same everywhere.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .validate import show

__all__ = ["StepLimit", "check_step_limit", "default_max_steps", "DEFAULT_STEP_CAP",
           "MAX_EPISODE_STEPS", "NO_LIMIT", "DEFAULT"]

#: The safety cap of an episode without a step limit, when none is given: 10⁵ moves. Settable:
#: ``train(..., max_steps=None, step_cap=N)``, ``FrozenLakeEnv(max_steps=None, step_cap=N)``,
#: ``--step-cap N``, the study key ``step_cap``.
DEFAULT_STEP_CAP = 100_000
#: The most moves of an episode, as a step limit or as a cap: 10⁷. Monte Carlo keeps an episode
#: in three arrays of this many entries (24 bytes a move: 240 MB at the bound), and episode
#: lengths are stored as int32 (far above it).
MAX_EPISODE_STEPS = 10_000_000
#: ``max_steps = "none"``: no step limit (also ``None`` from Python); its setting label.
NO_LIMIT = "none"
#: ``max_steps = "default"``: the caller's default limit (an env's own, ``max(100, 2·states)``).
DEFAULT = "default"


def default_max_steps(n_states: int) -> int:
    """The step limit used when none is given: ``max(100, 2 * n_states)`` (100 on 4x4, 200 on
    10x10; Gymnasium's FrozenLake uses 100 on 4x4)."""
    return max(100, 2 * int(n_states))


class StepLimit(NamedTuple):
    """A checked step limit: ``(N, None)`` for at most N moves an episode, or ``(None, cap)``
    for no limit, cut only by the safety cap. Unpacks as ``max_steps, step_cap``, the two keys
    of a run config (which holds ``step_cap`` only when ``max_steps`` is None)."""

    max_steps: int | None
    step_cap: int | None = None

    @property
    def moves(self) -> int:
        """A kernel's per-episode limit: the step limit, or else the cap."""
        return self.max_steps if self.max_steps is not None else int(self.step_cap or 0)

    @property
    def label(self) -> str:
        """``"none"`` or the limit's digits, as in a setting id (``max_steps=none``)."""
        return NO_LIMIT if self.max_steps is None else str(self.max_steps)


def _text(value, word: str) -> bool:
    return isinstance(value, str) and value.strip().lower() == word


def _moves(value) -> int | None:
    """``value`` as a number of moves in 1..MAX_EPISODE_STEPS, or None if it is not one."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not (
            1 <= value <= MAX_EPISODE_STEPS):
        return None
    return int(value)


def check_step_limit(max_steps, step_cap=None, *, default: StepLimit | None = None,
                     names: tuple[str, str] = ("max_steps", "step_cap")) -> StepLimit:
    """Read ``max_steps`` and ``step_cap`` into a :class:`StepLimit`.

    ``max_steps`` is an integer from 1 to :data:`MAX_EPISODE_STEPS`, ``None`` or ``"none"`` (no
    step limit; then ``step_cap``, an integer in the same range, defaults to
    :data:`DEFAULT_STEP_CAP`), or, when the caller has a ``default``, ``"default"`` (that
    default; a ``step_cap`` given replaces a default's cap). A cap given with a step limit is
    refused: it would do nothing. ``names`` are the two inputs' names in the error, which is one
    line naming the input and what was expected (``ValueError``)."""
    name, cap_name = names
    if default is not None and _text(max_steps, DEFAULT):
        if default.max_steps is not None:
            max_steps = default.max_steps
        else:
            max_steps = None
            step_cap = default.step_cap if step_cap is None else step_cap
    if max_steps is None or _text(max_steps, NO_LIMIT):
        if step_cap is None:
            return StepLimit(None, DEFAULT_STEP_CAP)
        cap = _moves(step_cap)
        if cap is None:
            raise ValueError(f"{cap_name}: expected an integer from 1 to {MAX_EPISODE_STEPS}, "
                             f"got {show(step_cap)}")
        return StepLimit(None, cap)
    limit = _moves(max_steps)
    if limit is None:
        expected = (f'an integer from 1 to {MAX_EPISODE_STEPS}, "none" (no step limit) or '
                    '"default"' if default is not None else
                    f'an integer from 1 to {MAX_EPISODE_STEPS} or "none" (no step limit)')
        raise ValueError(f"{name}: expected {expected}, got {show(max_steps)}")
    if step_cap is not None:
        raise ValueError(f'{cap_name}: applies only without a step limit ({name} "none"), got '
                         f"{show(step_cap)} with {name} {limit}")
    return StepLimit(limit)
