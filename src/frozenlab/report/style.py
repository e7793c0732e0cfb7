"""The report's look, shared by its figures: the resolution, a colour and a name per algorithm,
fixed layouts for matplotlib figures (margins in inches, titles and axis labels that are not
measured again at each drawing), and the encoding of a figure or a Pillow picture as PNG bytes
(:func:`figure_png`, :func:`image_png`; :func:`save_figure` writes one atomically)."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np

from .._files import atomic_write_bytes
from ..algorithms import LABELS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["DPI", "PNG_LEVEL", "COLOURS", "ENV_LABELS", "algorithm_label", "algorithm_colour",
           "new_figure", "set_margins", "unlabelled", "fixed_title", "text_inches", "figure_png",
           "image_png", "save_figure"]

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


def algorithm_colour(algorithm: str, i: int = 0) -> str:
    """The algorithm's colour (:data:`COLOURS`), else the i-th of matplotlib's cycle past them."""
    return COLOURS.get(algorithm, f"C{(i + 5) % 10}")


def new_figure(**kwargs) -> Figure:
    """A matplotlib figure (no pyplot); matplotlib is imported on first use, so importing
    the report does not load it."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def set_margins(fig: Figure, left: float, right: float, bottom: float, top: float,
             **spacing) -> None:
    """Fixed margins in inches (a tight or constrained layout would draw every figure twice
    to measure its text)."""
    width, height = fig.get_size_inches()
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, **spacing)


def unlabelled(*axes) -> None:
    """Of these axes (``ax.xaxis``, ``ax.yaxis``), those without a label get fixed label
    coordinates: matplotlib then does not measure their tick labels again at each drawing to
    place a label that is empty (a tenth of Figure 11's time; the picture is the same)."""
    for axis in axes:
        if not axis.get_label_text():
            axis.set_label_coords(0.5, 0.5)


def fixed_title(ax, text: str, **kwargs) -> None:
    """An axes title at a fixed height (``y`` given: matplotlib then skips measuring the tick
    labels to lift it, which none of these axes have above them)."""
    ax.set_title(text, y=1.0, **kwargs)


def text_inches(text: str, size: float) -> float:
    """A rough width of ``text`` at ``size`` points (0.55 em a character), for fixed margins
    without measuring the text."""
    return 0.55 * size / 72 * max((len(line) for line in str(text).split("\n")), default=0)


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
