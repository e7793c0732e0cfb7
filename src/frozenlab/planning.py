"""Ground truth: value iteration and exact policy evaluation on a :class:`TabularModel`.

"Optimal path", "correct policy" and "% of optimum" are measured against these numbers. Policy
evaluation is a sparse linear solve, so it is exact (to floating point) and scales to lakes of
tens of thousands of states.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .defaults import GAMMA
from .model import CONTINUE, GOAL, TabularModel, resolve_model
from .validate import check_unit

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["value_iteration", "evaluate_policy", "optimal_success_probability",
           "shortest_path_moves", "Solution", "PolicyEvaluation", "GroundTruth", "EVALUATIONS"]


@dataclass(frozen=True)
class Solution:
    """The result of value iteration."""

    q: np.ndarray  # (S, A) optimal action values; invalid actions hold -inf
    v: np.ndarray  # (S,) optimal state values (0 at terminal states)
    optimal_actions: np.ndarray  # (S, A) bool: actions within tol of the best (valid only)
    iterations: int
    gamma: float

    @property
    def policy(self) -> np.ndarray:
        """A deterministic optimal policy (lowest optimal action in each state)."""
        return np.argmax(self.optimal_actions, axis=1)


def _bellman_q(model: TabularModel, v: np.ndarray, gamma: float,
               reward: np.ndarray | None = None) -> np.ndarray:
    """Σ p (r + γ v(s')·[not terminal]) for every (state, offered action); ``reward`` defaults
    to the model's (the optimal success probability uses 1 at the goal instead)."""
    future = np.where(model.outcome == CONTINUE, v[model.next_state], 0.0)
    rewards = model.reward if reward is None else reward
    return model.offered_q((model.prob * (rewards + gamma * future)).sum(axis=2))


def _fixed_point(model: TabularModel, gamma: float, reward: np.ndarray | None, tol: float,
                 max_iterations: int) -> tuple[np.ndarray, int]:
    """Sweeps v ← max_a :func:`_bellman_q` (0 at terminal states) from v = 0 until the largest
    change is below ``tol``, at most ``max_iterations`` times: value iteration, once for both
    of its uses. Returns v and the number of sweeps."""
    v = np.zeros(model.n_states)
    terminal = model.terminal
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007
        v_new = np.where(terminal, 0.0, _bellman_q(model, v, gamma, reward).max(axis=1))
        delta = np.max(np.abs(v_new - v))
        v = v_new
        if delta < tol:
            break
    return v, it


def value_iteration(model_or_env, gamma: float = GAMMA, *, tol: float = 1e-12,
                    max_iterations: int = 1_000_000, action_tol: float = 1e-9) -> Solution:
    """Q*, V* and the set of optimal actions per state.

    Sweeps V ← max_a Σ p (r + γ V(s')·[not terminal]) until the largest change is below ``tol``
    (with γ = 1 this converges when every policy that matters terminates, as on a lake whose
    step reward is negative; ``max_iterations`` bounds it otherwise).
    """
    model = resolve_model(model_or_env)[0]
    gamma = check_unit("gamma", gamma)
    v, it = _fixed_point(model, gamma, None, tol, max_iterations)
    terminal = model.terminal
    q = _bellman_q(model, v, gamma)
    q[terminal] = np.where(model.valid[terminal], 0.0, -np.inf)
    best = q.max(axis=1, keepdims=True)
    optimal = model.valid & (q >= best - action_tol * np.maximum(1.0, np.abs(best)))
    return Solution(q=q, v=v, optimal_actions=optimal, iterations=it, gamma=gamma)


@dataclass(frozen=True)
class PolicyEvaluation:
    """Exact properties of a policy on a model."""

    value: np.ndarray  # (S,) discounted value of each state
    success: np.ndarray  # (S,) probability of reaching the goal from each state
    expected_steps: np.ndarray  # (S,) expected moves to the goal given it is reached (else inf)
    value_start: float
    success_start: float
    expected_steps_start: float


def _policy_matrix(model: TabularModel, policy: np.ndarray):
    """Sparse P_π restricted to continuing moves, plus the goal and reward vectors under π."""
    import scipy.sparse as sp  # SciPy is imported by the solves that need it, not with the module

    S = model.n_states
    idx = np.arange(S)
    ns = model.next_state[idx, policy]  # (S, K)
    p = model.prob[idx, policy]
    out = model.outcome[idx, policy]
    rew = model.reward[idx, policy]
    live = ~model.terminal
    cont = (out == CONTINUE) & (p > 0) & live[:, None]
    rows = np.repeat(idx, model.max_outcomes).reshape(S, -1)
    P = sp.csr_matrix((p[cont], (rows[cont], ns[cont])), shape=(S, S))
    p_goal = np.where(live, (p * (out == GOAL)).sum(axis=1), 0.0)
    r_pi = np.where(live, (p * rew).sum(axis=1), 0.0)
    return P, p_goal, r_pi


def _reaches(P: sp.csr_matrix, targets: np.ndarray) -> np.ndarray:
    """States from which a state in ``targets`` (bool) can be reached along P's edges."""
    reach = targets.copy()
    PT = P.T.tocsr()
    frontier = np.flatnonzero(reach)
    while frontier.size:
        nxt = np.unique(PT[frontier].indices)
        nxt = nxt[~reach[nxt]]
        reach[nxt] = True
        frontier = nxt
    return reach


def _evaluation(model: TabularModel, value: np.ndarray, success: np.ndarray,
                steps: np.ndarray) -> PolicyEvaluation:
    """The per-state arrays of an evaluation with their averages over the start distribution."""
    start = model.start
    on = start > 0
    return PolicyEvaluation(
        value=value, success=success, expected_steps=steps,
        value_start=float(start[on] @ value[on]),
        success_start=float(start[on] @ success[on]),
        expected_steps_start=float(start[on] @ steps[on]) if np.all(np.isfinite(steps[on]))
        else float("inf"),
    )


def _evaluate_deterministic(model: TabularModel, policy: np.ndarray,
                           gamma: float) -> PolicyEvaluation:
    """:func:`evaluate_policy` on a deterministic model, where each state has one successor
    under the policy: the chain from a state is a path that ends in a terminal move or enters
    a cycle, so the linear systems reduce to walks. Each state is resolved once, in O(S).

    One of the package's three walks along a policy, each for its own job: this one resolves
    every state's chain (the exact evaluation); :func:`frozenlab.rollout.policy_path` lists the
    states from the start (the figures' path); the kernels' compiled greedy walk measures the
    path from the start after every episode. They agree on the path from the start
    (tests/test_rollout.py).

    A path ending in a terminal move gives success [it is the goal], its length as the steps,
    and the value by the recurrence v = r + γ v(next) from its end. A cycle never terminates:
    success 0, steps inf, and for γ < 1 the value of its first state
    Σ_{k<L} γ^k r_k / (1 − γ^L), the others by the recurrence (NaN for γ = 1, as there)."""
    S = model.n_states
    idx = np.arange(S)
    k = np.argmax(model.prob[idx, policy], axis=1)  # the one outcome of each move
    nxt = model.next_state[idx, policy, k]
    out = model.outcome[idx, policy, k]
    rew = model.reward[idx, policy, k]
    live = ~model.terminal
    value = np.zeros(S)
    success = np.zeros(S)
    steps = np.full(S, np.inf)
    done = ~live  # terminal states: value 0, success 0, steps inf
    for s0 in range(S):
        if done[s0]:
            continue
        path = []
        on_path: dict[int, int] = {}
        s = s0
        while not done[s] and s not in on_path and out[s] == CONTINUE:
            on_path[s] = len(path)
            path.append(s)
            s = int(nxt[s])
        if s in on_path:  # a cycle from path[i] on; everything on the path never terminates
            cycle = path[on_path[s]:]
            if gamma < 1.0:
                total, g = 0.0, 1.0
                for c in cycle:
                    total += g * rew[c]
                    g *= gamma
                v_next = total / (1.0 - g)
                value[cycle[0]] = v_next
                for c in reversed(cycle[1:]):  # v(c) = r(c) + γ v(next(c)), next of last = c0
                    v_next = rew[c] + gamma * v_next
                    value[c] = v_next
                tail, v_next = path[:on_path[s]], value[cycle[0]]
            else:
                value[cycle] = np.nan
                tail, v_next = path[:on_path[s]], np.nan
            done[cycle] = True
            for c in reversed(tail):
                v_next = rew[c] + gamma * v_next
                value[c] = v_next
                done[c] = True
            continue
        if not done[s]:  # s makes a terminal move
            value[s] = rew[s]
            if out[s] == GOAL:
                success[s], steps[s] = 1.0, 1.0
            done[s] = True
        v_next, x, t = value[s], success[s], steps[s]
        for c in reversed(path):
            v_next = rew[c] + gamma * v_next
            value[c] = v_next
            success[c] = x
            t = t + 1.0
            steps[c] = t if x > 0 else np.inf
            done[c] = True
    return _evaluation(model, value, success, steps)


#: How :func:`evaluate_policy` may compute: ``"auto"`` (walks on a deterministic model, else
#: linear solves), ``"walk"`` (deterministic models only) or ``"linear"``.
EVALUATIONS = ("auto", "walk", "linear")


def evaluate_policy(model_or_env, policy, gamma: float = GAMMA, *,
                    method: str = "auto") -> PolicyEvaluation:
    """Exact value, success probability and expected steps to the goal of a deterministic policy
    (an action per state), on deterministic and slippery lakes alike.

    - success x solves x = p_goal + P_π x on the states that can reach the goal (the chain
      restricted to them is transient, so I − P is invertible); elsewhere x = 0;
    - expected steps given success come from the h-transformed chain P'_ij = P_ij x_j / x_i:
      t = 1 + P' t on the states with x > 0;
    - the value solves v = r_π + γ P_π v (γ < 1; with γ = 1 on the states that terminate almost
      surely, the others get NaN).

    On a deterministic model (``method="auto"`` or ``"walk"``) the same numbers come from
    walking each state's path (:func:`_evaluate_deterministic`), equal to the linear solves
    (``method="linear"``) to rounding.
    """
    model = resolve_model(model_or_env)[0]
    gamma = check_unit("gamma", gamma)
    policy = np.asarray(policy)
    if policy.shape != (model.n_states,) or not np.issubdtype(policy.dtype, np.integer):
        raise ValueError(f"policy: expected {model.n_states} integer actions, got shape "
                         f"{policy.shape} of {policy.dtype}")
    if policy.min() < 0 or policy.max() >= model.n_actions:
        raise ValueError(f"policy: actions must be in 0..{model.n_actions - 1}")
    if method not in EVALUATIONS:
        raise ValueError(f"method: expected one of {', '.join(EVALUATIONS)}, got {method!r}")
    if method == "walk" and not model.is_deterministic:
        raise ValueError(f"method: 'walk' needs a deterministic model; {model.name} is "
                         "stochastic")
    if method == "walk" or (method == "auto" and model.is_deterministic):
        return _evaluate_deterministic(model, policy, gamma)
    return _evaluate_linear(model, policy, gamma)


def _evaluate_linear(model: TabularModel, policy: np.ndarray, gamma: float) -> PolicyEvaluation:
    """:func:`evaluate_policy` by sparse linear solves, on any model."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    P, p_goal, r_pi = _policy_matrix(model, policy)
    S = model.n_states
    eye = sp.identity(S, format="csr")

    # success probability
    can = _reaches(P, p_goal > 0)
    success = np.zeros(S)
    ids = np.flatnonzero(can)
    if ids.size:
        A = (eye - P)[ids][:, ids].tocsc()
        success[ids] = np.atleast_1d(spla.spsolve(A, p_goal[ids]))
    success = np.clip(success, 0.0, 1.0)

    # expected steps given success (Doob h-transform)
    steps = np.full(S, np.inf)
    pos = np.flatnonzero(success > 1e-15)
    if pos.size:
        Pp = P[pos][:, pos].tocoo()
        xs = success[pos]
        Ph = sp.csr_matrix((Pp.data * xs[Pp.col] / xs[Pp.row], (Pp.row, Pp.col)),
                           shape=(pos.size, pos.size))
        A = (sp.identity(pos.size, format="csr") - Ph).tocsc()
        steps[pos] = np.atleast_1d(spla.spsolve(A, np.ones(pos.size)))

    # discounted value
    value = np.zeros(S)
    live = ~model.terminal
    if gamma < 1.0:
        ids = np.flatnonzero(live)
        A = (eye - gamma * P)[ids][:, ids].tocsc()
        value[ids] = np.atleast_1d(spla.spsolve(A, r_pi[ids]))
    else:
        p_term = np.where(live, 1.0 - np.asarray(P.sum(axis=1)).ravel(), 0.0)
        ends = _reaches(P, p_term > 1e-15) & live
        # a state ends surely if no closed class avoids termination; check by absorption prob
        ids = np.flatnonzero(ends)
        if ids.size:
            A = (eye - P)[ids][:, ids].tocsc()
            absorb = np.atleast_1d(spla.spsolve(A, p_term[ids]))
            sure = ids[absorb > 1 - 1e-9]
            value[live] = np.nan
            if sure.size:
                A = (eye - P)[sure][:, sure].tocsc()
                value[sure] = np.atleast_1d(spla.spsolve(A, r_pi[sure]))
        else:
            value[live] = np.nan
    return _evaluation(model, value, success, steps)


def optimal_success_probability(model_or_env, *, tol: float = 1e-12,
                                max_iterations: int = 1_000_000) -> tuple[float, np.ndarray]:
    """The largest probability of reaching the goal any policy achieves from the start, and per
    state: value iteration on x(s) = max_a Σ p·([goal] + [continue]·x(s')) from x = 0."""
    model = resolve_model(model_or_env)[0]
    goal = (model.outcome == GOAL).astype(float)
    x, _ = _fixed_point(model, 1.0, goal, tol, max_iterations)
    return float(model.start @ x), x


def shortest_path_moves(model: TabularModel) -> int | None:
    """Fewest moves from the start to the goal on a deterministic model (breadth-first search
    over the moves that neither fail nor stay put); None if unreachable or stochastic."""
    if not model.is_deterministic:
        return None
    start = model.start_state
    dist = {start: 0}
    queue = deque([start])
    while queue:
        s = queue.popleft()
        for a in model.valid_actions(s):
            o = model.outcome[s, a, 0]
            if o == GOAL:
                return dist[s] + 1
            s2 = int(model.next_state[s, a, 0])
            if o == CONTINUE and s2 not in dist:
                dist[s2] = dist[s] + 1
                queue.append(s2)
    return None


# --------------------------------------------------------------------------- one model's truth
class GroundTruth:
    """The exact answers about one model that the summaries of runs on it need, each computed
    once and kept by this object: value iteration per γ, the optimal success probability, the
    shortest path, and the evaluation of each distinct policy (the most recent ones, up to
    ``evaluation_floats`` floats). A study process trains many runs on one model and holds
    one of these per model; :meth:`frozenlab.TrainingResult.summary` takes it (or makes a new
    one). The answers are those of the plain functions, bit for bit, with their arrays made
    read-only since they are shared."""

    def __init__(self, model: TabularModel, evaluation_floats: int = 3_000_000):
        self.model = model
        self._solutions: dict[float, Solution] = {}
        self._evaluations: OrderedDict[tuple, PolicyEvaluation] = OrderedDict()
        self._evaluations_kept = max(16, evaluation_floats // (3 * max(1, model.n_states)))

    def value_iteration(self, gamma: float = GAMMA) -> Solution:
        """:func:`value_iteration` of the model at ``gamma`` (default tolerances)."""
        key = float(gamma)
        if key not in self._solutions:
            solution = value_iteration(self.model, gamma)
            _read_only(solution.q, solution.v, solution.optimal_actions)
            self._solutions[key] = solution
        return self._solutions[key]

    @cached_property
    def optimal_success(self) -> float:
        """:func:`optimal_success_probability` of the model, from the start."""
        return optimal_success_probability(self.model)[0]

    @cached_property
    def shortest_path_moves(self) -> int | None:
        """:func:`shortest_path_moves` of the model."""
        return shortest_path_moves(self.model)

    def evaluate(self, policy: np.ndarray, gamma: float = GAMMA) -> PolicyEvaluation:
        """:func:`evaluate_policy` of ``policy`` at ``gamma``."""
        policy = np.ascontiguousarray(policy)
        key = (policy.dtype.str, policy.tobytes(), float(gamma))
        kept = self._evaluations
        if key in kept:
            kept.move_to_end(key)
            return kept[key]
        evaluation = evaluate_policy(self.model, policy, gamma)
        _read_only(evaluation.value, evaluation.success, evaluation.expected_steps)
        kept[key] = evaluation
        while len(kept) > self._evaluations_kept:
            kept.popitem(last=False)
        return evaluation


def _read_only(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)
