"""The ``frozenlab`` command. Each group of subcommands lives in its own module and registers
itself on :data:`app`; :func:`main` turns every user error into one line on stderr and a non-zero
exit status, never a traceback (set ``FROZENLAB_DEBUG=1`` to see one)."""

from __future__ import annotations

from . import _app
from ._app import app, main  # noqa: F401

# Importing a command module registers its commands on `app`.
for _name in ("lake", "train", "study", "report", "bench"):
    try:
        __import__(f"{__name__}.{_name}")
    except ModuleNotFoundError as exc:  # a command module not written yet
        if exc.name != f"{__name__}.{_name}":
            raise

__all__ = ["app", "main", "_app"]
