"""Long episodes, measured: what the episodes a run's cap cut would have done had they gone on.

Under the report's protocol an episode ends only at the goal or in a hole; our runs stop an
episode at a safety cap (``step_cap``, or the step limit ``max_steps`` of a run with one), and
count it as *cut*. The report's falling is compared with our falling + cut only if a cut episode
would have fallen (or gone on for ever) rather than reached the goal. This module measures that
on each run's final policy.

The behaviour policy is the run's own at its end: ε-greedy in the final Q table with ε fixed at
the last value of the run's ε schedule; an exploratory action uniform over the offered actions,
the greedy one with ties broken uniformly at random among the maximisers (exact equality), as
the kernels break them (``algorithms.core.epsilon_greedy``). Together with the model this is a
Markov chain on the states with two absorbing outcomes, goal and hole, so nothing needs to be
sampled: the chance that an episode is still going after ``n`` moves, and that it reached the
goal or fell by then, are the rows of the chain's matrix raised to the power ``n`` (repeated
squaring), exact up to floating-point rounding, as the report's success probabilities are
(:func:`frozenlab.planning.evaluate_policy`). With ``LONG_BOUND`` = 10⁶ moves this costs two
matrix powers of (S + 2) × (S + 2) per run, their 20 squarings shared: about 10 ms on the
10x10 lake (compiled, :mod:`._chain_power`).

- :func:`behaviour_policy`: π(a | s) of the ε-greedy policy of a Q table.
- :func:`long_episode_shares`: for one run, the share of episodes longer than its cap, and among
  those the shares that reach the goal, fall, or are still going at the bound.
- :func:`final_epsilon`: the last ε of a run's schedule, from its results row.
- :func:`measure`: the table of the report's section, per (lake, algorithm, environment), for
  the cells whose training cut episodes.
- :func:`section`: that table as a report section.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._ctrl_c import held
from ..model import CONTINUE, FAIL, GOAL, TabularModel
from ..schedules import Schedule
from .columns import ordered
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES
from .sections import Section, Table
from .style import algorithm_label

__all__ = ["LONG_BOUND", "COMPARABLE_REACHED", "SECTION", "behaviour_policy",
           "long_episode_shares", "final_epsilon", "cut_length", "measure", "section"]

#: The hard bound of the measurement: moves after which an episode is counted as still going.
LONG_BOUND = 10**6
#: Below this share of long episodes that would reach the goal, a cut episode counts as one that
#: does not reach (the section's reading).
COMPARABLE_REACHED = 0.01
#: The section's heading.
SECTION = "Long episodes: what the cut episodes would have done"


def behaviour_policy(model: TabularModel, q, epsilon: float) -> np.ndarray:
    """π(a | s), shape (S, A): with probability ``epsilon`` an action uniform over the actions
    offered in s (``model.valid``), else a greedy one, uniform over the offered actions whose
    Q(s, a) equals the maximum exactly (the kernels' ``epsilon_greedy``). Terminal states get
    the same formula; no episode acts from them. Raises ``ValueError`` for a Q table of another
    shape or an ε outside [0, 1]."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (model.n_states, model.n_actions):
        raise ValueError(f"q: expected a ({model.n_states}, {model.n_actions}) table, got shape "
                         f"{q.shape}")
    if not (isinstance(epsilon, int | float | np.floating) and 0.0 <= float(epsilon) <= 1.0):
        raise ValueError(f"epsilon: expected a number from 0 to 1, got {epsilon!r}")
    valid = np.asarray(model.valid, dtype=bool)
    offered = model.offered_q(q)
    best = offered.max(axis=1, keepdims=True)
    greedy = valid & (offered == best)
    uniform = valid / valid.sum(axis=1, keepdims=True)
    return float(epsilon) * uniform + (1.0 - float(epsilon)) * greedy / greedy.sum(
        axis=1, keepdims=True)


def _chain(model: TabularModel, pi: np.ndarray) -> np.ndarray:
    """The (n + 2) × (n + 2) transition matrix of one move under ``pi``, over the n states that
    are not terminal (in state order: no move continues into a terminal state, whose outcome
    is a flag on the move), then two absorbing ones, n (reached the goal) and n + 1 (fell)."""
    going_states = np.flatnonzero(~np.asarray(model.terminal, bool))
    n = going_states.size
    index = np.full(model.n_states, -1)
    index[going_states] = np.arange(n)
    weight = (pi[:, :, None] * model.prob)[going_states]  # (n, A, K): each outcome slot
    outcome = model.outcome[going_states]
    going = outcome == CONTINUE
    m = np.zeros((n + 2, n + 2))
    rows = np.broadcast_to(np.arange(n)[:, None, None], weight.shape)
    np.add.at(m, (rows[going], index[model.next_state[going_states][going]]), weight[going])
    m[:n, n] = np.where(outcome == GOAL, weight, 0.0).sum(axis=(1, 2))
    m[:n, n + 1] = np.where(outcome == FAIL, weight, 0.0).sum(axis=(1, 2))
    m[n, n] = m[n + 1, n + 1] = 1.0
    return m


def long_episode_shares(model: TabularModel, q, epsilon: float, cap: int,
                        bound: int = LONG_BOUND) -> dict[str, float]:
    """For episodes of the ε-greedy policy of ``q`` (:func:`behaviour_policy`) from the model's
    start distribution: ``long``, the probability that an episode is still going after ``cap``
    moves (the share a cap of ``cap`` cuts); and, given that, ``reached`` and ``fell``, the
    probabilities that it reaches the goal or falls in a hole by move ``bound``, and ``going``,
    that it is still going after ``bound`` moves (the three sum to 1). The last three are NaN
    when ``long`` is 0. Exact: the chain's matrix to the powers ``cap`` and ``bound - cap``. Raises
    ``ValueError`` for a cap < 1 or a bound < cap."""
    for name, value in (("cap", cap), ("bound", bound)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"{name}: expected a whole number of moves >= 1, got {value!r}")
    if bound < cap:
        raise ValueError(f"bound: expected at least the cap ({cap}), got {bound}")
    from ._chain_power import advance, squarings  # numba, only when measured

    m = _chain(model, behaviour_policy(model, q, epsilon))
    S = m.shape[0] - 2  # the states that are not terminal, then goal and hole
    start = np.zeros(S + 2)
    start[:S] = model.start[~np.asarray(model.terminal, bool)]
    with held():  # a Ctrl-C while numba compiles the two comes after it
        powers = squarings(m, int(max(cap, bound - cap, 1)))
        at_cap = advance(start, powers, int(cap))
    long = float(at_cap[:S].sum())
    out = {"long": long, "reached": math.nan, "fell": math.nan, "going": math.nan}
    if long > 0:
        # the long episodes' own distribution at the cap, moved on to the bound (no
        # difference of two nearly equal numbers, however few the long episodes are)
        later = np.zeros(S + 2)
        later[:S] = at_cap[:S] / long
        at_bound = advance(later, powers, int(bound - cap))  # compiled above
        reached, fell = float(at_bound[S]), float(at_bound[S + 1])
        going = float(at_bound[:S].sum())
        total = reached + fell + going  # 1, up to rounding
        out.update(reached=reached / total, fell=fell / total, going=going / total)
    return out


def final_epsilon(row, trace_epsilon=None) -> float:
    """The last ε of a run: its schedule (the results row's ``epsilon.*`` columns) at its last
    episode, or else the last entry of ``trace_epsilon`` (a trace's ε column). Raises
    ``ValueError`` when neither gives a number (a visit-count ε has none)."""
    spec = {key.split(".", 1)[1]: value for key, value in dict(row).items()
            if isinstance(key, str) and key.startswith("epsilon.") and not _missing(value)}
    if spec:
        for key in ("episodes",):
            if key in spec:
                spec[key] = int(spec[key])
        values = Schedule.coerce(spec, "epsilon").values(int(row["episodes"]))
        eps = float(values[-1])
    elif trace_epsilon is not None and len(trace_epsilon):
        eps = float(np.asarray(trace_epsilon, dtype=float)[-1])
    else:
        eps = math.nan
    if not math.isfinite(eps):
        raise ValueError(f"run {row.get('run_id')!r}: no final ε (expected an ε schedule in "
                         "its results row or an ε column in its trace)")
    return eps


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def cut_length(row) -> int | None:
    """The moves after which a run cut an episode: its step limit ``max_steps``, or under the
    report's protocol (no step limit) its ``step_cap``; None if the row says neither."""
    for key in ("max_steps", "step_cap"):
        value = row.get(key)
        if not _missing(value):
            return int(value)
    return None


def _cut_cells(results: pd.DataFrame) -> pd.DataFrame:
    """The runs of the cells (lake, algorithm, environment) in which some run cut episodes."""
    if "episodes_cut" in results.columns:
        cut = pd.to_numeric(results["episodes_cut"], errors="coerce").fillna(0) > 0
    elif "ratio_cut" in results.columns:
        cut = pd.to_numeric(results["ratio_cut"], errors="coerce").fillna(0) > 0
    else:
        return results.iloc[:0]
    keys = ["lake", "algorithm", "environment"]
    any_cut = cut.groupby([results[k] for k in keys]).transform("any")
    return results[any_cut.to_numpy(dtype=bool)]


def measure(results: pd.DataFrame, source, directory, bound: int = LONG_BOUND) -> pd.DataFrame:
    """Per (lake, algorithm, environment) whose training cut episodes: the runs, the cap, the
    mean training shares of falling and cut, and from each run's final policy
    (:func:`long_episode_shares`) the mean share of episodes longer than the cap (``long``) and,
    pooled over the runs' long episodes, the shares that reach the goal, fall, or are still
    going at ``bound`` moves. Empty when no run cut an episode. ``source`` gives the Q tables
    (``load_arrays`` if it has it, else ``load_q``), the models and, for a row without an ε
    schedule, the trace's ε."""
    runs = _cut_cells(results)
    columns = ["lake", "algorithm", "environment", "runs", "cap", "ratio_falling", "ratio_cut",
               "long", "reached", "fell", "going"]
    if runs.empty:
        return pd.DataFrame(columns=columns)
    ids = list(runs["run_id"])
    batched = getattr(source, "load_arrays", None)
    tables = ({rid: a["q"] for rid, a in batched(directory, ids, ["q"]).items()}
              if batched is not None else {})
    models: dict[tuple, TabularModel] = {}
    done: dict[tuple, dict[str, float]] = {}
    rows = []
    for (lake, algorithm, env), cell in runs.groupby(["lake", "algorithm", "environment"],
                                                     sort=False):
        shares = []
        caps = set()
        for row in cell.to_dict("records"):
            cap = cut_length(row)
            if cap is None:
                continue
            caps.add(cap)
            key = (lake, env, row.get("slip", 0.0))
            if key not in models:
                models[key] = source.run_model(directory, row["run_id"])
            q = tables.get(row["run_id"])
            if q is None:
                q = source.load_q(directory, row["run_id"])
            trace_eps = None
            if not any(str(k).startswith("epsilon.") and not _missing(v)
                       for k, v in row.items()):
                trace_eps = source.load_trace(directory, row["run_id"])["epsilon"].to_numpy()
            eps = final_epsilon(row, trace_eps)
            # runs with one behaviour policy (the same greedy actions, ε and cap) share a chain
            offered = models[key].offered_q(np.asarray(q, dtype=np.float64))
            chain = (key, eps, cap, (offered == offered.max(axis=1, keepdims=True)).tobytes())
            if chain not in done:
                done[chain] = long_episode_shares(models[key], q, eps, cap, max(bound, cap))
            shares.append(done[chain])
        if not shares:
            continue
        long = np.array([s["long"] for s in shares])
        pooled = {}
        for name in ("reached", "fell", "going"):
            part = np.array([s[name] if s["long"] > 0 else 0.0 for s in shares])
            pooled[name] = float((part * long).sum() / long.sum()) if long.sum() > 0 else math.nan
        rows.append({"lake": lake, "algorithm": algorithm, "environment": env,
                     "runs": len(shares), "cap": ", ".join(str(c) for c in sorted(caps)),
                     "ratio_falling": float(pd.to_numeric(cell["ratio_falling"]).mean()),
                     "ratio_cut": float(pd.to_numeric(
                         cell["ratio_cut" if "ratio_cut" in cell else "ratio_timeout"]).mean()),
                     "long": float(long.mean()), **pooled})
    table = pd.DataFrame(rows, columns=columns)
    order = {"lake": LAKES, "algorithm": ALGORITHMS, "environment": ENVIRONMENTS}
    rank = [table[k].map({v: i for i, v in enumerate(ordered(table[k], order[k]))})
            for k in ("lake", "algorithm", "environment")]
    return table.assign(_a=rank[0], _b=rank[1], _c=rank[2]).sort_values(
        ["_a", "_b", "_c"]).drop(columns=["_a", "_b", "_c"]).reset_index(drop=True)


def _pct(x) -> str:
    return "n/a" if _missing(x) else f"{100 * float(x):.3g}%"


def section(table: pd.DataFrame, bound: int = LONG_BOUND, *,
            report: bool = True) -> Section | None:
    """The report's section of :func:`measure`'s table; None when no episode was cut.
    ``report``: the tables stand beside the ME5406 report's, whose protocol (no step limit)
    the text then names as the report's; else it speaks of runs without a step limit."""
    if table is None or table.empty:
        return None
    head = ["lake", "algorithm", "environment", "runs", "cap", "falling", "cut", "falling + cut",
            "longer than the cap", "of those: reach", "fall", f"still going at {bound:,}"]
    records: list[dict] = table.to_dict("records")
    rows = [[r["lake"], algorithm_label(r["algorithm"]), r["environment"], str(r["runs"]),
             r["cap"], _pct(r["ratio_falling"]), _pct(r["ratio_cut"]),
             _pct(r["ratio_falling"] + r["ratio_cut"]), _pct(r["long"]), _pct(r["reached"]),
             _pct(r["fell"]), _pct(r["going"])] for r in records]
    reached = pd.to_numeric(table["reached"], errors="coerce")
    unlimited = "the report's protocol" if report else "runs without a step limit"
    text = [
        "With no step limit" + (" (the ME5406 report's protocol)" if report else "")
        + " an episode ends only at the goal or in a hole; these runs cut an episode at a "
        "cap and count it apart (falling, cut). For the cells where training cut episodes, "
        "each run's final Q table is followed with ε fixed at the last value of its schedule "
        "(ties broken at random, as in training), exactly (the Markov chain of that policy, "
        f"not samples), with a hard bound of {bound:,} moves: the share of its episodes "
        "longer than the run's cap, and among those the shares that reach the goal, fall, or "
        "are still going at the bound (pooled over the runs' long episodes; falling and cut "
        "are the training shares, means over seeds)."]
    if not reached.notna().any():
        text.append("No final policy has an episode longer than its cap: the cut episodes came "
                    "from earlier in training.")
    elif reached.max() <= COMPARABLE_REACHED:
        text.append(
            f"At most {_pct(reached.max())} of any cell's long episodes would have reached the "
            "goal: a cut episode is one that does not reach, so "
            + ("the report's ratio of falling (its reaching + falling = 1)" if report else
               f"the ratio of falling of {unlimited} (where reaching + falling = 1)")
            + " compares with our falling + cut.")
    else:
        worst = records[int(np.nanargmax(reached.to_numpy(dtype=float)))]
        many = int((reached > COMPARABLE_REACHED).sum())
        text.append(
            f"In {many} cell{'s' if many != 1 else ''} more than "
            f"{_pct(COMPARABLE_REACHED)} of the long episodes would have reached the goal (at "
            f"most {_pct(worst['reached'])}: {algorithm_label(worst['algorithm'])}, "
            f"{worst['lake']} lake, {worst['environment']} environment); there falling + cut "
            f"overstates the falling {unlimited} would give by up to the cut share "
            "times that share, and in "
            "the other cells a cut episode is one that does not reach.")
    return Section(SECTION, "long_episodes", [*text, Table("", head, rows)],
                   data=table.replace({math.nan: None}).to_dict("records"))
