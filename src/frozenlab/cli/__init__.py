"""The ``frozenlab`` command. Each group of subcommands lives in its own module and registers
itself on :data:`app`; :func:`main` turns every user error into one line on stderr and a non-zero
exit status, never a traceback (set ``FROZENLAB_DEBUG=1`` to see one)."""

from __future__ import annotations

# Importing a command module registers its commands on `app`.
from . import bench, calibrate, evaluate, init, lake, report, results, study, train  # noqa: F401
from ._app import app, main

__all__ = ["app", "main"]
