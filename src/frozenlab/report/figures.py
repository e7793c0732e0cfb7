"""The report's figures in one namespace, for readers that want them all: the public names of
:mod:`~frozenlab.report.plots` (matplotlib figures of runs), :mod:`~frozenlab.report.grid_plots`
(a grid study's figures), :mod:`~frozenlab.report.pictures` (Pillow pictures of the lake and
GIFs), :mod:`~frozenlab.report.style` (the look, PNG encoding) and
:mod:`~frozenlab.report.drawing` (jobs, the drawing pool), and :func:`policy_path`
(:func:`frozenlab.rollout.policy_path`, the paths the pictures show). Nothing is defined here.
"""

from __future__ import annotations

from ..rollout import policy_path
from .drawing import BUILDERS, KINDS, PRELOAD, Drawer, render_job
from .grid_plots import EPS_STYLES, heatmap_figure, sensitivity_figure
from .pictures import (
    colour_bar_ticks,
    path_gif,
    paths_figure,
    paths_layout,
    policy_gif,
    value_figure,
)
from .plots import (
    Figure11,
    band,
    episodes_distribution_figure,
    figure11,
    learning_curves_figure,
    moving_ratio,
)
from .style import (
    COLOURS,
    DPI,
    ENV_LABELS,
    PNG_LEVEL,
    algorithm_colour,
    algorithm_label,
    figure_png,
    image_png,
    save_figure,
)

__all__ = [
    "BUILDERS", "COLOURS", "DPI", "ENV_LABELS", "EPS_STYLES", "KINDS", "PNG_LEVEL", "PRELOAD",
    "Drawer", "Figure11", "algorithm_colour", "algorithm_label", "band", "colour_bar_ticks",
    "episodes_distribution_figure", "figure11", "figure_png", "heatmap_figure", "image_png",
    "learning_curves_figure", "moving_ratio", "path_gif", "paths_figure", "paths_layout",
    "policy_gif", "policy_path", "render_job", "save_figure", "sensitivity_figure",
    "value_figure",
]
