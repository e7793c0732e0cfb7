"""``frozenlab evaluate``: the exact success probability and value of a saved policy (the greedy
policy of a ``frozenlab train --save`` file) on a variant of its lake: another map of the same
shape, another slip, rewards, action set or discount. Computed by the exact planning of
:mod:`frozenlab.planning` (policy evaluation, and value iteration for the optimum beside it)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, app


def _number(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _text(value: float | None, percent: bool = False) -> str:
    if value is None:
        return "—"
    return f"{value:.4g}%" if percent else f"{value:.6g}"


def evaluate_saved(result, map_spec: str | None = None, slip: float | None = None,
                   rewards: str | None = None, actions: str | None = None,
                   gamma: float | None = None) -> dict:
    """What ``frozenlab evaluate`` prints, as a dict: the greedy policy of the training
    ``result`` (over the actions the variant offers) on its lake changed by the given options
    (each left out keeps the result's own: its map, slip, rewards, action set and γ). Raises
    :class:`CLIError` naming the option."""
    from ..maps import LakeMap
    from ..metrics import percent_of
    from ..model import TabularModel, resolve_rewards
    from ..planning import evaluate_policy, optimal_success_probability, value_iteration
    from ..validate import check_unit

    own = result.model
    lake0 = own.lake
    if lake0 is None:
        raise CLIError(f"--policy: its model {own.name} has no lake map to evaluate on")
    if map_spec is None:
        lake = lake0
    else:
        try:
            lake = LakeMap.resolve(map_spec)
        except ValueError as exc:
            raise CLIError(f"--map {map_spec!r}: {exc}") from None
        if lake.shape != lake0.shape:
            (r, c), (r0, c0) = lake.shape, lake0.shape
            raise CLIError(f"--map {map_spec!r}: the lake is {r}x{c}, but the policy's lake is "
                           f"{r0}x{c0}; give a map of that shape")
    scheme = own.rewards if rewards is None else None
    if rewards is not None:
        try:
            scheme = resolve_rewards(rewards)
        except ValueError:
            raise CLIError(f"--rewards {rewards!r}: expected original, reshaped or three finite "
                           "numbers GOAL,HOLE,STEP") from None
    if actions is not None and actions not in ("all", "valid"):
        raise CLIError(f"--actions {actions!r}: expected all or valid")
    if slip is not None and not (math.isfinite(slip) and 0.0 <= slip <= 1.0):
        raise CLIError(f"--slip {slip!r}: expected a probability in [0, 1]")
    g = result.config["gamma"] if gamma is None else gamma
    try:
        g = check_unit("gamma", g)
    except ValueError:
        raise CLIError(f"--gamma {g!r}: expected a number in [0, 1]") from None
    model = TabularModel.from_lake(
        lake, rewards=scheme if scheme is not None else "original",
        actions=own.actions if actions is None else actions,
        slip=own.slip if slip is None else slip)
    # greedy over the actions this variant offers (with --actions valid a state may not offer
    # the trained greedy action; the best offered one by Q is taken there)
    policy = model.greedy_policy(result.q)
    changed = int((policy != result.greedy_policy()).sum())
    evaluation = evaluate_policy(model, policy, g)
    best_success = optimal_success_probability(model)[0]
    best_value = float(model.start @ value_iteration(model, g).v)
    success = evaluation.success_start
    return {
        "algorithm": result.config["algorithm"],
        "trained_on": {"map": list(lake0.rows), "rewards": list(own.rewards or ()),
                       "actions": own.actions, "slip": own.slip,
                       "gamma": result.config["gamma"]},
        "map": list(lake.rows), "rewards": list(model.rewards or ()), "actions": model.actions,
        "slip": model.slip, "gamma": g,
        "policy": [int(a) for a in policy],
        "states_not_offering_the_trained_action": changed,
        "success_probability": success,
        "optimal_success_probability": best_success,
        "pct_of_optimum": percent_of(success, best_success),
        "value_start": _number(evaluation.value_start),
        "optimal_value_start": _number(best_value),
        "expected_steps": _number(evaluation.expected_steps_start),
    }


@app.command(short_help="A saved policy's exact success and value on a lake.")
def evaluate(
    policy: Annotated[Path, typer.Option(
        "--policy", help="A result saved by 'frozenlab train --save FILE.npz': its final "
                         "greedy policy is evaluated.", show_default=False)],
    map: Annotated[str | None, typer.Option(  # noqa: A002
        "--map", help="A map of the same shape: built-in (4x4, 8x8, 10x10) or a file of "
                      "S/F/H/G rows. [default: the policy's own lake]",
        show_default=False)] = None,
    slip: Annotated[float | None, typer.Option(
        "--slip", help="Probability of sliding sideways. [default: the policy's]",
        show_default=False)] = None,
    rewards: Annotated[str | None, typer.Option(
        "--rewards", help="original, reshaped or GOAL,HOLE,STEP. [default: the policy's]",
        show_default=False)] = None,
    actions: Annotated[str | None, typer.Option(
        "--actions", help="all or valid. [default: the policy's]", show_default=False)] = None,
    gamma: Annotated[float | None, typer.Option(
        "--gamma", help="The discount of the value. [default: the policy's, from FILE]",
        show_default=False)] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> int:
    """The exact success probability and value (from the start) of a saved policy on a variant
    of its lake: another map of the same shape, slip, rewards, actions or γ; the optimum of
    that variant beside them (exact policy evaluation and value iteration, no sampling)."""
    from .lake import _load_policy

    result = _load_policy(policy)
    facts = evaluate_saved(result, map, slip, rewards, actions, gamma)
    if facts["states_not_offering_the_trained_action"]:
        typer.echo(f"frozenlab: note: in {facts['states_not_offering_the_trained_action']} "
                   "states this lake does not offer the policy's trained action (a move off "
                   "the grid); there it takes the best offered action by its Q table", err=True)
    if json_out:
        typer.echo(json.dumps({"file": str(policy), **facts}))
        return 0
    from rich.console import Console
    from rich.table import Table

    from ..algorithms import LABELS

    trained = facts["trained_on"]
    console = Console()
    console.print(f"[bold]{LABELS.get(facts['algorithm'], facts['algorithm'])}[/bold] policy "
                  f"of {policy}, trained on a {len(trained['map'])}x{len(trained['map'][0])} "
                  f"lake (rewards {_rewards(trained['rewards'])}, actions {trained['actions']}, "
                  f"slip {trained['slip']:g}, γ {trained['gamma']:g})")
    console.print(f"evaluated on: rewards {_rewards(facts['rewards'])}, actions "
                  f"{facts['actions']}, slip {facts['slip']:g}, γ {facts['gamma']:g}"
                  + ("" if facts["map"] == trained["map"] else ", another map:"))
    if facts["map"] != trained["map"]:
        console.print("\n".join(facts["map"]), markup=False)
    table = Table(show_header=True, header_style="bold")
    table.add_column("exact")
    table.add_column("policy", justify="right")
    table.add_column("optimum", justify="right")
    table.add_row("success probability", _text(facts["success_probability"]),
                  _text(facts["optimal_success_probability"]))
    table.add_row(f"value of the start (γ {facts['gamma']:g})", _text(facts["value_start"]),
                  _text(facts["optimal_value_start"]))
    table.add_row("% of optimum (success)", _text(facts["pct_of_optimum"], percent=True), "")
    table.add_row("expected moves to the goal, if reached", _text(facts["expected_steps"]), "")
    console.print(table)
    return 0


def _rewards(triple) -> str:
    return ", ".join(f"{v:+g}" for v in triple) if triple else "—"
