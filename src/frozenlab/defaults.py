"""What a run gets for every value it is not given: one table, :data:`DEFAULTS`, keyed by
hyperparameter, read by :func:`frozenlab.train`, ``frozenlab train``, a study file and the
plain boxes of :mod:`frozenlab.plain` alike (docs/defaults.md has the table and its evidence).

Each entry gives its value for a run of ``episodes`` episodes on a lake of ``states`` states, in
two rules: rule 2 (:data:`RULE`, today's), chosen from evidence so that every TD learner finds a
correct policy on both built-in lakes in the three environments (``benchmarks/
defaults_evidence.py``); and rule 1, the rule before that evidence (α 0.5 → 0.05 linear, Q
starting at 0, ε's decay uncapped), which a study file keeps with ``defaults = 1``: its run ids
are those of the runs it stored before rule 2.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .algorithms import canonical
from .maps import LakeMap
from .schedules import Schedule
from .step_limit import default_max_steps
from .validate import check_int

__all__ = ["GAMMA", "EPSILON_EPISODES", "ALPHA", "Q_INIT", "RULE", "RULES", "Default",
           "DEFAULTS", "default_value", "train_defaults", "default_episodes", "MC_10X10_NOTE"]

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
#: reward (optimism in the face of uncertainty). Sutton & Barto's boxes start at 0
#: ("arbitrarily"); pass ``q_init=0`` for them.
Q_INIT = 1.0

#: Today's rule, and every rule a study file may pin with its ``defaults`` key.
RULE = 2
RULES = (1, 2)


@dataclass(frozen=True)
class Default:
    """One hyperparameter's default: ``value(episodes, states)`` under today's rule,
    ``before(episodes, states)`` under rule 1, and ``text``, how the docs and the command
    line's help say today's value."""

    key: str
    text: str
    value: Callable[[int, int], object]
    before: Callable[[int, int], object]


def _epsilon(episodes: int, states: int) -> Schedule:
    return Schedule.linear(1.0, 0.01, max(1, min(episodes // 2, EPSILON_EPISODES)))


#: The one table of defaults, keyed by hyperparameter (``max_steps`` is the step limit).
DEFAULTS: dict[str, Default] = {d.key: d for d in (
    Default("gamma", "0.99", lambda n, s: GAMMA, lambda n, s: GAMMA),
    Default("epsilon", "linear 1 → 0.01 over half of training, at most 10,000 episodes",
            _epsilon, lambda n, s: Schedule.linear(1.0, 0.01, max(1, n // 2))),
    Default("alpha", "0.05, constant", lambda n, s: Schedule.constant(ALPHA),
            lambda n, s: Schedule.linear(0.5, 0.05, max(1, n))),
    Default("q_init", "1.0", lambda n, s: Q_INIT, lambda n, s: 0.0),
    Default("max_steps", "max(100, 2 × states)", lambda n, s: default_max_steps(s),
            lambda n, s: default_max_steps(s)),
    Default("check_every", "1 on a deterministic lake; on a stochastic one, as the checks' "
            "budget allows (null)", lambda n, s: None, lambda n, s: None),
    Default("first_visit", "true (Monte Carlo)", lambda n, s: True, lambda n, s: True),
    Default("learn_truncated", "true (Monte Carlo)", lambda n, s: True, lambda n, s: True),
)}


def default_value(key: str, episodes: int, states: int = 16, rule: int = RULE):
    """The default of ``key`` (a key of :data:`DEFAULTS`) for a run of ``episodes`` episodes on
    a lake of ``states`` states, under ``rule`` (:data:`RULES`)."""
    if rule not in RULES:
        raise ValueError(f"defaults: expected one of {', '.join(map(str, RULES))} (the rule of "
                         f"the defaults; {RULE} is today's), got {rule!r}")
    entry = DEFAULTS[key]
    return (entry.value if rule == RULE else entry.before)(episodes, states)


#: What the evidence says of Monte Carlo on the 10x10 lake (docs/defaults.md).
MC_10X10_NOTE = ("Monte Carlo on the 10x10 lake found a correct policy in no seed with the "
                 "defaults, and in most seeds with none of 36 settings tried at 20,000 and "
                 "100,000 episodes (at best 1 of 3 seeds: γ 1, ε 0.1, α visit_count, 100,000 "
                 "episodes; docs/defaults.md)")

#: ``frozenlab train``'s default episodes: the shorter lengths of the calibration sweep, at
#: which the defaults find a correct policy on the built-in lakes (docs/defaults.md).
EPISODES_4X4 = 3000
EPISODES_10X10 = 20_000


def train_defaults(algorithm: str, episodes: int, rule: int = RULE) -> dict:
    """γ, ε, α and Q's start of :data:`DEFAULTS`, as keyword arguments of
    :func:`frozenlab.train`, the same for every learner: ``gamma`` = :data:`GAMMA` (0.99);
    ``epsilon`` decays linearly from 1 to 0.01 over the first half of training but at most
    :data:`EPSILON_EPISODES` (10,000) episodes (``max(1, min(episodes // 2, 10_000))``), then
    holds (explore first, exploit later); ``alpha`` is :data:`ALPHA` (0.05) throughout;
    ``q_init`` is :data:`Q_INIT` (1.0), optimistic for the original reward. ``rule=1`` gives
    the rule before (ε over half of training, α linear 0.5 → 0.05 over all of it, Q from 0).

    With these the four TD learners (SARSA, Q-learning, Expected SARSA, Double Q) find a
    correct greedy policy on both built-in lakes and in all three environments (original,
    reshaped, valid actions), at 3000 episodes on 4x4 and 20,000 on 10x10, in every one of the
    sweep's seeds 0-9 and in 239 of 240 runs on the held-out seeds 100-109 (SARSA, 10x10,
    valid actions: 9 of 10); under rule 1, SARSA, Expected SARSA and Double Q found none on
    10x10 with the original reward. For Monte Carlo this is constant-α MC
    (``alpha="visit_count"`` is the sample average); it finds a correct policy on 4x4 in every
    seed, but on 10x10 in none: no setting tried finds one in most seeds, up to 100,000
    episodes (:data:`MC_10X10_NOTE`).
    """
    canonical(algorithm)
    episodes = check_int("episodes", episodes, 1)
    return {key: default_value(key, episodes, rule=rule)
            for key in ("gamma", "epsilon", "alpha", "q_init")}


def default_episodes(lake) -> int:
    """``frozenlab train``'s training length when ``--episodes`` is not given:
    :data:`EPISODES_4X4` (3000) for a lake of at most 16 cells, else :data:`EPISODES_10X10`
    (20,000): the lengths at which the defaults are shown to work on the built-in lakes.
    ``lake`` is what :meth:`LakeMap.resolve` takes (a built-in name, a map file, rows, a
    :class:`LakeMap`); a bad one raises its :class:`frozenlab.maps.MapError`."""
    cells = LakeMap.resolve(lake).n_states
    return EPISODES_4X4 if cells <= 16 else EPISODES_10X10
