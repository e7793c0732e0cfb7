"""The figures of a grid study (the data and the captions come from
:mod:`frozenlab.report.sensitivity`): performance against one hyperparameter, a line per
algorithm and ε schedule and a column per γ (:func:`sensitivity_figure`, Sutton & Barto's
Figure 6.3), and the mean ratio of reaching over two hyperparameters (:func:`heatmap_figure`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..metrics import bootstrap_ci
from .style import algorithm_colour, fixed_title, new_figure, set_margins, text_inches

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["EPS_STYLES", "sensitivity_figure", "heatmap_figure"]

#: Line style and marker of the i-th ε schedule on a sensitivity figure (cycled): eight, so the
#: built-in calibration sweep's five schedules each have their own.
EPS_STYLES = (("-", "o"), (":", "s"), ("-.", "^"), ((0, (1, 1)), "D"),
              ((0, (5, 1, 1, 1, 1, 1)), "v"), ((0, (3, 2)), "P"), ((0, (6, 2, 1, 2)), "X"),
              ((0, (1, 3)), "*"))


def sensitivity_figure(title: str, x_label: str, ticks: list[str], positions: list[float],
                       categorical: bool, columns: list[str], lines: list[dict]) -> Figure:
    """Performance against one hyperparameter (Sutton & Barto's Figure 6.3): two rows of
    panels, the mean ratio of reaching and the share of seeds with a correct policy, each point
    with its 95% bootstrap interval over seeds (:func:`frozenlab.metrics.bootstrap_ci`) as a
    band (an error bar for a lone point); a column of panels per item of ``columns`` (γ values;
    ``[""]`` for one column).

    ``ticks`` are the x labels at ``positions`` (numbers placed at their values, a log axis when
    they span more than a factor of 50; ``categorical``: 0, 1, 2, ...). Each line is a dict:
    ``label``, ``algorithm`` (its colour), ``style`` (index into :data:`EPS_STYLES`), ``column``
    (its column, -1 for every column), ``x`` (its points' positions, or None: drawn flat and
    dashed over the whole x range, one point), ``reaching`` and ``correct`` (per point, the
    seeds' values: ratios, and 1.0/0.0 for found a correct policy or not).
    """
    from matplotlib.colors import to_rgba

    if not lines:
        raise ValueError("lines: expected at least one line to draw, got none")
    if len(ticks) != len(positions) or not ticks:
        raise ValueError(f"ticks, positions: expected one position per tick (at least one), "
                         f"got {len(ticks)} ticks and {len(positions)} positions")
    columns = list(columns) or [""]
    ncol = len(columns)
    for line in lines:
        if not -1 <= int(line["column"]) < ncol:
            raise ValueError(f"lines: column {line['column']!r} of {line['label']!r} is not "
                             f"-1 or one of the {ncol} columns")
    longest = max(len(t) for t in ticks)
    rotate = categorical and longest * len(ticks) > 34
    panel_w, panel_h, gap_w, gap_h = 3.3, 2.1, 0.2, 0.2
    left = 0.72
    top = 0.2 + 0.22 * (title.count("\n") + 1) + (0.3 if any(columns) else 0.05)
    bottom = 0.55 + (text_inches("x" * longest, 8) * 0.5 if rotate else 0.0)
    legend_w = 0.75 + max(text_inches(line["label"], 8) for line in lines)
    width = max(left + ncol * panel_w + (ncol - 1) * gap_w + legend_w,
                left + 1.1 * text_inches(title, 11) + 0.2)
    legend_w = width - (left + ncol * panel_w + (ncol - 1) * gap_w)
    height = top + 2 * panel_h + gap_h + bottom
    fig = new_figure(figsize=(width, height))
    axes = fig.subplots(2, ncol, sharex=True, sharey=True, squeeze=False)
    set_margins(fig, left, legend_w, bottom, top, wspace=gap_w / panel_w, hspace=gap_h / panel_h)
    pos = np.asarray(positions, dtype=float)
    lo_x, hi_x = float(pos.min()), float(pos.max())
    log = not categorical and lo_x > 0 and hi_x / lo_x > 50
    span = (lo_x - 0.5, hi_x + 0.5) if hi_x == lo_x else (lo_x, hi_x)
    algorithms = list(dict.fromkeys(line["algorithm"] for line in lines))
    handles: dict[str, Any] = {}  # a line per legend label
    bands: dict[tuple[int, int], tuple[list, list]] = {}  # per axes: polygons, colours
    for line in lines:
        colour = algorithm_colour(line["algorithm"], algorithms.index(line["algorithm"]))
        style, marker = EPS_STYLES[int(line["style"]) % len(EPS_STYLES)]
        stats = [[bootstrap_ci(values) for values in line[key]]
                 for key in ("reaching", "correct")]
        flat = line["x"] is None
        x = np.array(span if flat else line["x"], dtype=float)
        cols = range(ncol) if int(line["column"]) < 0 else [int(line["column"])]
        for c in cols:
            for r, points in enumerate(stats):
                mean, lo, hi = (np.array(v, dtype=float) for v in zip(*points, strict=True))
                if flat:
                    mean, lo, hi = (np.repeat(v[:1], 2) for v in (mean, lo, hi))
                ax = axes[r, c]
                (artist,) = ax.plot(x, mean, color=colour, lw=1.0 if flat else 1.5,
                                    linestyle="--" if flat else style, marker=marker, ms=4)
                if len(x) > 1:  # the band's outline, drawn below with the others
                    polygons, colours = bands.setdefault((r, c), ([], []))
                    polygons.append(np.column_stack([np.r_[x, x[::-1]], np.r_[lo, hi[::-1]]]))
                    colours.append(to_rgba(colour, 0.08 if flat else 0.15))
                else:
                    ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], color=colour, lw=1,
                                capsize=3)
                handles.setdefault(line["label"], artist)
    from matplotlib.collections import PolyCollection
    from matplotlib.ticker import FixedLocator, NullLocator

    for (r, c), (polygons, colours) in bands.items():  # one collection an axes (limits set)
        axes[r, c].add_collection(PolyCollection(polygons, facecolors=colours, linewidths=0,
                                                 zorder=1), autolim=False)

    for c in range(ncol):
        for r in range(2):
            ax = axes[r, c]
            ax.grid(alpha=0.3)
            if log:
                ax.set_xscale("log")
            ax.xaxis.set_major_locator(FixedLocator(pos.tolist()))
            ax.xaxis.set_minor_locator(NullLocator())
            ax.yaxis.set_major_locator(FixedLocator([0.0, 0.25, 0.5, 0.75, 1.0]))
        if columns[c]:
            fixed_title(axes[0, c], columns[c], fontsize=10)
        bottom_ax = axes[1, c]
        bottom_ax.set_xticklabels(ticks, fontsize=8, rotation=25 if rotate else 0,
                                  ha="right" if rotate else "center")
        bottom_ax.set_xlabel(x_label)
    pad = 0.05 * (hi_x - lo_x) if not log and hi_x > lo_x else 0.0
    if categorical:
        pad = 0.3
    if log:
        axes[0, 0].set_xlim(lo_x / 1.3, hi_x * 1.3)
    else:
        axes[0, 0].set_xlim(span[0] - pad, span[1] + pad)
    axes[0, 0].set_ylim(-0.03, 1.03)
    axes[0, 0].set_ylabel("mean ratio of reaching")
    axes[1, 0].set_ylabel("share of seeds correct")
    fig.legend(list(handles.values()), list(handles), loc="upper left", fontsize=8,
               frameon=False, bbox_to_anchor=(1 - (legend_w - 0.1) / width, 1 - top / height))
    fig.suptitle(title, fontsize=11, x=left / width, y=1 - 0.12 / height, ha="left",
                 va="top")
    return fig


def heatmap_figure(title: str, panels: list[dict]) -> Figure:
    """The mean ratio of reaching over two hyperparameters: a panel per algorithm, one colour
    scale from 0 to 1, each cell annotated ``"72% / 4/5"`` (the ratio / the seeds with a
    correct policy of the seeds run); a cell with no run is grey and blank.

    Each panel is a dict: ``title``, ``row_label``, ``col_label``, ``rows`` and ``cols`` (tick
    labels), ``mean`` (rows × cols, NaN where no run), ``correct`` and ``seeds`` (rows × cols
    counts)."""
    if not panels:
        raise ValueError("panels: expected at least one heatmap panel, got none")
    shapes = []
    for panel in panels:
        shape = (len(panel["rows"]), len(panel["cols"]))
        for key in ("mean", "correct", "seeds"):
            if np.shape(panel[key]) != shape:
                raise ValueError(f"panels: {key} of {panel['title']!r} has shape "
                                 f"{np.shape(panel[key])}, expected {shape} (rows × cols)")
        shapes.append(shape)
    import textwrap

    import matplotlib as mpl

    cell_w, cell_h, font = 0.95, 0.42, 7.5
    titles = []  # each title's lines wrapped (at spaces) to its cells' width, 24 characters or more
    for panel, (_r, c) in zip(panels, shapes, strict=True):
        chars = max(24, int(c * cell_w / text_inches("x", 9)))
        titles.append("\n".join(part for line in str(panel["title"]).split("\n")
                                for part in textwrap.wrap(line, chars) or [""]))
    lefts = [0.45 + text_inches(max(p["rows"], key=len), 8) for p in panels]
    widths = [max(c * cell_w, text_inches(t, 9) + 0.1)
              for t, (_r, c) in zip(titles, shapes, strict=True)]
    rotate = [text_inches(max(p["cols"], key=len), 8) > 0.9 * w / max(1, c)
              for p, w, (_r, c) in zip(panels, widths, shapes, strict=True)]
    bottom = 0.5 + max(text_inches(max(p["cols"], key=len), 8) * 0.5 if rot else 0.15
                       for p, rot in zip(panels, rotate, strict=True))
    title_lines = max(t.count("\n") + 1 for t in titles)
    top = 0.45 + 0.18 * title_lines + 0.1
    gap, bar = 0.3, 1.0
    width = sum(lefts) + sum(widths) + gap * (len(panels) - 1) + bar + 0.1
    height = top + max(r for r, _c in shapes) * cell_h + bottom
    fig = new_figure(figsize=(width, height))
    cmap = mpl.colormaps["viridis"].with_extremes(bad="#d9d9d9")
    image = None
    x0 = 0.0
    for panel, text, (nr, nc), lw, w, rot in zip(panels, titles, shapes, lefts, widths, rotate,
                                                strict=True):
        x0 += lw
        h = nr * cell_h
        ax = fig.add_axes((x0 / width, (height - top - h) / height, w / width, h / height))
        x0 += w + gap
        mean = np.asarray(panel["mean"], dtype=float)
        image = ax.imshow(mean, cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto",
                          interpolation="nearest")
        correct, seeds = np.asarray(panel["correct"]), np.asarray(panel["seeds"])
        for i in range(nr):
            for j in range(nc):
                if np.isfinite(mean[i, j]):
                    ax.text(j, i, f"{100 * mean[i, j]:.0f}% / {correct[i, j]}/{seeds[i, j]}",
                            ha="center", va="center", fontsize=font,
                            color="black" if mean[i, j] > 0.6 else "white")
        ax.set_xticks(np.arange(nc))
        ax.set_xticklabels(panel["cols"], fontsize=8, rotation=30 if rot else 0,
                           ha="right" if rot else "center")
        ax.set_yticks(np.arange(nr))
        ax.set_yticklabels(panel["rows"], fontsize=8)
        ax.set_xlabel(panel["col_label"], fontsize=9)
        ax.set_ylabel(panel["row_label"], fontsize=9)
        fixed_title(ax, text, fontsize=9)
    if image is not None:
        rows_h = max(r for r, _c in shapes) * cell_h
        cax = fig.add_axes(((width - bar + 0.15) / width, (height - top - rows_h) / height,
                            0.14 / width, rows_h / height))
        fig.colorbar(image, cax=cax, label="mean ratio of reaching")
    fig.suptitle(title, fontsize=11, y=1 - 0.12 / height, va="top")
    return fig
