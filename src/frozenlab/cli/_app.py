"""The Typer application and the error policy of the command line."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

#: The commands in the order ``frozenlab --help`` lists them: one run, then studies, then the
#: tools behind the built-in report.
COMMAND_ORDER = ("train", "show", "play", "evaluate", "init", "run", "results", "report",
                 "reproduce", "calibrate", "bench")


class _Commands(TyperGroup):
    """The command group, listing its commands in :data:`COMMAND_ORDER` (any other after)."""

    def list_commands(self, ctx) -> list[str]:
        names = super().list_commands(ctx)
        return sorted(names, key=lambda n: (COMMAND_ORDER.index(n) if n in COMMAND_ORDER
                                            else len(COMMAND_ORDER)))


app = typer.Typer(
    name="frozenlab",
    cls=_Commands,
    help="Tabular reinforcement learning on the Frozen Lake: learners, studies, reports.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _print_version(asked: bool) -> None:
    if asked:
        from importlib.metadata import version

        typer.echo(f"frozenlab {version('frozenlab')}")
        raise typer.Exit()


@app.callback()
def _options(
    version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="Print the installed version and exit.")] = False,
) -> None:
    """Options before the command (``frozenlab --version``)."""


#: The DIR argument of the commands that read a study directory (``report``, ``calibrate``).
StudyDir = Annotated[Path, typer.Argument(
    metavar="DIR", help="A study directory (frozenlab run STUDY.toml --out DIR).",
    show_default=False)]


class CLIError(Exception):
    """An error to show the user as one line, with exit status ``code``."""

    def __init__(self, message: str, code: int = 1):
        super().__init__(message)
        self.code = code


def _fail(message: str, code: int) -> int:
    message = " ".join(str(message).split())  # one line, whatever the exception held
    print(f"frozenlab: error: {message}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return (and, as a script, exit with) its status."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        args = ["--help"]
    try:
        rv = app(args=args, prog_name="frozenlab", standalone_mode=False)
        if rv == 130:  # Ctrl-C: Typer turns KeyboardInterrupt into Exit(130), returned here
            code = _fail("interrupted", 130)
        else:
            code = rv if isinstance(rv, int) else 0
    except typer.Exit as exc:
        code = exc.exit_code
    except typer.Abort:
        code = _fail("interrupted", 130)
    except KeyboardInterrupt:
        code = _fail("interrupted", 130)
    except typer.TyperException as exc:
        # Bad usage, a file the parser cannot open, ...: typer >= 0.26 vendors click (and does
        # not install it), and every exception of that click derives from the public
        # typer.TyperException. A usage error carries its command's context, for the hint.
        ctx = getattr(exc, "ctx", None)
        hint = f" (see 'frozenlab {ctx.command_path.partition(' ')[2]} --help')".replace(
            "  ", " ") if ctx is not None else ""
        code = _fail(f"{exc.format_message()}{hint}", 2)
    except CLIError as exc:
        code = _fail(str(exc), exc.code)
    except (ValueError, TypeError, OSError, KeyError, LookupError) as exc:
        if os.environ.get("FROZENLAB_DEBUG"):
            raise
        code = _fail(str(exc) or exc.__class__.__name__, 1)
    except Exception as exc:  # a bug: still one line, with a way to see more
        if os.environ.get("FROZENLAB_DEBUG"):
            raise
        code = _fail(f"internal error: {exc.__class__.__name__}: {exc} "
                     "(rerun with FROZENLAB_DEBUG=1 for the traceback)", 3)
    if argv is None:
        sys.exit(code)
    return code
