"""``frozenlab bench``: environment steps per second of each learner next to a Gymnasium
baseline (see :mod:`frozenlab.bench`)."""

from __future__ import annotations

from typing import Annotated

import typer

from ._app import CLIError, app


@app.command(short_help="Steps per second of each learner beside a Gymnasium loop.")
def bench(
    episodes: Annotated[
        int, typer.Option("--episodes", help="Training episodes per learner run.")
    ] = 20_000,
    repeats: Annotated[
        int, typer.Option("--repeats", help="Timed runs per learner; figures are medians.")
    ] = 5,
    baseline_steps: Annotated[
        int, typer.Option("--baseline-steps", help="Environment steps per baseline run.")
    ] = 30_000,
    algorithm: Annotated[
        list[str] | None,
        typer.Option("--algorithm", help="Only this learner (repeatable). [default: all five]"),
    ] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the numbers as JSON.")] = False,
) -> int:
    """Print environment steps per second of each learner (10x10, 4x4, and 8x8 with slip 0.2;
    trace on) next to a Gymnasium-tutorial-style Q-learning loop on the same lake, and their
    ratio."""
    from ..bench import run_benchmark

    for name, value in (("--episodes", episodes), ("--repeats", repeats),
                        ("--baseline-steps", baseline_steps)):
        if value < 1:
            raise CLIError(f"{name} {value}: expected an integer >= 1")
    run_benchmark(episodes, repeats, algorithm or None, json_out, baseline_steps=baseline_steps)
    return 0
