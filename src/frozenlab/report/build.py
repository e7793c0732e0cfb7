"""Building the report (:func:`make_report`, :func:`build_report`): the figures planned
(:mod:`frozenlab.report.plan`) and drawn (:class:`frozenlab.report.drawing.Drawer`), the tables,
the claims, and every file written. ``frozenlab.report`` re-exports its public names; see the
package's docstring."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._files import atomic_write_bytes, jsonable
from .._system import available_cores
from ..calibrate import TargetError, calibrate, shipped_target
from ..rollout import policy_path
from .best import best_settings, best_settings_by_cell, is_grid
from .calibration_file import load_calibration
from .claim_checks import Claim, Evidence
from .claims import check_claims
from .columns import ordered
from .drawing import Drawer
from .fitting import is_builtin_report
from .fitting import section as fitting_section
from .html import FigureEntry, render_html, render_markdown
from .long_episodes import measure as measure_long_episodes
from .long_episodes import section as long_episodes_section
from .plan import plan_figures, sensitivity_figures
from .reference import ALGORITHMS, LAKES, load_reference
from .runs import RunReader
from .sections import Section
from .source import MemorySource, ResultsSource, StoreSource, open_source
from .stable import run_outcomes, sensitivity
from .stable import section as stable_section
from .style import DPI
from .table_data import build_tables
from .tables import table_blocks, table_summaries, tables_csv, tables_markdown, tables_preamble

__all__ = ["build_report", "make_report", "choose_settings", "ReportBuild", "ResultsSource",
           "StoreSource", "MemorySource"]

TITLE = "frozenlab: the ME5406 Frozen Lake study, rerun over many seeds"


@dataclass
class ReportBuild:
    """What :func:`make_report` wrote and computed."""

    out: Path
    html: Path
    markdown: Path
    tables_md: Path
    tables_csv: Path
    claims_json: Path
    measurements_json: Path | None = None
    figures: list[Path] = field(default_factory=list)
    gifs: list[Path] = field(default_factory=list)
    tables: pd.DataFrame | None = None
    claims: list[Claim] = field(default_factory=list)
    summaries: list[str] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)


def build_report(dir, out=None, *, source: ResultsSource | None = None) -> Path:
    """Build the report of the study in ``dir`` under ``out`` (default ``dir/report``) and
    return the path of ``report.html``. A bad ``dir`` (missing, not a study, no finished runs)
    raises ``ValueError``."""
    return make_report(dir, out, source=source).html


def make_report(dir, out=None, *, source: ResultsSource | None = None,
                dpi: int = DPI, workers: int | None = 1,
                recompute_workers: int | None = 1) -> ReportBuild:
    """Build the whole report; see :func:`build_report`. Returns every path written, the tidy
    table, the claims and a one-line summary per table.

    ``workers``: processes that draw the figures and GIFs (:class:`frozenlab.report.drawing.
    Drawer`); None for one per available core. The default, 1, draws them in this process, so
    a script needs no guard; more start the package's worker pool, whose processes import the
    caller's ``__main__`` again, as every start method but fork does: a script that asks for
    more needs the ``if __name__ == "__main__":`` guard. The workers draw while this process
    reads the runs and makes the tables and claims; the files are the same bytes either way.
    Files are written on a thread of their own.

    ``recompute_workers``: processes that train again the runs Figure 11 shows when the store
    keeps only their binned curves and they are long (more than :data:`PARALLEL_STEPS` steps
    in all); None for one per available core, 1 (the default) in this process, the same
    guard needed for more. ``frozenlab report`` and ``frozenlab reproduce`` use every core
    for both."""
    if workers is None:
        workers = available_cores()
    if recompute_workers is None:
        recompute_workers = available_cores()
    if (isinstance(recompute_workers, bool) or not isinstance(recompute_workers, int)
            or recompute_workers < 1):
        raise ValueError(f"recompute_workers: expected an integer >= 1 or None, got "
                         f"{recompute_workers!r}")
    with Drawer(workers, dpi=dpi) as drawer, _Writer() as writer:
        everything, source = open_source(dir, source)
        out = Path(dir) / "report" if out is None else Path(out)
        figures_dir, gifs_dir = out / "figures", out / "gifs"
        figures_dir.mkdir(parents=True, exist_ok=True)
        gifs_dir.mkdir(parents=True, exist_ok=True)
        # A grid study: the tables, the per-run figures and the claims show one setting per
        # (lake, algorithm), the one closest to the report's tables; the sensitivity figures,
        # the best settings and the claims across settings use them all.
        chosen = choose_settings(everything)
        results = everything
        if chosen:
            keep = [chosen.get((lk, alg)) == st for lk, alg, st in
                    zip(everything["lake"], everything["algorithm"], everything["setting"],
                        strict=True)]
            results = everything[np.asarray(keep, dtype=bool)].reset_index(drop=True)
        figures, paths, lake_maps, optimal_paths = plan_figures(results, source, dir,
                                                            drawer.submit, recompute_workers)
        grid_figures = sensitivity_figures(everything, drawer.submit) if chosen else []
        # tables and claims while the figures are drawn
        calibration = (load_calibration() if isinstance(source, StoreSource)
                       and is_builtin_report(dir) else None)
        tables = build_tables(results, calibration=calibration)
        blocks, preamble = table_blocks(tables), tables_preamble(tables)
        tables_md = writer.text(out / "tables.md",
                                tables_markdown(tables, blocks=blocks, preamble=preamble))
        tables_csv_path = writer.text(out / "tables.csv", tables_csv(tables))
        best = best_settings(everything) if chosen else None
        if chosen:  # every run's final greedy path, for the path claims across settings
            runs = RunReader(source, dir, everything)
            runs.prefetch(everything["run_id"][~everything["run_id"].isin(paths)], ("q",))
            for row in everything.to_dict("records"):
                if row["run_id"] not in paths:
                    paths[row["run_id"]] = policy_path(runs.model(row),
                                                               runs.policy(row))
        claims = check_claims(Evidence(results, paths, lake_maps, optimal_paths,
                                       all_results=everything if chosen else None))
        claims_json = writer.text(
            out / "claims.json", json.dumps([c.to_dict() for c in claims], indent=2) + "\n")
        sections = measured_sections(results, source, dir, calibration)
        measurements_json = writer.text(
            out / "measurements.json",
            json.dumps(jsonable({s.key: s.data for s in sections}), indent=2) + "\n")

        entries: list[FigureEntry] = []
        written_figures, written_gifs = [], []
        gif_at = next((i for i, f in enumerate(figures) if f.mime == "image/gif"), len(figures))
        for fig in figures[:gif_at] + grid_figures + figures[gif_at:]:
            assert fig.job is not None, fig.path  # every planned figure has its job
            data = fig.job.result()[fig.index]
            target = out / fig.path
            writer.write(target, data)
            (written_gifs if fig.mime == "image/gif" else written_figures).append(target)
            entries.append(FigureEntry(fig.section, fig.title, fig.path, data, fig.mime,
                                       fig.caption))
        drawer.close()

        # the report
        markdown, html = _write_report(writer, out, dir, results, everything, chosen, tables,
                                       claims, entries, blocks, preamble, best, sections)
    return ReportBuild(out=out, html=html, markdown=markdown, tables_md=tables_md,
                       tables_csv=tables_csv_path, claims_json=claims_json,
                       measurements_json=measurements_json,
                       figures=written_figures, gifs=written_gifs, tables=tables,
                       claims=claims, summaries=table_summaries(tables), sections=sections)


def measured_sections(results: pd.DataFrame, source: ResultsSource, dir,
                      calibration: dict | None = None) -> list[Section]:
    """The report's measured sections, in order, those that have something to show: the long
    episodes (:mod:`.long_episodes`: the cells whose training cut episodes), the episode
    number's sensitivity to its window and level (:mod:`.stable`: runs with stored traces) and,
    for the built-in ``report`` study only (:func:`.fitting.is_builtin_report`), the fitting's
    checks from the shipped calibration file (:mod:`.fitting`; ``calibration``, None when it is
    absent or the study is another)."""
    found = [long_episodes_section(measure_long_episodes(results, source, dir)),
             stable_section(sensitivity(results, run_outcomes(results, source, dir)))]
    if calibration is not None:
        found.append(fitting_section(calibration))
    return [s for s in found if s is not None]


def _write_report(writer, out, dir, results, everything, chosen, tables, claims, entries,
                  blocks, preamble, best, sections) -> tuple[Path, Path]:
    """report.md and report.html."""
    algorithms = ordered(results["algorithm"], ALGORITHMS)
    lakes = ordered(results["lake"], LAKES)
    seeds = results.groupby(["algorithm", "lake", "environment"]).size()
    per_cell = (f"{seeds.min()}" if seeds.min() == seeds.max()
                else f"{seeds.min()} to {seeds.max()}")
    n_envs = results["environment"].nunique()
    intro = [
        f"{len(results)} finished runs from {str(dir)!r}: {len(algorithms)} algorithm"
        f"{'s' if len(algorithms) != 1 else ''} × {len(lakes)} lake"
        f"{'s' if len(lakes) != 1 else ''} × {n_envs} environment"
        f"{'s' if n_envs != 1 else ''}, {per_cell} seeds per cell.",
        "Each table cell shows our mean over seeds with its 95% bootstrap interval, beside the "
        f"report's single-run number ({load_reference()['source']}).",
    ]
    if chosen:
        n_settings = everything.groupby(["lake", "algorithm"])["setting"].nunique()
        intro.insert(1, (
            f"A grid study: {len(everything)} runs in all, {n_settings.min()} to "
            f"{n_settings.max()} settings per lake and algorithm. The tables, the per-run "
            "figures and the claims show, for each lake and algorithm, one setting, the one "
            "closest to the report's tables (the distance of `frozenlab calibrate`; for a lake "
            "or algorithm the report lacks, the setting that most often finds a correct policy, "
            "then reaches the goal most often). The best settings, the sensitivity figures and "
            "the claims across settings use every setting."))
    parts = {"title": TITLE, "intro": intro, "tables": tables, "claims": claims,
             "figures": entries, "blocks": blocks, "preamble": preamble, "best": best,
             "sections": sections}
    return (writer.text(out / "report.md", render_markdown(**parts)),
            writer.text(out / "report.html", render_html(**parts)))


class _Writer:
    """Writes files atomically (``_files.atomic_write_bytes``) one after another on a thread
    of its own, so their fsyncs overlap the drawing; leaving the ``with`` block waits for them
    and raises the first error."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(1, thread_name_prefix="frozenlab-report-writer")
        self._pending: list = []

    def write(self, path: Path, data: bytes) -> Path:
        self._pending.append(self._pool.submit(atomic_write_bytes, path, data))
        return Path(path)

    def text(self, path: Path, text: str) -> Path:
        return self.write(path, text.encode("utf-8"))

    def __enter__(self) -> _Writer:
        return self

    def __exit__(self, exc_type, *_) -> None:
        self._pool.shutdown(wait=True, cancel_futures=exc_type is not None)
        if exc_type is None:
            for future in self._pending:
                future.result()


def choose_settings(results: pd.DataFrame) -> dict[tuple[str, str], str]:
    """For a grid study (some (lake, algorithm) with more than one setting), the setting the
    report shows for each (lake, algorithm): the one closest to the report's tables
    (:func:`frozenlab.calibrate.calibrate` with the shipped target) where the report has that
    lake and algorithm, else its best setting by the claims' rule
    (:func:`frozenlab.report.best.best_settings_by_cell`: the highest share of seeds that
    found a correct policy over the environments, then the highest mean ratio of reaching, then
    the first in grid order). Empty for a study with one setting per (lake, algorithm)."""
    if not is_grid(results):
        return {}
    chosen: dict[tuple[str, str], str] = {}
    try:
        for choice in calibrate(results, shipped_target()).choices:
            if choice.setting is not None:
                chosen[choice.lake, choice.algorithm] = choice.setting
    except TargetError:
        pass  # none of the report's (lake, algorithm) pairs is in the study
    for cell, best in best_settings_by_cell(results).items():
        chosen.setdefault(cell, best)
    return chosen
