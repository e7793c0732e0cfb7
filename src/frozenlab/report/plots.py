"""The report's matplotlib figures of runs, from numbers: each function takes traces or curves
and returns a ``Figure`` (no pyplot, no global state), drawn with a fixed layout
(:mod:`frozenlab.report.style`).

- :func:`figure11`: the report's Figure 11, four panels of one run (cumulative goals, cumulative
  falls, steps of each successful episode, return of each episode); :class:`Figure11` draws
  several runs in turn on one figure;
- :func:`learning_curves_figure`: ratio of reaching in a moving window and the share of seeds
  whose greedy policy is correct, per episode, mean over seeds with a 95% bootstrap band;
- :func:`episodes_distribution_figure`: episodes to a correct policy, box and strip per
  algorithm and environment.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..metrics import bootstrap_band
from ..model import FAIL, GOAL
from .style import (
    ENV_LABELS,
    algorithm_colour,
    algorithm_label,
    fixed_title,
    new_figure,
    set_margins,
    text_inches,
    unlabelled,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["moving_ratio", "band", "figure11", "Figure11", "learning_curves_figure",
           "episodes_distribution_figure", "rank_histogram_figure"]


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


def band(values: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

        fig = new_figure(figsize=(10, 6.4))
        axes = fig.subplots(2, 2, sharex=True)
        for ax, (name, _kind, _colour) in zip(axes.flat, self.PANELS, strict=True):
            fixed_title(ax, name, fontsize=10)
            ax.grid(alpha=0.3)
            # round steps, at most 6 intervals of episodes and 5 of values (matplotlib's
            # default makes up to nine, and making and drawing ticks is most of the time)
            for axis, bins in ((ax.xaxis, 6), (ax.yaxis, 5)):
                axis.set_major_locator(MaxNLocator(nbins=bins, steps=[1, 2, 2.5, 5, 10]))
        for ax in axes[1]:
            ax.set_xlabel("episode")
        for ax in axes.flat:
            unlabelled(ax.xaxis, ax.yaxis)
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


# ---------------------------------------------------------------------------- learning curves
def learning_curves_figure(curves: dict[str, dict[str, np.ndarray]], title: str,
                           window: int) -> Figure:
    """Two panels, one line per algorithm with a 95% bootstrap band over seeds: the ratio of
    reaching in a trailing window of ``window`` episodes, and the share of seeds whose greedy
    policy is correct after each episode.

    ``curves[algorithm]`` holds ``reached`` and ``correct``: bool arrays (seeds, episodes).
    """
    fig = new_figure(figsize=(11, 4.2))
    ax_reach, ax_correct = fig.subplots(1, 2, sharey=True)
    for ax in (ax_reach, ax_correct):
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
        unlabelled(ax.xaxis, ax.yaxis)
    for i, (algorithm, data) in enumerate(curves.items()):
        reached = np.asarray(data["reached"])
        seeds, n = reached.shape
        keep = _thin(n)
        correct = np.asarray(data["correct"])[:, keep].astype(float)
        x = keep + 1
        colour = algorithm_colour(algorithm, i)
        label = f"{algorithm_label(algorithm)} ({seeds} seeds)"
        for ax, values in ((ax_reach, moving_ratio(reached, window, at=keep)),
                           (ax_correct, correct)):
            mean, lo, hi = band(values, seed=i)
            ax.plot(x, mean, color=colour, lw=1.5, label=label)
            ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)
    fixed_title(ax_reach, f"ratio of reaching (moving window of {window} episodes)", fontsize=10)
    fixed_title(ax_correct, "share of seeds with a correct greedy policy", fontsize=10)
    ax_reach.set_ylim(-0.02, 1.02)
    for ax in (ax_reach, ax_correct):
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{title} — mean over seeds, 95% bootstrap band", fontsize=11)
    set_margins(fig, 0.47, 0.15, 0.58, 0.65, wspace=0.04)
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

    fig = new_figure(figsize=(max(6.0, 0.9 * len(groups) + 2), 4.6))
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
                    color=algorithm_colour(algorithm, algorithms.index(algorithm)), alpha=0.7)
    for i, (algorithm, (data, where)) in enumerate(boxes.items()):
        if data:  # one call per colour: the boxes of an algorithm's groups
            colour = algorithm_colour(algorithm, i)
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
    unlabelled(ax.xaxis, ax.yaxis)
    fixed_title(ax, f"{title}\n(k/n above each box: seeds that found a correct policy)",
           fontsize=10, pad=18)
    # room on the left for the longest tick label in view and the axis label beside it
    low, high = ax.get_ylim()
    labels = [ax.yaxis.get_major_formatter()(v) for v in ax.yaxis.get_major_locator()()
              if low <= v <= high]
    set_margins(fig, 0.4 + text_inches(max(labels, key=len, default=""), 10), 0.15, 0.53, 0.7)
    return fig


def rank_histogram_figure(counts: list[int], title: str) -> Figure:
    """The rank histogram of the target's numbers among our single runs: how many PITs fall in
    each tenth of [0, 1] (``counts``), with the count each bar would have if the PITs were
    uniform (the target's numbers single runs of ours). Tall bars at the ends: the target lies
    beyond our runs (below them on the left, above on the right)."""
    fig = new_figure(figsize=(6.4, 3.8))
    ax = fig.subplots()
    bins = len(counts)
    edges = np.linspace(0.0, 1.0, bins + 1)
    ax.bar(edges[:-1], counts, width=1.0 / bins, align="edge", color="#4c72b0",
           edgecolor="white")
    expected = sum(counts) / bins if bins else 0.0
    ax.axhline(expected, color="black", lw=1, ls="--",
               label=f"uniform: {expected:.1f} a bar")
    ax.set_xlim(0.0, 1.0)
    ax.set_xticks(edges[::2])
    ax.set_xlabel("the report's number among our seeds (PIT: 0 below all, 1 above all)")
    ax.set_ylabel("report numbers")
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.legend(loc="upper center", fontsize=8, frameon=False)
    ax.grid(alpha=0.3, axis="y")
    fixed_title(ax, title, fontsize=10)
    set_margins(fig, 0.7, 0.2, 0.6, 0.45)
    return fig
