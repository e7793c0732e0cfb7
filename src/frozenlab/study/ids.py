"""Run ids and setting labels: the names a run config is known by.

A run's id hashes its config's canonical JSON (:func:`run_id`); a *setting id* names one grid
point of a (lake, algorithm), ``key=label`` for each axis joined with ``,`` in the order of
:data:`AXES` (:func:`setting_id` writes it, :func:`parse_setting_id` reads it back, and
:func:`setting_label` formats each value). The format is documented in ``docs/studies.md``
("Settings"). Nothing here depends on the process, the machine or the locale."""

from __future__ import annotations

import hashlib
import json
import re

__all__ = ["SETTING", "DEFAULT_SETTING", "AXES", "canonical_json", "digest", "without_setting",
           "run_id", "setting_label", "setting_id", "parse_setting_id"]

#: The key of a cell or run config that holds its setting id (a label, not an input of the run).
SETTING = "setting"
#: The setting id of a (lake, algorithm) without grid axes.
DEFAULT_SETTING = "default"
#: The grid axes in the order of a setting id.
AXES = ("episodes", "max_steps", "epsilon", "alpha", "gamma", "q_init", "check_every",
        "first_visit", "learn_truncated")
#: A schedule table's fields in the order of its string form, and the defaults of the optional.
_SCHEDULE_FIELDS = {"constant": ("start",), "linear": ("start", "end", "episodes"),
                    "exponential": ("start", "decay", "floor"), "visit_count": ("power",)}
_FIELD_DEFAULTS = {"floor": 0.0, "power": 1.0}


def canonical_json(value) -> str:
    """The one JSON text of ``value`` that ids and fingerprints hash: sorted keys, no spaces."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)


def digest(value, n: int = 16) -> str:
    """The first ``n`` hex digits of the SHA-256 of ``value``'s canonical JSON."""
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()[:n]


def without_setting(config: dict) -> dict:
    """``config`` without its ``"setting"`` key (``config`` itself if it has none)."""
    return {k: v for k, v in config.items() if k != SETTING} if SETTING in config else config


def run_id(config: dict) -> str:
    """The run's id: the first 16 hex digits of the SHA-256 of its config's canonical JSON,
    without the config's ``"setting"`` key (a label, not an input of the run)."""
    return digest(without_setting(config))


def _number_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    x = float(value)
    if x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(x)  # the shortest text that reads back to x; no locale involved


def setting_label(value) -> str:
    """The text of one grid value in a setting id, formatted from what the file wrote:
    ``0.5`` → ``0.5``, ``1.0`` → ``1``, ``True`` → ``true``, a string as written,
    ``{"kind": "linear", "start": 1.0, "end": 0.01, "episodes": "50%"}`` →
    ``linear:1:0.01:50%``."""
    if isinstance(value, bool | int | float):
        return _number_text(value)
    if isinstance(value, str):
        return value.strip()
    if isinstance(value, dict):
        kind = str(value.get("kind", "constant")).strip().replace("-", "_")
        parts = [kind]
        for name in _SCHEDULE_FIELDS.get(kind, ()):
            if kind == "constant":
                v = value.get("value", value.get("start"))
            else:
                v = value.get(name, _FIELD_DEFAULTS.get(name))
            parts.append(re.sub(r"\s+", "", v) if isinstance(v, str) else
                         "" if v is None else _number_text(v))
        return ":".join(parts)
    return str(value)


def setting_id(labels: dict[str, str]) -> str:
    """The setting id of one grid point: ``key=label`` for each axis (in the order given, which
    is :data:`AXES`'s), joined with ``,``; :data:`DEFAULT_SETTING` with no axis."""
    return ",".join(f"{k}={v}" for k, v in labels.items()) or DEFAULT_SETTING


def parse_setting_id(sid) -> dict[str, str]:
    """The labels of a setting id, in the id's order (the inverse of :func:`setting_id`):
    ``"alpha=0.1,gamma=0.99"`` → ``{"alpha": "0.1", "gamma": "0.99"}``; ``"default"`` → ``{}``.

    Splitting on ``,`` and then on ``=`` is exact because no label of a valid study contains
    either: :func:`setting_label` writes numbers by ``repr`` or as integers (digits, ``.``,
    ``e``, ``+``, ``-``), booleans as ``true``/``false``, strings as written (for α and ε
    schedules that ``Schedule.coerce`` reads as a kind name and ``:``-separated numbers, for
    ``max_steps`` only ``none``), and schedule tables as ``kind:field:...`` of such numbers and
    shares like ``50%`` (the reader refuses any other share text). A malformed id raises a
    one-line ``ValueError``."""
    if not isinstance(sid, str) or not sid.strip():
        raise ValueError(f"setting: expected a setting id such as 'alpha=0.1,gamma=0.99' or "
                         f"'default', got {sid!r}")
    if sid == DEFAULT_SETTING:
        return {}
    labels: dict[str, str] = {}
    for part in sid.split(","):
        key, sep, label = part.partition("=")
        if not sep or not key or not label or "=" in label:
            raise ValueError(f"setting: expected key=value parts joined with ',', got {sid!r} "
                             f"(part {part!r})")
        if key in labels:
            raise ValueError(f"setting: axis {key!r} given twice in {sid!r}")
        labels[key] = label
    return labels
