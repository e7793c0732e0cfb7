"""``frozenlab calibrate DIR``: for each (lake, algorithm) of a finished grid study, the setting
whose results come closest to a target's rows (by default the report's Tables 1-6); see
:mod:`frozenlab.calibrate` for the distance and the aggregation over seeds."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, StudyDir, app


@app.command(short_help="Choose each lake and algorithm's setting for a target.")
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
        help="Also write a study file that runs each chosen setting (its resolved values) on "
             "every environment, with --seeds seeds apart from the grid's, at each lake's "
             "converged cap (with --check-protocol): how the built-in report study is "
             "refitted.", show_default=False)] = None,
    seeds: Annotated[int, typer.Option(
        "--seeds", help="Seeds of the --write-study file: 0..N-1, or, if the grid used any of "
                        "those, the N seeds after the grid's last, so that no run that chose "
                        "a setting is counted.")] = 20,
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
    check_protocol: Annotated[bool, typer.Option(
        "--check-protocol", help="Train the candidates that cut 1-50% of episodes at the "
                                 "sweep's cap again at a cap of 10^4, and the chosen settings "
                                 "at caps 10x apart to find where their numbers converge "
                                 "(minutes).")] = False,
    workers: Annotated[int, typer.Option(
        "--workers", help="Processes for --check-protocol's runs. [default: all cores]",
        show_default=False)] = 0,
    write_data: Annotated[Path | None, typer.Option(
        "--write-data", metavar="FILE",
        help="Also write the whole calibration as JSON: the fit, its identification, leave-one-"
             "environment-out scores, protocol and cap checks, the random-setting baseline and "
             "the grid's per-setting runs (frozenlab/data/calibration.json is the built-in "
             "report study's).", show_default=False)] = None,
) -> int:
    """Choose, for each (lake, algorithm), the setting whose single runs look most like the
    target's rows: one setting for all the environments, as the report kept it, among the
    settings compatible with the report's protocol.

    Each target number is placed among our seeds' values of a setting: its score is |2p - 1|
    for its mid-rank percentile p, 0 at our median, 1 beyond every seed (the report's never
    ranks above every number). A setting's score sums, over the environments, the ratio of
    reaching, the episode number (our episodes_to_plateau) and the episode length; the report's
    falling is compared with our falling + cut. Compatible: at most 1% of episodes cut at a cap
    of 10^4 (--check-protocol trains candidates at that cap; without it, at most 1% at the
    sweep's own cap). See frozenlab.calibrate, frozenlab.calibration_protocol and
    frozenlab.calibration_checks."""
    from .._files import atomic_write_text
    from .._system import available_cores
    from ..calibration_data import calibration_data, dumps
    from ..calibration_target import read_target, shipped_target
    from ..study.store import load_study
    from ..study_dir import load_finished_results

    if workers < 0:
        raise CLIError(f"--workers {workers}: expected a number of processes >= 1 (0: all "
                       "cores)", 2)
    if write_study is not None:
        _check_write_options(seeds, name, traces, random_lakes)
    for option, path in (("--write-data", write_data), ("--write-study", write_study)):
        if path is not None and path.is_dir():
            raise CLIError(f"{option} {str(path)!r}: is a directory, expected a file path")
        if path is not None and not path.parent.is_dir():
            raise CLIError(f"{option} {str(path)!r}: folder {str(path.parent)!r} does not "
                           "exist")
    # The target first: a bad target file is reported before the study is read.
    try:
        goal = shipped_target() if target is None else read_target(target)
        results = load_finished_results(directory)
        study = load_study(directory)
        calibration, data = calibration_data(results, study, goal, check=check_protocol,
                                             workers=workers or available_cores())
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if write_study is not None:
        _write_study(write_study, directory, calibration, data, seeds, name, lake,
                     random_lakes, random_of, traces, check_protocol, write_data)
    if write_data is not None:
        atomic_write_text(write_data, dumps(data))
    if json_out:
        typer.echo(json.dumps(calibration.to_dict()))
        return 0
    for line in calibration.lines():
        typer.echo(line)
    for line in _check_lines(data):
        typer.echo(line)
    if write_study is not None:
        typer.echo(f"study file: {write_study}")
    if write_data is not None:
        typer.echo(f"calibration data: {write_data}")
    return 0


def _check_lines(data: dict) -> list[str]:
    """The checks of the fit, as lines: identification, leave-one-out, protocol, cap, and the
    headline's statistic on the grid."""
    lines = [""]
    for c in data["choices"]:
        if c["setting"] is None:
            continue
        ru = c.get("runner_up")
        margin = f"margin {c['margin']:.2f}" if ru else "no runner-up"
        lines.append(f"{c['lake']} {c['algorithm']}: {margin}, chosen in "
                     f"{100 * c['chosen_share']:.0f}% of seed resamples "
                     f"({'identified' if c['identified'] else 'not identified'})")
        for loo in c.get("leave_one_out", []):
            lines.append(f"  {loo['held_out']} left out: fit on the others scores "
                         f"{loo['score']:.2f} on it (the choice {loo['chosen_score']:.2f}, "
                         f"median setting {loo['median_score']:.2f})")
    for nc in data["not_comparable"]:
        lines.append(f"{nc['lake']} {nc['algorithm']}: not comparable ({nc['why']})")
    head = data["headline"]
    base = head["baseline"]
    lines.append(f"on the grid ({data['statistic']}): a setting drawn at random per (lake, "
                 f"algorithm) reaches {base['median']:g} of {head['informative']} informative "
                 f"numbers (range {base['low']}-{base['high']}), the best {head['ceiling']}")
    if data.get("cap"):
        for lake, info in data["cap"]["lakes"].items():
            lines.append(f"cap on {lake}: numbers converged at {info['chosen']}"
                         if info["chosen"] else
                         f"cap on {lake}: not converged by {info['caps'][-1]}")
    return lines


def _check_write_options(seeds: int, name: str, traces: str, random_lakes: int) -> None:
    if not 1 <= seeds <= 1_000_000:
        raise CLIError(f"--seeds {seeds}: expected an integer from 1 to 1000000", 2)
    if not name.strip():
        raise CLIError("--name: expected a non-empty study name", 2)
    if traces not in ("full", "binned"):
        raise CLIError(f"--traces {traces!r}: expected full or binned", 2)
    if not 0 <= random_lakes <= 10_000:
        raise CLIError(f"--random-lakes {random_lakes}: expected an integer from 0 to 10000", 2)


def _write_study(path: Path, directory: Path, calibration, data: dict, seeds: int, name: str,
                 lakes: list[str] | None, random_lakes: int, random_of: list[str] | None,
                 traces: str, checked: bool, write_data: Path | None) -> None:
    from .._files import atomic_write_text
    from ..study.fitted import fitted_study_toml
    from ..study.store import load_study

    study = load_study(directory)
    sweep_seeds = {int(x) for x in study.get("seeds", [])}
    start = 0 if sweep_seeds.isdisjoint(range(seeds)) else max(sweep_seeds) + 1
    written_seeds: int | list[int] = seeds if start == 0 else list(range(start, start + seeds))
    caps = (data.get("cap") or {}).get("lakes", {})
    unconverged = []
    for lk in study["lakes"]:  # the converged cap of each lake under the protocol
        info = caps.get(lk["name"])
        if info:
            lk["step_cap"] = info["chosen"] or info["caps"][-1]
            if info["chosen"] is None:
                unconverged.append(f"{lk['name']} (not converged by {info['caps'][-1]})")
    choices = []
    for c in calibration.choices:
        item = c.to_dict()
        if item["setting"] is None:  # not comparable: run the closest setting regardless
            item["setting"] = item["fallback"]
            item["distance"] = None
        choices.append(item)
    target = calibration.target.get("shipped") or calibration.target.get("file")
    command = (f"    frozenlab calibrate {directory}"
               + (" --check-protocol" if checked else "")
               + f" --write-study {path.name} --seeds {seeds} --name {name}"
               + "".join(f" --lake {lk}" for lk in lakes or ())
               + (f" --random-lakes {random_lakes}" if random_lakes else "")
               + "".join(f" --random-of {lk}" for lk in random_of or ())
               + (f" --traces {traces}" if traces != "full" else "")
               + (f" --write-data {write_data.name}" if write_data is not None else ""))
    seeds_text = ("seeds 0.." + str(seeds - 1) if start == 0 else
                  f"seeds {start}..{start + seeds - 1}")
    import textwrap

    prose = (f"A study of fitted settings: each (lake, algorithm) runs the setting of the grid "
             f"study {study.get('name')!r} ({len(study.get('runs', []))} runs, seeds "
             f"{', '.join(map(str, sorted(sweep_seeds)))}) whose single runs look most like "
             f"the target {target} (score: see frozenlab.calibrate), among the settings "
             f"compatible with its protocol, on {seeds_text}, none of which chose a setting; "
             "each lake's safety cap is where the fitted settings' numbers converged"
             + (f" (the longest tried for {', '.join(unconverged)})" if unconverged else "")
             + ". Written (and refitted) by")
    header = (textwrap.fill(prose, 96) + "\n"
              f"    frozenlab run {study.get('name')} --out {directory}\n" + command)
    description = (f"Fitted settings: per (lake, algorithm) the setting of {study.get('name')!r} "
                   f"closest to {target}, on seeds apart from the fit's")
    try:
        text = fitted_study_toml(study, choices, name=name,
                                 seeds=written_seeds, header=header, description=description,
                                 lakes=lakes or None, random_lakes=random_lakes,
                                 random_of=random_of or None, traces=traces,
                                 target="report" if calibration.target.get("shipped") else None)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    atomic_write_text(path, text)
