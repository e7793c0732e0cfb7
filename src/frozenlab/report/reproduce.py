"""The ``frozenlab train`` line of each row of the report's tables: the one command that
computes that row's run of its first seed, bit for bit
(:func:`frozenlab.study.resolved.train_line`), printed under each table."""

from __future__ import annotations

from html import escape

import pandas as pd

from ..study.resolved import train_line
from .columns import ordered
from .reference import ENVIRONMENTS, ROW_LABELS

__all__ = ["TRAIN_LINES_INTRO", "attach_train_lines", "train_lines_markdown",
           "train_lines_html"]

TRAIN_LINES_INTRO = ("Each row's run of its first seed, as one command (another seed: change "
                     "--seed):")


def attach_train_lines(blocks: list[dict], results: pd.DataFrame, source, directory) -> None:
    """Give each table block its ``train`` list: ``(row label, line)`` per environment, the
    line of the run of the lowest seed among ``results``' rows of the block's lake, algorithm
    and environment; None where that run has no map to name (a Gymnasium env of one's own) or
    the rows pool several settings."""
    for block in blocks:
        rows = results[(results["lake"] == block["lake"])
                       & (results["algorithm"] == block["algorithm"])]
        lines = []
        for env in ordered(rows["environment"], ENVIRONMENTS):
            of_env = rows[rows["environment"] == env]
            line = None
            if "setting" not in of_env.columns or of_env["setting"].nunique() <= 1:
                first = of_env.sort_values("seed").iloc[0]
                config = source.run_config(directory, first["run_id"])
                if config.get("map") is not None and config.get("rewards") is not None:
                    line = train_line(config)
            lines.append((ROW_LABELS.get(env, env), line))
        block["train"] = lines


def train_lines_markdown(block: dict) -> list[str]:
    """The block's lines as Markdown: the intro and a fenced block, one comment and one line a
    row; nothing when it has none."""
    lines = [(label, line) for label, line in block.get("train", []) if line is not None]
    if not lines:
        return []
    body = [text for label, line in lines for text in (f"# {label}", line)]
    return [TRAIN_LINES_INTRO, "", "```sh", *body, "```", ""]


def train_lines_html(block: dict) -> str:
    """The block's lines as HTML (a ``<pre>`` of them), or "" when it has none."""
    lines = [(label, line) for label, line in block.get("train", []) if line is not None]
    if not lines:
        return ""
    body = "\n".join(f"# {escape(label)}\n{escape(line)}" for label, line in lines)
    return (f'<p class="note">{escape(TRAIN_LINES_INTRO)}</p>'
            f'<pre class="train"><code>{body}</code></pre>')
