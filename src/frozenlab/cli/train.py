"""``frozenlab train``: one training run, its summary as a table (or JSON), optionally saved and
its learning curves drawn.

Progress goes to stderr while the run lasts more than a second (a bar on a terminal, else a
plain line at each tenth of the episodes or every 30 s; ``-q`` and ``--json`` show none). Ctrl-C
stops the run within about 0.1 s (``train()`` runs the kernel in parts of about that long):
status 130, one line on stderr, and nothing written (the result and the figure are written
only after the run, each atomically).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from ._app import CLIError, app

if TYPE_CHECKING:
    from ..model import Rewards


def _rewards_arg(text: str) -> Rewards:
    """``--rewards`` checked by the one reader, :func:`frozenlab.model.resolve_rewards`."""
    from ..model import resolve_rewards

    try:
        resolve_rewards(text)
    except ValueError:
        raise CLIError(f"--rewards: expected original, reshaped or GOAL,HOLE,STEP, got "
                       f"{text!r}") from None
    return text


def _step_limit_args(max_steps: str | None, step_cap: int | None):
    """``--max-steps`` and ``--step-cap`` as ``train()``'s ``max_steps`` and ``step_cap``:
    ``--max-steps`` absent (train()'s default), a positive integer, or ``none`` (the report's
    protocol: no step limit, only the safety cap ``--step-cap``), read by
    :func:`frozenlab.step_limit.check_step_limit`."""
    from ..step_limit import DEFAULT, check_step_limit

    if max_steps is None:
        if step_cap is not None:
            raise CLIError(f'--step-cap: applies only without a step limit (--max-steps "none"), '
                           f"got {step_cap} without --max-steps")
        return DEFAULT, None
    try:
        value: int | str = int(max_steps)
    except ValueError:
        value = max_steps  # "none", or a mistake that check_step_limit names
    try:
        return check_step_limit(value, step_cap, names=("--max-steps", "--step-cap"))
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def _output_path(option: str, path: Path, suffix: str) -> None:
    """Refuse an output file path that cannot be written, before the run: a directory, a
    missing or read-only folder, or (``suffix``) another kind of file."""
    if suffix and path.suffix.lower() != suffix:
        raise CLIError(f"{option}: expected a {suffix} file name, got {str(path)!r}")
    parent = path.parent if str(path.parent) else Path(".")
    if path.exists() and path.is_dir():
        raise CLIError(f"{option}: {str(path)!r} is a directory, expected a file path")
    if not parent.is_dir():
        raise CLIError(f"{option}: folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise CLIError(f"{option}: folder {str(parent)!r} is not writable")


def value_text(value) -> str:
    """A summary value as ``frozenlab train`` prints it (and the README's tables show it):
    ``—`` for none, yes/no, thousands separators, four significant digits."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:,.0f}" if abs(value) >= 1e5 else f"{value:.4g}"
    if isinstance(value, int):
        return f"{value:,}"
    return str(value)


SUMMARY_ROWS = [
    ("ratio_reaching", "ratio of reaching"), ("ratio_falling", "ratio of falling"),
    ("ratio_cut", "ratio of cut episodes"), ("episodes_cut", "cut episodes"),
    ("first_success", "first success (episode)"),
    ("episodes_to_correct", "episodes to correct policy"),
    ("episodes_to_plateau", "episodes to the plateau of reaching"),
    ("episodes_to_optimal", "episodes to optimal policy"),
    ("final_path_length", "final path length"), ("shortest_path_length", "shortest path"),
    ("success_probability", "final policy: success probability"),
    ("pct_of_optimum", "final policy: % of optimum"),
    ("value_start", "final policy: value of start"), ("optimal_value_start", "optimal value"),
    ("mean_return", "mean return"), ("steps", "environment steps"),
    ("steps_per_second", "steps per second"),
]


#: On a slippery lake, ``frozenlab train`` writes a note when the final greedy policy's value
#: from the start is below this percentage of the optimal value.
SLIPPERY_NOTE_BELOW = 90.0


def slippery_hint(algorithm: str, episodes: int, summary: dict, gamma: float) -> str | None:
    """The one line ``frozenlab train`` writes on stderr after a run on a slippery lake whose
    final greedy policy is worth less than :data:`SLIPPERY_NOTE_BELOW` percent of the optimal
    value (what the learners maximise), or None: how far it is, and what the evidence of
    docs/defaults.md suggests (the defaults were chosen on deterministic lakes; on Gymnasium's
    8x8 lake with slip 0.2 the on-policy learners end with a policy worth nothing, Q-learning
    near the optimum)."""
    pct = summary["pct_of_optimal_value"]
    if pct is None or pct >= SLIPPERY_NOTE_BELOW:
        return None
    head = (f"frozenlab: note: the final greedy policy's value from the start is {pct:.3g}% "
            f"of the optimal value (γ {gamma:g}; it reaches the goal with probability "
            f"{summary['success_probability']:.3g}, the best policy with "
            f"{summary['optimal_success_probability']:.3g}) after {episodes:,} episodes; the "
            f"defaults were chosen on deterministic lakes")
    if algorithm == "q_learning":
        return (f"{head}: on a slippery one, another --alpha, --epsilon or --episodes may do "
                f"better (docs/defaults.md)")
    return (f"{head}: on slippery ones Q-learning comes nearest the optimum with them "
            f"(-a q-learning; docs/defaults.md)")


def no_goal_hint(algorithm: str, episodes: int, cells: int, own_settings: bool) -> str:
    """The one line ``frozenlab train`` writes on stderr when the final greedy policy does not
    reach the goal: what happened, and what to try (docs/defaults.md has the evidence)."""
    from ..defaults import EPISODES_4X4, EPISODES_10X10, MC_10X10_NOTE

    head = f"frozenlab: note: the final greedy policy does not reach the goal after " \
           f"{episodes:,} episodes"
    if cells not in (16, 100):  # the evidence has the built-in 4x4 and 10x10 lakes only
        return (f"{head}; train longer (--episodes {2 * episodes:,}); the defaults' evidence "
                f"covers the 4x4 and 10x10 lakes (docs/defaults.md)")
    if algorithm == "mc" and cells > 16:
        return f"{head}; {MC_10X10_NOTE}: try a TD learner (-a q-learning)"
    shown = EPISODES_4X4 if cells <= 16 else EPISODES_10X10
    if own_settings:
        return (f"{head}; train longer (--episodes {2 * episodes:,}), or leave out --gamma, "
                f"--alpha, --epsilon and --q-init: the defaults find a correct policy in every "
                f"seed of the evidence at {shown:,} episodes on this size of lake")
    return (f"{head}; train longer (--episodes {max(2 * episodes, shown):,}): the defaults "
            f"find a correct policy in every seed of the evidence at {shown:,} episodes on the "
            f"built-in lake of this size")


@app.command(short_help="Train one learner on one lake and print its summary.")
def train(
    algorithm: str = typer.Option("q-learning", "--algorithm", "-a",
                                  help="mc | sarsa | q-learning | expected-sarsa | double-q"),
    map: str = typer.Option("4x4", "--map", "-m",
                            help="4x4, 8x8, 10x10, a map file, or rows joined by / (SFF/FHF/FFG)"),
    rewards: str = typer.Option("original", help="original | reshaped | GOAL,HOLE,STEP"),
    actions: str = typer.Option("all", help="all | valid"),
    slip: float = typer.Option(0.0, help="probability of sliding sideways (0 = deterministic)"),
    episodes: int = typer.Option(
        None, "--episodes", "-n", show_default=False,
        help="training episodes (default: 3000 on a lake of at most 16 cells such as 4x4, "
             "20000 on a larger one such as 10x10: where the defaults are shown to work)"),
    seed: int = typer.Option(0, help="seed (same seed, same bits)"),
    gamma: float = typer.Option(None, help="discount (default 0.99)"),
    alpha: str = typer.Option(None, help="step size (default 0.05): 0.1, linear:0.5:0.05:N, "
                                         "visit_count, ..."),
    epsilon: str = typer.Option(None, help="exploration (default linear 1 → 0.01 over the "
                                           "first half): 0.1, linear:1:0.01:N, "
                                           "exponential:1:0.999:0.01"),
    q_init: float = typer.Option(None, "--q-init",
                                 help="initial value of every Q(s, a) (default 1.0)"),
    max_steps: str = typer.Option(
        None, help="step limit per episode (default max(100, 2·cells)), or none: the report's "
                   "protocol, an episode ends only at the goal or in a hole"),
    step_cap: int = typer.Option(
        None, help="with --max-steps none: cut an episode after this many moves (default "
                   "100000); cut episodes are counted (ratio_cut)"),
    first_visit: bool = typer.Option(True, "--first-visit/--every-visit", help="MC only"),
    learn_truncated: bool = typer.Option(
        True, "--learn-truncated/--skip-truncated",
        help="MC only: learn from episodes cut by the step limit or the cap, or skip them"),
    check_every: int = typer.Option(
        None, "--check-every", show_default=False,
        help="slippery lakes: compute the greedy policy's exact success probability at "
             "episodes 0, N, 2N, ... and the last, when the policy changed (1: after every "
             "change). Default: after every change while the checks cost at most about a "
             "fifth of the run"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON"),
    save: Path = typer.Option(None, help="write the result (.npz) for `frozenlab show --policy`"),
    curves: Path = typer.Option(
        None, "--curves", show_default=False,
        help="draw the run's learning curves into this PNG file: the moving shares of reaching "
             "and falling, the episode length, and the greedy check after each episode"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress on stderr"),
):
    """Train one learner on one lake and print its summary (the report's metrics and more).
    When the final greedy policy does not reach the goal (on a slippery lake: when it is worth
    less than 90% of the optimal value), a one-line note on stderr says so and what to try.
    A run of more than a second shows its progress on stderr (a bar on a terminal, else a line
    at each tenth or every 30 s); Ctrl-C stops it (status 130)."""
    from ..algorithms import canonical
    from ..defaults import default_episodes, train_defaults
    from ..training import train as run_training

    algo = canonical(algorithm)
    limit, cap = _step_limit_args(max_steps, step_cap)
    if actions not in ("all", "valid"):
        raise CLIError(f"--actions: expected all or valid, got {actions!r}")
    if save is not None:
        _output_path("--save", save, "")
    if curves is not None:
        _output_path("--curves", curves, ".png")
    if check_every is not None and check_every < 1:
        raise CLIError(f"--check-every {check_every}: expected an integer >= 1")
    if check_every is not None and not slip:
        raise CLIError(f"--check-every {check_every}: for a slippery lake (--slip P > 0); on "
                       "this one the greedy policy is checked after every episode, exactly")
    if not first_visit and canonical(algorithm) != "mc":
        raise CLIError("--every-visit: for Monte Carlo only (-a mc); the other learners have "
                       "no visits to count")
    if not learn_truncated and canonical(algorithm) != "mc":
        raise CLIError("--skip-truncated: for Monte Carlo only (-a mc); the TD learners "
                       "bootstrap from a cut episode's last state")
    if episodes is None:
        episodes = default_episodes(map)
    own_settings = any(v is not None for v in (gamma, alpha, epsilon, q_init))
    defaults = train_defaults(algo, episodes)  # what is not given; checks episodes as train()
    from ..progress import Progress

    with Progress("frozenlab train", episodes, "episodes",
                  mode="off" if quiet or as_json else "auto", transient=True) as progress:
        result = run_training(
            algo, map, episodes=episodes, seed=seed,
            gamma=defaults["gamma"] if gamma is None else gamma,
            alpha=defaults["alpha"] if alpha is None else alpha,
            epsilon=defaults["epsilon"] if epsilon is None else epsilon,
            q_init=defaults["q_init"] if q_init is None else q_init, max_steps=limit,
            step_cap=cap, rewards=_rewards_arg(rewards), actions=actions, slip=slip,
            first_visit=first_visit, learn_truncated=learn_truncated,
            check_every=check_every, progress=progress)
    summary = result.summary()
    saved = result.save(save) if save is not None else None
    if curves is not None:
        from ..curves import write_curves

        write_curves(result, curves)
    if not result.model.is_deterministic:
        hint = slippery_hint(algo, episodes, summary, result.config["gamma"])
        if hint is None and not summary["success_probability"]:
            hint = no_goal_hint(algo, episodes, result.model.n_states, own_settings)
        if hint is not None:
            typer.echo(hint, err=True)
    elif not summary["success_probability"]:
        typer.echo(no_goal_hint(algo, episodes, result.model.n_states, own_settings), err=True)
    if as_json:
        if saved is not None:
            summary["saved"] = str(saved)
        if curves is not None:
            summary["curves"] = str(curves)
        typer.echo(json.dumps(summary, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    cfg = result.config
    console = Console()
    console.print(f"[bold]{summary['label']}[/bold] on {result.model.name}: rewards {rewards}, "
                  f"actions {actions}" + (f", slip {slip:g}" if slip else ""))
    steps = (f"at most {cfg['max_steps']:,} moves" if cfg["max_steps"] is not None else
             f"no step limit, cut at {cfg['step_cap']:,} moves")
    console.print(f"{episodes:,} episodes ({steps}), seed {seed}, γ {cfg['gamma']:g}, "
                  f"ε {result.epsilon_schedule}, α {result.alpha_schedule}, Q starts at "
                  f"{cfg['q_init']:g}")
    if result.greedy_checks is not None:
        every = cfg["check_every"]
        console.print(f"greedy policy's success probability computed exactly after "
                      f"{result.greedy_checks:,} episodes (" +
                      (f"at most every {every:,} episodes, " if every is not None else
                       "as the checks' budget allows, ") +
                      "when it had changed; carried forward in between)")
    if summary["episodes_cut"] and cfg["max_steps"] is None:
        console.print(f"[bold]{summary['episodes_cut']:,} episodes hit the cap of "
                      f"{cfg['step_cap']:,} moves[/bold] (counted as cut)")
    table = Table(show_header=True, header_style="bold")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, label in SUMMARY_ROWS:
        table.add_row(label, value_text(summary.get(key)))
    console.print(table)
    if result.lake is not None and result.model.is_deterministic:
        from ..render import lake_text
        from ..rollout import policy_path

        path = policy_path(result.model, result.greedy_policy())
        console.print("greedy path: " + " → ".join(
            f"({s // result.lake.ncols},{s % result.lake.ncols})" for s in path))
        console.print(lake_text(result.lake, path=path, color=False))
    if saved is not None:
        console.print(f"saved: {saved}  (draw it: frozenlab show --policy {saved})")
    if curves is not None:
        console.print(f"learning curves: {curves}")
