"""Step sizes inside kernels: the per-episode α of a schedule, or 1/n(s, a)^power."""

from __future__ import annotations

from numba import njit

from ..schedules import VISIT_COUNT, schedule_value
from ._core import HELPER


@njit(**HELPER)
def episode_value(sched, ep):
    """ε or α for episode ``ep`` from an encoded schedule ``(kind, a, b, c)``."""
    return schedule_value(sched[0], sched[1], sched[2], sched[3], ep)


@njit(**HELPER)
def step_size(alpha_sched, alpha_ep, visits, idx):
    """The α of one update of pair ``idx``: the episode's α, or for a visit-count schedule
    1/n^power where n counts the updates of that pair including this one (so the first is 1,
    and with power 1 Q is the running mean of its targets)."""
    if alpha_sched[0] == VISIT_COUNT:
        visits[idx] += 1
        n = float(visits[idx])
        power = alpha_sched[1]
        return 1.0 / n if power == 1.0 else 1.0 / n**power
    return alpha_ep
