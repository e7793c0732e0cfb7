"""``frozenlab init FILE``: write a commented example study to start from.

The examples are the package's (``frozenlab.examples``: ``src/frozenlab/examples/*.toml``);
``--list`` lists them, ``--example NAME`` picks one. The file written is the shipped file,
byte for byte, and ``frozenlab run FILE --out DIR`` runs it as it is."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ._app import CLIError, app


def _example_facts(name: str) -> dict:
    """An example's name, description and count of runs (cells × seeds), read by the study
    reader itself."""
    from ..examples import example_description, example_text
    from ..study.config import parse_study

    study = parse_study(example_text(name), default_name=name, source=f"example {name!r}")
    return {"name": name, "description": example_description(name), "cells": len(study.cells),
            "runs": len(study.runs)}


def _target(file: Path, force: bool) -> Path:
    """``file`` checked before anything is written: its folder exists, it is no directory, and
    it does not exist unless ``force``."""
    parent = file.parent if str(file.parent) else Path(".")
    if file.is_dir():
        raise CLIError(f"FILE {str(file)!r}: is a directory, expected a file name such as "
                       "study.toml")
    if file.exists() and not force:
        raise CLIError(f"FILE {str(file)!r}: exists; choose another name, or --force to "
                       "overwrite it")
    if not parent.is_dir():
        raise CLIError(f"FILE {str(file)!r}: folder {str(parent)!r} does not exist")
    return file


@app.command(short_help="Write an example study to start from (--manual: the format).")
def init(
    file: Annotated[Path | None, typer.Argument(
        metavar="FILE", help="The study file to write, e.g. study.toml.",
        show_default=False)] = None,
    example: Annotated[str | None, typer.Option(
        "--example", "-e", help="Which shipped example to write (see --list). "
                                "[default: starter]", show_default=False)] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite FILE if it exists.")] = False,
    list_examples: Annotated[bool, typer.Option(
        "--list", help="List the shipped examples (name, runs, description); write nothing.")]
        = False,
    manual: Annotated[bool, typer.Option(
        "--manual", help="Print the manual of the study file format (every key; "
                         "docs/studies.md, shipped with the package); write nothing.")]
        = False,
    json_out: Annotated[bool, typer.Option(
        "--json", help="Print what was written (or, with --list, the examples) as JSON.")]
        = False,
) -> int:
    """Write a commented example study file to start from; `frozenlab run FILE --out DIR` runs
    it as it is, and `frozenlab results DIR` shows its table.

    The default example, starter, is SARSA and Q-learning on the 4x4 lake over two step sizes
    and two exploration schedules, in two environments, 5 seeds: 80 runs, seconds. The file
    format is documented in docs/studies.md, which --manual prints."""
    from .._files import atomic_write_text
    from ..examples import DEFAULT_EXAMPLE, example_names, example_text

    names = example_names()
    if manual:
        if file is not None or example is not None or force or list_examples or json_out:
            raise CLIError("--manual: prints the manual and writes nothing; leave out FILE, "
                           "--example, --force, --list and --json", 2)
        _print_manual()
        return 0
    if list_examples:
        if file is not None or example is not None or force:
            raise CLIError("--list: lists the examples and writes nothing; leave out FILE, "
                           "--example and --force", 2)
        facts = [_example_facts(name) for name in names]
        if json_out:
            typer.echo(json.dumps(facts))
            return 0
        width = max(len(name) for name in names)
        for f in facts:
            typer.echo(f"{f['name']:<{width}}  {f['runs']:>6,} runs  {f['description']}")
        typer.echo("write one: frozenlab init FILE --example NAME")
        return 0
    if file is None:
        raise CLIError("FILE: missing; give the study file to write, e.g. 'frozenlab init "
                       "study.toml' (or --list to see the examples)", 2)
    name = DEFAULT_EXAMPLE if example is None else example
    if name not in names:
        raise CLIError(f"--example {name!r}: expected one of {', '.join(names)}", 2)
    target = _target(file, force)
    text = example_text(name)
    facts = _example_facts(name)
    try:
        atomic_write_text(target, text)
    except OSError as exc:
        raise CLIError(f"FILE {str(file)!r}: {exc.strerror or exc}") from None
    if json_out:
        typer.echo(json.dumps({"file": str(target), "example": name,
                               "description": facts["description"], "cells": facts["cells"],
                               "runs": facts["runs"]}))
        return 0
    typer.echo(f"wrote {target}: the example {name!r}, {facts['description']} "
               f"({facts['runs']:,} runs)")
    results = f"{target.with_suffix('')}-results"
    typer.echo(f"run it:  frozenlab run {target} --out {results}")
    typer.echo(f"then:    frozenlab results {results}")
    typer.echo("the format: frozenlab init --manual (docs/studies.md)")
    return 0


def _print_manual() -> None:
    """The manual on standard output: drawn by Rich on a terminal, else as its Markdown."""
    import sys

    from ..examples import manual_text

    text = manual_text()
    if sys.stdout.isatty():
        from rich.console import Console
        from rich.markdown import Markdown

        Console().print(Markdown(text))
    else:
        typer.echo(text, nl=False)
