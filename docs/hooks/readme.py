"""MkDocs hook: the site's home page is README.md, its links made to work from docs/.

The README sits at the repository's root and links to ``docs/...`` (pictures, pages), which
GitHub resolves from the root. ``docs/index.md`` holds only a marker; this hook replaces it
with the README, each link ``docs/X`` made ``X`` (relative to ``docs/``, where the site's
pages are) and each link to a file outside ``docs/`` (``LICENSE``, ``benchmarks/README.md``)
written as its path in code, since the site does not hold it. Nothing is downloaded.
"""

from __future__ import annotations

import re
from pathlib import Path

MARKER = "<!-- the README, inserted by docs/hooks/readme.py -->"
_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")


def readme_for_site(text: str) -> str:
    """The README's Markdown with its links rewritten for a page in ``docs/``."""

    def fix(match: re.Match) -> str:
        bang, label, target = match.groups()
        if re.match(r"[a-z]+:|#", target):  # a web address or an anchor: as it is
            return match.group(0)
        if target.startswith("docs/"):
            return f"{bang}[{label}]({target[len('docs/'):]})"
        return f"`{target}`" if label == target else f"{label} (`{target}`)"

    return _LINK.sub(fix, text)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if MARKER not in markdown:
        return markdown
    readme = Path(config["config_file_path"]).parent / "README.md"
    return markdown.replace(MARKER, readme_for_site(readme.read_text(encoding="utf-8")))
