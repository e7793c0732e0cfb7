"""``frozenlab report DIR``: Tables 1-6, figures, GIFs, the claims, report.md and report.html of
a study directory written by ``frozenlab run`` (or ``frozenlab reproduce``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, StudyDir, app


@app.command(short_help="Build a study's report: tables, figures, GIFs, claims.")
def report(
    directory: StudyDir,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Where to write the report. [default: DIR/report]",
        show_default=False)] = None,
    target: Annotated[str | None, typer.Option(
        "--target", metavar="report|none|FILE",
        help="What the tables compare with: report (the ME5406 report's Tables 1-6, and its "
             "claims), none, or a target file (JSON, the schema of `frozenlab calibrate "
             "--target`); the keywords win over files of that name. [default: the study's "
             "`target`, else none]", show_default=False)] = None,
    setting: Annotated[str | None, typer.Option(
        "--setting", metavar="best|closest",
        help="For a grid study, the setting of each lake and algorithm the tables show: "
             "closest (to the target's tables) or best (the most seeds with a correct policy, "
             "then the highest ratio of reaching, then the fewest episodes to a correct "
             "policy). [default: closest with a target, best without]",
        show_default=False)] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print the paths, table summaries and claim verdicts as JSON.")] = False,
) -> int:
    """Build the report of a study: tables (Markdown, CSV), figures (PNG), GIFs, the report's
    claims checked against the results (when compared with the report), report.md and a
    self-contained report.html. The report is written beside the old one and swapped in whole,
    so an interrupted report leaves the previous one as it was; an --out holding files a
    report does not write is refused, so none is lost."""
    from ..calibration_target import TargetError
    from ..report import make_report
    from ..report.claim_checks import NO_DATA

    if setting is not None and setting not in ("best", "closest"):
        raise CLIError(f"--setting: expected best or closest, got {setting!r}")
    try:  # a missing or unreadable directory is one line too (study_dir.check_study_dir)
        built = make_report(directory, out, workers=None, recompute_workers=None,
                            target="auto" if target is None else target, setting=setting)
    except TargetError as exc:
        raise CLIError(f"--target: {exc}") from None
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if json_out:
        typer.echo(json.dumps({
            "out": str(built.out), "html": str(built.html), "markdown": str(built.markdown),
            "tables_md": str(built.tables_md), "tables_csv": str(built.tables_csv),
            "claims_json": str(built.claims_json),
            "figures": [str(p) for p in built.figures], "gifs": [str(p) for p in built.gifs],
            "tables": built.summaries,
            "claims": [{"number": c.number, "verdict": c.verdict} for c in built.claims],
        }))
        return 0
    typer.echo(f"report:  {built.html}")
    typer.echo(f"         {built.markdown}")
    typer.echo(f"tables:  {built.tables_md}, {built.tables_csv}")
    typer.echo(f"figures: {len(built.figures)} PNG in {built.out / 'figures'}, "
               f"{len(built.gifs)} GIF in {built.out / 'gifs'}")
    for line in built.summaries:
        typer.echo(line)
    unchecked = [str(c.number) for c in built.claims if c.verdict == NO_DATA]
    for claim in built.claims:
        if claim.verdict != NO_DATA:
            typer.echo(f"claim {claim.number}: {claim.verdict}")
    if unchecked:
        typer.echo(f"claim{'s' if len(unchecked) > 1 else ''} {', '.join(unchecked)}: not "
                   "checked on this study (report.md says what each needs)")
    return 0
