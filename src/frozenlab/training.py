"""``train()``: one training run, a pure function of (model, algorithm, hyperparameters, seed).

Python does the bookkeeping (resolve the environment, validate and encode the schedules, seed the
generator through ``numpy.random.SeedSequence``, allocate the trace); one compiled kernel does the
work and fills the trace; :class:`TrainingResult` reads it.

The kernel runs in calls of about :attr:`Chunking.seconds` each (:data:`CHUNKING`), each going on
where the last stopped, with the same bits as one call: between calls ``train()`` reports
progress (its ``progress`` callback) and Python sees a Ctrl-C, which propagates as an ordinary
``KeyboardInterrupt`` (one that arrives while numba compiles the kernel, once the compile is
done: :func:`frozenlab._ctrl_c.held`).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from ._ctrl_c import held
from ._files import atomic_write
from .algorithms import LABELS, canonical
from .algorithms.arguments import prepare
from .defaults import train_defaults
from .maps import LakeMap
from .model import Rewards, TabularModel, resolve_model
from .planning import GroundTruth
from .rollout import policy_path
from .schedules import Schedule
from .step_limit import StepLimit, check_step_limit, default_max_steps
from .validate import check_finite, check_int, check_unit

__all__ = ["train", "TrainingResult", "TRACE_BYTES_PER_EPISODE", "Chunking", "CHUNKING"]

#: Bytes the trace keeps per episode: outcome (int8) + length (int32) + return (float32) +
#: greedy path length (int32). Stochastic models add 4 (greedy success, float32); a visit-count
#: α adds 4 (mean α of the episode, float32). ε and α of a schedule are recomputed, not stored.
TRACE_BYTES_PER_EPISODE = 1 + 4 + 4 + 4


@dataclass(frozen=True)
class Chunking:
    """How ``train()`` cuts a run into kernel calls. A call stops after the episode at which
    it has done its work (units: an episode's moves plus one, and an exact greedy check's
    :attr:`~frozenlab.algorithms.arguments.Books.solve_units`), or at ``episodes`` episodes if
    that is set. The first call may do ``first_work``; each later one as much as the last call
    did in ``seconds`` (between ``min_work`` and ``max_work``), so a call takes about
    ``seconds`` whatever the learner, lake and machine. A run whose work fits in the first
    call is one call. The results do not depend on any of this (tests/test_train_chunks.py)."""

    seconds: float = 0.1
    first_work: int = 1 << 20  # about 10-50 ms of a kernel
    min_work: int = 1 << 12
    max_work: int = 1 << 32
    episodes: int | None = None


#: The chunking of every ``train()`` call.
CHUNKING = Chunking()


def _run_chunks(run, algorithm: str, kernel_env, params, q, rng, books, work,
                progress: Callable[[int, int], object] | None) -> float:
    """Run the kernel over all of ``params.episodes`` in calls cut by :data:`CHUNKING`, calling
    ``progress(episodes done, episodes)`` before the first and after each; return the seconds
    spent in the calls."""
    chunking = CHUNKING
    total = params.episodes
    state = books.run  # (next episode, work this call may still do), read by the kernel
    state[0] = 0
    budget = chunking.first_work
    seconds = 0.0
    if progress is not None:
        progress(0, total)
    while state[0] < total:
        stop = total if chunking.episodes is None else min(total, int(state[0]) +
                                                           chunking.episodes)
        state[1] = budget
        t0 = time.perf_counter()
        run(algorithm, kernel_env, params._replace(episodes=stop), q, rng, books, work)
        dt = time.perf_counter() - t0
        seconds += dt
        if progress is not None:
            progress(int(state[0]), total)
        done = budget - int(state[1])
        if dt > 0:
            budget = min(chunking.max_work, max(chunking.min_work,
                                                int(done / dt * chunking.seconds)))
    return seconds


def _own_step_cap(env, env_limit: int | None) -> int | None:
    """The cap of a frozenlab env made without a step limit (``max_steps=None``) and not
    wrapped in a ``TimeLimit``; None for anything else."""
    base = getattr(env, "unwrapped", None)
    if base is None or env_limit is not None or getattr(base, "max_steps", 0) is not None:
        return None
    cap = getattr(base, "step_cap", None)
    return int(cap) if isinstance(cap, int | np.integer) and not isinstance(cap, bool) else None


def train(
    algorithm: str,
    env="4x4",
    *,
    episodes: int,
    seed: int = 0,
    gamma: float | None = None,
    alpha=None,
    epsilon=None,
    max_steps: int | str | None = "default",
    step_cap: int | None = None,
    rewards: Rewards = "original",
    actions: str = "all",
    slip: float = 0.0,
    q_init: float | None = None,
    first_visit: bool = True,
    learn_truncated: bool = True,
    check_every: int | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> TrainingResult:
    """Train one learner and return its :class:`TrainingResult`.

    Args:
        algorithm: ``"mc"``, ``"sarsa"``, ``"q_learning"``, ``"expected_sarsa"`` or
            ``"double_q"`` (``"q-learning"`` etc. accepted).
        env: a map name (``"4x4"``, ``"10x10"``) or file, a :class:`LakeMap`, a
            :class:`TabularModel`, a frozenlab env, or a Gymnasium env with ``unwrapped.P``.
        episodes: number of training episodes (>= 1).
        seed: the run's seed (an int >= 0); the same seed gives bit-identical results.
        gamma: discount in [0, 1] (default 0.99).
        alpha: step size: a number in (0, 1], a :class:`Schedule` or its string/dict form
            (default 0.05, :func:`frozenlab.defaults.train_defaults`). For MC,
            ``"visit_count"`` is the sample average.
        epsilon: exploration rate in [0, 1], a number or a schedule (default: linear from 1 to
            0.01 over half of training, at most 10,000 episodes). The defaults find a correct
            policy for every TD learner on 4x4 (3000 episodes) and 10x10 (20,000) in the three
            environments; Monte Carlo on 10x10 finds none (docs/defaults.md).
        max_steps: step limit per episode: an integer, or ``"default"`` (the env's own limit,
            else ``max(100, 2·states)``), or ``None`` (also ``"none"``) for the report's
            protocol: no step limit, an episode ends only at the goal or in a hole, and
            ``step_cap`` stops one that never does (a frozenlab env made with
            ``max_steps=None`` gives this by default, with its own cap).
        step_cap: only with ``max_steps=None``: the moves after which an episode is cut
            (default :data:`frozenlab.step_limit.DEFAULT_STEP_CAP`, 10⁵). Cut episodes (outcome
            ``CONTINUE`` in the trace) are counted in the summary as ``episodes_cut`` and
            ``ratio_cut``; when none is cut, ratio of reaching + ratio of falling = 1. Monte Carlo
            keeps an episode in three arrays of ``step_cap`` entries (24 bytes a move: 2.4 MB
            for 10⁵).
        rewards: the lake's rewards when ``env`` is a map (see
            :meth:`TabularModel.from_lake`).
        actions: the lake's actions when ``env`` is a map: ``"all"`` or ``"valid"``.
        slip: the lake's slip probability when ``env`` is a map.
        q_init: initial value of every Q(s, a) of a non-terminal state (default: see
            :func:`frozenlab.defaults.train_defaults`, 1.0).
        first_visit: MC only; False gives every-visit MC.
        learn_truncated: MC only; whether episodes cut by the step limit (or the cap) are
            learned from.
        check_every: on stochastic models, when the greedy policy's exact success probability
            (the trace's ``greedy_success``) is computed, by a direct solve of the policy's
            Markov chain. It is computed only after an episode in which the greedy policy
            changed: the value of an unchanged policy is unchanged, so carrying it forward is
            exact. With the default (None), after every such episode as long as the checks so
            far have cost at most a quarter of the learning's work (in a cost model:
            :func:`frozenlab.algorithms.arguments.solve_units`), and after the last episode;
            so the checks take at most about a fifth of the run. Where the policy changes
            faster than that, a changed policy waits for its check, at most about
            ``4 · solve_units`` units of work (moves + 1 per episode) after the last check:
            548 on a 4x4 lake, 1,888 on 8x8, 3,728 on 10x10; meanwhile the trace holds the
            last checked value, and ``episodes_to_correct`` (``first_correct``,
            ``correct_late``) may be off by the episodes of that wait (docs/design.md, "The
            greedy check on a stochastic lake"). An integer k: at episodes 0, k, 2k, ...
            (0-based) and the last, when the policy changed, whatever the cost (k = 1: exact
            after every episode); ``greedy_checks`` on the result counts the checks.
            Deterministic models walk the greedy path after every episode, whatever this is.
        progress: called as ``progress(episodes_done, episodes)`` when the learning starts
            (0 done) and after each part of the run (about every 0.1 s, :data:`CHUNKING`),
            for a progress bar (a :class:`frozenlab.progress.Progress` is such a function).
            A ``KeyboardInterrupt`` (Ctrl-C) stops ``train()`` within about that time and
            propagates as usual.
    """
    algorithm = canonical(algorithm)
    episodes = check_int("episodes", episodes, 1)
    if isinstance(seed, np.random.SeedSequence):
        seq = seed
        seed_value = seed.entropy
    else:
        seed_value = check_int("seed", seed, 0)
        seq = np.random.SeedSequence(seed_value)
    model, env_limit = resolve_model(env, rewards, actions, slip)
    defaults = train_defaults(algorithm, episodes)
    gamma = check_unit("gamma", defaults["gamma"] if gamma is None else gamma)
    # a share of the training length ("50%") is read against this run's episodes
    eps_s = Schedule.coerce(defaults["epsilon"] if epsilon is None else epsilon, "epsilon",
                            episodes=episodes)
    eps_s.validate("epsilon", 0.0, 1.0)
    alpha_s = Schedule.coerce(defaults["alpha"] if alpha is None else alpha, "alpha",
                              episodes=episodes)
    alpha_s.validate("alpha", 0.0, 1.0, low_open=True)
    # "default": the env's own protocol (a frozenlab env without a step limit: its cap), the
    # env's own limit, or the default limit
    protocol_cap = _own_step_cap(env, env_limit)
    own = (StepLimit(None, protocol_cap) if protocol_cap is not None else
           StepLimit(env_limit if env_limit is not None else default_max_steps(model.n_states)))
    limit = check_step_limit(max_steps, step_cap, default=own)
    max_steps, step_cap = limit
    # The kernels take one per-episode limit, the moves after which a running episode is cut:
    # the step limit, or else the cap (the same code and speed for both).
    cut_length = limit.moves
    q_init = check_finite("q_init", defaults["q_init"] if q_init is None else q_init)
    deterministic = model.is_deterministic
    if check_every is None:
        check_every = 1 if deterministic else None  # None: as the credit allows
    else:
        check_every = check_int("check_every", check_every, 1)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress: expected a function of (episodes done, episodes), got "
                        f"{progress!r}")

    S, A = model.n_states, model.n_actions
    Q = np.zeros((S, A))
    Q[~model.terminal] = float(q_init)
    st = seq.generate_state(4, np.uint64)
    if not st.any():  # xoshiro's one forbidden state; SeedSequence never yields it in practice
        st[0] = np.uint64(1)
    kernel_env, params, books, work = prepare(
        algorithm, model, Q, episodes=episodes, cut_length=cut_length, gamma=gamma,
        epsilon=eps_s, alpha=alpha_s, check_every=0 if check_every is None else check_every,
        first_visit=first_visit, learn_truncated=learn_truncated)
    # numba comes with the kernels, here and not with the package (docs/design.md). Importing
    # them and a call with zero episodes load (or compile) the kernel for these argument types,
    # so the timed calls below measure learning only; a Ctrl-C while numba imports or compiles
    # comes after it (raised inside an import, it can land in importlib's module-lock callback,
    # where Python prints it as ignored and drops it: seen once in CI, a study run to its end).
    with held():
        from .algorithms.kernels import run

        run(algorithm, kernel_env, params._replace(episodes=0), Q, st, books, work)
    elapsed = _run_chunks(run, algorithm, kernel_env, params, Q, st, books, work, progress)
    if algorithm == "double_q":
        Q = Q / 2  # (Q1 + Q2) / 2
    trace = books.trace
    config = {
        "algorithm": algorithm, "episodes": episodes, "seed": seed_value, "gamma": gamma,
        "alpha": alpha_s.to_dict(), "epsilon": eps_s.to_dict(), "max_steps": max_steps,
        "q_init": float(q_init), "first_visit": bool(first_visit),
        "learn_truncated": bool(learn_truncated), "check_every": check_every,
        "model": model.name, "rewards": list(model.rewards) if model.rewards else None,
        "actions": model.actions, "slip": model.slip,
        "map": list(model.lake.rows) if model.lake is not None else None,
    }
    if max_steps is None:  # the report's protocol; a run with a step limit has no cap key
        config["step_cap"] = step_cap
    return TrainingResult(
        config=config, model=model, q=Q, outcomes=trace.outcome, lengths=trace.length,
        returns=trace.ret, greedy_lengths=trace.greedy_length,
        greedy_success=trace.greedy_success if trace.greedy_success.size else None,
        alpha_means=trace.alpha_mean if trace.alpha_mean.size else None, elapsed=elapsed,
        greedy_checks=None if deterministic else int(books.check[2]),
    )


@dataclass(eq=False)
class TrainingResult:
    """What one training run produced: the final Q table and the per-episode trace.

    Per-episode arrays (index k = episode k + 1): ``outcomes`` (1 goal, 2 hole, 0 *cut*: ended
    without terminating, by the step limit ``config["max_steps"]`` or, when that is None (the
    report's protocol), by the safety cap ``config["step_cap"]``),
    ``lengths`` (moves), ``returns`` (undiscounted), ``greedy_lengths`` (moves the greedy policy
    after this episode takes to the goal, -1 if it does not get there; deterministic models),
    ``greedy_success`` (its exact success probability; stochastic models, else None),
    ``epsilons`` and ``alphas`` (the values used). ``greedy_checks``: on a stochastic model, how
    many times that probability was computed (after the other episodes it is carried forward,
    see ``train()``'s ``check_every``); None on a deterministic one.
    """

    config: dict
    model: TabularModel
    q: np.ndarray
    outcomes: np.ndarray
    lengths: np.ndarray
    returns: np.ndarray
    greedy_lengths: np.ndarray
    greedy_success: np.ndarray | None = None
    alpha_means: np.ndarray | None = None
    elapsed: float = math.nan
    greedy_checks: int | None = None
    _summary: dict | None = field(default=None, repr=False)

    # ----------------------------------------------------------------- views
    @property
    def algorithm(self) -> str:
        return self.config["algorithm"]

    @property
    def episodes(self) -> int:
        return self.config["episodes"]

    @property
    def lake(self) -> LakeMap | None:
        return self.model.lake

    @property
    def steps(self) -> int:
        """Environment steps taken in training."""
        return int(self.lengths.sum(dtype=np.int64))

    @property
    def epsilon_schedule(self) -> Schedule:
        return Schedule.coerce(dict(self.config["epsilon"]), "epsilon")

    @property
    def alpha_schedule(self) -> Schedule:
        return Schedule.coerce(dict(self.config["alpha"]), "alpha")

    @property
    def epsilons(self) -> np.ndarray:
        """ε used in each episode (recomputed by the kernel's own schedule function)."""
        return self.epsilon_schedule.values(self.episodes)

    @property
    def alphas(self) -> np.ndarray:
        """α used in each episode; for a visit-count α, the mean α of the episode's updates."""
        if self.alpha_means is not None:
            return self.alpha_means.astype(float)
        return self.alpha_schedule.values(self.episodes)

    def greedy_policy(self) -> np.ndarray:
        """The greedy action in every state over the valid actions, ties to the lowest action
        (the rule of every greedy check)."""
        return self.model.greedy_policy(self.q)

    def greedy_path(self) -> list[int]:
        """States visited following the final greedy policy from the start, as
        :func:`frozenlab.rollout.policy_path` follows any policy (to the goal, a hole, or the
        first revisit, included once so that a loop shows; on a slippery lake, the intended
        moves)."""
        return policy_path(self.model, self.greedy_policy())

    # ----------------------------------------------------------------- summary
    def summary(self, truth: GroundTruth | None = None) -> dict:
        """Every metric of the run (docs/design.md defines them), as plain JSON-ready values.

        Outcomes: ``ratio_reaching``, ``ratio_falling`` and ``ratio_cut`` (episodes that ended
        without terminating) sum to 1, and ``episodes_cut`` counts the cut ones; when none is
        cut, reaching + falling = 1 exactly. ``ratio_timeout`` is ``ratio_cut`` under its old
        name (stored studies and the tables read it). The protocol is in ``max_steps`` (the
        step limit) and ``step_cap``: ``max_steps`` an integer and ``step_cap`` None for an
        ordinary limit (cut = hit the limit), or ``max_steps`` None and ``step_cap`` an
        integer for the report's protocol (no step limit; cut = hit the cap).
        """
        if self._summary is not None:
            return dict(self._summary)
        if truth is None:
            truth = GroundTruth(self.model)
        elif truth.model is not self.model:
            raise ValueError("truth: expected the GroundTruth of this run's model")
        gamma = self.config["gamma"]
        solution = truth.value_iteration(gamma)
        evaluation = truth.evaluate(self.greedy_policy(), gamma)
        opt_success = truth.optimal_success
        out = {"algorithm": self.algorithm, "label": LABELS[self.algorithm],
               "model": self.model.name, "episodes": self.episodes, "seed": self.config["seed"],
               "steps": self.steps}
        out.update({k: float(v) for k, v in metrics.outcome_ratios(self.outcomes).items()})
        out["episodes_cut"] = metrics.outcome_counts(self.outcomes)["cut"]
        out["max_steps"] = self.config.get("max_steps")
        out["step_cap"] = self.config.get("step_cap")
        out["first_success"] = metrics.first_success(self.outcomes)
        shortest = truth.shortest_path_moves
        ok = metrics.greedy_correct(self.greedy_lengths, self.greedy_success, opt_success)
        out["first_correct"] = metrics.first_episode(ok)
        out["episodes_to_correct"] = metrics.episodes_until_always(ok)
        out["episodes_to_stable"] = metrics.episodes_to_stable(self.outcomes)
        out["stable_window"] = metrics.STABLE_WINDOW
        out["stable_level"] = metrics.STABLE_LEVEL
        out["episodes_to_plateau"] = metrics.episodes_to_plateau(self.outcomes)
        out["plateau"] = metrics.plateau_share(self.outcomes)
        out["plateau_window"] = metrics.PLATEAU_WINDOW
        out["plateau_level"] = metrics.PLATEAU_LEVEL
        out["falls_change_point"] = metrics.falls_change_point(self.outcomes)
        out["ratio_reaching_late"] = metrics.share_reaching_late(self.outcomes)
        out["correct_late"] = metrics.share_correct_late(ok)
        out["episodes_to_optimal"] = metrics.episodes_until_always(metrics.greedy_optimal(
            self.greedy_lengths, shortest, self.greedy_success, opt_success))
        if self.greedy_success is None:  # deterministic: the last greedy walk's length
            final = int(self.greedy_lengths[-1])
            out["final_path_length"] = final if final >= 0 else None
        else:  # stochastic: the final policy's expected number of steps
            steps = evaluation.expected_steps_start
            out["final_path_length"] = steps if math.isfinite(steps) else None
        out["shortest_path_length"] = shortest
        out["found_correct"] = out["episodes_to_correct"] is not None
        out["found_optimal"] = out["episodes_to_optimal"] is not None
        out["success_probability"] = evaluation.success_start
        out["optimal_success_probability"] = opt_success
        out["pct_of_optimum"] = metrics.percent_of(evaluation.success_start, opt_success)
        out["value_start"] = evaluation.value_start
        out["optimal_value_start"] = float(self.model.start @ solution.v)
        out["pct_of_optimal_value"] = metrics.percent_of(evaluation.value_start,
                                                         out["optimal_value_start"])
        out["mean_return"] = float(self.returns.mean(dtype=np.float64))
        out["mean_length"] = float(self.lengths.mean(dtype=np.float64))
        out["elapsed_seconds"] = float(self.elapsed)
        out["steps_per_second"] = (self.steps / self.elapsed
                                   if self.elapsed and self.elapsed > 0 else None)
        for k, v in list(out.items()):
            if isinstance(v, float) and not math.isfinite(v):
                out[k] = None
        self._summary = out
        return dict(out)

    # ----------------------------------------------------------------- persistence
    def save(self, path: str | os.PathLike) -> Path:
        """Write the result to an ``.npz`` file (atomically: a temporary file, then rename)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(
                ".npz")
        arrays: dict[str, Any] = {
            "q": self.q, "outcomes": self.outcomes, "lengths": self.lengths,
            "returns": self.returns, "greedy_lengths": self.greedy_lengths,
            "model_next_state": self.model.next_state, "model_prob": self.model.prob,
            "model_reward": self.model.reward, "model_outcome": self.model.outcome,
            "model_n_outcomes": self.model.n_outcomes, "model_valid": self.model.valid,
            "model_start": self.model.start, "model_state_kind": self.model.state_kind,
        }
        if self.greedy_success is not None:
            arrays["greedy_success"] = self.greedy_success
        if self.alpha_means is not None:
            arrays["alpha_means"] = self.alpha_means
        meta = {"format": "frozenlab.TrainingResult/1", "config": self.config,
                "elapsed": self.elapsed, "greedy_checks": self.greedy_checks,
                "model": {"name": self.model.name, "rewards": self.model.rewards,
                          "actions": self.model.actions, "slip": self.model.slip,
                          "shape": self.model.shape,
                          "lake": list(self.model.lake.rows) if self.model.lake else None}}
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
        path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp):
            with open(tmp, "wb") as fh:  # a file object: savez would append ".npz" to a name
                np.savez_compressed(fh, **arrays)

        atomic_write(path, write)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> TrainingResult:
        """Read a result written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"result file {str(path)!r}: no such file")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            meta = json.loads(arrays.pop("meta").tobytes().decode())
        except Exception as exc:  # zip, npy or JSON damage
            raise ValueError(f"result file {str(path)!r}: not a readable frozenlab result "
                             f"({exc.__class__.__name__})") from None
        if meta.get("format") != "frozenlab.TrainingResult/1":
            raise ValueError(f"result file {str(path)!r}: not a frozenlab training result")
        m = meta["model"]
        model = TabularModel(
            arrays["model_next_state"], arrays["model_prob"], arrays["model_reward"],
            arrays["model_outcome"], arrays["model_n_outcomes"], arrays["model_valid"],
            arrays["model_start"], arrays["model_state_kind"],
            lake=LakeMap.parse(m["lake"]) if m["lake"] else None,
            rewards=tuple(m["rewards"]) if m["rewards"] else None, actions=m["actions"],
            slip=m["slip"], name=m["name"], shape=tuple(m["shape"]) if m["shape"] else None)
        return cls(config=meta["config"], model=model, q=arrays["q"],
                   outcomes=arrays["outcomes"], lengths=arrays["lengths"],
                   returns=arrays["returns"], greedy_lengths=arrays["greedy_lengths"],
                   greedy_success=arrays.get("greedy_success"),
                   alpha_means=arrays.get("alpha_means"), elapsed=meta.get("elapsed", math.nan),
                   greedy_checks=meta.get("greedy_checks"))
