"""The learners against values computed independently: by hand on tiny MDPs, by the plain-Python
transcription of each box (frozenlab.plain), by value iteration, and by statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

import frozenlab
from frozenlab import TabularModel, plain, train
from frozenlab.algorithms import ALGORITHMS, core
from frozenlab.algorithms.arguments import Env, prepare
from frozenlab.model import CONTINUE, GOAL
from frozenlab.planning import value_iteration
from frozenlab.schedules import Schedule
from helpers import assert_same_bits


def chain(n_states=3, step=-0.1, goal=1.0, stay=0.0, goal_next=None):
    """A one-action chain 0 → 1 → ... → goal. With ``stay`` > 0 the first state keeps the robot
    in place with that probability. ``goal_next`` redirects the goal transition's next state
    (to prove the terminal flag, not the next state's Q, decides the bootstrap)."""
    S, A, K = n_states, 1, 2
    ns = np.zeros((S, A, K), dtype=np.int64)
    p = np.zeros((S, A, K))
    r = np.zeros((S, A, K))
    o = np.zeros((S, A, K), dtype=np.int8)
    n = np.ones((S, A), dtype=np.int64)
    kind = np.zeros(S, dtype=np.int8)
    kind[-1] = 1
    for s in range(S - 1):
        nxt = s + 1
        ns[s, 0, 0], p[s, 0, 0] = nxt, 1.0 - (stay if s == 0 else 0.0)
        r[s, 0, 0] = goal if nxt == S - 1 else step
        o[s, 0, 0] = GOAL if nxt == S - 1 else CONTINUE
        if nxt == S - 1 and goal_next is not None:
            ns[s, 0, 0] = goal_next
        if s == 0 and stay > 0:
            ns[s, 0, 1], p[s, 0, 1], r[s, 0, 1], o[s, 0, 1] = 0, stay, step, CONTINUE
            n[s, 0] = 2
    ns[-1, 0, 0], p[-1, 0, 0], o[-1, 0, 0] = S - 1, 1.0, GOAL
    start = np.zeros(S)
    start[0] = 1.0
    if stay == 0:
        ns, p, r, o = ns[..., :1], p[..., :1], r[..., :1], o[..., :1]
    return TabularModel(ns, p, r, o, n, np.ones((S, A), dtype=bool), start, kind, name="chain")


# ----------------------------------------------------------------------------- by hand
@pytest.mark.parametrize("algorithm", ["sarsa", "q_learning", "expected_sarsa"])
def test_td_two_episodes_by_hand(algorithm):
    # 0 -(-0.1)-> 1 -(+1)-> goal, α = 0.5, γ = 0.9, one action so no choice is random.
    # Episode 1: Q(1) = 0 + .5(1 - 0) = .5 is updated after Q(0) = 0 + .5(-.1 + .9·0 - 0) = -.05.
    # Episode 2: Q(0) = -.05 + .5(-.1 + .9·.5 + .05) = .15;  Q(1) = .5 + .5(1 - .5) = .75.
    r1 = train(algorithm, chain(), episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0,
               q_init=0.0)
    assert r1.q[:2, 0].tolist() == pytest.approx([-0.05, 0.5], abs=1e-15)
    r2 = train(algorithm, chain(), episodes=2, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0,
               q_init=0.0)
    assert r2.q[:2, 0].tolist() == pytest.approx([0.15, 0.75], abs=1e-15)
    assert r2.outcomes.tolist() == [1, 1] and r2.lengths.tolist() == [2, 2]
    assert r2.returns.tolist() == pytest.approx([0.9, 0.9], abs=1e-6)


def test_double_q_by_hand():
    # Each step updates Q1 or Q2 (a coin); whichever learns, the reported Q is (Q1 + Q2)/2 and
    # with one action the target is the same: Q1(1) or Q2(1) = .5 after episode 1.
    r = train("double_q", chain(), episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0,
              q_init=0.0)
    assert r.q[1, 0] == pytest.approx(0.25)  # (0.5 + 0) / 2
    assert r.q[0, 0] == pytest.approx(-0.025)  # (-0.05 + 0) / 2


def test_mc_one_episode_by_hand():
    # Returns: G_1 = 1, G_0 = -0.1 + 0.9·1 = 0.8; constant α = 0.5 gives Q = α·G.
    r = train("mc", chain(), episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0, q_init=0.0)
    assert r.q[:2, 0].tolist() == pytest.approx([0.4, 0.5], abs=1e-15)
    # Sample average (α = 1/n): after one episode Q equals the return itself.
    r = train("mc", chain(), episodes=1, seed=0, alpha="visit_count", gamma=0.9, epsilon=0.0,
              q_init=0.0)
    assert r.q[:2, 0].tolist() == pytest.approx([0.8, 1.0], abs=1e-15)


def _revisiting_episode():
    """A seed whose single episode stays in state 0 at least twice (T >= 3)."""
    for seed in range(100):
        r = train("mc", chain(stay=0.6), episodes=1, seed=seed, alpha="visit_count",
                  gamma=0.9, epsilon=0.0, q_init=0.0)
        if r.lengths[0] >= 4:
            return seed, int(r.lengths[0])
    raise AssertionError("no revisiting episode in 100 seeds")


def test_first_visit_versus_every_visit():
    # In state 0 the robot stays with probability .6; an episode of T moves is (T - 2) stays,
    # the move to 1, the move to the goal. (0, a) occurs T - 1 times.
    seed, T = _revisiting_episode()
    gamma, step = 0.9, -0.1
    rewards = [step] * (T - 1) + [1.0]
    G = [0.0] * T
    acc = 0.0
    for t in range(T - 1, -1, -1):
        acc = gamma * acc + rewards[t]
        G[t] = acc
    kw = dict(episodes=1, seed=seed, alpha="visit_count", gamma=gamma, epsilon=0.0, q_init=0.0)
    first = train("mc", chain(stay=0.6), first_visit=True, **kw)
    every = train("mc", chain(stay=0.6), first_visit=False, **kw)
    # first visit: only t = 0 counts; every visit: the mean over t = 0 .. T-2 (state 0)
    assert first.q[0, 0] == pytest.approx(G[0], abs=1e-12)
    assert every.q[0, 0] == pytest.approx(np.mean(G[: T - 1]), abs=1e-12)
    assert first.q[0, 0] != pytest.approx(every.q[0, 0])
    assert first.q[1, 0] == every.q[1, 0] == pytest.approx(G[T - 1], abs=1e-12)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_no_bootstrap_from_a_terminal_transition(algorithm):
    # The goal transition points back at state 0, whose Q is the optimistic 5: a learner that
    # bootstrapped there would learn 1 + .9·5; the terminal flag must stop it.
    model = chain(goal_next=0)
    r = train(algorithm, model, episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0,
              q_init=5.0)
    q1 = r.q[1, 0] * (2 if algorithm == "double_q" else 1)  # double_q halves (Q1+Q2)
    expected = {"mc": 5.0 + 0.5 * (1.0 - 5.0), "double_q": None}.get(algorithm, 3.0)
    if algorithm == "double_q":
        # the learning table moves from 2.5 (half of q_init) to 2.5 + .5(1 - 2.5); other stays
        assert q1 == pytest.approx((2.5 + 0.5 * (1 - 2.5)) + 2.5)
    else:
        assert q1 == pytest.approx(expected)


@pytest.mark.parametrize("algorithm", ["sarsa", "q_learning", "expected_sarsa"])
def test_bootstrap_at_the_step_limit(algorithm):
    # max_steps = 1 cuts the episode after 0 → 1, which is not terminal: the update must use
    # Q(1) = 5: 5 + .5(-.1 + .9·5 - 5) = 4.7.
    r = train(algorithm, chain(), episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0,
              q_init=5.0, max_steps=1)
    assert r.outcomes.tolist() == [0]  # timeout
    assert r.q[0, 0] == pytest.approx(4.7)


def test_mc_truncated_episode_is_learned_or_skipped():
    kw = dict(episodes=1, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0, max_steps=1, q_init=0.0)
    learned = train("mc", chain(), **kw)
    assert learned.q[0, 0] == pytest.approx(0.5 * -0.1)  # the truncated return -0.1
    skipped = train("mc", chain(), learn_truncated=False, **kw)
    assert skipped.q[0, 0] == 0.0


# ----------------------------------------------------------------------------- the plain boxes
def linear(start, end, n, episodes):
    """A linear schedule's value in each episode, written from its definition (not
    Schedule.values): start + (end - start)·k/n until episode n, then end."""
    return [end if k >= n else start + (end - start) * (k / n) for k in range(episodes)]


CASES = [
    ("4x4", "original", "all", 0.0, 300),
    ("4x4", "reshaped", "valid", 0.0, 300),
    ("10x10", "original", "all", 0.0, 60),
    ("4x4", "original", "all", 2 / 3, 200),
]


@pytest.mark.parametrize("algorithm", ALGORITHMS)
@pytest.mark.parametrize("lake,rewards,actions,slip,episodes", CASES)
def test_kernel_equals_the_plain_box_bit_for_bit(algorithm, lake, rewards, actions, slip,
                                                 episodes):
    model = TabularModel.from_lake(lake, rewards=rewards, actions=actions, slip=slip)
    eps, alpha = (0.9, 0.05, episodes // 2), (0.5, 0.1, episodes)
    res = train(algorithm, model, episodes=episodes, seed=7, gamma=0.95, q_init=0.0,
                epsilon=Schedule.linear(*eps), alpha=Schedule.linear(*alpha), max_steps=100)
    box = plain.learn(algorithm, model, episodes=episodes, seed=7, gamma=0.95, q_init=0.0,
                      epsilon=linear(*eps, episodes), alpha=linear(*alpha, episodes),
                      max_steps=100)
    np.testing.assert_array_equal(res.outcomes, box.outcomes)
    np.testing.assert_array_equal(res.lengths, box.lengths)
    np.testing.assert_array_equal(res.returns, box.returns)
    np.testing.assert_array_equal(res.q, box.q)  # bit for bit
    if slip == 0:
        np.testing.assert_array_equal(res.greedy_lengths, box.greedy_lengths)
    else:
        assert box.greedy_lengths is None


def test_sarsa_bootstraps_from_the_action_it_executes():
    # Were SARSA to draw a fresh action for its next step instead of executing A', the random
    # stream and so the whole run would differ from the box; plain.sarsa executes A'.
    model = TabularModel.from_lake("4x4")
    res = train("sarsa", model, episodes=200, seed=3, gamma=0.9, epsilon=0.3, alpha=0.3,
                q_init=0.0)
    box = plain.sarsa(model, episodes=200, seed=3, gamma=0.9, epsilon=0.3, alpha=0.3,
                      max_steps=100, q_init=0.0)
    np.testing.assert_array_equal(res.q, box.q)


# ----------------------------------------------------------------------------- statistics
def _tiny_env(valid):
    """An Env of one state whose only field the action choice reads is ``valid``."""
    none_i, none_f = np.zeros(0, dtype=np.int64), np.zeros(0)
    return Env(next_state=none_i, cum_prob=none_f, reward=none_f,
               outcome=np.zeros(0, dtype=np.int8), valid=valid, start_cum=none_f,
               n_actions=valid.size, n_outcomes=1, start_state=0)


def test_ties_are_broken_uniformly():
    # Three maximal actions of four: each should be drawn 1/3 of the time, the fourth never.
    Q = np.array([[1.0, 0.5, 1.0, 1.0]])
    valid = np.ones(4, dtype=np.bool_)
    st = np.random.SeedSequence(11).generate_state(4, np.uint64)
    n = 30_000
    env = _tiny_env(valid)
    counts = np.bincount([core.greedy_random_tie(Q, 0, env, st) for _ in range(n)],
                         minlength=4)
    assert counts[1] == 0
    expected = n / 3
    chi2 = sum((counts[a] - expected) ** 2 / expected for a in (0, 2, 3))
    assert chi2 < 13.8  # 2 degrees of freedom, p = 0.001


def test_exploration_is_uniform_over_valid_actions():
    # In a top-left corner only down and right keep the robot on the lake.
    model = TabularModel.from_lake("4x4", actions="valid")
    env = prepare("q_learning", model, np.zeros((16, 4)), episodes=1, cut_length=1,
                  gamma=0.9, epsilon=Schedule.constant(0.5), alpha=Schedule.constant(0.1),
                  check_every=1)[0]
    Q = np.zeros((16, 4))
    Q[0] = [0.0, 0.0, 9.0, 0.0]  # greedy: right
    st = np.random.SeedSequence(5).generate_state(4, np.uint64)
    n = 40_000
    acts = np.array([core.epsilon_greedy(Q, 0, env, 0.5, st) for _ in range(n)])
    assert set(np.unique(acts)) == {1, 2}
    # P(down) = ε/2 = .25, P(right) = 1 - ε + ε/2 = .75 (the report's eq. 1)
    assert abs((acts == 1).mean() - 0.25) < 0.01


# ----------------------------------------------------------------------------- ground truth
def test_q_learning_converges_to_value_iteration():
    # Deterministic lake, uniformly random behaviour (ε = 1), α = 1: each backup is exact, so
    # enough sweeps of experience give Q* to rounding.
    model = TabularModel.from_lake("4x4")
    res = train("q_learning", model, episodes=20_000, seed=1, gamma=0.9, epsilon=1.0, alpha=1.0,
                q_init=0.0)
    sol = value_iteration(model, 0.9)
    live = ~model.terminal
    np.testing.assert_allclose(res.q[live], sol.q[live], atol=1e-9)


def test_q_learning_converges_on_a_slippery_lake():
    model = TabularModel.from_lake("4x4", slip=2 / 3)
    res = train("q_learning", model, episodes=100_000, seed=2, gamma=0.9, epsilon=1.0,
                alpha="visit_count:0.8", q_init=0.0)
    sol = value_iteration(model, 0.9)
    live = ~model.terminal
    err = np.abs(res.q[live] - sol.q[live])
    assert err.mean() < 0.01 and err.max() < 0.05
    # and its greedy policy is one of the optimal ones wherever the optimum is clear-cut
    clear = live & (np.sort(sol.q, axis=1)[:, -1] - np.sort(sol.q, axis=1)[:, -2] > 0.05)
    greedy = res.greedy_policy()
    assert all(sol.optimal_actions[s, greedy[s]] for s in np.flatnonzero(clear))


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_every_learner_finds_the_six_step_path_on_4x4(algorithm):
    lengths = [train(algorithm, "4x4", episodes=3000, seed=s).summary()["final_path_length"]
               for s in range(10)]
    assert lengths == [6] * 10


def test_q_learning_finds_the_18_step_path_on_10x10():
    assert frozenlab.LakeMap.builtin("10x10").shortest_path_length() == 18
    for s in range(6):
        summary = train("q_learning", "10x10", episodes=20_000, seed=s).summary()
        assert summary["final_path_length"] == 18
        assert summary["success_probability"] == 1.0


# ----------------------------------------------------------------------------- reproducibility
@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_same_seed_same_bits(algorithm):
    kw = dict(episodes=500, gamma=0.95, rewards="reshaped", slip=0.1)
    a, b = train(algorithm, "4x4", seed=5, **kw), train(algorithm, "4x4", seed=5, **kw)
    c = train(algorithm, "4x4", seed=6, **kw)
    assert_same_bits(a, b)
    assert not np.array_equal(a.q, c.q)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_learners_work_on_gymnasium_envs(algorithm):
    import gymnasium as gym

    for env_id, kwargs in (("FrozenLake-v1", {"is_slippery": False}), ("CliffWalking-v1", {}),
                           ("Taxi-v4", {})):
        env = gym.make(env_id, **kwargs)
        res = train(algorithm, env, episodes=50, seed=0, max_steps=50)
        assert np.all(np.isfinite(res.q))
        assert res.q.shape == (env.observation_space.n, env.action_space.n)


def test_trace_is_compact():
    res = train("q_learning", "4x4", episodes=1000, seed=0)
    per_episode = sum(getattr(res, n).itemsize for n in
                      ("outcomes", "lengths", "returns", "greedy_lengths"))
    assert per_episode == frozenlab.training.TRACE_BYTES_PER_EPISODE == 13
    assert res.greedy_success is None and res.alpha_means is None
    assert math.isclose(res.epsilons[0], 1.0) and res.epsilons[-1] == pytest.approx(0.01)
