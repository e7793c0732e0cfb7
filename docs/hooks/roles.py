"""Griffe extension for the API pages: the package's docstrings name objects with Sphinx roles
(:class:`~frozenlab.TabularModel`, :func:`.train`), which Markdown would print as they are. Each
is shown as the object's name in code (the last part only after ``~``, as Sphinx does); nothing
in the sources changes."""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`(~?)([^`]+)`")


def plain_roles(text: str) -> str:
    """``text`` with every Sphinx role written as a code span of the name it points at."""

    def name(match: re.Match) -> str:
        tilde, target = match.groups()
        target = target.lstrip(".")
        return f"`{target.rsplit('.', 1)[-1] if tilde else target}`"

    return _ROLE.sub(name, text)


class SphinxRoles(griffe.Extension):
    def on_object(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain_roles(obj.docstring.value)
