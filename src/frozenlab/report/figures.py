"""The report's figures, from numbers: each function takes traces, policies or value tables and
returns a matplotlib ``Figure`` (no pyplot, no global state); :func:`save_figure` writes a PNG
atomically.

- :func:`figure11`: the report's Figure 11, four panels of one run (cumulative goals, cumulative
  falls, steps of each successful episode, return of each episode);
- :func:`paths_figure`: final greedy paths as red arrows on the lake, side by side;
- :func:`learning_curves_figure`: ratio of reaching in a moving window and the share of seeds whose
  greedy policy is correct, per episode, mean over seeds with a 95% bootstrap band;
- :func:`episodes_distribution_figure`: episodes to a correct policy, box and strip per
  algorithm and environment;
- :func:`value_figure`: the optimal value function and learned ones as heatmaps with the greedy
  action of each state as an arrow;
- :func:`policy_gif`: the robot following a policy, as a GIF.

Lake pictures come from :mod:`frozenlab.render` (the report's look: black holes, a green frisbee,
a red robot, red arrows); paths from :func:`frozenlab.rollout.policy_path` (re-exported here as
:func:`policy_path`).
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.figure import Figure

from .. import render
from .._files import atomic_write_bytes
from ..algorithms import LABELS
from ..metrics import bootstrap_band
from ..model import FAIL, GOAL
from ..rollout import policy_path

__all__ = [
    "DPI",
    "greedy_policy",
    "policy_path",
    "moving_ratio",
    "figure11",
    "paths_figure",
    "learning_curves_figure",
    "episodes_distribution_figure",
    "value_figure",
    "policy_gif",
    "save_figure",
]

DPI = 110
ARROWS = "←↓→↑"  # one per action: 0 left, 1 down, 2 right, 3 up
#: A colour per algorithm, the same in every figure.
COLOURS = {"mc": "#1f77b4", "sarsa": "#d62728", "q_learning": "#2ca02c",
           "expected_sarsa": "#9467bd", "double_q": "#ff7f0e"}
ENV_LABELS = {"original": "original", "reshaped": "reshaped", "valid": "valid"}


def _label(algorithm: str) -> str:
    return LABELS.get(algorithm, algorithm)


def _colour(algorithm: str, i: int = 0) -> str:
    return COLOURS.get(algorithm, f"C{(i + 5) % 10}")


# ---------------------------------------------------------------------------- policies
def greedy_policy(q: np.ndarray, model) -> np.ndarray:
    """The greedy action of every state over the model's valid actions, ties to the lowest action
    (the rule of :meth:`TrainingResult.greedy_policy` and of every greedy check)."""
    q = np.where(model.valid, np.asarray(q, dtype=float), -np.inf)
    return np.argmax(q, axis=1).astype(np.int64)


# ---------------------------------------------------------------------------- curves
def moving_ratio(hits: np.ndarray, window: int) -> np.ndarray:
    """Share of ``hits`` (bool, last axis = episodes) in a trailing window of ``window``
    episodes; the first episodes average over the episodes so far."""
    hits = np.asarray(hits, dtype=float)
    c = np.cumsum(hits, axis=-1)
    n = hits.shape[-1]
    idx = np.arange(n)
    lo = idx - window
    total = c.copy()
    back = np.where(lo >= 0, lo, 0)
    total[..., lo >= 0] -= c[..., back[lo >= 0]]
    count = np.minimum(idx + 1, window)
    return total / count


def _thin(n: int, points: int = 400) -> np.ndarray:
    """Indices of at most ``points`` episodes spread over ``n``, always including the last."""
    if n <= points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, points).round().astype(int))


# ---------------------------------------------------------------------------- figure 11
def figure11(trace, title: str) -> Figure:
    """The report's Figure 11 for one run: cumulative goals, cumulative falls, steps of each
    successful episode, and the return of each episode, against the episode number."""
    episode = np.asarray(trace["episode"])
    outcome = np.asarray(trace["outcome"])
    length = np.asarray(trace["length"])
    ret = np.asarray(trace["return"], dtype=float)
    fig = Figure(figsize=(10, 6.4))
    axes = fig.subplots(2, 2)
    goal = outcome == GOAL
    panels = [
        (axes[0, 0], episode, np.cumsum(goal), "goals reached (cumulative)", "line", "C2"),
        (axes[0, 1], episode, np.cumsum(outcome == FAIL), "falls into a hole (cumulative)",
         "line", "C3"),
        (axes[1, 0], episode[goal], length[goal], "steps of each successful episode", "dots",
         "C0"),
        (axes[1, 1], episode, ret, "return of each episode", "dots", "C4"),
    ]
    for ax, x, y, name, kind, colour in panels:
        if kind == "line":
            ax.plot(x, y, color=colour, lw=1.4)
        elif len(x):
            ax.plot(x, y, ".", color=colour, ms=2, alpha=0.5, rasterized=True)
        else:
            ax.text(0.5, 0.5, "never", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("episode")
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.88, wspace=0.22, hspace=0.42)
    return fig


# ---------------------------------------------------------------------------- paths
def _draw_lake(ax, lake, path=None) -> None:
    """The lake with ``path`` as red arrows (render.py's picture)."""
    cell = 40 if max(lake.shape) <= 8 else 24
    ax.imshow(render.lake_frame(lake, robot=None, cell=cell, path=path),
              interpolation="antialiased")
    ax.set_xticks([])
    ax.set_yticks([])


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


def paths_figure(lake, paths: dict[str, list[int]], title: str) -> Figure:
    """Each labelled path (states from the start) as red arrows on its own copy of the lake,
    side by side."""
    n = max(1, len(paths))
    side = 3.2 if max(lake.shape) <= 8 else 4.0
    fig = Figure(figsize=(side * n, side + 0.9))
    axes = np.atleast_1d(fig.subplots(1, n))
    for ax, (label, path) in zip(axes, paths.items(), strict=False):
        _draw_lake(ax, lake, path)
        ax.set_title(f"{label}\n{_path_note(lake, path)}", fontsize=9)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------- learning curves
def learning_curves_figure(curves: dict[str, dict[str, np.ndarray]], title: str,
                           window: int) -> Figure:
    """Two panels, one line per algorithm with a 95% bootstrap band over seeds: the ratio of
    reaching in a trailing window of ``window`` episodes, and the share of seeds whose greedy
    policy is correct after each episode.

    ``curves[algorithm]`` holds ``reached`` and ``correct``: bool arrays (seeds, episodes).
    """
    fig = Figure(figsize=(11, 4.2))
    ax_reach, ax_correct = fig.subplots(1, 2)
    for i, (algorithm, data) in enumerate(curves.items()):
        reached = np.asarray(data["reached"])
        correct = np.asarray(data["correct"], dtype=float)
        seeds, n = reached.shape
        keep = _thin(n)
        x = keep + 1
        colour = _colour(algorithm, i)
        label = f"{_label(algorithm)} ({seeds} seeds)"
        for ax, values in ((ax_reach, moving_ratio(reached, window)[:, keep]),
                           (ax_correct, correct[:, keep])):
            mean, lo, hi = bootstrap_band(values, seed=i)
            ax.plot(x, mean, color=colour, lw=1.5, label=label)
            ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)
    ax_reach.set_title(f"ratio of reaching (moving window of {window} episodes)", fontsize=10)
    ax_correct.set_title("share of seeds with a correct greedy policy", fontsize=10)
    for ax in (ax_reach, ax_correct):
        ax.set_xlabel("episode")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{title} — mean over seeds, 95% bootstrap band", fontsize=11)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------- distributions
def episodes_distribution_figure(groups: list[tuple[str, str, np.ndarray, int]],
                                 title: str) -> Figure:
    """Episodes to a correct policy: a box and the seeds as dots per group.

    ``groups`` holds ``(algorithm, environment, values, seeds)``: the values of the seeds that
    found a correct policy, and how many seeds ran (shown as ``k/n``).
    """
    fig = Figure(figsize=(max(6.0, 0.9 * len(groups) + 2), 4.6))
    ax = fig.subplots()
    rng = np.random.default_rng(0)
    positions = np.arange(1, len(groups) + 1)
    finite = [np.asarray(v, dtype=float)[np.isfinite(v)] for _, _, v, _ in groups]
    algorithms = list(dict.fromkeys(a for a, _, _, _ in groups))
    for pos, (algorithm, _env, _v, _n), values in zip(positions, groups, finite, strict=True):
        colour = _colour(algorithm, algorithms.index(algorithm))
        if values.size:
            ax.boxplot([values], positions=[pos], widths=0.55, showfliers=False,
                       medianprops={"color": "black"},
                       boxprops={"color": colour}, whiskerprops={"color": colour},
                       capprops={"color": colour})
            ax.plot(pos + rng.uniform(-0.18, 0.18, values.size), values, "o", ms=3.5,
                    color=colour, alpha=0.7)
    everything = np.concatenate(finite) if finite else np.array([])
    positive = everything[everything > 0]
    if positive.size and positive.max() / positive.min() > 50:
        ax.set_yscale("log")
    top = ax.get_ylim()[1]
    for pos, (_a, _e, _v, seeds), values in zip(positions, groups, finite, strict=True):
        ax.annotate(f"{values.size}/{seeds}", (pos, 1.0), xycoords=("data", "axes fraction"),
                    ha="center", va="bottom", fontsize=8)
    ax.set_ylim(top=top)
    ax.set_xticks(positions)
    ax.set_xticklabels([f"{_label(a)}\n{ENV_LABELS.get(e, e)}" for a, e, _, _ in groups],
                       fontsize=8)
    ax.set_xlim(0.4, len(groups) + 0.6)
    ax.set_ylabel("episodes to a correct policy")
    ax.grid(alpha=0.3, axis="y")
    ax.set_title(f"{title}\n(k/n above each box: seeds that found a correct policy)",
                 fontsize=10, pad=18)
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------- values
def value_figure(lake, panels: dict[str, tuple[np.ndarray, np.ndarray]], title: str) -> Figure:
    """Heatmaps of state values with the policy's action in each non-terminal state as an arrow;
    ``panels[label] = (values (S,), policy (S,))``. Holes are black, the goal is marked G; all
    panels share one colour scale."""
    nrows, ncols = lake.shape
    grid = lake.grid
    terminal = np.isin(grid, ["H", "G"]).ravel()
    live = [np.asarray(v, dtype=float)[~terminal] for v, _ in panels.values()]
    stacked = np.concatenate([x[np.isfinite(x)] for x in live]) if live else np.array([0.0])
    vmin, vmax = (float(stacked.min()), float(stacked.max())) if stacked.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    n = max(1, len(panels))
    side = 3.4 if max(lake.shape) <= 8 else 4.4
    fig = Figure(figsize=(side * n + 1.0, side + 0.8))
    axes = np.atleast_1d(fig.subplots(1, n))
    import matplotlib as mpl

    cmap = mpl.colormaps["viridis"].with_extremes(bad="black")
    image = None
    font = 11 if max(lake.shape) <= 8 else 8
    for ax, (label, (values, policy)) in zip(axes, panels.items(), strict=False):
        v = np.asarray(values, dtype=float).copy()
        v[(grid == "H").ravel()] = np.nan
        image = ax.imshow(v.reshape(nrows, ncols), cmap=cmap, vmin=vmin, vmax=vmax,
                          interpolation="nearest")
        for s in range(nrows * ncols):
            r, c = divmod(s, ncols)
            if grid[r, c] == "G":
                ax.text(c, r, "G", ha="center", va="center", color="white", fontsize=font,
                        fontweight="bold")
            elif grid[r, c] != "H":
                shade = (v[s] - vmin) / (vmax - vmin) if math.isfinite(v[s]) else 0.0
                ax.text(c, r, ARROWS[int(policy[s])], ha="center", va="center", fontsize=font,
                        color="black" if shade > 0.6 else "white")
        ax.set_title(label, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    # Fixed margins (tight or constrained layout would double the drawing time).
    right = 1.0 - 1.15 / fig.get_figwidth()
    fig.subplots_adjust(left=0.2 / fig.get_figwidth(), right=right, bottom=0.04, top=0.84,
                        wspace=0.06)
    if image is not None:
        cax = fig.add_axes((right + 0.1 / fig.get_figwidth(), 0.1, 0.14 / fig.get_figwidth(),
                            0.7))
        fig.colorbar(image, cax=cax, label="state value")
    fig.suptitle(title, fontsize=11)
    return fig


# ---------------------------------------------------------------------------- GIFs
def policy_gif(model, policy, cell: int = 32, fps: float = 4) -> bytes:
    """The robot following ``policy`` from the start (the states of :func:`policy_path`) as GIF
    bytes, one frame per state; the last frame is held three times as long."""
    from PIL import Image

    lake = model.lake
    states = policy_path(model, policy)
    frames = [render.lake_frame(lake, robot=s, cell=cell) for s in states]
    images = [Image.fromarray(np.ascontiguousarray(f[..., :3], dtype=np.uint8)).convert(
        "P", palette=Image.Palette.ADAPTIVE, colors=64, dither=Image.Dither.NONE) for f in frames]
    step = max(10, round(1000 / fps))
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=[step] * (len(images) - 1) + [3 * step], loop=0)
    return buffer.getvalue()


# ---------------------------------------------------------------------------- files
def figure_png(fig: Figure, dpi: int = DPI) -> bytes:
    """A figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def save_figure(fig: Figure, path, dpi: int = DPI) -> bytes:
    """Write ``fig`` as a PNG at ``path`` atomically; returns the bytes written."""
    data = figure_png(fig, dpi)
    atomic_write_bytes(path, data)
    return data
