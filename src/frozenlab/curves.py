"""One run's learning curves as a figure (``frozenlab train --curves FILE.png``): three panels
against the episode number, from the run's trace:

1. the shares of episodes that reached the goal and fell into a hole (and were cut, if any
   were) in a trailing window of episodes;
2. the mean episode length (moves) in the same window;
3. the greedy check after each episode: on a deterministic lake the greedy policy's path length
   to the goal (a gap where it does not reach it) beside the shortest path; on a stochastic
   one its exact success probability beside the optimum and the band within which it counts as
   correct (``metrics.CORRECT_TOLERANCE``). A vertical line marks ``episodes_to_correct``.

:func:`curves_data` computes what is drawn (plain arrays, tested against a hand computation);
:func:`curves_figure` draws it with the report's look (:mod:`frozenlab.report.style`, whose
:func:`~frozenlab.report.plots.moving_ratio` it uses); :func:`write_curves` writes the PNG
atomically. matplotlib is imported when a figure is made.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import metrics
from .model import CONTINUE, FAIL, GOAL

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .training import TrainingResult

__all__ = ["curves_window", "curves_points", "curves_data", "curves_figure", "write_curves"]

#: Episodes shown at most: the curves are read at these many points spread over the run.
POINTS = 600


def curves_window(episodes: int) -> int:
    """The trailing window of the moving shares and means: ``metrics.STABLE_WINDOW`` (100)
    episodes, or 1/200 of the run if that is more (a 10⁶-episode run: 5000), at most the
    run."""
    return max(1, min(episodes, max(metrics.STABLE_WINDOW, math.ceil(episodes / 200))))


def curves_points(episodes: int, points: int = POINTS) -> np.ndarray:
    """The 0-based episodes the curves are read at: all of a short run, else ``points`` spread
    evenly over it, the first and the last included."""
    if episodes <= points:
        return np.arange(episodes)
    return np.unique(np.linspace(0, episodes - 1, points).round().astype(np.int64))


def curves_data(result: TrainingResult) -> dict:
    """What :func:`curves_figure` draws: ``episode`` (1-based, at :func:`curves_points`),
    ``window``, ``reaching``, ``falling``, ``cut`` (None when no episode was cut) and
    ``length`` (trailing-window shares and mean), ``greedy`` (the check after each shown
    episode: path length with NaN where the walk does not reach the goal, or success
    probability), ``greedy_kind`` (``"path length"`` or ``"success probability"``),
    ``reference`` (the shortest path or the optimal success probability) and
    ``episodes_to_correct``."""
    from .report.plots import moving_ratio

    n = result.episodes
    at = curves_points(n)
    window = curves_window(n)
    outcomes = np.asarray(result.outcomes)
    cut = outcomes == CONTINUE
    summary = result.summary()
    if result.greedy_success is None:
        lengths = np.asarray(result.greedy_lengths, dtype=float)[at]
        greedy = np.where(lengths >= 0, lengths, np.nan)
        kind, reference = "path length", summary["shortest_path_length"]
    else:
        greedy = np.asarray(result.greedy_success, dtype=float)[at]
        kind, reference = "success probability", summary["optimal_success_probability"]
    return {
        "episode": at + 1, "window": window,
        "reaching": moving_ratio(outcomes == GOAL, window, at=at),
        "falling": moving_ratio(outcomes == FAIL, window, at=at),
        "cut": moving_ratio(cut, window, at=at) if cut.any() else None,
        "length": moving_ratio(np.asarray(result.lengths, dtype=float), window, at=at),
        "greedy": greedy, "greedy_kind": kind, "reference": reference,
        "episodes_to_correct": summary["episodes_to_correct"],
    }


def curves_figure(result: TrainingResult) -> Figure:
    """The three panels of :func:`curves_data` for ``result``, one episode axis."""
    from .algorithms import LABELS
    from .report.style import algorithm_colour, fixed_title, new_figure, set_margins, unlabelled

    data = curves_data(result)
    x, window = data["episode"], data["window"]
    fig = new_figure(figsize=(9, 8))
    ax_out, ax_len, ax_greedy = fig.subplots(3, 1, sharex=True)
    ax_out.plot(x, data["reaching"], color="C2", lw=1.4, label="reached the goal")
    ax_out.plot(x, data["falling"], color="C3", lw=1.4, label="fell into a hole")
    if data["cut"] is not None:
        ax_out.plot(x, data["cut"], color="C7", lw=1.2, label="cut (step limit)")
    ax_out.set_ylim(-0.02, 1.02)
    ax_out.legend(fontsize=8, loc="center right")
    fixed_title(ax_out, f"share of episodes (trailing window of {window:,})", fontsize=10)
    ax_len.plot(x, data["length"], color="C0", lw=1.4)
    fixed_title(ax_len, f"mean episode length, moves (trailing window of {window:,})",
                fontsize=10)
    colour = algorithm_colour(result.algorithm)
    if data["greedy_kind"] == "path length":
        greedy = data["greedy"]
        top = 1.15 * max(np.nanmax(greedy) if np.isfinite(greedy).any() else 1.0,
                         data["reference"] or 1.0)
        ax_greedy.fill_between(x, 0, top, where=np.isnan(greedy), color="C3", alpha=0.12, lw=0,
                               step="mid", label="does not reach the goal")
        if data["reference"] is not None:
            ax_greedy.axhline(data["reference"], color="black", ls="--", lw=1,
                              label=f"shortest path ({data['reference']} moves)")
        ax_greedy.plot(x, greedy, color=colour, lw=2, label="greedy path", zorder=3)
        ax_greedy.set_ylim(0, top)
        title = "greedy policy after each episode: moves to the goal"
    else:
        ax_greedy.plot(x, data["greedy"], color=colour, lw=1.4, label="greedy policy")
        optimum = data["reference"]
        ax_greedy.axhline(optimum, color="black", ls="--", lw=1, label=f"optimum ({optimum:.4g})")
        ax_greedy.axhspan(optimum - metrics.CORRECT_TOLERANCE, optimum, color="black",
                          alpha=0.08, lw=0, label="correct")
        ax_greedy.set_ylim(-0.02, 1.02)
        title = "greedy policy after each episode: exact success probability"
    if data["episodes_to_correct"] is not None:
        ax_greedy.axvline(data["episodes_to_correct"], color="grey", ls=":", lw=1,
                          label=f"correct from episode {data['episodes_to_correct']:,}")
    ax_greedy.legend(fontsize=8, loc="lower right")
    fixed_title(ax_greedy, title, fontsize=10)
    ax_greedy.set_xlabel("episode")
    for ax in (ax_out, ax_len, ax_greedy):
        ax.grid(alpha=0.3)
        unlabelled(ax.xaxis, ax.yaxis)
    cfg = result.config
    fig.suptitle(f"{LABELS[result.algorithm]} on {result.model.name}: {result.episodes:,} "
                 f"episodes, seed {cfg['seed']}", fontsize=11)
    set_margins(fig, 0.7, 0.25, 0.55, 0.6, hspace=0.3)
    return fig


def write_curves(result: TrainingResult, path) -> bytes:
    """Draw :func:`curves_figure` into the PNG file ``path`` (atomically); the bytes written."""
    from .report.style import save_figure

    return save_figure(curves_figure(result), path)
