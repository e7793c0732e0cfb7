"""A section of the report made of text and tables (:class:`Section`): the measured sections
(:mod:`.long_episodes`, :mod:`.stable`, :mod:`.fitting`) build one, and ``html.py`` prints it
as Markdown and as HTML; its ``data`` goes into ``measurements.json``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Section", "Table"]


@dataclass(frozen=True)
class Table:
    """A table of strings: a caption (may be empty), the head and the rows."""

    caption: str
    head: list[str]
    rows: list[list[str]]


@dataclass(frozen=True)
class Section:
    """A titled section: its blocks in order, each a paragraph (a string) or a :class:`Table`;
    ``key``: its name in ``measurements.json``; ``data``: its numbers as plain JSON-ready
    values."""

    title: str
    key: str
    blocks: list[str | Table] = field(default_factory=list)
    data: Any = None

    def text(self) -> str:
        """Every word and number of the section as one plain text (for searching it)."""
        parts = [self.title]
        for block in self.blocks:
            if isinstance(block, Table):
                parts += [block.caption, " | ".join(block.head)]
                parts += [" | ".join(r) for r in block.rows]
            else:
                parts.append(block)
        return "\n".join(parts)
