"""Building the report (:func:`make_report`, :func:`build_report`): reading a study's runs,
handing the drawing to :class:`frozenlab.report.figures.Drawer`, the tables, the claims, the
files. ``frozenlab.report`` re-exports its public names; see the package's docstring."""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .._files import atomic_write_bytes
from .._system import available_cores
from ..defaults import GAMMA
from ..metrics import greedy_correct
from . import figures as fig_mod
from .claims import Claim, Evidence, best_settings_by_cell, check_claims
from .html import FigureEntry, render_html, render_markdown
from .reference import ALGORITHMS, ENVIRONMENTS, LAKES, load_reference
from .sensitivity import SECTION as SENSITIVITY_SECTION
from .sensitivity import plan as sensitivity_plan
from .source import MemorySource, ResultsSource, StoreSource, open_source
from .tables import (
    best_settings,
    build_tables,
    is_grid,
    ordered,
    table_blocks,
    table_summaries,
    tables_csv,
    tables_markdown,
)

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
    figures: list[Path] = field(default_factory=list)
    gifs: list[Path] = field(default_factory=list)
    tables: pd.DataFrame | None = None
    claims: list[Claim] = field(default_factory=list)
    summaries: list[str] = field(default_factory=list)


def build_report(dir, out=None, *, source: ResultsSource | None = None) -> Path:
    """Build the report of the study in ``dir`` under ``out`` (default ``dir/report``) and
    return the path of ``report.html``. A bad ``dir`` (missing, not a study, no finished runs)
    raises ``ValueError``."""
    return make_report(dir, out, source=source).html


# ---------------------------------------------------------------------------- helpers
def _safe(*parts) -> str:
    """A file-name stem from lake, algorithm and environment names (a study may name an
    environment ``slippery[slip=0.1]``)."""
    return "_".join(re.sub(r"[^A-Za-z0-9_.-]+", "-", str(p)).strip("-") or "x" for p in parts)


def _representative(rows: pd.DataFrame) -> pd.Series:
    """The median seed by ratio of reaching (the lower of the two middle ones; ties by seed)."""
    ranked = rows.sort_values(["ratio_reaching", "seed"], kind="stable")
    return ranked.iloc[(len(ranked) - 1) // 2]


def _gamma(rows: pd.DataFrame) -> float:
    if "gamma" in rows.columns:
        g = pd.to_numeric(rows["gamma"], errors="coerce").dropna()
        if len(g):
            return float(g.iloc[0])
    return GAMMA


def _correct(greedy_length: np.ndarray, greedy_success: np.ndarray | None, row) -> np.ndarray:
    """After each episode: is the greedy policy correct (:func:`frozenlab.metrics.
    greedy_correct`, against the run's optimal success probability, as its summary is)?"""
    optimum = row.get("optimal_success_probability")
    optimum = 1.0 if optimum is None or not math.isfinite(float(optimum)) else float(optimum)
    return greedy_correct(greedy_length, greedy_success, optimum)


def _correct_curve(trace: pd.DataFrame, row) -> np.ndarray:
    """:func:`_correct` of a trace table (whose ``greedy_success`` is all NaN, or absent, for a
    deterministic run: it has none)."""
    success = (trace["greedy_success"].to_numpy() if "greedy_success" in trace.columns
               else None)
    if success is not None and np.isnan(success).all():
        success = None
    return _correct(trace["greedy_length"].to_numpy(), success, row)


def _bin_shares(arrays: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Episodes per bin and the share of them counted in ``curve.<name>`` of a run's stored
    curves (the arithmetic of ``store.load_curves``)."""
    end = arrays["curve.episode"].astype(np.int32)
    counts = np.diff(np.concatenate([[0], end])).astype(np.int32)
    return counts, arrays[f"curve.{name}"] / counts.astype(np.float64)


#: What the report reads of every run (its final Q table, and what its learning curves need),
#: and of each cell's representative run (Figure 11's columns), where the source reads many
#: runs at once (``load_arrays``).
_RUN_COLUMNS = ("q", "trace.outcome", "trace.greedy_length", "trace.greedy_success",
                "curve.episode", "curve.reached", "curve.correct")
_FIG11_COLUMNS = ("trace.outcome", "trace.length", "trace.return")
#: Figure 11's runs whose trace the store does not keep are trained again on every core when
#: they take more steps than this in all (about 1.5 s on one core here), else in this process
#: (starting a worker takes about 2 s).
_PARALLEL_STEPS = 10**8


class _Runs:
    """Per-run reads with the model cached per (lake, environment, slip). Where the source
    offers ``load_arrays`` (many runs' stored arrays in one read per file), :meth:`prefetch`
    reads them first and the other reads use them; else each read asks the source."""

    def __init__(self, source, directory, results):
        self.source, self.directory, self.results = source, directory, results
        self._models = {}
        self._arrays: dict[str, dict] = {}
        self._batched = getattr(source, "load_arrays", None)
        self._recomputing = None  # (run ids to come, the iterator of recompute_traces)
        self._recomputed: dict[str, dict] = {}

    def prefetch(self, run_ids, columns, extra: dict | None = None) -> None:
        """Read ``columns`` of these runs, and ``extra[id]`` of some, at once (if the source
        can)."""
        if self._batched is None:
            return
        for rid, arrays in self._batched(self.directory, list(run_ids), columns,
                                         extra).items():
            self._arrays.setdefault(rid, {}).update(arrays)

    def _read(self, rid, *columns) -> dict | None:
        arrays = self._arrays.get(rid)
        if arrays is not None and all(c in arrays for c in columns):
            return arrays
        return None

    def model(self, row):
        key = (row["lake"], row["environment"], row.get("slip", 0.0))
        if key not in self._models:
            self._models[key] = self.source.run_model(self.directory, row["run_id"])
        return self._models[key]

    def q(self, row) -> np.ndarray:
        arrays = self._read(row["run_id"], "q")
        if arrays is not None:
            return arrays["q"]
        return self.source.load_q(self.directory, row["run_id"])

    def policy(self, row) -> np.ndarray:
        return self.model(row).greedy_policy(self.q(row))

    def recompute(self, rows, workers: int) -> None:
        """Start training again, in this order, those of ``rows`` whose trace the store does not
        keep (where the source can: ``recompute_traces``), on ``workers`` processes if they
        take more than :data:`_PARALLEL_STEPS` steps in all; :meth:`figure11_trace` takes them
        as they come. Call after :meth:`prefetch` of ``trace.outcome``."""
        recompute = getattr(self.source, "recompute_traces", None)
        todo = [row for row in rows if (arrays := self._read(row["run_id"], "trace.outcome"))
                is not None and arrays["trace.outcome"] is None]
        if recompute is None or not todo:
            return
        steps = pd.to_numeric(pd.Series([row.get("steps") for row in todo]),
                              errors="coerce").fillna(0).sum()
        ids = [str(row["run_id"]) for row in todo]
        self._recomputing = (set(ids), recompute(self.directory, ids,
                                                 workers if steps > _PARALLEL_STEPS else 1))

    def close(self) -> None:
        """Stop a recomputation still running (its workers end at once)."""
        if self._recomputing is not None:
            self._recomputing[1].close()
            self._recomputing = None

    def _recomputed_trace(self, rid: str) -> dict | None:
        if self._recomputing is None or rid not in self._recomputing[0]:
            return None
        waiting, iterator = self._recomputing
        while rid not in self._recomputed:
            got, arrays = next(iterator)
            self._recomputed[got] = arrays
        waiting.discard(rid)
        if not waiting:  # the last one: the iterator ends, and its workers with it
            for _ in iterator:
                pass
            self._recomputing = None
        return self._recomputed.pop(rid)

    def figure11_trace(self, row) -> dict[str, np.ndarray]:
        """The columns Figure 11 draws (``episode``, ``outcome``, ``length``, ``return``), as
        plain arrays (cheap to send to a worker); a trace the store does not keep is
        recomputed (:meth:`recompute`, or by the source's ``load_trace``)."""
        arrays = self._read(row["run_id"], *_FIG11_COLUMNS)
        if arrays is not None and arrays["trace.outcome"] is not None:
            n = len(arrays["trace.outcome"])  # copies: views would keep whole files' columns
            return {"episode": np.arange(1, n + 1, dtype=np.int32),
                    **{name: np.array(arrays[f"trace.{name}"]) for name in ("outcome", "length",
                                                                            "return")}}
        recomputed = self._recomputed_trace(str(row["run_id"]))
        if recomputed is not None:
            n = len(recomputed["outcome"])
            return {"episode": np.arange(1, n + 1, dtype=np.int32),
                    **{name: recomputed[name] for name in ("outcome", "length", "return")}}
        trace = self.source.load_trace(self.directory, row["run_id"])
        return {name: trace[name].to_numpy() for name in ("episode", "outcome", "length",
                                                           "return")}

    def curves(self, row) -> tuple[np.ndarray, np.ndarray]:
        """Per episode: reached the goal, greedy policy correct. From the trace; for a run
        stored as binned curves, each episode gets its bin's shares (so a trailing window of
        whole bins gives exactly the windowed ratio at the bins' ends)."""
        arrays = self._read(row["run_id"], *_RUN_COLUMNS[1:])
        if arrays is not None:
            if arrays["trace.outcome"] is not None:
                return (arrays["trace.outcome"] == 1,
                        _correct(arrays["trace.greedy_length"], arrays["trace.greedy_success"],
                                 row))
            counts, reached = _bin_shares(arrays, "reached")
            _counts, correct = _bin_shares(arrays, "correct")
            return np.repeat(reached, counts), np.repeat(correct, counts)
        binned = getattr(self.source, "binned_curves", None)
        bins = binned(self.directory, row["run_id"]) if binned is not None else None
        if bins is not None:
            counts = bins["episodes"].to_numpy()
            return (np.repeat(bins["reached"].to_numpy(), counts),
                    np.repeat(bins["correct"].to_numpy(), counts))
        t = self.source.load_trace(self.directory, row["run_id"])
        return t["outcome"].to_numpy() == 1, _correct_curve(t, row)


# ---------------------------------------------------------------------------- the build
@dataclass
class _Figure:
    """A figure of the report: where it goes, and the job (with its place in the job's output)
    that draws it."""

    section: str
    title: str
    path: str  # relative to the report directory, with forward slashes
    mime: str = "image/png"
    caption: str = ""
    job: object = None
    index: int = 0


def make_report(dir, out=None, *, source: ResultsSource | None = None,
                dpi: int = fig_mod.DPI, workers: int | None = 1,
                recompute_workers: int | None = 1) -> ReportBuild:
    """Build the whole report; see :func:`build_report`. Returns every path written, the tidy
    table, the claims and a one-line summary per table.

    ``workers``: processes that draw the figures and GIFs (:class:`frozenlab.report.figures.
    Drawer`); None for one per available core. The default, 1, draws them in this process, so
    a script needs no guard; more start the package's worker pool, whose processes import the
    caller's ``__main__`` again, as every start method but fork does: a script that asks for
    more needs the ``if __name__ == "__main__":`` guard. The workers draw while this process
    reads the runs and makes the tables and claims; the files are the same bytes either way.
    Files are written on a thread of their own.

    ``recompute_workers``: processes that train again the runs Figure 11 shows when the store
    keeps only their binned curves and they are long (more than :data:`_PARALLEL_STEPS` steps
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
    with fig_mod.Drawer(workers, dpi=dpi) as drawer, _Writer() as writer:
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
        figures, paths, lake_maps, optimal_paths = _collect(results, source, dir,
                                                            drawer.submit, recompute_workers)
        grid_figures = _sensitivity(everything, drawer.submit) if chosen else []
        # tables and claims while the figures are drawn
        tables = build_tables(results)
        blocks = table_blocks(tables)
        tables_md = writer.text(out / "tables.md", tables_markdown(tables, blocks=blocks))
        tables_csv_path = writer.text(out / "tables.csv", tables_csv(tables))
        best = best_settings(everything) if chosen else None
        if chosen:  # every run's final greedy path, for the path claims across settings
            runs = _Runs(source, dir, everything)
            runs.prefetch(everything["run_id"][~everything["run_id"].isin(paths)], ("q",))
            for row in everything.to_dict("records"):
                if row["run_id"] not in paths:
                    paths[row["run_id"]] = fig_mod.policy_path(runs.model(row),
                                                               runs.policy(row))
        claims = check_claims(Evidence(results, paths, lake_maps, optimal_paths,
                                       all_results=everything if chosen else None))
        claims_json = writer.text(
            out / "claims.json", json.dumps([c.to_dict() for c in claims], indent=2) + "\n")

        entries: list[FigureEntry] = []
        written_figures, written_gifs = [], []
        done: dict[int, list[bytes]] = {}
        gif_at = next((i for i, f in enumerate(figures) if f.mime == "image/gif"), len(figures))
        for fig in figures[:gif_at] + grid_figures + figures[gif_at:]:
            key = id(fig.job)
            if key not in done:
                done[key] = fig.job.result()
            data = done[key][fig.index]
            target = out / fig.path
            writer.write(target, data)
            (written_gifs if fig.mime == "image/gif" else written_figures).append(target)
            entries.append(FigureEntry(fig.section, fig.title, fig.path, data, fig.mime,
                                       fig.caption))
        del done
        drawer.close()

        # the report
        markdown, html = _write_report(writer, out, dir, results, everything, chosen, tables,
                                       claims, entries, blocks, best)
    return ReportBuild(out=out, html=html, markdown=markdown, tables_md=tables_md,
                       tables_csv=tables_csv_path, claims_json=claims_json,
                       figures=written_figures, gifs=written_gifs, tables=tables,
                       claims=claims, summaries=table_summaries(tables))


def _write_report(writer, out, dir, results, everything, chosen, tables, claims, entries,
                  blocks, best) -> tuple[Path, Path]:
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
             "figures": entries, "blocks": blocks, "best": best}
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


#: A rough guess at each job's drawing time (seconds on one core, for the built-in study),
#: used only to start the long ones first.
_COST = {"figure11": 0.12, "curves": 0.2, "values": 0.04, "paths": 0.05, "episodes": 0.1,
         "gif": 0.01, "sensitivity": 0.2, "heatmap": 0.13}


def choose_settings(results: pd.DataFrame) -> dict[tuple[str, str], str]:
    """For a grid study (some (lake, algorithm) with more than one setting), the setting the
    report shows for each (lake, algorithm): the one closest to the report's tables
    (:func:`frozenlab.calibrate.calibrate` with the shipped target) where the report has that
    lake and algorithm, else its best setting by the claims' rule
    (:func:`frozenlab.report.claims.best_settings_by_cell`: the highest share of seeds that
    found a correct policy over the environments, then the highest mean ratio of reaching, then
    the first in grid order). Empty for a study with one setting per (lake, algorithm)."""
    if not is_grid(results):
        return {}
    from ..calibrate import TargetError, calibrate, shipped_target

    chosen: dict[tuple[str, str], str] = {}
    try:
        for choice in calibrate(results, shipped_target()).choices:
            chosen[choice.lake, choice.algorithm] = choice.setting
    except TargetError:
        pass  # none of the report's (lake, algorithm) pairs is in the study
    for cell, best in best_settings_by_cell(results).items():
        chosen.setdefault(cell, best)
    return chosen


def _sensitivity(results: pd.DataFrame, submit) -> list[_Figure]:
    """The sensitivity figures and heatmaps of a grid study, handed to the workers."""
    figures = []
    for job in sensitivity_plan(results):
        fig = _Figure(SENSITIVITY_SECTION, job.title, f"figures/{job.file}", caption=job.caption)
        fig.job = submit(job.kind, job.args)
        figures.append(fig)
    return figures
#: Figure 11s drawn by one job: the first costs about twice the others (it makes the axes and
#: ticks), and a study with many cells still spreads them over the workers.
_FIG11_JOB = 9


def _collect(results: pd.DataFrame, source: ResultsSource, dir, submit,
             recompute_workers: int = 1):
    """Read what every figure shows and hand the drawing jobs to ``submit(kind, args)``.
    Returns the figures in the report's order, every run's final greedy path, the lakes and an
    optimal path per lake (for the claims).

    The runs' arrays are read in three passes over the store's files (where the source can:
    ``load_arrays``), each followed by the jobs it allows, so the workers draw from the start
    while this process reads: the Q tables (small) for the paths, value functions and GIFs;
    then what the Figure 11s need, the longest jobs, which show only each cell's
    representative run (trained again on ``recompute_workers`` processes where the store
    keeps only binned curves, see :meth:`_Runs.recompute`); then what the learning curves
    need. Within a pass the lake with the longest runs goes first, and its longest jobs."""
    from ..planning import value_iteration

    runs = _Runs(source, dir, results)
    grouped = results.groupby(["lake", "environment", "algorithm"], sort=False)
    cells = {key: rows for key, rows in grouped}
    positions = grouped.indices  # each cell's rows, as positions in results
    representatives = {key: _representative(rows) for key, rows in cells.items()}
    algorithms = ordered(results["algorithm"], ALGORITHMS)
    lakes = ordered(results["lake"], LAKES)
    episodes = (pd.to_numeric(results["episodes"], errors="coerce").fillna(0)
                if "episodes" in results.columns else pd.Series(0, index=results.index))
    work = episodes.groupby(results["lake"].astype(str)).sum()
    by_work = sorted(lakes, key=lambda lk: -float(work.get(lk, 0)))
    envs_of = {lake: ordered(results.loc[results["lake"] == lake, "environment"], ENVIRONMENTS)
               for lake in lakes}
    records = results.to_dict("records")
    paths: dict[str, list[int]] = {}
    lake_maps, optimal_paths = {}, {}
    shown: dict[tuple, _Figure] = {}  # (kind, lake, env[, algorithm]) -> figure

    def cell_algorithms(lake, env) -> list:
        return [a for a in algorithms if (lake, env, a) in cells]

    def where(lake, env, algorithm) -> str:
        return f"{fig_mod.algorithm_label(algorithm)}, {lake} lake, {env} environment"

    def hand_out(jobs: list[tuple[float, str, dict, list[_Figure]]]) -> None:
        for _cost, kind, args, drawn in sorted(jobs, key=lambda job: -job[0]):
            handle = submit(kind, args)
            for fig in drawn:
                fig.job = handle

    def add(jobs, key, section, name, kind, args, title, caption="") -> None:
        fig = shown[key] = _Figure(section, title, f"figures/{name}", caption=caption)
        jobs.append((_COST[kind], kind, args, [fig]))

    # 1. the Q tables: every run's final greedy path (the path claims read them), the paths,
    # value functions and GIFs
    runs.prefetch(results["run_id"], ("q",))
    for lake in by_work:
        jobs: list[tuple[float, str, dict, list[_Figure]]] = []
        for env in envs_of[lake]:
            algs = cell_algorithms(lake, env)
            model = runs.model(cells[lake, env, algs[0]].iloc[0])
            lake_map = model.lake
            lake_maps.setdefault(lake, lake_map)
            gamma = _gamma(results[(results["lake"] == lake) & (results["environment"] == env)])
            solution = value_iteration(model, gamma)
            optimal_path = fig_mod.policy_path(model, solution.policy)
            optimal_paths.setdefault(lake, optimal_path)
            path_panels, value_panels = {}, {"optimal V* (value iteration)":
                                             (solution.v, solution.policy)}
            for algorithm in algs:
                for i in positions[lake, env, algorithm]:
                    row = records[i]
                    paths[row["run_id"]] = fig_mod.policy_path(runs.model(row), runs.policy(row))
                rep = representatives[lake, env, algorithm]
                seed = int(rep["seed"])
                label = fig_mod.algorithm_label(algorithm)
                rep_model = runs.model(rep)
                q = runs.q(rep)
                learned_v = rep_model.offered_q(q).max(axis=1)
                learned_v[rep_model.terminal] = 0.0
                value_panels[f"{label}, seed {seed}: max_a Q"] = (learned_v, runs.policy(rep))
                path_panels[f"{label} (seed {seed})"] = paths[rep["run_id"]]
                # the GIF of the final policy
                size = 48 if max(lake_map.shape) <= 8 else 32
                gif = shown["gif", lake, env, algorithm] = _Figure(
                    "GIFs of the final policies", f"{where(lake, env, algorithm)}, seed {seed}",
                    f"gifs/{_safe(algorithm, lake, env)}.gif", mime="image/gif")
                jobs.append((_COST["gif"], "gif", {"lake": lake_map,
                                                   "states": paths[rep["run_id"]],
                                                   "cell": size}, [gif]))
            path_panels["optimal (value iteration)"] = optimal_path
            add(jobs, ("paths", lake, env), "Paths of the final greedy policies",
                f"paths_{_safe(lake, env)}.png", "paths",
                {"lake": lake_map, "paths": path_panels,
                 "title": f"Final greedy paths, {lake} lake, {env} environment (median seed of "
                          "each method)"},
                f"Paths, {lake} lake, {env} environment")
            add(jobs, ("values", lake, env), "Value functions", f"values_{_safe(lake, env)}.png",
                "values",
                {"lake": lake_map, "panels": value_panels,
                 "title": f"State values and greedy actions, {lake} lake, {env} environment "
                          f"(γ = {gamma:g})"},
                f"Values, {lake} lake, {env} environment",
                "optimal arrows break ties to the lowest action (left, down, right, up)")
        hand_out(jobs)

    # 2. Figure 11 of each cell's representative seed (every run's outcomes, which the curves
    # need too, come in the same pass): a job draws up to _FIG11_JOB of a lake's, in turn on
    # one figure
    runs.prefetch(results["run_id"], _FIG11_COLUMNS[:1],
                  extra={rep["run_id"]: _FIG11_COLUMNS[1:] for rep in representatives.values()})
    runs.recompute([representatives[lake, env, algorithm] for lake in by_work
                    for env in envs_of[lake] for algorithm in cell_algorithms(lake, env)],
                   recompute_workers)
    try:
        for lake in by_work:
            batch = []
            for env in envs_of[lake]:
                for algorithm in cell_algorithms(lake, env):
                    rep = representatives[lake, env, algorithm]
                    seed = int(rep["seed"])
                    text = where(lake, env, algorithm)
                    fig = shown["fig11", lake, env, algorithm] = _Figure(
                        "Figure 11 (one run per cell)", f"{text}, seed {seed}",
                        f"figures/fig11_{_safe(algorithm, lake, env)}.png")
                    batch.append((fig, {"trace": runs.figure11_trace(rep),
                                        "title": f"{text}: seed {seed} (median ratio of reaching "
                                                 f"of {len(cells[lake, env, algorithm])} seeds)"}))
            for start in range(0, len(batch), _FIG11_JOB):
                chunk = batch[start:start + _FIG11_JOB]
                handle = submit("figure11", {"runs": [run for _fig, run in chunk]})
                for i, (fig, _run) in enumerate(chunk):
                    fig.job, fig.index = handle, i
    finally:
        runs.close()  # after an error: stop the recomputation

    # 3. every seed's learning curves, and the distributions of episodes to a correct policy
    runs.prefetch(results["run_id"], [c for c in _RUN_COLUMNS if c not in _FIG11_COLUMNS
                                      and c != "q"])
    for lake in by_work:
        jobs = []
        for env in envs_of[lake]:
            curves = {}
            for algorithm in cell_algorithms(lake, env):
                reached, correct = [], []
                for i in positions[lake, env, algorithm]:
                    r, c = runs.curves(records[i])
                    reached.append(r)
                    correct.append(c)
                n = min(len(r) for r in reached)
                curves[algorithm] = {"reached": np.array([r[:n] for r in reached]),
                                     "correct": np.array([c[:n] for c in correct])}
            shortest = min(len(c["reached"][0]) for c in curves.values())
            window = max(10, shortest // 50)
            add(jobs, ("curves", lake, env), "Learning curves", f"curves_{_safe(lake, env)}.png",
                "curves", {"curves": curves, "title": f"{lake} lake, {env} environment",
                           "window": window},
                f"Learning curves, {lake} lake, {env} environment")
        groups = []
        for algorithm in algorithms:
            for env in envs_of[lake]:
                rows = cells.get((lake, env, algorithm))
                if rows is None or rows.empty:
                    continue
                values = pd.to_numeric(rows["episodes_to_correct"], errors="coerce")
                groups.append((algorithm, env, values.to_numpy(dtype=float), len(rows)))
        add(jobs, ("episodes", lake), "Episodes to a correct policy",
            f"episodes_to_correct_{_safe(lake)}.png", "episodes",
            {"groups": groups, "title": f"Episodes to a correct policy, {lake} lake"},
            f"Episodes to a correct policy, {lake} lake")
        hand_out(jobs)

    # the report's order: per lake and environment Figure 11 of each algorithm, the paths, the
    # curves and the values; per lake the distributions; then every GIF
    ordered_figures = []
    for lake in lakes:
        for env in envs_of[lake]:
            ordered_figures += [shown["fig11", lake, env, a] for a in cell_algorithms(lake, env)]
            ordered_figures += [shown[kind, lake, env] for kind in ("paths", "curves", "values")]
        ordered_figures.append(shown["episodes", lake])
    ordered_figures += [shown["gif", lake, env, a] for lake in lakes for env in envs_of[lake]
                        for a in cell_algorithms(lake, env)]
    return ordered_figures, paths, lake_maps, optimal_paths
