"""The report as Markdown (``report.md``, figures linked) and as one self-contained HTML page
(``report.html``, every figure and GIF embedded as a base64 data URI, no network, no files
beside it).

Both are printed from the same pieces: the tables (:func:`frozenlab.report.tables.table_blocks`,
headed by how many of the report's numbers lie inside our intervals), the measured sections
after them (:class:`frozenlab.report.sections.Section`: the long episodes, the episode number's
sensitivity, the fitting's checks), for a grid study the best setting per lake, environment and
algorithm (:func:`frozenlab.report.best.best_settings`), the checked claims
(:mod:`frozenlab.report.claims`) and the figures (:class:`FigureEntry`).

In the HTML each cell of the report's layout holds our number and, under it, the report's, so
Tables 1-6 fit a 1400-pixel-wide window without sideways scrolling; a cell's class says whether
the report's number lies inside our interval (``inside``, ``outside``).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from html import escape

from .best import BEST_RULE
from .claim_checks import NO_DATA, NOT_SUPPORTED, PARTLY, SUPPORTED, Claim
from .every_setting import SORT_SCRIPT, every_setting_html, every_setting_markdown
from .reproduce import train_lines_html, train_lines_markdown
from .sections import Section, Table
from .tables import (
    INSIDE_MARK,
    OUTSIDE_MARK,
    PARTS,
    best_rows,
    table_blocks,
    tables_preamble,
)

__all__ = ["FigureEntry", "METRIC_NOTES", "metric_notes", "BEST_TITLE", "render_markdown",
           "render_html", "markdown_section"]

#: The heading of the best-setting section (a grid study's report).
BEST_TITLE = "Best setting per lake, environment and algorithm"
EVERY_TITLE = "Every setting"
EVERY_TEXT = ("Each setting of the grid in each environment: the mean over its seeds with the "
              "95% bootstrap interval, \"(k/n)\" where only k of its n seeds have a value; "
              "\"(shown)\" marks the setting the tables above show. tables.csv holds the same, "
              "one row per setting and metric.")

def metric_notes(compared: bool = True) -> tuple[tuple[str, str], ...]:
    """The metric definitions (docs/design.md, "Metrics"; computed in frozenlab.metrics and
    TrainingResult.summary), as the report shows them; ``compared``: whether its tables stand
    beside a target's numbers (else the sentences about the ME5406 report are left out)."""
    protocol = ("under the report's protocol, no step limit, by the safety cap" if compared
                else "with no step limit, by the safety cap")
    reading = "the report's own reading of its training plots" if compared else \
        "a reading of the training curve"
    return (
        ("ratio of reaching / falling / cut episodes",
         "share of training episodes that ended at the goal, in a hole, or cut by the step "
         f"limit ({protocol})."),
        ("first success", "the first training episode that reached the goal."),
        ("episode number (episodes to the plateau)",
         f"{reading}, the onset of a plateau: the first episode e ≥ W at which the share of "
         "reaching over the last W episodes reaches q′ × the run's plateau, its share of "
         "reaching over its last max(10% of training, 500) episodes; never below a plateau of "
         "5% (W and q′ under each table)."
         + (" Compared with the report's episode number." if compared else "")),
        ("change point of the falls",
         "the episode where the curve of cumulative falls lies farthest above its chord: the "
         "kink where falls become rare, a cross-check of the episode number with no "
         "parameter."),
        ("episodes to stable reaching (old reading)",
         "the smallest episode count e ≥ W from which every window of the last W episodes "
         "keeps a share q of reaching to the end: a last passage, which grows with the "
         "training length; kept for studies stored before the plateau."),
        ("first correct greedy policy",
         "the first episode after which the greedy policy reaches the goal, whatever came "
         "later."),
        ("correct to the end (episodes to a correct policy)",
         "the smallest episode count after which the greedy policy reaches the goal after every "
         "later episode, to the end of training (on a slippery lake: its exact success "
         "probability stays within 0.01 of the optimum). Averaged over the seeds that found "
         "one; “k/n seeds” says how many did."),
        ("greedy correct, last half",
         "the share of the last half of training's episodes after which the greedy policy was "
         "correct: 100% for a policy that settled before halfway, less for one that still "
         "flips, whose episode number alone would look like a late success."),
        ("episodes to optimal policy",
         "likewise, with the greedy path as short as the shortest path (slippery lake: success "
         "probability at the optimum)."),
        ("episode length (final path length)",
         "steps the final greedy policy takes to the goal; averaged over the seeds whose final "
         "policy is correct."),
        ("final success probability",
         "exact probability that the final greedy policy reaches the goal from the start, "
         "computed from the model (value iteration and policy evaluation), not sampled."),
        ("seeds with a correct policy",
         "share of seeds whose greedy policy was correct at the end."),
        ("intervals", "[low, high] is the 95% percentile-bootstrap interval of the mean over "
         "seeds (10,000 resamples, seeded)." + (" The report's number is one run with unstated "
                                                "hyperparameters." if compared else "")),
    )


#: The metric definitions of a report compared with the ME5406 report (:func:`metric_notes`).
METRIC_NOTES = metric_notes(True)


def _compared(tables) -> bool:
    """Whether the tables stand beside a target's numbers."""
    return "report" in tables.columns and bool(tables["report"].notna().any())


VERDICT_COLOURS = {SUPPORTED: "#1b7f3b", PARTLY: "#b36b00", NOT_SUPPORTED: "#b3261e",
                   NO_DATA: "#666666"}


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the report: where it sits, what it shows, and its bytes."""

    section: str  # heading it is listed under
    title: str
    path: str  # relative to the report directory, with forward slashes
    data: bytes
    mime: str = "image/png"
    caption: str = ""


# ---------------------------------------------------------------------------- Markdown
def _md_row(cells) -> str:
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def markdown_section(section: Section) -> list[str]:
    """A :class:`~frozenlab.report.sections.Section` as Markdown lines."""
    out = [f"## {section.title}", ""]
    for block in section.blocks:
        if isinstance(block, Table):
            if block.caption:
                out += [f"### {block.caption}", ""]
            out += [_md_row(block.head), _md_row(["---"] * len(block.head))]
            out += [_md_row(r) for r in block.rows]
            out.append("")
        else:
            out += [block, ""]
    return out


def render_markdown(*, title: str, intro: list[str], tables, claims: list[Claim],
                    figures: list[FigureEntry], blocks: list[dict] | None = None,
                    best=None, sections: list[Section] | None = None,
                    preamble: list[str] | None = None, every=None) -> str:
    """``report.md``: the metrics, the tables (headed by how many of the report's numbers lie
    inside our intervals), the best settings (``best``, a DataFrame from
    :func:`~frozenlab.report.best.best_settings`, if given), the claims and links to the
    figures. ``blocks`` and ``preamble``: :func:`~frozenlab.report.tables.table_blocks` and
    :func:`~frozenlab.report.tables.tables_preamble` of ``tables``, if already made;
    ``sections``: the measured sections, printed after the tables; ``every``: a grid study's
    table of every setting (:func:`~frozenlab.report.every_setting.every_setting`), if given.
    The claims section is left out when ``claims`` is empty."""
    out = [f"# {title}", ""]
    out += [line for p in intro for line in (p, "")]
    out += ["## Metrics", ""]
    out += [f"- **{name}**: {text}" for name, text in metric_notes(_compared(tables))]
    out += ["", "## Tables", ""]
    preamble = tables_preamble(tables) if preamble is None else preamble
    if preamble:
        headline, *legend = preamble
        out += [f"**{headline}**", ""]
        out += [line for text in legend for line in (text, "")]
    for block in table_blocks(tables) if blocks is None else blocks:
        out += [f"### {block['title']}", ""]
        if block.get("note"):
            out += [block["note"], ""]
        for part in PARTS:
            head, rows = block[part]
            out += [_md_row(head), _md_row(["---"] * len(head))]
            out += [_md_row(r) for r in rows]
            out.append("")
        out += train_lines_markdown(block)
    for section in sections or []:
        out += markdown_section(section)
    if every is not None:
        out += [f"## {EVERY_TITLE}", "", EVERY_TEXT, ""]
        out += every_setting_markdown(every)
        out.append("")
    if best is not None:
        head, rows = best_rows(best)
        out += [f"## {BEST_TITLE}", "", BEST_RULE, "", _md_row(head), _md_row(["---"] * len(head))]
        out += [_md_row(r) for r in rows]
        out.append("")
    if claims:
        out += ["## The report's claims", ""]
    for claim in claims:
        out += [f"### Claim {claim.number}: {claim.verdict}", "", f"> {claim.text}", ""]
        for statement, holds in claim.parts:
            mark = "n/a" if holds is None else ("yes" if holds else "no")
            out.append(f"- {statement}: **{mark}**")
        out += [f"- {d}" for d in claim.details]
        out.append("")
    out += ["## Figures", ""]
    section = None
    for fig in figures:
        if fig.section != section:
            section = fig.section
            out += [f"### {section}", ""]
        out += [f"![{fig.title}]({fig.path})", ""]
        if fig.caption:
            out += [f"*{fig.caption}*", ""]
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------- HTML
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto;
       max-width: 1200px; padding: 1rem 2rem 4rem; color: #1d1d1f; line-height: 1.45; }
h1 { border-bottom: 2px solid #ddd; padding-bottom: .3rem; }
h2 { margin-top: 2.5rem; border-bottom: 1px solid #eee; }
table { border-collapse: collapse; margin: .6rem 0 1.2rem; font-size: .85rem; }
th, td { border: 1px solid #ddd; padding: .25rem .5rem; text-align: right; vertical-align: top; }
th:first-child, td:first-child { text-align: left; white-space: nowrap; }
th { background: #f5f5f7; }
.nw { white-space: nowrap; }
td .ref { display: block; color: #555; font-size: .92em; }
td .mark { font-weight: bold; }
td.inside .mark { color: #1b7f3b; }
td.outside .mark { color: #b3261e; }
td.outside { background: #fdf3f2; }
td.text, th.text { text-align: left; }
td.setting { text-align: left; overflow-wrap: break-word; max-width: 24rem; }
table.measured td { overflow-wrap: anywhere; max-width: 16rem; }
.headline { font-size: 1.05rem; }
pre.train { font-size: .78rem; background: #f5f5f7; padding: .5rem; overflow-x: auto; }
.legend { font-size: .85rem; color: #555; }
.legend .inside { color: #1b7f3b; font-weight: bold; }
.legend .outside { color: #b3261e; font-weight: bold; }
.scroll { overflow-x: auto; }
.claim { border-left: 5px solid #999; padding: .4rem 1rem; margin: 1rem 0; background: #fafafa; }
.verdict { font-weight: bold; text-transform: uppercase; font-size: .85rem; }
figure { margin: 1rem 0 2rem; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .85rem; color: #555; }
.gifs { display: flex; flex-wrap: wrap; gap: 1rem; }
.gifs figure { margin: 0; }
nav a { margin-right: 1rem; }
dt { font-weight: bold; } dd { margin: 0 0 .5rem 1.2rem; }
"""

# Counts the images that loaded (complete and with a width) once the page has loaded; a test
# reads these attributes back from the DOM in headless Chromium.
_SCRIPT = """
function frozenlabCountImages() {
  var images = Array.prototype.slice.call(document.images);
  var ok = images.filter(function (img) { return img.complete && img.naturalWidth > 0; });
  document.body.dataset.imagesOk = String(ok.length);
  document.body.dataset.imagesTotal = String(images.length);
}
window.addEventListener("load", frozenlabCountImages);
// Tables wider than their box (so scrolled sideways): counted as the images are.
function frozenlabCountWideTables() {
  var boxes = Array.prototype.slice.call(document.querySelectorAll(".scroll"));
  var wide = boxes.filter(function (box) { return box.scrollWidth > box.clientWidth + 1; });
  document.body.dataset.tablesWide = String(wide.length);
  document.body.dataset.tablesTotal = String(boxes.length);
}
window.addEventListener("load", frozenlabCountWideTables);
"""


def _data_uri(fig: FigureEntry) -> str:
    return f"data:{fig.mime};base64,{base64.b64encode(fig.data).decode('ascii')}"


def _pieces(*texts: str) -> str:
    """Pieces of a cell, each kept on one line, the line breaking between them if it must."""
    return " ".join(f'<span class="nw">{escape(t)}</span>' for t in texts if t)


def _main_table(block: dict) -> str:
    """The report's layout, one cell per (environment, metric): our number and mark, and
    under it the report's number; the cell's class says inside or outside."""
    parts = ['<div class="scroll"><table class="main"><thead><tr><th></th>']
    parts += [f"<th>{escape(c['label'])}</th>" for c in block["cells"][0][1]]
    parts.append("</tr></thead><tbody>")
    for label, cells in block["cells"]:
        parts.append(f"<tr><td>{escape(label)}</td>")
        for c in cells:
            cls = "" if c["within"] is None else \
                (' class="inside"' if c["within"] else ' class="outside"')
            mark = f' <span class="mark">{escape(c["mark"])}</span>' if c["mark"] else ""
            ref = (f'<span class="ref">report {escape(c["report"])}</span>'
                   if block.get("target", True) else "")
            parts.append(f"<td{cls}>{_pieces(c['value'], c['seeds'])}{mark}{ref}</td>")
        parts.append("</tr>")
    parts.append("</tbody></table></div>")
    return "".join(parts)


def _extra_table(block: dict, key: str = "extra_cells") -> str:
    parts = ['<div class="scroll"><table class="extra"><thead><tr><th></th>']
    parts += [f"<th>{escape(c['label'])}</th>" for c in block[key][0][1]]
    parts.append("</tr></thead><tbody>")
    for label, cells in block[key]:
        parts.append(f"<tr><td>{escape(label)}</td>")
        parts += [f"<td>{_pieces(c['value'], c['seeds'])}</td>" for c in cells]
        parts.append("</tr>")
    parts.append("</tbody></table></div>")
    return "".join(parts)


def _best_table(best) -> str:
    head, rows = best_rows(best)
    setting = head.index("best setting")
    parts = ['<div class="scroll"><table class="best"><thead><tr>']
    parts += [f'<th class="text">{escape(h)}</th>' if i <= setting else f"<th>{escape(h)}</th>"
              for i, h in enumerate(head)]
    parts.append("</tr></thead><tbody>")
    for row in rows:
        parts.append("<tr>")
        for i, cell in enumerate(row):
            if i == setting:  # a long grid label may break after its commas
                label = ",<wbr>".join(escape(p) for p in cell.split(","))
                parts.append(f'<td class="setting">{label}</td>')
            elif i < setting:
                parts.append(f'<td class="text">{escape(cell)}</td>')
            else:
                value, _, seeds = cell.partition(" (")
                parts.append(f"<td>{_pieces(value, '(' + seeds if seeds else '')}</td>")
        parts.append("</tr>")
    parts.append("</tbody></table></div>")
    return "".join(parts)


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text.lower()).strip("-")


def _html_section(section: Section) -> list[str]:
    """A :class:`~frozenlab.report.sections.Section` as HTML."""
    out = [f'<h2 id="{_slug(section.title)}">{escape(section.title)}</h2>']
    for block in section.blocks:
        if not isinstance(block, Table):
            out.append(f"<p>{escape(block)}</p>")
            continue
        if block.caption:
            out.append(f"<h3>{escape(block.caption)}</h3>")
        parts = ['<div class="scroll"><table class="measured"><thead><tr>']
        parts += [f"<th>{escape(h)}</th>" for h in block.head]
        parts.append("</tr></thead><tbody>")
        for row in block.rows:
            parts.append("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>")
        parts.append("</tbody></table></div>")
        out.append("".join(parts))
    return out


def render_html(*, title: str, intro: list[str], tables, claims: list[Claim],
                figures: list[FigureEntry], blocks: list[dict] | None = None,
                best=None, sections: list[Section] | None = None,
                preamble: list[str] | None = None, every=None) -> str:
    """``report.html``: the same content as :func:`render_markdown`, with every figure inline.
    ``blocks``, ``best``, ``sections``, ``preamble`` and ``every`` as for
    :func:`render_markdown`; the table of every setting sorts by the column clicked."""
    measured = list(sections or [])
    figure_sections = list(dict.fromkeys(f.section for f in figures))
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{escape(title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{escape(title)}</h1>"]
    out += [f"<p>{escape(p)}</p>" for p in intro]
    nav = ['<a href="#metrics">Metrics</a>', '<a href="#tables">Tables</a>']
    nav += [f'<a href="#{_slug(m.title)}">{escape(m.title.split(":")[0])}</a>' for m in measured]
    if every is not None:
        nav.append(f'<a href="#{_slug(EVERY_TITLE)}">Every setting</a>')
    if best is not None:
        nav.append(f'<a href="#{_slug(BEST_TITLE)}">Best settings</a>')
    if claims:
        nav.append('<a href="#claims">Claims</a>')
    nav += [f'<a href="#{_slug(s)}">{escape(s)}</a>' for s in figure_sections]
    out.append(f"<nav>{''.join(nav)}</nav>")

    out.append('<h2 id="metrics">Metrics</h2><dl>')
    out += [f"<dt>{escape(name)}</dt><dd>{escape(text)}</dd>"
            for name, text in metric_notes(_compared(tables))]
    out.append("</dl>")

    out.append('<h2 id="tables">Tables</h2>')
    preamble = tables_preamble(tables) if preamble is None else preamble
    headline, *legend = preamble or [""]
    if headline:
        out.append(f'<p class="headline"><b>{escape(headline)}</b></p>')
    for text in legend:
        text = escape(text)
        for mark, cls in ((INSIDE_MARK, "inside"), (OUTSIDE_MARK, "outside")):
            text = text.replace(mark, f'<span class="{cls}">{mark}</span>', 1)
        out.append(f'<p class="legend">{text}</p>')
    for block in table_blocks(tables) if blocks is None else blocks:
        out.append(f"<h3>{escape(block['title'])}</h3>")
        if block.get("note"):
            out.append(f'<p class="note">{escape(block["note"])}</p>')
        out.append(_main_table(block))
        out.append(_extra_table(block, "readings_cells"))
        out.append(_extra_table(block))
        out.append(train_lines_html(block))
    for section in measured:
        out += _html_section(section)

    if every is not None:
        out.append(f'<h2 id="{_slug(EVERY_TITLE)}">{escape(EVERY_TITLE)}</h2>')
        out.append(f"<p>{escape(EVERY_TEXT)} Click a column's header to sort by it.</p>")
        out.append(every_setting_html(every))
    if best is not None:
        out.append(f'<h2 id="{_slug(BEST_TITLE)}">{escape(BEST_TITLE)}</h2>')
        out.append(f"<p>{escape(BEST_RULE)}</p>")
        out.append(_best_table(best))

    if claims:
        out.append('<h2 id="claims">The report\'s claims</h2>')
    for claim in claims:
        colour = VERDICT_COLOURS.get(claim.verdict, "#666")
        out.append(f'<div class="claim" style="border-color:{colour}">')
        out.append(f'<p><span class="verdict" style="color:{colour}">Claim {claim.number}: '
                   f"{escape(claim.verdict)}</span><br><q>{escape(claim.text)}</q></p><ul>")
        for statement, holds in claim.parts:
            mark = "n/a" if holds is None else ("yes" if holds else "no")
            out.append(f"<li>{escape(statement)}: <b>{mark}</b></li>")
        out += [f"<li>{escape(d)}</li>" for d in claim.details]
        out.append("</ul></div>")

    for section in figure_sections:
        out.append(f'<h2 id="{_slug(section)}">{escape(section)}</h2>')
        group = [f for f in figures if f.section == section]
        gifs = all(f.mime == "image/gif" for f in group)
        if gifs:
            out.append('<div class="gifs">')
        for fig in group:
            caption = escape(fig.title + (f" — {fig.caption}" if fig.caption else ""))
            out.append(f'<figure><img src="{_data_uri(fig)}" alt="{escape(fig.title)}">'
                       f"<figcaption>{caption}</figcaption></figure>")
        if gifs:
            out.append("</div>")
    out.append(f"<script>{_SCRIPT}{SORT_SCRIPT if every is not None else ''}</script>"
               "</body></html>")
    return "\n".join(out) + "\n"
