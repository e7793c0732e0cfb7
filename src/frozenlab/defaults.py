"""The default hyperparameters, defined once: :func:`frozenlab.train`, the planner, the study
files and the report all read them from here, and ``frozenlab train`` its default training
length. The evidence for them is ``benchmarks/defaults_evidence.py`` (docs/defaults.md)."""

from __future__ import annotations

from .algorithms import canonical
from .maps import LakeMap
from .schedules import Schedule
from .validate import check_int

__all__ = ["GAMMA", "ALPHA", "Q_INIT", "default_hyperparameters", "default_episodes",
           "MC_10X10_NOTE"]

#: The default discount, for learning and for the exact ground truth alike.
GAMMA = 0.99

#: The default step size, constant.
ALPHA = 0.05

#: The default initial value of every Q(s, a) of a non-terminal state: the original reward of
#: the goal, so an action not yet tried looks at least as good as any return of the original
#: reward (optimism in the face of uncertainty).
Q_INIT = 1.0

#: What the evidence says of Monte Carlo on the 10x10 lake (docs/defaults.md).
MC_10X10_NOTE = ("Monte Carlo found no correct policy on the 10x10 lake in any seed of the "
                 "evidence (docs/defaults.md), with these defaults or any setting tried, up to "
                 "100,000 episodes")

#: ``frozenlab train``'s default episodes: the shorter lengths of the calibration sweep, at
#: which the defaults find a correct policy on the built-in lakes (docs/defaults.md).
EPISODES_4X4 = 3000
EPISODES_10X10 = 20_000


def default_hyperparameters(algorithm: str, episodes: int) -> dict:
    """The defaults of :func:`frozenlab.train`, the same for every learner, as keyword
    arguments of ``train``: ``gamma`` = :data:`GAMMA` (0.99); ``epsilon`` decays linearly from
    1 to 0.01 over the first half of training (``max(1, episodes // 2)`` episodes), then holds
    (explore first, exploit later); ``alpha`` is :data:`ALPHA` (0.05) throughout; ``q_init`` is
    :data:`Q_INIT` (1.0), optimistic for the original reward.

    With these the four TD learners (SARSA, Q-learning, Expected SARSA, Double Q) find a
    correct greedy policy in every seed of the evidence (10 seeds) on both built-in lakes and
    in all three environments (original, reshaped, valid actions), at 3000 episodes on 4x4 and
    20,000 on 10x10; before (α 0.5 → 0.05 linear, Q starting at 0) SARSA, Expected SARSA and
    Double Q found none on 10x10 with the original reward. For Monte Carlo this is constant-α
    MC (``alpha="visit_count"`` is the sample average); it finds a correct policy on 4x4 in
    every seed, but on 10x10 it found none in any seed of the evidence, with these defaults or
    any setting tried, up to 100,000 episodes (:data:`MC_10X10_NOTE`).
    """
    canonical(algorithm)
    episodes = check_int("episodes", episodes, 1)
    return {
        "gamma": GAMMA,
        "epsilon": Schedule.linear(1.0, 0.01, max(1, episodes // 2)),
        "alpha": Schedule.constant(ALPHA),
        "q_init": Q_INIT,
    }


def default_episodes(lake) -> int:
    """``frozenlab train``'s training length when ``--episodes`` is not given:
    :data:`EPISODES_4X4` (3000) for a lake of at most 16 cells, else :data:`EPISODES_10X10`
    (20,000): the lengths at which the defaults are shown to work on the built-in lakes.
    ``lake`` is what :meth:`LakeMap.resolve` takes (a built-in name, a map file, rows, a
    :class:`LakeMap`); a bad one raises its :class:`frozenlab.maps.MapError`."""
    cells = LakeMap.resolve(lake).n_states
    return EPISODES_4X4 if cells <= 16 else EPISODES_10X10
