"""Reading a study directory's results: the table of its runs (:func:`load_results`) and each
run's stored config and summary, Q table, binned curves, trace and model; many runs' arrays in
one pass over their files (:func:`load_arrays`). The layout is described in
:mod:`frozenlab.study.store`.

The functions that read one run at a time take ``reader=``, a
:class:`~frozenlab.study.reader.StoreReader` to keep what they read for the next call; without
one, each call reads afresh.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable, Mapping

import numpy as np

from .. import metrics
from ..maps import LakeMap
from ..model import TabularModel, resolve_rewards
from ..schedules import Schedule
from .batches import batch_files, read_arrow, read_batch, read_columns
from .compute import recompute_record
from .directory import load_study
from .reader import StoreReader
from .records import ARRAY_COLUMNS, ARRAY_DTYPES, COLUMNS, CorruptRun, StoreError, stored_trace

__all__ = ["load_results", "load_run", "load_q", "load_curves", "curves_frame", "has_trace",
           "load_trace", "trace_frame", "load_arrays", "array_request", "run_model",
           "stored_config", "IDENTITY"]


def load_run(out, rid: str, reader: StoreReader | None = None) -> dict:
    """A run's stored ``run_id``, ``config``, ``train_config`` and ``summary``."""
    record = (reader or StoreReader()).record(out, rid)
    return {k: record[k] for k in ("run_id", "config", "train_config", "summary")}


def load_q(out, rid: str, reader: StoreReader | None = None) -> np.ndarray:
    """A run's final Q table, states × actions (float64)."""
    return np.array((reader or StoreReader()).record(out, rid)["q"], dtype=np.float64)


def load_curves(out, rid: str, reader: StoreReader | None = None):
    """A run's learning curves in bins (:func:`bin_width` episodes each), as a
    :class:`pandas.DataFrame` with one row per bin: ``episode`` (the bin's last episode),
    ``episodes`` (how many it holds), the shares of its episodes that ``reached`` the goal,
    ``fell`` into a hole or were ``cut`` by the step limit, the mean ``length`` and ``return``,
    and the shares of its episodes after which the greedy policy was ``correct`` and
    ``optimal`` (the summary's definitions). Kept for every run, whatever ``traces``."""
    return curves_frame((reader or StoreReader()).record(out, rid)["curves"])


def curves_frame(curves: dict):
    """The table :func:`load_curves` makes of a run's stored curves (shares of the counts)."""
    import pandas as pd

    end = curves["episode"].astype(np.int32)
    counts = np.diff(np.concatenate([[0], end])).astype(np.int32)
    n = counts.astype(np.float64)
    reached, fell = curves["reached"] / n, curves["fell"] / n
    return pd.DataFrame({
        "episode": end, "episodes": counts, "reached": reached, "fell": fell,
        "cut": (counts - curves["reached"] - curves["fell"]) / n,
        "length": curves["length"].astype(np.float64),
        "return": curves["return"].astype(np.float64),
        "correct": curves["correct"] / n, "optimal": curves["optimal"] / n})


def has_trace(out, rid: str, reader: StoreReader | None = None) -> bool:
    """Whether the run's full per-episode trace is stored (``traces = "full"``)."""
    return (reader or StoreReader()).record(out, rid)["trace"] is not None



def array_request(run_ids, columns, extra=None) -> tuple[list[str], list[str],
                                                         dict[str, list[str]]]:
    """The arguments of :func:`load_arrays` checked and normalised: the ids (strings, in
    order, each once), the columns, and the extra columns per id; ``ValueError`` naming an
    unknown column, or an id of ``extra`` that is not in ``run_ids``."""
    def names(what, given) -> list[str]:
        what = [what] if isinstance(what, str) else list(dict.fromkeys(what))
        unknown = [c for c in what if c not in ARRAY_DTYPES]
        if unknown:
            raise ValueError(f"{given}: unknown column {unknown[0]!r}; expected names of "
                             f"{', '.join(ARRAY_COLUMNS)}")
        return what

    ids = list(dict.fromkeys(str(r) for r in ([run_ids] if isinstance(run_ids, str)
                                              else run_ids)))
    more = {str(rid): names(what, f"extra[{rid!r}]") for rid, what in (extra or {}).items()}
    known = set(ids)
    stray = [rid for rid in more if rid not in known]
    if stray:
        raise ValueError(f"extra: run {stray[0]!r} is not one of run_ids")
    return ids, names(columns, "columns"), more


def load_arrays(out, run_ids: Iterable[str], columns: Iterable[str],
                extra: Mapping[str, Iterable[str]] | None = None,
                verify: bool = True, reader: StoreReader | None = None,
                ) -> dict[str, dict[str, np.ndarray | None]]:
    """Stored arrays of many runs at once: for each id of ``run_ids`` (in that order), a dict
    from each of ``columns`` (and of ``extra[id]``, more columns for some of the runs, read in
    the same pass) to the run's array, or None where the run has no such column (the
    ``trace.*`` of a run kept as binned curves, ``trace.greedy_success`` on a deterministic
    lake, ``trace.alpha_mean`` without visit-count α).

    ``columns`` are names of :data:`ARRAY_COLUMNS`: ``"q"`` (the final Q table, states ×
    actions, float64, as :func:`load_q`), ``"curve.<name>"`` (the stored counts and means of
    the binned curves, :data:`CURVE_ARRAYS`; :func:`load_curves` makes shares of them) and
    ``"trace.<name>"`` (:data:`TRACE_ARRAYS`: ``outcome``, ``length``, ``return``,
    ``greedy_length``, ``greedy_success``, ``alpha_mean``, the arrays :func:`load_trace`
    puts in its table). Each batch file that holds one of the runs is read once, and only
    these columns, so the arrays of a whole study cost about one read of its files; they are
    read-only views of one buffer per file and column.

    ``verify`` checks the Parquet page checksums of what is read; the rows' SHA-256 checksums
    cover every column, so only a whole read checks them (:func:`load_trace`, :func:`load_q`,
    ``read_batch(path, verify=True)``). An unknown column raises ``ValueError``; an id with no
    finished run, or a damaged file, :class:`StoreError`."""
    ids, columns, more = array_request(run_ids, columns, extra)
    found: dict[str, dict] = {}
    for path, wanted in (reader or StoreReader()).locate(out, ids).items():
        read = list(dict.fromkeys([*columns, *(c for rid in wanted for c in more.get(rid, ()))]))
        try:
            runs = read_columns(path, read, verify)
        except FileNotFoundError:
            raise StoreError(f"run {wanted[0]!r}: its batch file {path.name} disappeared "
                             "while it was read") from None
        except CorruptRun as exc:
            raise StoreError(f"run {wanted[0]!r}: its batch file {path.name} is damaged "
                             f"({exc}); rerun the study to recompute it") from None
        for rid in wanted:
            if rid not in runs:
                raise StoreError(f"run {rid!r}: no finished run in {str(out)!r}")
            keep = dict.fromkeys([*columns, *more.get(rid, ())])
            found[rid] = {c: runs[rid][c] for c in keep}
    return {rid: found[rid] for rid in ids}


def trace_frame(config: dict, trace: dict):
    """The table :func:`load_trace` makes of a run's config and stored trace arrays (ε and α
    recomputed from the config's schedules, or α the stored visit-count mean)."""
    import pandas as pd

    n = int(config["episodes"])
    eps = Schedule.coerce(dict(config["epsilon"]), "epsilon").values(n)
    if trace["alpha_mean"] is not None:
        alpha = trace["alpha_mean"].astype(float)
    else:
        alpha = Schedule.coerce(dict(config["alpha"]), "alpha").values(n)
    gs = (trace["greedy_success"] if trace["greedy_success"] is not None
          else np.full(n, np.nan, dtype=np.float32))
    columns = {"episode": np.arange(1, n + 1, dtype=np.int32), "outcome": trace["outcome"],
               "length": trace["length"], "return": trace["return"],
               "greedy_length": trace["greedy_length"], "greedy_success": gs,
               "epsilon": eps, "alpha": alpha}
    return pd.DataFrame({name: np.ascontiguousarray(columns[name], dtype=dtype)
                         for name, dtype in COLUMNS})


def load_trace(out, rid: str, verify: bool = True, recompute: bool = False,
               reader: StoreReader | None = None):
    """A run's per-episode trace as a :class:`pandas.DataFrame` (columns of :data:`COLUMNS`).

    Stored only for studies run with ``traces = "full"``; for a run kept as binned curves,
    ``recompute=True`` trains it again from its stored config (a run is a pure function of its
    config) and checks the final Q table against the stored one
    (:func:`~frozenlab.study.compute.recompute_record`): the
    table a full store would give (its arrays kept in the stored dtypes), else a
    :class:`StoreError` says so."""
    reader = reader or StoreReader()
    record = reader.record(out, rid, verify=verify)
    if record["trace"] is not None:
        return trace_frame(record["config"], record["trace"])
    if not recompute:
        raise StoreError(f"run {rid!r}: {str(out)!r} keeps its binned curves only (the study "
                         "ran with traces = \"binned\"); use load_curves, load_trace(..., "
                         "recompute=True), or rerun the study with traces = \"full\" into a new "
                         "directory")
    return trace_frame(record["config"], stored_trace(recompute_record(rid, record)))


def _stored_config(out, rid: str, reader: StoreReader) -> dict:
    """A run's stored config, read from its batch file's ``run_id`` and ``config`` columns only
    (Parquet page checksums checked), so a model costs no decoding of the file's arrays."""
    path = reader.where(out, rid)
    try:
        _meta, table = read_arrow(path, ["run_id", "config"], verify=True)
        ids = table.column("run_id").to_pylist()
        text = table.column("config")[ids.index(rid)].as_py()
        return json.loads(text)
    except (CorruptRun, FileNotFoundError, ValueError, OSError) as exc:
        raise StoreError(f"run {rid!r}: its batch file {path.name} is damaged or gone "
                         f"({exc.__class__.__name__}); rerun the study to recompute it") from None


def stored_config(out, rid: str, reader: StoreReader | None = None) -> dict:
    """A run's stored config (with its seed and labels), as its study resolved it."""
    return _stored_config(out, rid, reader or StoreReader())


def run_model(out, rid: str, reader: StoreReader | None = None) -> TabularModel:
    """The :class:`~frozenlab.TabularModel` a run trained on, rebuilt from its config."""
    c = _stored_config(out, rid, reader or StoreReader())
    rewards = resolve_rewards(c["rewards"])  # a scheme name, or (goal, hole, step) as a list
    return TabularModel.from_lake(LakeMap.parse(c["map"]), rewards=rewards,
                                  actions=c["actions"], slip=c["slip"])


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    else:
        out[prefix] = tuple(value) if isinstance(value, list) else value


IDENTITY = ("run_id", "lake", "environment", "algorithm", "setting", "seed", "episodes")


#: The summary keys of the plateau reading of the report's episode number, added to the
#: summary after some studies were stored (``plateau_window`` last: a run that has it has all).
PLATEAU_KEYS = ("episodes_to_plateau", "plateau", "falls_change_point", "plateau_level",
                "plateau_window")


def _read_plateaus(out, rows: list[dict]) -> None:
    """Give the rows of runs stored before the plateau reading existed its keys, read from
    their stored per-episode outcomes (a study with ``traces = "full"``); a run kept as binned
    curves has none to read them from, and keeps them absent (its report shows the old
    reading, ``episodes_to_stable``, so labelled)."""
    old = [row for row in rows if PLATEAU_KEYS[-1] not in row]
    arrays = load_arrays(out, [row["run_id"] for row in old], ["trace.outcome"], verify=False)
    for row in old:
        outcomes = arrays[row["run_id"]]["trace.outcome"]
        if outcomes is None:
            continue
        row.update({"episodes_to_plateau": metrics.episodes_to_plateau(outcomes),
                    "plateau": metrics.plateau_share(outcomes),
                    "falls_change_point": metrics.falls_change_point(outcomes),
                    "plateau_level": metrics.PLATEAU_LEVEL,
                    "plateau_window": metrics.PLATEAU_WINDOW})


def load_results(out, verify: bool = False):
    """One row per finished run in the study directory ``out``, as a :class:`pandas.DataFrame`.

    Columns: ``run_id, lake, environment, algorithm, setting, seed, episodes``, then the run's
    resolved settings (``rewards``, ``actions``, ``slip``, ``max_steps``, ``gamma``, ``q_init``,
    ``check_every``, MC's ``first_visit`` / ``learn_truncated``, schedules flattened as
    ``alpha.kind``, ``epsilon.start``, ...), then every key of ``TrainingResult.summary()``.
    ``setting`` is the id of the run's grid point (``"default"`` without grids), so
    ``df.groupby(["lake", "environment", "algorithm", "setting"])`` groups the seeds of each.
    Rows follow the study's grid order. Only ids, configs and summaries are read unless
    ``verify`` (read everything and check the checksums); damaged files are skipped with a
    warning. A run stored before the plateau reading existed gets its keys
    (:data:`PLATEAU_KEYS`) from its stored outcomes where it kept them (``traces = "full"``).
    """
    import pandas as pd

    study = load_study(out)
    order: dict[str, int] = {}
    labels: dict[str, str] = {}
    for i, r in enumerate(study.get("runs", [])):
        order[r["run_id"]] = i
        labels[r["run_id"]] = r.get("setting", "default")
    rows = []
    seen: set[str] = set()
    settings: dict[str, None] = {}
    summaries: dict[str, None] = {}
    for path in batch_files(out):
        try:
            records = read_batch(path, verify=verify, columns="all" if verify else "meta")
        except (CorruptRun, FileNotFoundError) as exc:
            warnings.warn(f"skipping batch file {path.name}: {exc}", stacklevel=2)
            continue
        for record in records:
            rid = record["run_id"]
            if rid in seen:
                continue
            seen.add(rid)
            config = record["config"]
            row = {"run_id": rid}
            for key in IDENTITY[1:]:
                row[key] = (labels.get(rid, config.get("setting", "default"))
                            if key == "setting" else config[key])
            flat: dict = {}
            for key, value in config.items():
                if key not in IDENTITY and key != "map":
                    _flatten(key, value, flat)
            row.update(flat)
            settings.update(dict.fromkeys(flat))
            for key, value in record["summary"].items():
                row.setdefault(key, value)
            summaries.update(dict.fromkeys(record["summary"]))
            rows.append(row)
    rows.sort(key=lambda r: (order.get(r["run_id"], len(order)), r["run_id"]))
    if any(PLATEAU_KEYS[-1] not in row for row in rows):
        _read_plateaus(out, rows)
        summaries.update(dict.fromkeys(PLATEAU_KEYS))
    columns: list[str] = list(IDENTITY)
    for group in (settings, summaries):  # settings, then the summary; each in first-seen order
        for key in group:
            if key not in columns:
                columns.append(key)
    return pd.DataFrame(rows, columns=columns)
