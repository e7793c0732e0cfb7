"""Example study files shipped with the package (``src/frozenlab/examples/*.toml``), to copy
and edit: ``frozenlab init FILE --example NAME`` writes one, ``frozenlab init --list`` lists
them. Unlike the built-in studies (:data:`frozenlab.study.BUILTIN_STUDIES`, run by name), an
example is a starting point: its file is meant to be written out and changed.

- ``starter``: SARSA and Q-learning on the 4x4 lake over α × ε, 5 seeds (80 runs, seconds);
  what ``frozenlab init FILE`` writes.
- ``sweep``: MC, SARSA and Q-learning on the 10x10 lake and 20 random 10x10 lakes over ε, α, γ
  and the training length (2400 runs).

The file format is documented in ``docs/studies.md``, shipped here as ``studies.md`` (a link
to it in the source tree, so there is one text): :func:`manual_text`, ``frozenlab init
--manual``."""

from __future__ import annotations

import tomllib
from importlib import resources

__all__ = ["DEFAULT_EXAMPLE", "example_names", "example_text", "example_description",
           "manual_text"]

#: The example ``frozenlab init`` writes without ``--example``.
DEFAULT_EXAMPLE = "starter"


def example_names() -> tuple[str, ...]:
    """The names of the shipped examples (their file names without ``.toml``), sorted."""
    folder = resources.files(__name__)
    return tuple(sorted(p.name[:-len(".toml")] for p in folder.iterdir()
                        if p.name.endswith(".toml")))


def example_text(name: str) -> str:
    """The text of the example ``name``; a one-line ``ValueError`` for another name."""
    names = example_names()
    if name not in names:
        raise ValueError(f"example {name!r}: expected one of {', '.join(names)} "
                         "(frozenlab init --list)")
    return resources.files(__name__).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def example_description(name: str) -> str:
    """The example's ``description`` key (what ``frozenlab init --list`` prints beside it)."""
    return str(tomllib.loads(example_text(name)).get("description", ""))


def manual_text() -> str:
    """The manual of the study file format, ``docs/studies.md`` (Markdown), as the package
    ships it, so that an installed frozenlab has it without the repository."""
    return resources.files(__name__).joinpath("studies.md").read_text(encoding="utf-8")
