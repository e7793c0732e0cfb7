"""MkDocs hook: links from the tutorial notebook to the other pages work in the site too.

A notebook's Markdown cells link to ``algorithms.md``, as GitHub and Jupyter resolve them next
to ``docs/tutorial.ipynb``; the notebook's page is converted as it is, so the site would keep
``href="algorithms.md"``. Here each such link becomes the page's address in the site, and a
link to a page that does not exist is a warning (an error under ``--strict``).
"""

from __future__ import annotations

import logging
import re

log = logging.getLogger("mkdocs.hooks.notebook_links")
_HREF = re.compile(r'href="([^":#?]+\.md)(#[^"]*)?"')
_files = None


def on_files(files, config):
    global _files
    _files = files
    return files


def on_post_page(output: str, page, config) -> str:
    if not page.file.src_uri.endswith(".ipynb") or _files is None:
        return output

    def fix(match: re.Match) -> str:
        target, anchor = match.group(1), match.group(2) or ""
        base = page.file.src_uri.rpartition("/")[0]
        linked = _files.get_file_from_path(f"{base}/{target}" if base else target)
        if linked is None:
            log.warning("%s links to %s, which is not a page of the site", page.file.src_uri,
                        target)
            return match.group(0)
        return f'href="{linked.url_relative_to(page.file)}{anchor}"'

    return _HREF.sub(fix, output)
