"""Drawing the report's figures as jobs: :func:`render_job` turns plain data (arrays, lakes,
strings) into PNG or GIF bytes, so a job gives the same bytes in whichever process draws it;
:class:`Drawer` runs the jobs in this process or on the package's worker pool
(:func:`frozenlab._pool.process_pool`)."""

from __future__ import annotations

from concurrent.futures import Future

from .._pool import process_pool
from .grid_plots import heatmap_figure, sensitivity_figure
from .pictures import path_gif, paths_figure, value_figure
from .plots import (
    Figure11,
    episodes_distribution_figure,
    learning_curves_figure,
    rank_histogram_figure,
)
from .style import DPI, figure_png, image_png

__all__ = ["BUILDERS", "KINDS", "PRELOAD", "render_job", "Drawer"]

#: What a job may draw: a kind name for each figure function (and ``"gif"``, ``"figure11"``).
BUILDERS = {"curves": learning_curves_figure,
            "episodes": episodes_distribution_figure,
            "sensitivity": sensitivity_figure, "heatmap": heatmap_figure,
            "pit": rank_histogram_figure}

#: Every kind of job :func:`render_job` draws.
KINDS = (*BUILDERS, "figure11", "paths", "values", "gif")


def render_job(kind: str, args: dict, dpi: int = DPI) -> list[bytes]:
    """Figures of the report as encoded bytes: ``[PNG of BUILDERS[kind](**args)]``; for
    ``kind="paths"`` the PNG of :func:`paths_figure` (a Pillow picture) at ``dpi``; for
    ``kind="gif"`` ``[path_gif(**args)]``; for ``kind="figure11"`` one PNG of Figure 11 per
    item of ``args["runs"]`` (``trace`` and ``title``), drawn in turn on one
    :class:`Figure11` the job holds (nothing outlives a job). A pure function of its arguments
    (plain arrays, lakes and strings), so it gives the same bytes in this process or in a
    worker."""
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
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
        # the pool starts its workers from a thread of its own: the first one waits (about a
        # second) for the fork server to import what a job needs, and the caller reads its
        # runs meanwhile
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
