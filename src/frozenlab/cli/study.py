"""``frozenlab run`` and ``frozenlab reproduce``: compute a study into a results directory.

A bad study file is refused whole (every mistake on one line, separated by ``; ``) before
anything is written; a directory of another study, or one another run is using, is refused;
Ctrl-C keeps the finished runs and exits with status 130. Progress goes to stderr: a bar on a
terminal, else a plain line at each tenth of the runs or every 30 s (none in the first 2 s);
``-q`` and ``--json`` show none.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, app

WorkersOpt = Annotated[
    int | None,
    typer.Option("--workers", help="Worker processes (or Ray CPUs). [default: all cores]")]
BackendOpt = Annotated[str, typer.Option("--backend", help="local (processes) or ray.")]
AddressOpt = Annotated[
    str | None, typer.Option("--address", help="Ray cluster address (with --backend ray); "
                             "default: start a local Ray.")]
SeedsOpt = Annotated[
    int | None, typer.Option("--seeds", help="Use seeds 0..N-1 instead of the study's.")]
QuietOpt = Annotated[bool, typer.Option(
    "--quiet", "-q", help="No progress (the bar on a terminal, else a line at each tenth of the "
                          "runs or every 30 s), no summary line.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print a JSON summary on stdout at the end.")]
TracesOpt = Annotated[
    str | None, typer.Option("--traces", help="What to keep of each run besides its summary and "
                             "Q: binned (learning curves in at most 200 bins) or full (every "
                             "episode). [default: the study's traces, else binned]",
                             show_default=False)]


def _options(workers, backend, address, seeds, traces=None) -> None:
    from ..study.config import TRACES
    from ..study.runner import BACKENDS

    if traces is not None and traces not in TRACES:
        raise CLIError(f"--traces {traces!r}: expected one of {', '.join(TRACES)}", 2)

    if backend not in BACKENDS:
        raise CLIError(f"--backend {backend!r}: expected one of {', '.join(BACKENDS)}", 2)
    if address is not None and backend != "ray":
        raise CLIError("--address: only with --backend ray", 2)
    if workers is not None and workers < 1:
        raise CLIError(f"--workers {workers}: expected an integer >= 1", 2)
    if seeds is not None and not 1 <= seeds <= 1_000_000:
        raise CLIError(f"--seeds {seeds}: expected an integer from 1 to 1000000", 2)


def _execute(study_path, out: Path, workers, backend, address, seeds, quiet, json_out,
             traces=None, label="frozenlab run"):
    """Validate, run, and report; returns the :class:`RunReport`."""
    from ..study.config import StudyError, read_study
    from ..study.runner import StudyInterrupted, run_study
    from ..study.store import StoreError

    _options(workers, backend, address, seeds, traces)
    try:
        study = read_study(study_path, seeds=seeds)
    except StudyError as exc:
        raise CLIError(str(exc)) from None
    try:
        report = run_study(study, out, workers=workers, backend=backend, address=address,
                           progress=False if (quiet or json_out) else None, traces=traces,
                           progress_label=label)
    except StoreError as exc:
        raise CLIError(str(exc)) from None
    except StudyInterrupted as exc:
        raise CLIError(str(exc), 130) from None
    if not quiet and not json_out:
        typer.echo(report.text())
    return report


@app.command(short_help="Run a study into a results directory (resumable).")
def run(
    study: Annotated[Path, typer.Argument(
        help="The study file (TOML; its format: docs/studies.md, which 'frozenlab init "
             "--manual' prints, and 'frozenlab init FILE' writes an example), or the name of "
             "a built-in study: report, common, "
             "calibration, lakes.", show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="The results directory (created; rerun the "
                                      "same command to resume).", show_default=False)],
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    seeds: SeedsOpt = None,
    traces: TracesOpt = None,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> int:
    """Run a study: every (lake, environment, algorithm, setting, seed), in batched Parquet files.

    Finished runs are skipped, so rerunning the same command resumes an interrupted study, and
    a study grown by new grid values or seeds computes only the new runs. A name of a built-in
    study (report, common, calibration, lakes) that is not a file here runs the shipped study."""
    from contextlib import nullcontext

    from ..study import BUILTIN_STUDIES, builtin_study_path

    named = not study.exists() and str(study) in BUILTIN_STUDIES
    with _builtin(builtin_study_path(str(study))) if named else nullcontext(study) as path:
        report = _execute(path, out, workers, backend, address, seeds, quiet, json_out, traces)
    if json_out:
        typer.echo(json.dumps(report.to_dict()))
    return 0


@app.command(short_help="Rerun the report's study and build its report.")
def reproduce(
    out: Annotated[Path | None, typer.Option(
        "--out", help="The results directory. [default: frozenlab-report, or frozenlab-STUDY "
                      "for another --study]", show_default=False)] = None,
    study: Annotated[str, typer.Option(
        "--study", help="The built-in study: report (each method at the setting fitted to the "
                        "report's tables, under its protocol), common (one common setting for "
                        "every method, the fair comparison), calibration (the sweep the "
                        "fitted settings come from) or lakes (the fitted settings, the 10x10 ones "
                        "on 20 random 10x10 lakes too).")] = "report",
    seeds: SeedsOpt = None,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    no_report: Annotated[bool, typer.Option("--no-report", help="Only run the study.")] = False,
    quiet: QuietOpt = False,
    json_out: JsonOpt = False,
) -> int:
    """Rerun the report's experiments (a built-in study, by default report.toml), then build the
    report.

    The report and common studies keep every run's full per-episode trace (the report draws
    Figure 11 and per-episode learning curves from them)."""
    from ..study import BUILTIN_STUDIES, builtin_study_path

    if study not in BUILTIN_STUDIES:
        raise CLIError(f"--study {study!r}: expected one of {', '.join(BUILTIN_STUDIES)}", 2)
    if out is None:
        out = Path("frozenlab-report" if study == "report" else f"frozenlab-{study}")
    with _builtin(builtin_study_path(study)) as path:
        report = _execute(path, out, workers, backend, address, seeds, quiet, json_out,
                          label="frozenlab reproduce")
    result = report.to_dict()
    result["report"] = None
    if not no_report:
        from ..report import make_report

        result["report"] = str(make_report(out, workers=None, recompute_workers=None).html)
        if not quiet and not json_out:
            typer.echo(f"report: {result['report']}")
    if json_out:
        typer.echo(json.dumps(result))
    return 0


class _builtin:
    """The built-in study as a real file path (``importlib.resources.as_file``)."""

    def __init__(self, resource):
        from importlib import resources

        self._ctx = resources.as_file(resource)

    def __enter__(self) -> Path:
        return self._ctx.__enter__()

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)
