"""``frozenlab calibrate DIR``: for each (lake, algorithm) of a finished grid study, the setting
whose results come closest to a target's rows (by default the report's Tables 1-6); see
:mod:`frozenlab.calibrate` for the distance and the aggregation over seeds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, StudyDir, app


@app.command()
def calibrate(
    directory: StudyDir,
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
    write_study: Annotated[Path | None, typer.Option(
        "--write-study", metavar="FILE",
        help="Also write a study file that runs each chosen setting (its resolved values, so "
             "its runs are the grid's runs) on every environment, with --seeds seeds: how the "
             "built-in report study is refitted.", show_default=False)] = None,
    seeds: Annotated[int, typer.Option(
        "--seeds", help="Seeds of the --write-study file (0..N-1).")] = 20,
    name: Annotated[str, typer.Option("--name", help="Name of the --write-study file's study.")]
        = "report",
    lake: Annotated[list[str] | None, typer.Option(
        "--lake", help="Write only this lake (repeat for several). [default: every lake with "
                       "a choice]", show_default=False)] = None,
    random_of: Annotated[list[str] | None, typer.Option(
        "--random-of", help="Random lakes only after this lake (repeat for several). "
                            "[default: after every lake written]", show_default=False)] = None,
    traces: Annotated[str, typer.Option(
        "--traces", help="What the --write-study file's runs keep: full (every episode) or "
                         "binned (learning curves).")] = "full",
    random_lakes: Annotated[int, typer.Option(
        "--random-lakes", help="Also write, after each lake, N random lakes of its size and "
                               "share of holes trained with its settings.")] = 0,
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
    from ..calibration_target import read_target, shipped_target
    from ..study_dir import load_finished_results

    # The target first: a bad target file is reported before the study is read.
    try:
        goal = shipped_target() if target is None else read_target(target)
        results = load_finished_results(directory)
        calibration = run_calibration(results, goal)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if write_study is not None:
        _write_study(write_study, directory, calibration, seeds, name, lake, random_lakes,
                     random_of, traces)
    if json_out:
        typer.echo(json.dumps(calibration.to_dict()))
        return 0
    for line in calibration.lines():
        typer.echo(line)
    if write_study is not None:
        typer.echo(f"study file: {write_study}")
    return 0


def _write_study(path: Path, directory: Path, calibration, seeds: int, name: str,
                 lakes: list[str] | None, random_lakes: int, random_of: list[str] | None,
                 traces: str) -> None:
    from .._files import atomic_write_text
    from ..study.fitted import fitted_study_toml
    from ..study.store import load_study

    if not 1 <= seeds <= 1_000_000:
        raise CLIError(f"--seeds {seeds}: expected an integer from 1 to 1000000", 2)
    if not name.strip():
        raise CLIError("--name: expected a non-empty study name", 2)
    if traces not in ("full", "binned"):
        raise CLIError(f"--traces {traces!r}: expected full or binned", 2)
    if not 0 <= random_lakes <= 10_000:
        raise CLIError(f"--random-lakes {random_lakes}: expected an integer from 0 to 10000", 2)
    if path.exists() and path.is_dir():
        raise CLIError(f"--write-study {str(path)!r}: is a directory, expected a file path")
    if not path.parent.is_dir():
        raise CLIError(f"--write-study {str(path)!r}: folder {str(path.parent)!r} does not "
                       "exist")
    study = load_study(directory)
    target = calibration.target.get("shipped") or calibration.target.get("file")
    header = (f"A study of fitted settings: each (lake, algorithm) runs the setting of the grid "
              f"study\n{study.get('name')!r} ({len(study.get('runs', []))} runs) closest to "
              f"the target {target}\n(distance in points, see frozenlab.calibrate), with the "
              "values its grid runs were trained with,\nso seeds the grid has are its runs. "
              "Written (and refitted) by\n"
              f"    frozenlab run {study.get('name')} --out {directory}\n"
              f"    frozenlab calibrate {directory} --write-study {path.name} --seeds {seeds}"
              f" --name {name}" + "".join(f" --lake {lk}" for lk in lakes or ())
              + (f" --random-lakes {random_lakes}" if random_lakes else "")
              + "".join(f" --random-of {lk}" for lk in random_of or ())
              + (f" --traces {traces}" if traces != "full" else ""))
    description = (f"Fitted settings: per (lake, algorithm) the setting of {study.get('name')!r} "
                   f"closest to {target}")
    try:
        text = fitted_study_toml(study, [c.to_dict() for c in calibration.choices], name=name,
                                 seeds=seeds, header=header, description=description,
                                 lakes=lakes or None, random_lakes=random_lakes,
                                 random_of=random_of or None, traces=traces)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    atomic_write_text(path, text)
