"""Ground truth: value iteration and exact policy evaluation on a :class:`TabularModel`.

"Optimal path", "correct policy" and "% of optimum" are measured against these numbers. Policy
evaluation is a sparse linear solve, so it is exact (to floating point) and scales to lakes of
tens of thousands of states.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .defaults import GAMMA
from .model import CONTINUE, GOAL, TabularModel, resolve_model
from .validate import check_unit

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["value_iteration", "evaluate_policy", "optimal_success_probability", "Solution",
           "PolicyEvaluation", "cached_value_iteration", "cached_evaluate_policy",
           "cached_optimal_success_probability"]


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


def _bellman_q(model: TabularModel, v: np.ndarray, gamma: float) -> np.ndarray:
    cont = model.outcome == CONTINUE
    future = np.where(cont, v[model.next_state], 0.0)
    q = (model.prob * (model.reward + gamma * future)).sum(axis=2)
    return np.where(model.valid, q, -np.inf)


def value_iteration(model_or_env, gamma: float = GAMMA, *, tol: float = 1e-12,
                    max_iterations: int = 1_000_000, action_tol: float = 1e-9) -> Solution:
    """Q*, V* and the set of optimal actions per state.

    Sweeps V ← max_a Σ p (r + γ V(s')·[not terminal]) until the largest change is below ``tol``
    (with γ = 1 this converges when every policy that matters terminates, as on a lake whose
    step reward is negative; ``max_iterations`` bounds it otherwise).
    """
    model = resolve_model(model_or_env)[0]
    gamma = check_unit("gamma", gamma)
    v = np.zeros(model.n_states)
    terminal = model.terminal
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007
        q = _bellman_q(model, v, gamma)
        v_new = np.where(terminal, 0.0, q.max(axis=1))
        delta = np.max(np.abs(v_new - v))
        v = v_new
        if delta < tol:
            break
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


def evaluate_policy(model_or_env, policy, gamma: float = GAMMA) -> PolicyEvaluation:
    """Exact value, success probability and expected steps to the goal of a deterministic policy
    (an action per state), on deterministic and slippery lakes alike.

    - success x solves x = p_goal + P_π x on the states that can reach the goal (the chain
      restricted to them is transient, so I − P is invertible); elsewhere x = 0;
    - expected steps given success come from the h-transformed chain P'_ij = P_ij x_j / x_i:
      t = 1 + P' t on the states with x > 0;
    - the value solves v = r_π + γ P_π v (γ < 1; with γ = 1 on the states that terminate almost
      surely, the others get NaN).

    On a deterministic model the same numbers come from walking each state's path
    (:func:`_evaluate_deterministic`), equal to the linear solves to rounding.
    """
    model = resolve_model(model_or_env)[0]
    gamma = check_unit("gamma", gamma)
    policy = np.asarray(policy)
    if policy.shape != (model.n_states,) or not np.issubdtype(policy.dtype, np.integer):
        raise ValueError(f"policy: expected {model.n_states} integer actions, got shape "
                         f"{policy.shape} of {policy.dtype}")
    if policy.min() < 0 or policy.max() >= model.n_actions:
        raise ValueError(f"policy: actions must be in 0..{model.n_actions - 1}")
    if model.is_deterministic:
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
    x = np.zeros(model.n_states)
    cont = model.outcome == CONTINUE
    goal = (model.outcome == GOAL).astype(float)
    terminal = model.terminal
    for _ in range(max_iterations):
        future = np.where(cont, x[model.next_state], 0.0)
        q = (model.prob * (goal + future)).sum(axis=2)
        q = np.where(model.valid, q, -np.inf)
        new = np.where(terminal, 0.0, q.max(axis=1))
        delta = np.max(np.abs(new - x))
        x = new
        if delta < tol:
            break
    return float(model.start @ x), x


# --------------------------------------------------------------------------- memoised on a model
# A model's arrays are read-only, so what these functions compute from a model (and a γ, a
# policy) can be kept on the model object itself: a study worker trains many runs on one model
# and summarises each, and value iteration or a policy's exact evaluation is the same for all of
# them. The results are the very objects the plain functions return (same bits), with their
# arrays made read-only since they are shared.
_MEMO = "_planning_memo"
#: Policy evaluations kept per model: at most this many floats (3 arrays of S per evaluation).
_EVALUATION_FLOATS = 3_000_000


def _memo(model: TabularModel, kind: str, key, compute: Callable[[], Any], limit: int):
    store = model.__dict__.get(_MEMO)
    if store is None:  # a frozen dataclass: its __dict__ is still writable, as cached_property
        store = model.__dict__.setdefault(_MEMO, {})
    table: OrderedDict = store.setdefault(kind, OrderedDict())
    if key in table:
        table.move_to_end(key)
        return table[key]
    value = compute()
    table[key] = value
    while len(table) > limit:
        table.popitem(last=False)
    return value


def _frozen(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def cached_value_iteration(model: TabularModel, gamma: float = GAMMA) -> Solution:
    """:func:`value_iteration` of ``model`` at ``gamma`` (default tolerances), computed once per
    (model object, γ)."""
    def compute() -> Solution:
        solution = value_iteration(model, gamma)
        _frozen(solution.q, solution.v, solution.optimal_actions)
        return solution

    return _memo(model, "value_iteration", float(gamma), compute, 64)


def cached_optimal_success_probability(model: TabularModel) -> tuple[float, np.ndarray]:
    """:func:`optimal_success_probability` of ``model``, computed once per model object."""
    def compute() -> tuple[float, np.ndarray]:
        best, x = optimal_success_probability(model)
        _frozen(x)
        return best, x

    return _memo(model, "optimal_success", None, compute, 1)


def cached_evaluate_policy(model: TabularModel, policy: np.ndarray,
                           gamma: float = GAMMA) -> PolicyEvaluation:
    """:func:`evaluate_policy` of ``policy`` on ``model`` at ``gamma``, computed once per (model
    object, policy, γ); the most recently used evaluations are kept (up to a few million
    floats per model)."""
    policy = np.ascontiguousarray(policy)

    def compute() -> PolicyEvaluation:
        evaluation = evaluate_policy(model, policy, gamma)
        _frozen(evaluation.value, evaluation.success, evaluation.expected_steps)
        return evaluation

    key = (policy.dtype.str, policy.tobytes(), float(gamma))
    limit = max(16, _EVALUATION_FLOATS // (3 * max(1, model.n_states)))
    return _memo(model, "evaluate_policy", key, compute, limit)
