"""The five learners in plain Python, one function per Sutton & Barto box.

Each function reads like the box it transcribes (the box is quoted in its docstring), a line of
Python for a line of the box. They are slow (a few thousand steps a second) and meant to be
read: the compiled kernels of :mod:`frozenlab.algorithms` do the same work hundreds of times
faster. They draw the same random numbers in the same order as the kernels (xoshiro256**
seeded by ``numpy.random.SeedSequence(seed)``), so with the same arguments a function here
gives the Q table of :func:`frozenlab.train` bit for bit: :func:`replay` runs the box of a
finished run with its arguments, and ``np.array_equal(replay(run).q, run.q)`` holds. That is
how the tests check the kernels (``tests/test_learners.py``). The code here shares nothing with
the kernels: it reads the model's public arrays (``next_state``, ``prob``, ``reward``,
``outcome``, ``valid``, ``start``) and uses neither numba nor the kernels' helpers.

What every function shares, the lake and its policies, is :class:`Lake`; the random numbers are
:class:`Random`. An episode ends at the goal, in a hole, or after ``max_steps`` moves (a *cut*
episode: a time limit, not a terminal state, so the TD learners still bootstrap from its last
state). Greedy choices inside a box break ties uniformly at random; the greedy *checks* after
each episode (:meth:`Lake.greedy_path_length`) break them towards the lowest action, as
``numpy.argmax`` and every check of the package do.

Every learner takes the same keyword arguments and returns a :class:`Run`:

- ``env``: a map name (``"4x4"``, ``"10x10"``), a :class:`~frozenlab.LakeMap`, a
  :class:`~frozenlab.TabularModel` or a Gymnasium env with ``unwrapped.P``; ``rewards``,
  ``actions``, ``slip``: the lake's variant when ``env`` is a map
  (:meth:`frozenlab.TabularModel.from_lake`);
- ``episodes`` (>= 1), ``seed`` (an int >= 0), ``gamma`` (γ in [0, 1]);
- ``epsilon``: ε in [0, 1], a number, one per episode (a run's ``epsilons``) or a schedule
  (a :class:`~frozenlab.schedules.Schedule`, its string or its table);
- ``alpha``: α in (0, 1], a number, one per episode (a run's ``alphas``), a schedule, or
  ``"visit_count"`` for 1/n(s, a), n counting the updates of (s, a);
- ``max_steps``: the moves after which an episode is cut; ``q_init``: Q(s, a) at the start in
  every state that is not terminal (Q(terminal, ·) = 0).

What is not given comes from the one table of defaults, :data:`frozenlab.defaults.DEFAULTS`,
as in :func:`frozenlab.train`: γ 0.99, ε linear 1 → 0.01 over half of training (at most 10,000
episodes), α 0.05, a step limit of max(100, 2 × states) and Q starting at 1.0. The book's boxes
start at 0 ("arbitrarily"; pass ``q_init=0``), and its Monte Carlo box averages the returns
(``alpha="visit_count"``).
"""

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .algorithms import canonical
from .defaults import default_value
from .model import CONTINUE, FAIL, GOAL, TabularModel, resolve_model
from .schedules import Schedule, parse_number
from .validate import check_finite, check_int, check_unit

__all__ = ["Random", "Lake", "Run", "monte_carlo", "sarsa", "q_learning", "expected_sarsa",
           "double_q", "LEARNERS", "learn", "replay"]

_MASK = (1 << 64) - 1


class Random:
    """xoshiro256** (Blackman & Vigna, 2018) on Python integers: the kernels' generator.

    Seeded with the four 64-bit words of ``numpy.random.SeedSequence(seed)``, as
    :func:`frozenlab.train` seeds its kernels.
    """

    def __init__(self, seed: int):
        self.s = [int(v) for v in np.random.SeedSequence(seed).generate_state(4, np.uint64)]
        if not any(self.s):  # the generator's one forbidden state (train() does the same)
            self.s[0] = 1

    def bits(self) -> int:
        """The next 64 random bits."""
        s0, s1, s2, s3 = self.s
        x = (s1 * 5) & _MASK
        result = ((((x << 7) | (x >> 57)) & _MASK) * 9) & _MASK
        t = (s1 << 17) & _MASK
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        s3 = ((s3 << 45) | (s3 >> 19)) & _MASK
        self.s = [s0, s1, s2, s3]
        return result

    def uniform(self) -> float:
        """A float uniform on [0, 1), from the top 53 bits."""
        return (self.bits() >> 11) * (1.0 / 9007199254740992.0)

    def below(self, n: int) -> int:
        """An integer uniform on {0, ..., n - 1}."""
        return int(self.uniform() * n)


class Lake:
    """The environment and the policies the boxes use, read from the public arrays of
    ``model`` (a :class:`~frozenlab.TabularModel`), every random choice drawn from ``rng``."""

    def __init__(self, model: TabularModel, rng: Random):
        self.model, self.rng = model, rng
        self.actions = [[int(a) for a in np.flatnonzero(row)] for row in model.valid]
        self.terminal = model.terminal

    def start(self) -> int:
        """"Initialize S": the start state, drawn from the start distribution when there are
        several (Taxi); on a lake it is fixed and no random number is drawn."""
        starts = np.flatnonzero(self.model.start)
        if starts.size == 1:
            return int(starts[0])
        return self._draw(self.model.start, int(starts[-1]))

    def step(self, s: int, a: int) -> tuple[int, float, int]:
        """"Take action A, observe R, S'": ``(S', R, outcome)``, outcome ``CONTINUE``, ``GOAL``
        or ``FAIL``; a random number is drawn only on a lake with several outcomes (slippery)."""
        m = self.model
        k = 0
        if m.max_outcomes > 1:
            k = self._draw(m.prob[s, a], int(m.n_outcomes[s, a]) - 1)
        return int(m.next_state[s, a, k]), float(m.reward[s, a, k]), int(m.outcome[s, a, k])

    def _draw(self, probabilities: np.ndarray, last: int) -> int:
        """The first index whose cumulative probability exceeds a uniform draw (up to ``last``,
        which takes what rounding leaves)."""
        cumulative = np.cumsum(probabilities[: last + 1])
        cumulative[last] = np.inf
        u = self.rng.uniform()
        k = 0
        while u >= cumulative[k]:
            k += 1
        return k

    def greedy(self, Q: np.ndarray, s: int) -> int:
        """argmax_a Q(s, a) over the actions offered in s, ties broken uniformly at random (a
        random number is drawn only when there is a tie)."""
        best = max(Q[s, a] for a in self.actions[s])
        ties = [a for a in self.actions[s] if Q[s, a] == best]
        return ties[0] if len(ties) == 1 else ties[self.rng.below(len(ties))]

    def epsilon_greedy(self, Q: np.ndarray, s: int, epsilon: float) -> int:
        """"Choose A from S using policy derived from Q (ε-greedy)": with probability ε an
        action uniform over the offered ones (the greedy one included), else greedy."""
        if epsilon > 0 and self.rng.uniform() < epsilon:
            return self.actions[s][self.rng.below(len(self.actions[s]))]
        return self.greedy(Q, s)

    def max_value(self, Q: np.ndarray, s: int) -> float:
        """max_a Q(s, a) over the offered actions."""
        return max(Q[s, a] for a in self.actions[s])

    def expected_value(self, Q: np.ndarray, s: int, epsilon: float) -> float:
        """Σ_a π(a|s) Q(s, a) under the ε-greedy policy: every maximiser is worth max Q(s, ·),
        so it is ε · mean Q(s, ·) + (1 − ε) · max Q(s, ·)."""
        values = [Q[s, a] for a in self.actions[s]]
        return epsilon * (sum(values) / len(values)) + (1 - epsilon) * max(values)

    def greedy_path_length(self, Q: np.ndarray) -> int:
        """Moves the greedy policy (ties to the lowest action) takes from the start to the goal
        on a deterministic model, or -1 if it falls into a hole or walks in a loop."""
        s, seen, moves = self.model.start_state, set(), 0
        while s not in seen:
            seen.add(s)
            a = self.actions[s][0]
            for b in self.actions[s]:
                if Q[s, b] > Q[s, a]:
                    a = b
            moves += 1
            if self.model.outcome[s, a, 0] == GOAL:
                return moves
            if self.model.outcome[s, a, 0] == FAIL:
                return -1
            s = int(self.model.next_state[s, a, 0])
        return -1


class Run(NamedTuple):
    """What a plain learner returns: the final Q table, (states, actions), and per episode its
    outcome (``GOAL`` 1, ``FAIL`` 2, ``CONTINUE`` 0: cut), moves, undiscounted return (float32)
    and :meth:`Lake.greedy_path_length` after it (None on a model that is not deterministic):
    the arrays of :class:`frozenlab.TrainingResult` of the same names, to compare bit for bit.
    """

    q: np.ndarray
    outcomes: np.ndarray
    lengths: np.ndarray
    returns: np.ndarray
    greedy_lengths: np.ndarray | None


class _Setup:
    """What surrounds a box: the checked arguments, each episode's rates, the trace."""

    def __init__(self, env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init, rewards,
                 actions, slip, tables=1):
        self.model = resolve_model(env, rewards, actions, slip)[0]
        self.episodes = check_int("episodes", episodes, 1)
        self.lake = Lake(self.model, Random(check_int("seed", seed, 0)))

        def given(key, value):  # what is not given: the one table of defaults
            return (default_value(key, self.episodes, self.model.n_states)
                    if value is None else value)

        self.gamma = check_unit("gamma", given("gamma", gamma))
        self.max_steps = check_int("max_steps", given("max_steps", max_steps), 1)
        self.epsilons = self._rates("epsilon", given("epsilon", epsilon), check_unit)
        alpha = given("alpha", alpha)
        self.visit_count = _is_visit_count(alpha)
        self.alphas = [] if self.visit_count else self._rates("alpha", alpha, _check_alpha)
        self.visits = np.zeros((tables, *self.model.valid.shape), dtype=np.int64)
        self.q_init = check_finite("q_init", given("q_init", q_init))
        self.trace: list[tuple[int, int, float, int]] = []
        self.total = 0.0

    def _rates(self, name, value, check) -> list[float]:
        if isinstance(value, Schedule | dict) or (isinstance(value, str) and
                                                   parse_number(value) is None):
            # a schedule, or its string or table form: its value at each episode
            value = Schedule.coerce(value, name, episodes=self.episodes).values(self.episodes)
        if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
            if len(value) != self.episodes:
                raise ValueError(f"{name}: expected a number or {self.episodes} numbers (one "
                                 f"per episode), got {len(value)} numbers")
            return [check(name, v) for v in value]
        return [check(name, value)] * self.episodes

    def initial_q(self) -> np.ndarray:
        """Q(s, a) = q_init, except that Q(terminal, ·) = 0."""
        Q = np.zeros(self.model.valid.shape)
        Q[~self.lake.terminal] = self.q_init
        return Q

    def begin(self, episode: int) -> float:
        """Start an episode: its ε."""
        self.total = 0.0  # the episode's undiscounted return
        self._alpha = self.alphas[episode] if self.alphas else 0.0
        return self.epsilons[episode]

    def alpha(self, s: int, a: int, table: int = 0) -> float:
        """α of an update of Q(s, a): the episode's, or 1/n(s, a) counting this update."""
        if not self.visit_count:
            return self._alpha
        self.visits[table, s, a] += 1
        return 1.0 / float(self.visits[table, s, a])

    def reward(self, r: float) -> None:
        self.total += r

    def end(self, outcome: int, moves: int, Q: np.ndarray) -> None:
        """Record the episode, and the greedy policy after it."""
        greedy = self.lake.greedy_path_length(Q) if self.model.is_deterministic else 0
        self.trace.append((outcome, moves, self.total, greedy))

    def result(self, Q: np.ndarray) -> Run:
        outcomes, lengths, returns, greedy = zip(*self.trace, strict=True)
        return Run(q=Q, outcomes=np.array(outcomes, dtype=np.int8),
                   lengths=np.array(lengths, dtype=np.int32),
                   returns=np.array(returns, dtype=np.float32),
                   greedy_lengths=(np.array(greedy, dtype=np.int32)
                                   if self.model.is_deterministic else None))


def _is_visit_count(alpha) -> bool:
    """Whether ``alpha`` is 1/n(s, a): ``"visit_count"`` or its schedule of power 1."""
    if isinstance(alpha, str | dict) and not (isinstance(alpha, str) and parse_number(alpha)):
        alpha = Schedule.coerce(alpha, "alpha")
    if isinstance(alpha, Schedule) and alpha.kind == "visit_count":
        if alpha.power not in (None, 1.0):
            raise ValueError(f"alpha: the plain learners take 1/n, not {alpha}")
        return True
    return False


def _check_alpha(name: str, value) -> float:
    if check_unit(name, value) == 0.0:  # α = 0 learns nothing
        raise ValueError(f"{name}: expected a number in (0, 1] or \"visit_count\", got 0.0")
    return float(value)


def monte_carlo(env="4x4", *, episodes: int, seed: int = 0, gamma: float | None = None,
                epsilon=None, alpha=None, max_steps: int | None = None,
                q_init: float | None = None, first_visit: bool = True, rewards="original",
                actions: str = "all", slip: float = 0.0) -> Run:
    """On-policy first-visit MC control (for ε-soft policies), Sutton & Barto, section 5.4.

    ```text
    Initialize: π ← an arbitrary ε-soft policy; Q(s, a) arbitrarily; Returns(s, a) ← empty
    Repeat forever (for each episode):
        Generate an episode following π: S0, A0, R1, ..., S_{T-1}, A_{T-1}, R_T
        G ← 0
        Loop for each step of episode, t = T-1, T-2, ..., 0:
            G ← γG + R_{t+1}
            Unless the pair S_t, A_t appears in S0, A0, S1, A1, ..., S_{t-1}, A_{t-1}:
                Append G to Returns(S_t, A_t)
                Q(S_t, A_t) ← average(Returns(S_t, A_t))
                A* ← argmax_a Q(S_t, a)
                For all a ∈ A(S_t): π(a|S_t) ← 1 - ε + ε/|A(S_t)| if a = A*, else ε/|A(S_t)|
    ```

    π is ε-greedy in Q, which is the box's π: the greedy action with probability
    1 - ε + ε/|A(S_t)|, every other one with ε/|A(S_t)|. The average is kept incrementally,
    Q ← Q + (G - Q)/n (``alpha="visit_count"``); a constant α may replace 1/n. A cut episode
    is learned from with the rewards it saw. ``first_visit=False`` gives every-visit MC.
    """
    run = _Setup(env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init, rewards,
                 actions, slip)
    lake, gamma = run.lake, run.gamma
    Q = run.initial_q()
    for k in range(run.episodes):
        eps = run.begin(k)
        # Generate an episode following π: S0, A0, R1, ..., S_{T-1}, A_{T-1}, R_T
        episode, S, end = [], lake.start(), CONTINUE
        while len(episode) < run.max_steps:
            A = lake.epsilon_greedy(Q, S, eps)
            S2, R, end = lake.step(S, A)
            run.reward(R)
            episode.append((S, A, R))
            if end != CONTINUE:
                break
            S = S2
        G = 0.0
        for t in range(len(episode) - 1, -1, -1):
            S, A, R = episode[t]
            G = gamma * G + R
            if first_visit and any((s, a) == (S, A) for s, a, _ in episode[:t]):
                continue  # the pair appears earlier: not its first visit
            Q[S, A] += run.alpha(S, A) * (G - Q[S, A])  # Q ← average(Returns(S, A))
        run.end(end, len(episode), Q)
    return run.result(Q)


def sarsa(env="4x4", *, episodes: int, seed: int = 0, gamma: float | None = None,
          epsilon=None, alpha=None, max_steps: int | None = None, q_init: float | None = None,
          rewards="original", actions: str = "all", slip: float = 0.0) -> Run:
    """Sarsa (on-policy TD control) for estimating Q ≈ q*, Sutton & Barto, section 6.4.

    ```text
    Algorithm parameters: step size α ∈ (0, 1], small ε > 0
    Initialize Q(s, a), for all s ∈ S+, a ∈ A(s), arbitrarily except that Q(terminal, ·) = 0
    Loop for each episode:
        Initialize S
        Choose A from S using policy derived from Q (e.g., ε-greedy)
        Loop for each step of episode:
            Take action A, observe R, S'
            Choose A' from S' using policy derived from Q (e.g., ε-greedy)
            Q(S, A) ← Q(S, A) + α[R + γQ(S', A') - Q(S, A)]
            S ← S'; A ← A';
        until S is terminal
    ```

    At a terminal move Q(terminal, ·) = 0, so the target is R and no A' is chosen.
    """
    run = _Setup(env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init, rewards,
                 actions, slip)
    lake, gamma = run.lake, run.gamma
    Q = run.initial_q()
    for k in range(run.episodes):
        eps = run.begin(k)
        S = lake.start()
        A = lake.epsilon_greedy(Q, S, eps)
        steps, end = 0, CONTINUE
        while steps < run.max_steps:
            S2, R, end = lake.step(S, A)
            steps += 1
            run.reward(R)
            if end != CONTINUE:
                Q[S, A] += run.alpha(S, A) * (R - Q[S, A])
                break
            A2 = lake.epsilon_greedy(Q, S2, eps)
            Q[S, A] += run.alpha(S, A) * (R + gamma * Q[S2, A2] - Q[S, A])
            S, A = S2, A2
        run.end(end, steps, Q)
    return run.result(Q)


def q_learning(env="4x4", *, episodes: int, seed: int = 0, gamma: float | None = None,
               epsilon=None, alpha=None, max_steps: int | None = None,
               q_init: float | None = None, rewards="original", actions: str = "all",
               slip: float = 0.0) -> Run:
    """Q-learning (off-policy TD control) for estimating π ≈ π*, Sutton & Barto, section 6.5.

    ```text
    Algorithm parameters: step size α ∈ (0, 1], small ε > 0
    Initialize Q(s, a), for all s ∈ S+, a ∈ A(s), arbitrarily except that Q(terminal, ·) = 0
    Loop for each episode:
        Initialize S
        Loop for each step of episode:
            Choose A from S using policy derived from Q (e.g., ε-greedy)
            Take action A, observe R, S'
            Q(S, A) ← Q(S, A) + α[R + γ max_a Q(S', a) - Q(S, A)]
            S ← S'
        until S is terminal
    ```
    """
    return _td_control(False, env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init,
                       rewards, actions, slip)


def expected_sarsa(env="4x4", *, episodes: int, seed: int = 0, gamma: float | None = None,
                   epsilon=None, alpha=None, max_steps: int | None = None,
                   q_init: float | None = None, rewards="original", actions: str = "all",
                   slip: float = 0.0) -> Run:
    """Expected Sarsa, Sutton & Barto, section 6.6: Q-learning's box with the update (6.9),

    ```text
    Q(S, A) ← Q(S, A) + α[R + γ Σ_a π(a|S') Q(S', a) - Q(S, A)]
    ```

    with π the ε-greedy policy: Σ_a π(a|S') Q(S', a) = ε · mean_a Q(S', a) + (1 - ε) ·
    max_a Q(S', a) (:meth:`Lake.expected_value`). The book gives the rule, not a box.
    """
    return _td_control(True, env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init,
                       rewards, actions, slip)


def _td_control(expected, env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init,
                rewards, actions, slip) -> Run:
    """The box of Q-learning, with Expected Sarsa's target when ``expected``."""
    run = _Setup(env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init, rewards,
                 actions, slip)
    lake, gamma = run.lake, run.gamma
    Q = run.initial_q()
    for k in range(run.episodes):
        eps = run.begin(k)
        S = lake.start()
        steps, end = 0, CONTINUE
        while steps < run.max_steps:
            A = lake.epsilon_greedy(Q, S, eps)
            S2, R, end = lake.step(S, A)
            steps += 1
            run.reward(R)
            if end != CONTINUE:
                target = R  # Q(terminal, ·) = 0
            elif expected:
                target = R + gamma * lake.expected_value(Q, S2, eps)
            else:
                target = R + gamma * lake.max_value(Q, S2)
            Q[S, A] += run.alpha(S, A) * (target - Q[S, A])
            if end != CONTINUE:
                break
            S = S2
        run.end(end, steps, Q)
    return run.result(Q)


def double_q(env="4x4", *, episodes: int, seed: int = 0, gamma: float | None = None,
             epsilon=None, alpha=None, max_steps: int | None = None,
             q_init: float | None = None, rewards="original", actions: str = "all",
             slip: float = 0.0) -> Run:
    """Double Q-learning, for estimating Q1 ≈ Q2 ≈ q*, Sutton & Barto, section 6.7.

    ```text
    Algorithm parameters: step size α ∈ (0, 1], small ε > 0
    Initialize Q1(s, a) and Q2(s, a), for all s ∈ S+, a ∈ A(s), such that Q(terminal, ·) = 0
    Loop for each episode:
        Initialize S
        Loop for each step of episode:
            Choose A from S using the policy ε-greedy in Q1 + Q2
            Take action A, observe R, S'
            With 0.5 probability:
                Q1(S, A) ← Q1(S, A) + α[R + γ Q2(S', argmax_a Q1(S', a)) - Q1(S, A)]
            else:
                Q2(S, A) ← Q2(S, A) + α[R + γ Q1(S', argmax_a Q2(S', a)) - Q2(S, A)]
            S ← S'
        until S is terminal
    ```

    Q1 and Q2 each start at half of ``q_init``; the Q returned is (Q1 + Q2) / 2. With
    ``alpha="visit_count"`` each table counts its own updates.
    """
    run = _Setup(env, episodes, seed, gamma, epsilon, alpha, max_steps, q_init, rewards,
                 actions, slip, tables=2)
    lake, gamma = run.lake, run.gamma
    Q1 = run.initial_q() / 2
    Q2 = run.initial_q() / 2
    Q = Q1 + Q2
    for k in range(run.episodes):
        eps = run.begin(k)
        S = lake.start()
        steps, end = 0, CONTINUE
        while steps < run.max_steps:
            A = lake.epsilon_greedy(Q, S, eps)
            S2, R, end = lake.step(S, A)
            steps += 1
            run.reward(R)
            if lake.rng.uniform() < 0.5:
                alpha = run.alpha(S, A, table=0)
                target = R if end != CONTINUE else R + gamma * Q2[S2, lake.greedy(Q1, S2)]
                Q1[S, A] += alpha * (target - Q1[S, A])
            else:
                alpha = run.alpha(S, A, table=1)
                target = R if end != CONTINUE else R + gamma * Q1[S2, lake.greedy(Q2, S2)]
                Q2[S, A] += alpha * (target - Q2[S, A])
            Q[S, A] = Q1[S, A] + Q2[S, A]
            if end != CONTINUE:
                break
            S = S2
        run.end(end, steps, Q)
    return run.result(Q / 2)


#: The plain learner of each algorithm name of :func:`frozenlab.train`.
LEARNERS = {"mc": monte_carlo, "sarsa": sarsa, "q_learning": q_learning,
            "expected_sarsa": expected_sarsa, "double_q": double_q}


def learn(algorithm: str, env="4x4", **kwargs) -> Run:
    """Run the plain learner of ``algorithm`` (a name :func:`frozenlab.train` takes, such as
    ``"q-learning"``) with the keyword arguments of its function."""
    return LEARNERS[canonical(algorithm)](env, **kwargs)


def replay(result) -> Run:
    """The plain learner of a :class:`frozenlab.TrainingResult`'s algorithm, on its model, with
    its seed and hyperparameters (ε and α per episode, as the kernel used them): if the kernel
    is the box, the same Q table and trace, bit for bit.

    ```python
    fast = frozenlab.train("sarsa", "4x4", episodes=500, seed=3)
    assert np.array_equal(plain.replay(fast).q, fast.q)
    ```
    """
    c = result.config
    if c["alpha"]["kind"] == "visit_count" and c["alpha"]["power"] != 1.0:
        raise ValueError(f"alpha: the plain learners take 1/n, not 1/n^{c['alpha']['power']:g}")
    if not c["learn_truncated"]:
        raise ValueError("learn_truncated: the plain Monte Carlo learns from every episode")
    extra = {"first_visit": c["first_visit"]} if c["algorithm"] == "mc" else {}
    return learn(c["algorithm"], result.model, episodes=c["episodes"], seed=c["seed"],
                 gamma=c["gamma"], epsilon=result.epsilons,
                 alpha="visit_count" if c["alpha"]["kind"] == "visit_count" else result.alphas,
                 max_steps=c["max_steps"] or c["step_cap"], q_init=c["q_init"], **extra)
