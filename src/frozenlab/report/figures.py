"""The report's figures, from numbers: each function takes traces, policies or value tables and
returns a matplotlib ``Figure`` (no pyplot, no global state), except :func:`paths_figure` and
:func:`value_figure`, pictures of the lake's cells, which are Pillow images (no axes to lay
out; a fifth of the time); :func:`save_figure` writes a PNG atomically.

- :func:`figure11`: the report's Figure 11, four panels of one run (cumulative goals, cumulative
  falls, steps of each successful episode, return of each episode);
- :func:`paths_figure`: final greedy paths as red arrows on the lake, side by side;
- :func:`learning_curves_figure`: ratio of reaching in a moving window and the share of seeds whose
  greedy policy is correct, per episode, mean over seeds with a 95% bootstrap band;
- :func:`episodes_distribution_figure`: episodes to a correct policy, box and strip per
  algorithm and environment;
- :func:`value_figure`: the optimal value function and learned ones as heatmaps with the greedy
  action of each state as an arrow;
- :func:`sensitivity_figure`: a grid study's ratio of reaching and share of seeds correct
  against one hyperparameter, a line per algorithm and ε schedule, a column per γ (Sutton &
  Barto's Figure 6.3; the data from :mod:`frozenlab.report.sensitivity`);
- :func:`heatmap_figure`: the mean ratio of reaching over two hyperparameters, a panel per
  algorithm, each cell annotated with the ratio and the seeds with a correct policy;
- :func:`policy_gif`: the robot following a policy, as a GIF.

Lake pictures come from :mod:`frozenlab.render` (the report's look: black holes, a green frisbee,
a red robot, red arrows); paths from :func:`frozenlab.rollout.policy_path` (re-exported here as
:func:`policy_path`).

The report draws them as jobs (:func:`render_job`: plain data in, PNG or GIF bytes out), on
the package's worker pool or in its own process (:class:`Drawer`). Each figure is drawn once,
with a fixed layout (no tight layout, which draws twice), and encoded once; its bytes go to
the file and into the page. matplotlib is imported when the first figure is made.
"""

from __future__ import annotations

import io
from concurrent.futures import Future
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import render
from .._files import atomic_write_bytes
from .._pool import process_pool
from ..algorithms import LABELS
from ..metrics import bootstrap_band, bootstrap_ci
from ..model import FAIL, GOAL
from ..rollout import policy_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "DPI",
    "algorithm_label",
    "policy_path",
    "moving_ratio",
    "figure11",
    "paths_figure",
    "learning_curves_figure",
    "episodes_distribution_figure",
    "value_figure",
    "sensitivity_figure",
    "heatmap_figure",
    "policy_gif",
    "save_figure",
]

DPI = 110
#: zlib level of the PNGs (Pillow's ``compress_level``): 3 deflates the report's figures in
#: about 0.9 of the default 6's time, for files about 7% larger.
PNG_LEVEL = 3


#: A colour per algorithm, the same in every figure.
COLOURS = {"mc": "#1f77b4", "sarsa": "#d62728", "q_learning": "#2ca02c",
           "expected_sarsa": "#9467bd", "double_q": "#ff7f0e"}
ENV_LABELS = {"original": "original", "reshaped": "reshaped", "valid": "valid"}


def algorithm_label(algorithm: str) -> str:
    """The name a figure or caption gives an algorithm (``"Q-learning"`` for ``q_learning``)."""
    return LABELS.get(algorithm, algorithm)


def _colour(algorithm: str, i: int = 0) -> str:
    return COLOURS.get(algorithm, f"C{(i + 5) % 10}")


# ---------------------------------------------------------------------------- curves
def moving_ratio(hits: np.ndarray, window: int, at: np.ndarray | None = None) -> np.ndarray:
    """Share of ``hits`` (bool, last axis = episodes) in a trailing window of ``window``
    episodes; the first episodes average over the episodes so far. ``at``: only at these
    (0-based) episode indices."""
    hits = np.asarray(hits)
    # counts of bool hits in integers (exact either way; a quarter of the memory of floats)
    c = np.cumsum(hits, axis=-1, dtype=np.int64 if hits.dtype == bool else float)
    n = hits.shape[-1]
    idx = np.arange(n) if at is None else np.asarray(at, dtype=int)
    lo = idx - window
    total = c[..., idx]
    back = lo >= 0
    total[..., back] -= c[..., lo[back]]
    count = np.minimum(idx + 1, window)
    return total / count


def _band(values: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`frozenlab.metrics.bootstrap_band` of ``values`` (seeds × points), resampling only
    the points where the seeds differ: where they all agree every resample's mean is that
    value, so the band is the value itself (a curve before anything is learned, or after
    every seed has it, is often so for long stretches)."""
    values = np.asarray(values, dtype=float)
    same = (values == values[:1]).all(axis=0)
    if values.shape[0] < 2 or not same.any():
        return bootstrap_band(values, seed=seed)
    mean = values.mean(axis=0)
    lo, hi = mean.copy(), mean.copy()
    differ = ~same
    if differ.any():
        # the resampled rows do not depend on the points kept, so these are the full band's
        m, lo[differ], hi[differ] = bootstrap_band(values[:, differ], seed=seed)
        mean[differ] = m
    return mean, lo, hi


def _thin(n: int, points: int = 400) -> np.ndarray:
    """Indices of at most ``points`` episodes spread over ``n``, always including the last."""
    if n <= points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, points).round().astype(int))


def _new_figure(**kwargs) -> Figure:
    """A matplotlib figure (no pyplot); matplotlib is imported on first use, so importing
    this module (and the report) does not load it."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def _margins(fig: Figure, left: float, right: float, bottom: float, top: float,
             **spacing) -> None:
    """Fixed margins in inches (a tight or constrained layout would draw every figure twice
    to measure its text)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, **spacing)


def _unlabelled(*axes) -> None:
    """Of these axes (``ax.xaxis``, ``ax.yaxis``), those without a label get fixed label
    coordinates: matplotlib then does not measure their tick labels again at each drawing to
    place a label that is empty (a tenth of Figure 11's time; the picture is the same)."""
    for axis in axes:
        if not axis.get_label_text():
            axis.set_label_coords(0.5, 0.5)


def _title(ax, text: str, **kwargs) -> None:
    """An axes title at a fixed height (``y`` given: matplotlib then skips measuring the tick
    labels to lift it, which none of these axes have above them)."""
    ax.set_title(text, y=1.0, **kwargs)


# ---------------------------------------------------------------------------- figure 11
def figure11(trace, title: str) -> Figure:
    """The report's Figure 11 for one run: cumulative goals, cumulative falls, steps of each
    successful episode, and the return of each episode, against the episode number (one
    episode axis for the four panels)."""
    return Figure11().draw(trace, title)


class Figure11:
    """Figure 11 for one run after another on one matplotlib figure: the axes, their ticks
    and labels are made once (most of a figure's drawing time goes into making them), the
    data, limits and titles anew for each run, so each picture is the one :func:`figure11`
    draws on a new figure."""

    #: (title, kind, colour) of the four panels, row by row
    PANELS = (("goals reached (cumulative)", "line", "C2"),
              ("falls into a hole (cumulative)", "line", "C3"),
              ("steps of each successful episode", "dots", "C0"),
              ("return of each episode", "dots", "C4"))

    def __init__(self):
        from matplotlib.ticker import MaxNLocator

        fig = _new_figure(figsize=(10, 6.4))
        axes = fig.subplots(2, 2, sharex=True)
        for ax, (name, _kind, _colour) in zip(axes.flat, self.PANELS, strict=True):
            _title(ax, name, fontsize=10)
            ax.grid(alpha=0.3)
            # round steps, at most 6 intervals of episodes and 5 of values (matplotlib's
            # default makes up to nine, and making and drawing ticks is most of the time)
            for axis, bins in ((ax.xaxis, 6), (ax.yaxis, 5)):
                axis.set_major_locator(MaxNLocator(nbins=bins, steps=[1, 2, 2.5, 5, 10]))
        for ax in axes[1]:
            ax.set_xlabel("episode")
        for ax in axes.flat:
            _unlabelled(ax.xaxis, ax.yaxis)
        self.suptitle = fig.suptitle("", fontsize=11)
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.88, wspace=0.22,
                            hspace=0.3)
        self.fig = fig
        self.axes = list(axes.flat)

    def draw(self, trace, title: str) -> Figure:
        """The figure, now showing ``trace`` (columns ``episode``, ``outcome``, ``length``,
        ``return``) under ``title``."""
        episode = np.asarray(trace["episode"])
        outcome = np.asarray(trace["outcome"])
        length = np.asarray(trace["length"])
        ret = np.asarray(trace["return"], dtype=float)
        goal = outcome == GOAL
        data = [(episode, np.cumsum(goal)), (episode, np.cumsum(outcome == FAIL)),
                (episode[goal], length[goal]), (episode, ret)]
        for ax in self.axes:
            for artist in [*ax.lines, *ax.texts]:
                artist.remove()
        for ax, (x, y), (_name, kind, colour) in zip(self.axes, data, self.PANELS, strict=True):
            ax.set_autoscaley_on(True)
            if kind == "line":
                ax.plot(x, y, color=colour, lw=1.4)
            elif len(x):
                ax.plot(x, y, ".", color=colour, ms=2, alpha=0.5)
            else:
                ax.text(0.5, 0.5, "never", ha="center", va="center", transform=ax.transAxes)
            ax.relim()  # the data limits of this run's lines only
            if not len(x):
                ax.set_ylim(0.0, 1.0)
        for ax in self.axes:
            ax.autoscale_view()
        self.suptitle.set_text(title)
        return self.fig


# ---------------------------------------------------------------------------- paths
def _path_note(lake, path) -> str:
    end = path[-1]
    r, c = divmod(end, lake.ncols)
    tile = lake.grid[r, c]
    moves = len(path) - 1
    steps = f"{moves} step{'' if moves == 1 else 's'}"
    if tile == "G":
        return f"{steps} to the goal"
    if tile == "H":
        return f"falls into a hole after {steps}"
    if len(path) >= 2 and path[-1] == path[-2]:
        return f"stuck against the edge after {steps}"
    return f"goes round in a loop after {steps}"


def paths_layout(lake, n: int, dpi: int = DPI) -> tuple[tuple[int, int], list[tuple]]:
    """The pixel layout of :func:`paths_figure` with ``n`` panels: the picture's (width,
    height) and each panel's lake box (left, top, right, bottom). A panel is 3.2 inches wide
    (4 for lakes wider or taller than 8 cells) with the lake as large as fits under its
    label, 0.95 inch above for the title and labels."""
    side = 3.2 if max(lake.shape) <= 8 else 4.0
    n = max(1, n)
    column, width, height = round(side * dpi), round(side * n * dpi), round((side + 0.9) * dpi)
    room = round((side - 0.2) * dpi)  # the lake's box: its longer side fills it
    nrows, ncols = lake.shape
    w, h = (room, max(1, round(room * nrows / ncols))) if ncols >= nrows else \
        (max(1, round(room * ncols / nrows)), room)
    bottom = height - round(0.15 * dpi)
    boxes = []
    for i in range(n):
        left = i * column + (column - w) // 2
        boxes.append((left, bottom - h, left + w, bottom))
    return (width, height), boxes


def _font(size: int, bold: bool = False):
    """matplotlib's DejaVu Sans (bold: DejaVu Sans Bold) at ``size`` pixels, for pictures
    drawn with Pillow (the font of the other figures)."""
    from pathlib import Path

    import matplotlib
    from PIL import ImageFont

    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name),
                              size)


def paths_figure(lake, paths: dict[str, list[int]], title: str, dpi: int = DPI):
    """Each labelled path (states from the start) as red arrows on its own copy of the lake,
    side by side, under ``title``: a Pillow image (RGB) laid out by :func:`paths_layout`.

    The lakes are :func:`frozenlab.render.lake_frame`'s pictures (40 pixels a cell up to 8
    cells a side, else 24) scaled to their boxes, each framed in black under its label and
    what its path does. Drawn with Pillow, not matplotlib: the picture has no axes to measure
    or lay out, and draws in about a fifth of the time."""
    from PIL import Image, ImageDraw

    (width, height), boxes = paths_layout(lake, len(paths), dpi)
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    cell = 40 if max(lake.shape) <= 8 else 24
    small, large = _font(round(9 * dpi / 72)), _font(round(11 * dpi / 72))
    for (left, top, right, bottom), (label, path) in zip(boxes, paths.items(), strict=False):
        frame = Image.fromarray(render.lake_frame(lake, robot=None, cell=cell, path=path))
        image.paste(frame.resize((right - left, bottom - top), Image.Resampling.LANCZOS),
                    (left, top))
        draw.rectangle((left - 1, top - 1, right, bottom), outline="black")
        draw.multiline_text(((left + right) / 2, top - round(0.06 * dpi)),
                            f"{label}\n{_path_note(lake, path)}", fill="black", font=small,
                            anchor="md", align="center", spacing=round(2 * dpi / 72))
    draw.text((width / 2, round(0.08 * dpi)), title, fill="black", font=large, anchor="ma")
    return image


# ---------------------------------------------------------------------------- learning curves
def learning_curves_figure(curves: dict[str, dict[str, np.ndarray]], title: str,
                           window: int) -> Figure:
    """Two panels, one line per algorithm with a 95% bootstrap band over seeds: the ratio of
    reaching in a trailing window of ``window`` episodes, and the share of seeds whose greedy
    policy is correct after each episode.

    ``curves[algorithm]`` holds ``reached`` and ``correct``: bool arrays (seeds, episodes).
    """
    fig = _new_figure(figsize=(11, 4.2))
    ax_reach, ax_correct = fig.subplots(1, 2, sharey=True)
    for ax in (ax_reach, ax_correct):
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
        _unlabelled(ax.xaxis, ax.yaxis)
    for i, (algorithm, data) in enumerate(curves.items()):
        reached = np.asarray(data["reached"])
        seeds, n = reached.shape
        keep = _thin(n)
        correct = np.asarray(data["correct"])[:, keep].astype(float)
        x = keep + 1
        colour = _colour(algorithm, i)
        label = f"{algorithm_label(algorithm)} ({seeds} seeds)"
        for ax, values in ((ax_reach, moving_ratio(reached, window, at=keep)),
                           (ax_correct, correct)):
            mean, lo, hi = _band(values, seed=i)
            ax.plot(x, mean, color=colour, lw=1.5, label=label)
            ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)
    _title(ax_reach, f"ratio of reaching (moving window of {window} episodes)", fontsize=10)
    _title(ax_correct, "share of seeds with a correct greedy policy", fontsize=10)
    ax_reach.set_ylim(-0.02, 1.02)
    for ax in (ax_reach, ax_correct):
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{title} — mean over seeds, 95% bootstrap band", fontsize=11)
    _margins(fig, 0.47, 0.15, 0.58, 0.65, wspace=0.04)
    return fig


# ---------------------------------------------------------------------------- distributions
def episodes_distribution_figure(groups: list[tuple[str, str, np.ndarray, int]],
                                 title: str) -> Figure:
    """Episodes to a correct policy: a box and the seeds as dots per group (a log scale when
    the values span more than a factor of 50), the episode counts with thousands separators.

    ``groups`` holds ``(algorithm, environment, values, seeds)``: the values of the seeds that
    found a correct policy, and how many seeds ran (shown as ``k/n``).
    """
    from matplotlib.ticker import NullFormatter, StrMethodFormatter

    fig = _new_figure(figsize=(max(6.0, 0.9 * len(groups) + 2), 4.6))
    ax = fig.subplots()
    rng = np.random.default_rng(0)
    positions = np.arange(1, len(groups) + 1)
    finite = [np.asarray(v, dtype=float)[np.isfinite(v)] for _, _, v, _ in groups]
    algorithms = list(dict.fromkeys(a for a, _, _, _ in groups))
    boxes: dict[str, tuple[list, list]] = {a: ([], []) for a in algorithms}
    for pos, (algorithm, _env, _v, _n), values in zip(positions, groups, finite, strict=True):
        if values.size:
            boxes[algorithm][0].append(values)
            boxes[algorithm][1].append(pos)
            ax.plot(pos + rng.uniform(-0.18, 0.18, values.size), values, "o", ms=3.5,
                    color=_colour(algorithm, algorithms.index(algorithm)), alpha=0.7)
    for i, (algorithm, (data, where)) in enumerate(boxes.items()):
        if data:  # one call per colour: the boxes of an algorithm's groups
            colour = _colour(algorithm, i)
            ax.boxplot(data, positions=where, widths=0.55, showfliers=False,
                       medianprops={"color": "black"}, boxprops={"color": colour},
                       whiskerprops={"color": colour}, capprops={"color": colour})
    everything = np.concatenate(finite) if finite else np.array([])
    positive = everything[everything > 0]
    if positive.size and positive.max() / positive.min() > 50:
        ax.set_yscale("log")  # a factor of 50 holds a whole decade: a labelled tick
        ax.yaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
    top = ax.get_ylim()[1]
    for pos, (_a, _e, _v, seeds), values in zip(positions, groups, finite, strict=True):
        ax.annotate(f"{values.size}/{seeds}", (pos, 1.0), xycoords=("data", "axes fraction"),
                    ha="center", va="bottom", fontsize=8)
    ax.set_ylim(top=top)
    ax.set_xticks(positions)
    ax.set_xticklabels([f"{algorithm_label(a)}\n{ENV_LABELS.get(e, e)}" for a, e, _, _ in groups],
                       fontsize=8)
    ax.set_xlim(0.4, len(groups) + 0.6)
    ax.set_ylabel("episodes to a correct policy")
    ax.grid(alpha=0.3, axis="y")
    _unlabelled(ax.xaxis, ax.yaxis)
    _title(ax, f"{title}\n(k/n above each box: seeds that found a correct policy)",
           fontsize=10, pad=18)
    # room on the left for the longest tick label in view and the axis label beside it
    low, high = ax.get_ylim()
    labels = [ax.yaxis.get_major_formatter()(v) for v in ax.yaxis.get_major_locator()()
              if low <= v <= high]
    _margins(fig, 0.4 + _text_inches(max(labels, key=len, default=""), 10), 0.15, 0.53, 0.7)
    return fig


# ---------------------------------------------------------------------------- values
def _value_range(lake, panels) -> tuple[float, float]:
    """The colour scale of :func:`value_figure`: the finite values of every panel's
    non-terminal states (a half unit either side of a single value)."""
    terminal = np.isin(lake.grid, ["H", "G"]).ravel()
    live = [np.asarray(v, dtype=float)[~terminal] for v, _ in panels.values()]
    stacked = np.concatenate([x[np.isfinite(x)] for x in live]) if live else np.array([0.0])
    vmin, vmax = (float(stacked.min()), float(stacked.max())) if stacked.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    return vmin, vmax


def _ticks(vmin: float, vmax: float) -> list[tuple[float, str]]:
    """Round tick values within [vmin, vmax] (matplotlib's ``MaxNLocator``, steps of 1, 2,
    2.5 or 5) with labels of one number of decimals, minus signs as matplotlib writes them."""
    from matplotlib.ticker import MaxNLocator

    span = vmax - vmin
    values = [float(t) for t in MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]).tick_values(
        vmin, vmax) if vmin - 1e-9 * span <= t <= vmax + 1e-9 * span]
    decimals = next((d for d in range(7) if all(abs(round(t, d) - t) <= 1e-9 * max(span, 1e-300)
                                                 for t in values)), 6)
    return [(t, f"{0.0 if abs(t) <= 1e-12 * span else t:.{decimals}f}".replace("-", "\u2212"))
            for t in values]


def _arrow_sprite(action: int, size: int, colour: tuple) -> tuple:
    """An anti-aliased arrow of ``size`` pixels pointing along ``action`` (left, down, right,
    up) in ``colour``: (colour image, coverage mask), drawn at 4x and reduced."""
    from PIL import Image, ImageDraw

    k = 4
    shaft, head, neck = 0.07, 0.24, 0.05
    outline = np.array([(-0.5, -shaft), (neck, -shaft), (neck, -head), (0.5, 0.0),
                        (neck, head), (neck, shaft), (-0.5, shaft)])
    dx, dy = ((-1, 0), (0, 1), (1, 0), (0, -1))[action]  # on the picture, y grows down
    turned = outline @ np.array([[dx, -dy], [dy, dx]]).T
    mask = Image.new("L", (size * k, size * k), 0)
    ImageDraw.Draw(mask).polygon([tuple(p) for p in (turned + 0.5) * size * k], fill=255)
    return Image.new("RGB", (size, size), colour), mask.resize((size, size),
                                                              Image.Resampling.BOX)


def value_figure(lake, panels: dict[str, tuple[np.ndarray, np.ndarray]], title: str,
                 dpi: int = DPI):
    """Heatmaps of state values with the policy's action in each non-terminal state as an
    arrow (white on dark cells, black on light ones); ``panels[label] = (values (S,),
    policy (S,))``. Holes are black, the goal is marked G; all panels share one colour scale
    (viridis, with a colour bar). A Pillow image (RGB): a heatmap is a picture of cells, so it
    is painted cell by cell, not laid out by matplotlib."""
    import matplotlib as mpl
    from PIL import Image, ImageDraw

    nrows, ncols = lake.shape
    grid = lake.grid
    vmin, vmax = _value_range(lake, panels)
    n = max(1, len(panels))
    side = 3.4 if max(lake.shape) <= 8 else 4.4
    width, height = round((side * n + 1.0) * dpi), round((side + 0.8) * dpi)
    cell = round((side - 0.2) * dpi) // max(nrows, ncols)
    w, h = cell * ncols, cell * nrows
    top = height - round(0.2 * dpi) - h
    column = (width - round(1.15 * dpi) - round(0.2 * dpi)) / n
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    small, large = _font(round(9 * dpi / 72)), _font(round(11 * dpi / 72))
    ticks_font = _font(round(10 * dpi / 72))
    viridis = mpl.colormaps["viridis"]
    font = 11 if max(lake.shape) <= 8 else 8
    bold = _font(round(font * dpi / 72), bold=True)
    arrow = max(3, round(0.9 * font * dpi / 72))
    holes = (grid == "H").ravel()
    sprites: dict[tuple, tuple] = {}  # (action, colour): this picture's arrows, drawn once
    goal_r, goal_c = lake.goal
    live = [s for s in range(nrows * ncols) if grid[divmod(s, ncols)] not in ("H", "G")]
    for i, (label, (values, policy)) in enumerate(panels.items()):
        left = round(0.2 * dpi + (i + 0.5) * column - w / 2)
        v = np.asarray(values, dtype=float)
        shade = np.clip(np.nan_to_num((v - vmin) / (vmax - vmin), nan=0.0), 0.0, 1.0)
        colours = (viridis(shade)[:, :3] * 255).round().astype(np.uint8)
        colours[holes | ~np.isfinite(v)] = 0
        cells = colours.reshape(nrows, ncols, 3)
        picture = np.repeat(np.repeat(cells, cell, axis=0), cell, axis=1)
        image.paste(Image.fromarray(picture), (left, top))
        for s in live:  # the greedy actions
            r, c = divmod(s, ncols)
            colour = (0, 0, 0) if shade[s] > 0.6 else (255, 255, 255)
            key = (int(policy[s]), colour)
            if key not in sprites:
                sprites[key] = _arrow_sprite(key[0], arrow, colour)
            fill, mask = sprites[key]
            image.paste(fill, (left + c * cell + (cell - arrow) // 2,
                               top + r * cell + (cell - arrow) // 2), mask)
        draw.text((left + goal_c * cell + cell / 2, top + goal_r * cell + cell / 2), "G",
                  fill="white", font=bold, anchor="mm")
        draw.rectangle((left - 1, top - 1, left + w, top + h), outline="black")
        draw.text((left + w / 2, top - round(0.06 * dpi)), label, fill="black", font=small,
                  anchor="md")
    # the colour bar: the scale from vmin (bottom) to vmax, its ticks and its label
    bar_left, bar_w = width - round(0.95 * dpi), round(0.14 * dpi)
    ramp = (viridis(np.linspace(1.0, 0.0, h))[:, :3] * 255).round().astype(np.uint8)
    image.paste(Image.fromarray(np.repeat(ramp[:, None], bar_w, axis=1)), (bar_left, top))
    draw.rectangle((bar_left - 1, top - 1, bar_left + bar_w, top + h), outline="black")
    tick = round(3.5 * dpi / 72)
    widest = 0.0
    for value, text in _ticks(vmin, vmax):
        y = top + (h - 1) * (vmax - value) / (vmax - vmin)
        draw.line((bar_left + bar_w, y, bar_left + bar_w + tick, y), fill="black")
        draw.text((bar_left + bar_w + tick + 3, y), text, fill="black", font=ticks_font,
                  anchor="lm")
        widest = max(widest, draw.textlength(text, font=ticks_font))
    name = Image.new("L", (round(draw.textlength("state value", font=ticks_font)) + 4,
                           round(14 * dpi / 72)), 255)
    ImageDraw.Draw(name).text((2, name.height / 2), "state value", fill=0, font=ticks_font,
                              anchor="lm")
    name = name.rotate(90, expand=True)
    image.paste(name.convert("RGB"), (round(bar_left + bar_w + tick + 8 + widest),
                                      round(top + (h - name.height) / 2)))
    draw.text((width / 2, round(0.08 * dpi)), title, fill="black", font=large, anchor="ma")
    return image


# ---------------------------------------------------------------------------- sensitivity
#: Line style and marker of the i-th ε schedule on a sensitivity figure (cycled): eight, so the
#: built-in calibration sweep's five schedules each have their own.
EPS_STYLES = (("-", "o"), (":", "s"), ("-.", "^"), ((0, (1, 1)), "D"),
              ((0, (5, 1, 1, 1, 1, 1)), "v"), ((0, (3, 2)), "P"), ((0, (6, 2, 1, 2)), "X"),
              ((0, (1, 3)), "*"))


def _text_inches(text: str, size: float) -> float:
    """A rough width of ``text`` at ``size`` points (0.55 em a character), for fixed margins
    without measuring the text."""
    return 0.55 * size / 72 * max((len(line) for line in str(text).split("\n")), default=0)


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
    bottom = 0.55 + (_text_inches("x" * longest, 8) * 0.5 if rotate else 0.0)
    legend_w = 0.75 + max(_text_inches(line["label"], 8) for line in lines)
    width = max(left + ncol * panel_w + (ncol - 1) * gap_w + legend_w,
                left + 1.1 * _text_inches(title, 11) + 0.2)
    legend_w = width - (left + ncol * panel_w + (ncol - 1) * gap_w)
    height = top + 2 * panel_h + gap_h + bottom
    fig = _new_figure(figsize=(width, height))
    axes = fig.subplots(2, ncol, sharex=True, sharey=True, squeeze=False)
    _margins(fig, left, legend_w, bottom, top, wspace=gap_w / panel_w, hspace=gap_h / panel_h)
    pos = np.asarray(positions, dtype=float)
    lo_x, hi_x = float(pos.min()), float(pos.max())
    log = not categorical and lo_x > 0 and hi_x / lo_x > 50
    span = (lo_x - 0.5, hi_x + 0.5) if hi_x == lo_x else (lo_x, hi_x)
    algorithms = list(dict.fromkeys(line["algorithm"] for line in lines))
    handles: dict[str, Any] = {}  # a line per legend label
    bands: dict[tuple[int, int], tuple[list, list]] = {}  # per axes: polygons, colours
    for line in lines:
        colour = _colour(line["algorithm"], algorithms.index(line["algorithm"]))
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
            _title(axes[0, c], columns[c], fontsize=10)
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
        chars = max(24, int(c * cell_w / _text_inches("x", 9)))
        titles.append("\n".join(part for line in str(panel["title"]).split("\n")
                                for part in textwrap.wrap(line, chars) or [""]))
    lefts = [0.45 + _text_inches(max(p["rows"], key=len), 8) for p in panels]
    widths = [max(c * cell_w, _text_inches(t, 9) + 0.1)
              for t, (_r, c) in zip(titles, shapes, strict=True)]
    rotate = [_text_inches(max(p["cols"], key=len), 8) > 0.9 * w / max(1, c)
              for p, w, (_r, c) in zip(panels, widths, shapes, strict=True)]
    bottom = 0.5 + max(_text_inches(max(p["cols"], key=len), 8) * 0.5 if rot else 0.15
                       for p, rot in zip(panels, rotate, strict=True))
    title_lines = max(t.count("\n") + 1 for t in titles)
    top = 0.45 + 0.18 * title_lines + 0.1
    gap, bar = 0.3, 1.0
    width = sum(lefts) + sum(widths) + gap * (len(panels) - 1) + bar + 0.1
    height = top + max(r for r, _c in shapes) * cell_h + bottom
    fig = _new_figure(figsize=(width, height))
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
        _title(ax, text, fontsize=9)
    if image is not None:
        rows_h = max(r for r, _c in shapes) * cell_h
        cax = fig.add_axes(((width - bar + 0.15) / width, (height - top - rows_h) / height,
                            0.14 / width, rows_h / height))
        fig.colorbar(image, cax=cax, label="mean ratio of reaching")
    fig.suptitle(title, fontsize=11, y=1 - 0.12 / height, va="top")
    return fig


# ---------------------------------------------------------------------------- GIFs
def policy_gif(model, policy, cell: int = 32, fps: float = 4) -> bytes:
    """The robot following ``policy`` from the start (the states of :func:`policy_path`) as GIF
    bytes, one frame per state; the last frame is held three times as long."""
    return path_gif(model.lake, policy_path(model, policy), cell=cell, fps=fps)


def path_gif(lake, states, cell: int = 32, fps: float = 4) -> bytes:
    """The robot visiting ``states`` in turn on ``lake`` as GIF bytes (see :func:`policy_gif`):
    the frames of :func:`frozenlab.render.lake_frame`, on one exact palette."""
    from PIL import Image

    indexed = render.robot_frames_indexed(lake, states, cell=cell)
    if indexed is not None:
        palette, pictures = indexed
        flat = palette.ravel().tolist()
        images = []
        for picture in pictures:
            image = Image.fromarray(picture)  # "L", which putpalette makes "P"
            image.putpalette(flat)
            images.append(image)
    else:  # more colours than a GIF palette holds: quantise each frame
        images = [Image.fromarray(render.lake_frame(lake, robot=s, cell=cell)).convert(
            "P", palette=Image.Palette.ADAPTIVE, colors=256, dither=Image.Dither.NONE)
            for s in states]
    step = max(10, round(1000 / fps))
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=[step] * (len(images) - 1) + [3 * step], loop=0)
    return buffer.getvalue()


# ---------------------------------------------------------------------------- files
def figure_png(fig: Figure, dpi: int = DPI) -> bytes:
    """A figure as PNG bytes: drawn once with Agg at ``dpi``, encoded by :func:`image_png` (RGB
    when the picture is opaque, as the report's are)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    image = Image.fromarray(np.asarray(canvas.buffer_rgba()))
    if image.getchannel("A").getextrema()[0] == 255:  # the least alpha: opaque
        image = image.convert("RGB")
    return image_png(image)


def image_png(image) -> bytes:
    """A Pillow image as PNG bytes (zlib level :data:`PNG_LEVEL`)."""
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", compress_level=PNG_LEVEL)
    return buffer.getvalue()


def save_figure(fig, path, dpi: int = DPI) -> bytes:
    """Write ``fig`` (a matplotlib figure, drawn at ``dpi``, or a Pillow image) as a PNG at
    ``path`` atomically; returns the bytes written."""
    from PIL import Image

    data = image_png(fig) if isinstance(fig, Image.Image) else figure_png(fig, dpi)
    atomic_write_bytes(path, data)
    return data


# ---------------------------------------------------------------------------- jobs
#: What a job may draw: a kind name for each figure function (and ``"gif"``, ``"figure11"``).
BUILDERS = {"curves": learning_curves_figure,
            "episodes": episodes_distribution_figure,
            "sensitivity": sensitivity_figure, "heatmap": heatmap_figure}


def render_job(kind: str, args: dict, dpi: int = DPI) -> list[bytes]:
    """Figures of the report as encoded bytes: ``[PNG of BUILDERS[kind](**args)]``; for
    ``kind="paths"`` the PNG of :func:`paths_figure` (a Pillow picture) at ``dpi``; for
    ``kind="gif"`` ``[path_gif(**args)]``; for ``kind="figure11"`` one PNG of Figure 11 per
    item of ``args["runs"]`` (``trace`` and ``title``), drawn in turn on one
    :class:`Figure11` the job holds (nothing outlives a job). A pure function of its arguments
    (plain arrays, lakes and strings), so it gives the same bytes in this process or in a
    worker."""
    if kind == "gif":
        return [path_gif(**args)]
    if kind in ("paths", "values"):
        return [image_png((paths_figure if kind == "paths" else value_figure)(**args, dpi=dpi))]
    if kind == "figure11":  # one figure, drawn on in turn: its axes and ticks made once
        canvas = Figure11()
        return [figure_png(canvas.draw(run["trace"], run["title"]), dpi) for run in args["runs"]]
    return [figure_png(BUILDERS[kind](**args), dpi)]


#: The modules a drawing job needs: the fork server of :func:`frozenlab._pool.process_pool`
#: imports them once, before it forks the workers.
PRELOAD = (__name__, "matplotlib.figure", "matplotlib.backends.backend_agg",
           "matplotlib.ticker", "PIL.Image", "PIL.ImageDraw", "PIL.ImageFont")


class Drawer:
    """Draws jobs (:func:`render_job`) on ``workers`` processes of the package's pool
    (:func:`frozenlab._pool.process_pool`), or, with ``workers=1``, in this process as each
    is submitted (no pool, so a script needs no ``if __name__ == "__main__":`` guard).

    :meth:`submit` returns a :class:`concurrent.futures.Future` of the job's bytes. Jobs carry
    plain data, so their bytes do not depend on the process that drew them. Leaving the
    ``with`` block (or :meth:`close`) waits for the jobs running; after an error the jobs not
    started are cancelled."""

    def __init__(self, workers: int = 1, dpi: int = DPI):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
        self.dpi = dpi
        self.workers = workers
        self._pool = process_pool(workers, preload=PRELOAD) if workers > 1 else None

    def submit(self, kind: str, args: dict) -> Future:
        """Start a job; its future holds ``render_job(kind, args, dpi)``."""
        if self._pool is not None:
            return self._pool.submit(render_job, kind, args, self.dpi)
        future: Future = Future()
        try:
            future.set_result(render_job(kind, args, self.dpi))
        except Exception as exc:
            future.set_exception(exc)
        return future

    def close(self, cancel: bool = False) -> None:
        """Wait for the running jobs and end the workers; ``cancel``: the jobs not started
        are dropped."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=cancel)

    def __enter__(self) -> Drawer:
        return self

    def __exit__(self, exc_type, *_) -> None:
        self.close(cancel=exc_type is not None)
