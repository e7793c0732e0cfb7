"""The default hyperparameters, defined once: :func:`frozenlab.train`, the planner, the study
files and the report all read them from here."""

from __future__ import annotations

from .algorithms import canonical
from .schedules import Schedule

__all__ = ["GAMMA", "default_hyperparameters"]

#: The default discount, for learning and for the exact ground truth alike.
GAMMA = 0.99


def default_hyperparameters(algorithm: str, episodes: int) -> dict:
    """The defaults of :func:`frozenlab.train`, the same for every learner: γ = :data:`GAMMA`;
    ε decays linearly from 1 to 0.01 over the first half of training, then holds (explore first,
    exploit later); α anneals linearly from 0.5 to 0.05 over all episodes. For Monte Carlo this
    is constant-α MC; the box's sample average is ``alpha="visit_count"`` (on the 4x4 lake it
    fails on about a third of seeds within 3000 episodes: early returns of a poor policy weigh
    on the average forever)."""
    canonical(algorithm)
    return {
        "gamma": GAMMA,
        "epsilon": Schedule.linear(1.0, 0.01, max(1, episodes // 2)),
        "alpha": Schedule.linear(0.5, 0.05, max(1, episodes)),
    }
