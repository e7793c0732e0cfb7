"""Building the report (:func:`make_report`, :func:`build_report`): the figures planned
(:mod:`frozenlab.report.plan`) and drawn (:class:`frozenlab.report.drawing.Drawer`), the tables,
the claims, and every file written. ``frozenlab.report`` re-exports its public names; see the
package's docstring."""

from __future__ import annotations

import json
import os
import shutil
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from .._ctrl_c import result_of
from .._files import atomic_write_bytes, jsonable
from .._system import available_cores
from ..calibrate import TargetError, calibrate
from ..calibration.headline import sentence
from ..calibration_target import Target
from ..rollout import policy_path
from .best import BEST_RULE_SHORT, best_settings, best_settings_by_cell, is_grid
from .calibration_file import load_calibration
from .claim_checks import NO_DATA, Claim, Evidence
from .claims import check_claims
from .columns import ordered
from .digits_section import digits_section
from .drawing import Drawer
from .every_setting import every_setting, setting_rows
from .fitting import is_builtin_report
from .fitting import section as fitting_section
from .headline import headline_section, pit_figure, secondary_line
from .html import FigureEntry, markdown_section, render_html, render_markdown
from .long_episodes import measure as measure_long_episodes
from .long_episodes import section as long_episodes_section
from .plan import plan_figures, sensitivity_figures
from .reference import ALGORITHMS, LAKES, TARGET_KEYWORDS, is_shipped, resolve_target
from .reproduce import attach_train_lines
from .runs import RunReader
from .sections import Section
from .shipped_claims import attach_shipped
from .source import MemorySource, ResultsSource, StoreSource, open_source
from .stable import run_outcomes, sensitivity
from .stable import section as stable_section
from .style import DPI
from .table_data import build_tables
from .tables import table_blocks, table_summaries, tables_csv, tables_markdown, tables_preamble

__all__ = ["build_report", "make_report", "choose_settings", "study_target", "ReportBuild",
           "ResultsSource", "StoreSource", "MemorySource"]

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


def build_report(dir, out=None, *, source: ResultsSource | None = None, target="auto",
                 setting: str | None = None) -> Path:
    """Build the report of the study in ``dir`` under ``out`` (default ``dir/report``) and
    return the path of ``report.html``. A bad ``dir`` (missing, not a study, no finished runs)
    raises ``ValueError``; ``target`` and ``setting`` as for :func:`make_report`."""
    return make_report(dir, out, source=source, target=target, setting=setting).html


def make_report(dir, out=None, *, source: ResultsSource | None = None,
                target="auto", setting: str | None = None,
                dpi: int = DPI, workers: int | None = 1,
                recompute_workers: int | None = 1) -> ReportBuild:
    """Build the whole report; see :func:`build_report`. Returns every path written, the tidy
    table, the claims and a one-line summary per table.

    ``target``: what the tables compare with. ``"auto"`` (the default) takes the study's own
    ``target`` key (:func:`study_target`); ``"report"`` the ME5406 report's Tables 1-6 (and its
    claims); ``"none"`` nothing; anything else a target file (the keywords win over a file of
    the same name). ``setting``: for a grid study, which setting of each (lake, algorithm) the
    tables, per-run figures and claims show: ``"closest"`` (the calibration's, closest to the
    target; the default with a target, refused without one) or ``"best"`` (the best-setting
    rule of :mod:`frozenlab.report.best`; the default without a target).

    The report is written whole into a new folder beside ``out`` and then swapped in, so an
    interrupted report leaves the previous one as it was (:func:`_swap_in`). ``out`` must be
    new, empty, or a report folder (one holding ``report.html`` or ``report.md``).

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
    if setting not in (None, "best", "closest"):
        raise ValueError(f"setting: expected 'best' or 'closest', got {setting!r}")
    everything, source = open_source(dir, source)
    target_value = study_target(dir) if target == "auto" else target
    goal = resolve_target(target_value)
    how = setting or ("closest" if goal is not None else "best")
    if how == "closest" and goal is None:
        raise ValueError("--setting closest: there is no target to be closest to (the study "
                         "has none, or --target none); give --target report or a target "
                         "file, or --setting best")
    final = Path(dir) / "report" if out is None else Path(out)
    with _writing(final):
        staging = _staging(final)
        try:
            with Drawer(workers, dpi=dpi) as drawer, _Writer() as writer:
                built = _build(dir, staging, final, everything, source, goal, how, drawer,
                               writer, recompute_workers)
            _swap_in(staging, final)
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)
    return built


def _build(dir, out: Path, final: Path, everything: pd.DataFrame, source: ResultsSource,
           goal: Target | None, how: str, drawer: Drawer, writer: _Writer,
           recompute_workers: int) -> ReportBuild:
    """Every file of the report, written under ``out`` (the staging folder); the paths
    returned are those they will have under ``final``."""
    figures_dir, gifs_dir = out / "figures", out / "gifs"
    figures_dir.mkdir(parents=True, exist_ok=True)
    gifs_dir.mkdir(parents=True, exist_ok=True)
    # A grid study: the tables, the per-run figures and the claims show one setting per
    # (lake, algorithm), the one closest to the target or the best one; the sensitivity
    # figures, the table of every setting, the best settings and the claims across settings
    # use them all.
    chosen = choose_settings(everything, goal, how)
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
    builtin = is_builtin_report(dir)
    calibration = (load_calibration() if isinstance(source, StoreSource) and builtin
                   and is_shipped(goal) else None)
    tables = build_tables(results, calibration=calibration, target=goal)
    blocks, preamble = table_blocks(tables), tables_preamble(tables)
    head = headline_section(results, goal, calibration)
    if head is not None:  # the count with its null opens the comparison
        preamble = [sentence(head.data), secondary_line(head.data), *preamble[1:]]
        grid_figures.append(pit_figure(head.data, drawer.submit))
    attach_train_lines(blocks, results, source, dir)
    every = every_setting(everything, chosen) if chosen else None
    csv = tables.assign(shown=True)
    if every is not None:
        csv = pd.concat([csv, setting_rows(every, everything, is_shipped(goal))],
                        ignore_index=True)
    writer.text(out / "tables.md", tables_markdown(tables, blocks=blocks, preamble=preamble)
                + ("" if head is None else "\n".join(["", *markdown_section(head)])))
    writer.text(out / "tables.csv", tables_csv(csv))
    best = best_settings(everything) if chosen else None
    claims: list[Claim] = []
    if is_shipped(goal):  # the claims are the report's
        if chosen:  # every run's final greedy path, for the path claims across settings
            runs = RunReader(source, dir, everything)
            runs.prefetch(everything["run_id"][~everything["run_id"].isin(paths)], ("q",))
            for row in everything.to_dict("records"):
                if row["run_id"] not in paths:
                    paths[row["run_id"]] = policy_path(runs.model(row), runs.policy(row))
        claims = check_claims(Evidence(results, paths, lake_maps, optimal_paths,
                                       all_results=everything if chosen else None))
        if builtin:  # the verdicts at the common setting, across settings and lakes
            attach_shipped(claims)
    writer.text(out / "claims.json",
                json.dumps([c.to_dict() for c in claims], indent=2) + "\n")
    sections = [*([head] if head else []),
                *measured_sections(results, source, dir, calibration, goal)]
    writer.text(out / "measurements.json",
                json.dumps(jsonable({s.key: s.data for s in sections}), indent=2) + "\n")

    entries: list[FigureEntry] = []
    written_figures, written_gifs = [], []
    gif_at = next((i for i, f in enumerate(figures) if f.mime == "image/gif"), len(figures))
    for fig in figures[:gif_at] + grid_figures + figures[gif_at:]:
        assert fig.job is not None, fig.path  # every planned figure has its job
        data = result_of(fig.job)[fig.index]
        writer.write(out / fig.path, data)
        (written_gifs if fig.mime == "image/gif" else written_figures).append(final / fig.path)
        section: str = fig.section
        if not is_shipped(goal):
            section = OWN_SECTIONS.get(section, section)
        entries.append(FigureEntry(section, fig.title, fig.path, data, fig.mime, fig.caption))
    drawer.close()

    # the report
    shown = [c for c in claims if c.verdict != NO_DATA]
    unchecked = [c for c in claims if c.verdict == NO_DATA]
    intro = _intro(dir, results, everything, chosen, goal, how, builtin, unchecked)
    parts = {"title": _title(dir, builtin), "intro": intro, "tables": tables,
             "claims": shown, "figures": entries, "blocks": blocks, "preamble": preamble,
             "best": best, "sections": sections, "every": every}
    writer.text(out / "report.md", render_markdown(**parts))
    writer.text(out / "report.html", render_html(**parts))
    return ReportBuild(out=final, html=final / "report.html", markdown=final / "report.md",
                       tables_md=final / "tables.md", tables_csv=final / "tables.csv",
                       claims_json=final / "claims.json",
                       measurements_json=final / "measurements.json",
                       figures=written_figures, gifs=written_gifs, tables=tables,
                       claims=claims, summaries=table_summaries(tables), sections=sections)


#: The figure sections named after the ME5406 report's figures, as a report that is not
#: compared with it names them.
OWN_SECTIONS: dict[str, str] = {"Figure 11 (one run per cell)": "One run per cell"}

#: What a report writes at the top of its folder. A folder holding one of the first two and
#: nothing but these is a report folder, one :func:`make_report` may replace whole.
_REPORT_FILES = ("report.html", "report.md")
_REPORT_ENTRIES = frozenset({*_REPORT_FILES, "tables.md", "tables.csv", "claims.json",
                             "measurements.json", "figures", "gifs"})


@contextmanager
def _writing(final: Path):
    """Held while a report is written to ``final``: a lock beside it (``.<name>.lock``), so
    that a second report of the same folder is refused in one line rather than removing the
    first one's work (``ValueError``). The lock file is removed when the report is done, so
    nothing is left beside the report; a report that starts in that instant may then miss the
    lock, which leaves the two as they were without it."""
    from filelock import FileLock, Timeout

    path = final.parent / f".{final.name}.lock"
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(path), timeout=0)
        lock.acquire()
    except Timeout:
        raise ValueError(f"--out {str(final)!r}: another frozenlab report is writing it; "
                         "wait for it to end") from None
    except OSError as exc:
        raise ValueError(f"--out {str(final)!r}: cannot write there "
                         f"({exc.strerror or exc.__class__.__name__})") from None
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        lock.release()


def _staging(final: Path) -> Path:
    """A new empty folder beside ``final`` to write the report into (made as ``mkdir`` makes
    one, so with the user's permissions). ``ValueError`` (one line) when ``final`` is not a
    folder, holds anything a report does not write (it would be lost when the new report
    replaces the folder), is or holds the current folder, or its parent cannot be written."""
    if final.exists():
        if not final.is_dir():
            raise ValueError(f"--out {str(final)!r}: exists and is not a folder")
        here = Path.cwd().resolve()
        if here == final.resolve() or final.resolve() in here.parents:
            raise ValueError(f"--out {str(final)!r}: is the current folder or holds it; the "
                             "report replaces its folder whole, so give a folder inside it")
        entries = sorted(p.name for p in final.iterdir())
        if entries and not any((final / f).is_file() for f in _REPORT_FILES):
            raise ValueError(f"--out {str(final)!r}: exists and is not a report folder (no "
                             "report.html or report.md); give a new or empty folder")
        foreign = [name for name in entries if name not in _REPORT_ENTRIES]
        if foreign:
            shown = ", ".join(foreign[:5]) + (", …" if len(foreign) > 5 else "")
            raise ValueError(f"--out {str(final)!r}: holds {shown}, which a report does not "
                             "write; the report replaces its folder whole, so move them or "
                             "give another folder")
    for old in final.parent.glob(f".{final.name}.*.partial"):  # left by an interrupted one
        shutil.rmtree(old, ignore_errors=True)
    try:
        staging = final.parent / f".{final.name}.{uuid.uuid4().hex[:12]}.partial"
        staging.mkdir()
        return staging
    except OSError as exc:
        raise ValueError(f"--out {str(final)!r}: cannot write there "
                         f"({exc.strerror or exc.__class__.__name__})") from None


def _swap_in(staging: Path, final: Path) -> None:
    """Put the finished report ``staging`` in place of ``final``: the old folder is renamed
    aside, the new one renamed in, the old one removed; between the two renames there is
    briefly no report, never a mix of two."""
    aside = None
    if final.exists():
        aside = final.parent / f".{final.name}.{os.getpid()}.old.partial"
        final.rename(aside)
    staging.rename(final)
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def study_target(dir) -> str:
    """The ``target`` of the study in ``dir`` (its ``study.json``): ``"report"`` or
    ``"none"``. A ``study.json`` written before studies had a target takes that of the
    built-in study it is (same name and fingerprint: the built-in report, common, calibration
    and lakes studies say ``"report"``), else ``"none"``; a folder without one (results held
    in memory) is compared with the report."""
    from ..study import BUILTIN_STUDIES, builtin_study_path, read_study

    try:
        stored = json.loads((Path(dir) / "study.json").read_text("utf-8"))
    except (OSError, ValueError, TypeError):
        return "report"
    if not isinstance(stored, dict):
        return "none"
    if stored.get("target") in TARGET_KEYWORDS:
        return stored["target"]
    name = stored.get("name")
    if name in BUILTIN_STUDIES:
        with resources.as_file(builtin_study_path(name)) as path:
            study = read_study(path)
        if stored.get("fingerprint") == study.fingerprint and study.target:
            return study.target
    return "none"


def _title(dir, builtin: bool) -> str:
    """The built-in report study's title, or the study's own name."""
    if builtin:
        return TITLE
    try:
        name = json.loads((Path(dir) / "study.json").read_text("utf-8")).get("name")
    except (OSError, ValueError, TypeError, AttributeError):
        name = None
    return f"frozenlab report: the study {name!r}" if name else "frozenlab report"


def _intro(dir, results, everything, chosen, goal: Target | None, how: str, builtin: bool,
           unchecked: list[Claim]) -> list[str]:
    """The paragraphs under the title: what ran, what the tables show and compare with."""
    algorithms = ordered(results["algorithm"], ALGORITHMS)
    lakes = ordered(results["lake"], LAKES)
    seeds = results.groupby(["algorithm", "lake", "environment"]).size()
    per_cell = (f"{seeds.min()}" if seeds.min() == seeds.max()
                else f"{seeds.min()} to {seeds.max()}")
    n_envs = results["environment"].nunique()
    description = _description(dir)
    intro = [
        (f"{description} " if description and not builtin else "")
        + f"{len(everything)} finished runs from {str(dir)!r}: {len(algorithms)} algorithm"
        f"{'s' if len(algorithms) != 1 else ''} × {len(lakes)} lake"
        f"{'s' if len(lakes) != 1 else ''} × {n_envs} environment"
        f"{'s' if n_envs != 1 else ''}, {per_cell} seeds per cell."]
    if goal is None:
        intro.append("Each table cell shows our mean over seeds with its 95% bootstrap "
                     "interval. The tables compare with no published numbers (`frozenlab "
                     "report --target report` or `--target FILE` compares them).")
    else:
        source = goal.source.get("source") or goal.where
        beside = "the report's single-run number" if is_shipped(goal) else "the target's number"
        intro.append("Each table cell shows our mean over seeds with its 95% bootstrap "
                     f"interval, beside {beside} ({source}).")
    if chosen:
        n_settings = everything.groupby(["lake", "algorithm"])["setting"].nunique()
        span = (f"{n_settings.min()}" if n_settings.min() == n_settings.max()
                else f"{n_settings.min()} to {n_settings.max()}")
        shows = (", the per-run figures and the claims" if is_shipped(goal)
                 else " and the per-run figures")
        rule = ("the one closest to the target's tables (the distance of `frozenlab "
                "calibrate`; for a lake or algorithm the target lacks, the best one)"
                if how == "closest" else f"the best one ({BEST_RULE_SHORT})")
        intro.insert(1, (
            f"A grid study: {span} settings per lake and algorithm. The tables{shows} show, "
            "for each lake and "
            f"algorithm, one setting ({len(results)} of the {len(everything)} runs), {rule}; "
            "the table of every setting, the best settings and the sensitivity figures use "
            "them all."))
    if unchecked:
        needs = "; ".join(f"claim {c.number} needs: {c.parts[0][0]}" if c.parts else
                          f"claim {c.number}: no data" for c in unchecked)
        intro.append("The report's claim" + ("s " if len(unchecked) > 1 else " ")
                     + ", ".join(str(c.number) for c in unchecked) + " cannot be checked on "
                     "this study and " + ("are" if len(unchecked) > 1 else "is")
                     + f" left out ({needs}).")
    return intro


def _description(dir) -> str:
    try:
        text = json.loads((Path(dir) / "study.json").read_text("utf-8")).get("description")
    except (OSError, ValueError, TypeError, AttributeError):
        return ""
    text = str(text or "").strip()
    return text if not text or text.endswith(".") else text + "."


def measured_sections(results: pd.DataFrame, source: ResultsSource, dir,
                      calibration: dict | None = None,
                      target: Target | str | None = "report") -> list[Section]:
    """The report's measured sections that have something to show, in order: the long episodes
    (:mod:`.long_episodes`), the episode number's sensitivity (:mod:`.stable`), the target's
    digits (:mod:`.digits_section`) and, for the built-in ``report`` study only, the fitting's
    checks from the shipped calibration file (:mod:`.fitting`; ``calibration``, None when it is
    absent or the study is another). ``target``: whose numbers the sensitivity and the digits
    read; the long episodes name the ME5406 report's protocol only beside its own tables."""
    target = resolve_target(target)
    found = [long_episodes_section(measure_long_episodes(results, source, dir),
                                   report=is_shipped(target)),
             stable_section(sensitivity(results, run_outcomes(results, source, dir),
                                        target=target)), digits_section(results, target)]
    if calibration is not None:
        found.append(fitting_section(calibration))
    return [s for s in found if s is not None]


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


def choose_settings(results: pd.DataFrame, target: Target | str | None = "report",
                    how: str = "closest"
                    ) -> dict[tuple[str, str], str]:
    """For a grid study (some (lake, algorithm) with more than one setting), the setting the
    report shows for each (lake, algorithm). ``how`` ``"closest"``: the one closest to
    ``target``'s tables (:func:`frozenlab.calibrate.calibrate`; ``target`` as for
    :func:`frozenlab.report.reference.resolve_target`, the report's tables by default) where
    the target has that lake and algorithm, else its best setting; ``"best"``: the best
    setting by the rule of :mod:`frozenlab.report.best` (:func:`~frozenlab.report.best.
    best_settings_by_cell`: the highest share of seeds that found a correct policy over the
    environments, then the highest mean ratio of reaching, then the fewest episodes to a
    correct policy, then the first in grid order). Empty for a study with one setting per
    (lake, algorithm)."""
    if how not in ("best", "closest"):
        raise ValueError(f"how: expected 'best' or 'closest', got {how!r}")
    if not is_grid(results):
        return {}
    chosen: dict[tuple[str, str], str] = {}
    goal = resolve_target(target) if how == "closest" else None
    if goal is not None:
        try:
            for choice in calibrate(results, goal).choices:
                if choice.setting is not None:
                    chosen[choice.lake, choice.algorithm] = choice.setting
        except TargetError as exc:
            if goal.strict:  # a target file names what the study lacks
                raise ValueError(str(exc)) from None
            # none of the report's (lake, algorithm) pairs is in the study
    for cell, best in best_settings_by_cell(results).items():
        chosen.setdefault(cell, best)
    return chosen
