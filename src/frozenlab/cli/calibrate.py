"""``frozenlab calibrate DIR``: for each (lake, algorithm) of a finished grid study, the setting
whose results come closest to a target's rows (by default the report's Tables 1-6); see
:mod:`frozenlab.calibrate` for the distance and the aggregation over seeds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, app


@app.command()
def calibrate(
    directory: Annotated[Path, typer.Argument(
        metavar="DIR", help="A finished study directory (frozenlab run STUDY.toml --out DIR).",
        show_default=False)],
    target: Annotated[Path | None, typer.Option(
        "--target", metavar="FILE",
        help="A JSON target with the schema of frozenlab/data/report_tables.json: "
             "tables[algorithm][lake][environment] = [ratio_reaching, ratio_falling, "
             "episode_number, episode_length], null = never. Every algorithm and lake in it must "
             "be in the study. [default: the report's Tables 1-6, for the pairs the study has]",
        show_default=False)] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print {choices: [{lake, algorithm, setting, distance, runner_up, "
                       "ranking, cells: [{environment, target, ours, inside, distance, terms}]}], "
                       "target, distance, skipped} as JSON.")] = False,
) -> int:
    """Choose, for each (lake, algorithm), the setting closest to the target's rows: one setting
    for all the environments, as the report kept it.

    Distance (points), summed over the environments in both study and target: 100·|Δ ratio of
    reaching| + 100·|Δ ratio of falling| + 25·|Δ log10 episode number| + 1·|Δ episode length|
    (moves); an episode number or length that is null (never) on one side only costs 50, on
    both 0. Ours: mean ratios over seeds; the median episode number and length over the seeds
    that have one, null when fewer than half do. Each target number is shown beside our mean
    and 95% bootstrap interval over seeds, and whether it lies inside (a null target: whether 0
    lies in the interval of the share of seeds that found one)."""
    from ..calibrate import calibrate as run_calibration
    from ..calibrate import load_finished_results, read_target, shipped_target

    # The target first: a bad target file is reported before the study is read.
    try:
        goal = shipped_target() if target is None else read_target(target)
        results = load_finished_results(directory)
        calibration = run_calibration(results, goal)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if json_out:
        typer.echo(json.dumps(calibration.to_dict()))
        return 0
    for line in calibration.lines():
        typer.echo(line)
    return 0
