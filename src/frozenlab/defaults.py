"""The default hyperparameters, defined once, in two rules:

- :func:`train_defaults`: the defaults a user gets, chosen from evidence so that every TD learner
  finds a correct policy on both built-in lakes in the three environments
  (``benchmarks/defaults_evidence.py``, docs/defaults.md); ``frozenlab train`` uses them, with
  its default training length :func:`default_episodes`.
- :func:`default_hyperparameters`: the rule before that evidence (α 0.5 → 0.05, Q starting at
  0), which study files that leave γ, ε or α out resolve to (their run ids and fingerprints are
  made of it), the planner, and :func:`frozenlab.train` until it reads :func:`train_defaults`.
"""

from __future__ import annotations

from .algorithms import canonical
from .maps import LakeMap
from .schedules import Schedule
from .validate import check_int

__all__ = ["GAMMA", "EPSILON_EPISODES", "ALPHA", "Q_INIT", "train_defaults",
           "default_hyperparameters", "default_episodes", "MC_10X10_NOTE"]

#: The default discount, for learning and for the exact ground truth alike.
GAMMA = 0.99

#: The most episodes over which the default ε decays: with a longer decay, SARSA's estimates
#: lose the optimism of Q's start while ε is still high, and on 10x10 with the original reward
#: it found a correct policy in 0 of 5 seeds at 50,000 episodes (docs/defaults.md).
EPSILON_EPISODES = 10_000

#: The default step size, constant.
ALPHA = 0.05

#: The default initial value of every Q(s, a) of a non-terminal state: the original reward of
#: the goal, so an action not yet tried looks at least as good as any return of the original
#: reward (optimism in the face of uncertainty).
Q_INIT = 1.0

#: What the evidence says of Monte Carlo on the 10x10 lake (docs/defaults.md).
MC_10X10_NOTE = ("Monte Carlo on the 10x10 lake found a correct policy in no seed with the "
                 "defaults, and in most seeds with none of 36 settings tried at 20,000 and "
                 "100,000 episodes (at best 1 of 3 seeds: γ 1, ε 0.1, α visit_count, 100,000 "
                 "episodes; docs/defaults.md)")

#: ``frozenlab train``'s default episodes: the shorter lengths of the calibration sweep, at
#: which the defaults find a correct policy on the built-in lakes (docs/defaults.md).
EPISODES_4X4 = 3000
EPISODES_10X10 = 20_000


def train_defaults(algorithm: str, episodes: int) -> dict:
    """The defaults a user gets, the same for every learner, as keyword arguments of
    :func:`frozenlab.train`: ``gamma`` = :data:`GAMMA` (0.99); ``epsilon`` decays linearly from
    1 to 0.01 over the first half of training but at most :data:`EPSILON_EPISODES` (10,000)
    episodes (``max(1, min(episodes // 2, 10_000))``), then holds (explore first, exploit
    later); ``alpha`` is :data:`ALPHA` (0.05) throughout; ``q_init`` is :data:`Q_INIT` (1.0),
    optimistic for the original reward.

    With these the four TD learners (SARSA, Q-learning, Expected SARSA, Double Q) find a
    correct greedy policy on both built-in lakes and in all three environments (original,
    reshaped, valid actions), at 3000 episodes on 4x4 and 20,000 on 10x10, in every one of the
    sweep's seeds 0-9 and in 239 of 240 runs on the held-out seeds 100-109 (SARSA, 10x10,
    valid actions: 9 of 10); before (α 0.5 → 0.05 linear, Q starting at 0) SARSA, Expected SARSA and
    Double Q found none on 10x10 with the original reward. For Monte Carlo this is constant-α
    MC (``alpha="visit_count"`` is the sample average); it finds a correct policy on 4x4 in
    every seed, but on 10x10 in none: no setting tried finds one in most seeds, up to 100,000
    episodes (:data:`MC_10X10_NOTE`).
    """
    canonical(algorithm)
    episodes = check_int("episodes", episodes, 1)
    return {
        "gamma": GAMMA,
        "epsilon": Schedule.linear(1.0, 0.01, max(1, min(episodes // 2, EPSILON_EPISODES))),
        "alpha": Schedule.constant(ALPHA),
        "q_init": Q_INIT,
    }


def default_hyperparameters(algorithm: str, episodes: int) -> dict:
    """The rule before :func:`train_defaults`, unchanged: γ = :data:`GAMMA`; ε decays linearly
    from 1 to 0.01 over the first half of training, then holds; α anneals linearly from 0.5 to
    0.05 over all episodes; Q starts at 0 (no ``q_init`` key). Study files that leave γ, ε or α
    out resolve to it, so their run ids stay those of the runs they stored. On 10x10 with the
    original reward it finds a correct policy for Q-learning only (docs/defaults.md)."""
    canonical(algorithm)
    return {
        "gamma": GAMMA,
        "epsilon": Schedule.linear(1.0, 0.01, max(1, episodes // 2)),
        "alpha": Schedule.linear(0.5, 0.05, max(1, episodes)),
    }


def default_episodes(lake) -> int:
    """``frozenlab train``'s training length when ``--episodes`` is not given:
    :data:`EPISODES_4X4` (3000) for a lake of at most 16 cells, else :data:`EPISODES_10X10`
    (20,000): the lengths at which the defaults are shown to work on the built-in lakes.
    ``lake`` is what :meth:`LakeMap.resolve` takes (a built-in name, a map file, rows, a
    :class:`LakeMap`); a bad one raises its :class:`frozenlab.maps.MapError`."""
    cells = LakeMap.resolve(lake).n_states
    return EPISODES_4X4 if cells <= 16 else EPISODES_10X10
