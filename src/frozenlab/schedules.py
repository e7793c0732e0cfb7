"""Schedules for ε and α, one value per episode, as the report anneals them.

A :class:`Schedule` is a small, validated value object. Kernels never see the object: they get
``Schedule.encode()`` (a kind code and three numbers) and call :func:`schedule_value`, the
formula, which the kernels compile (``algorithms.core.schedule_value``). :meth:`Schedule.values`
evaluates the same formula in NumPy, with the same floating-point operations in the same order,
so the value a kernel used in episode ``k`` is recomputed exactly afterwards without being
stored (``tests/test_schedules.py`` checks it bit for bit against the compiled formula). This
module imports no numba: the study files, the store and the report read schedules without it.

Kinds:
    constant(v)                      v
    linear(start, end, episodes)     start → end linearly over ``episodes`` episodes, then end
    exponential(start, decay, floor) max(floor, start · decayᵏ)
    visit_count(power=1)             α only: 1 / n(s, a)^power, n = updates of (s, a) so far
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np

__all__ = ["Schedule", "schedule_value", "has_share", "number_label", "parse_number", "CONSTANT",
           "LINEAR", "EXPONENTIAL", "VISIT_COUNT", "FIELDS", "SHARE"]

CONSTANT, LINEAR, EXPONENTIAL, VISIT_COUNT = 0, 1, 2, 3
KIND_NAMES = {"constant": CONSTANT, "linear": LINEAR, "exponential": EXPONENTIAL,
              "visit_count": VISIT_COUNT}
#: Each kind's fields, in the order of its label (``linear:start:end:episodes``).
FIELDS = {"constant": ("start",), "linear": ("start", "end", "episodes"),
          "exponential": ("start", "decay", "floor"), "visit_count": ("power",)}
#: The fields that may be left out, and their values then.
OPTIONAL = {"floor": 0.0, "power": 1.0}
#: A linear schedule's episodes as a share of the training length: ``50%``, ``12.5%``.
SHARE = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*%\s*$")
_EXAMPLES = ("expected e.g. '0.1', 'linear:1:0.01:5000', 'linear:1:0.01:50%', "
             "'exponential:1:0.999:0.01' or 'visit_count'")


#: Above this exponent numba computes ``b ** k`` (a float to an integer power) as
#: ``math.pow(b, float(k))``; up to it, by repeated squaring (numba's ``int_power``).
_SQUARING_MAX = 0x10000


def schedule_value(kind, a, b, c, k):
    """The value of an encoded schedule at episode ``k`` (0-based). ``VISIT_COUNT`` returns the
    power; the kernel applies 1/n(s, a)^power itself. Plain Python that the kernels compile with
    numba (``algorithms.core``), where ``b**k`` is numba's float-to-integer power;
    :meth:`Schedule.values` evaluates it for every episode at once, with the same operations."""
    if kind == CONSTANT:
        return a
    if kind == LINEAR:  # a = start, b = end, c = episodes over which to anneal
        if k >= c:
            return b
        return a + (b - a) * (k / c)
    if kind == EXPONENTIAL:  # a = start, b = decay per episode, c = floor
        v = a * b**k
        return v if v > c else c
    return a  # VISIT_COUNT: the power


@dataclass(frozen=True)
class Schedule:
    kind: str
    start: float
    end: float | None = None
    episodes: int | None = None
    decay: float | None = None
    floor: float | None = None
    power: float | None = None

    # ----------------------------------------------------------------- constructors
    @classmethod
    def constant(cls, value: float) -> Schedule:
        return cls("constant", float(value))

    @classmethod
    def linear(cls, start: float, end: float, episodes: int) -> Schedule:
        return cls("linear", float(start), end=float(end), episodes=int(episodes))

    @classmethod
    def exponential(cls, start: float, decay: float, floor: float = 0.0) -> Schedule:
        return cls("exponential", float(start), decay=float(decay), floor=float(floor))

    @classmethod
    def visit_count(cls, power: float = 1.0) -> Schedule:
        return cls("visit_count", 1.0, power=float(power))

    @classmethod
    def coerce(cls, spec, name: str, episodes: int | None = None) -> Schedule:
        """A schedule from any form frozenlab writes or reads: a number (constant), a
        :class:`Schedule`, a mapping such as ``{"kind": "linear", "start": 1, "end": 0.01,
        "episodes": 5000}``, or its label, ``"0.1"``, ``"constant:0.1"``,
        ``"linear:1:0.01:5000"``, ``"exponential:1:0.999:0.01"``, ``"visit_count"``,
        ``"visit_count:0.8"`` (the setting labels of ``frozenlab.study.ids.setting_label`` and
        :meth:`label`).

        A linear schedule's ``episodes`` may be a share of the training length, ``"50%"``
        (``"linear:1:0.01:50%"``, or ``"50%"`` in the mapping): it needs ``episodes``, the run's
        number of episodes, and becomes ``max(1, round(episodes · share / 100))``. Anything
        else raises a one-line ``ValueError`` that starts with ``name``."""
        if isinstance(spec, Schedule):
            return spec
        if isinstance(spec, bool):
            raise ValueError(f"{name}: expected a number or a schedule, got {spec!r}")
        if isinstance(spec, int | float | np.floating | np.integer):
            return cls.constant(float(spec))
        shown = spec
        if isinstance(spec, str):
            spec = _read_label(spec, name)
        if isinstance(spec, dict):
            return cls._from_table(spec, name, episodes, shown)
        what = "a list" if isinstance(spec, list | tuple) else type(spec).__name__
        raise ValueError(f"{name}: expected a number or a schedule, got {what} {_show(spec)}")

    @classmethod
    def _from_table(cls, spec: dict, name: str, episodes: int | None, shown) -> Schedule:
        """:meth:`coerce` of a mapping (also what a label reads as)."""
        spec = dict(spec)
        kind = spec.pop("kind", "constant")
        if not isinstance(kind, str):
            raise ValueError(f"{name}: schedule kind must be a string, got {kind!r}")
        kind = kind.strip().replace("-", "_")
        if kind not in FIELDS:
            raise ValueError(f"{name}: unknown schedule kind {kind!r}, expected one of "
                             f"{', '.join(FIELDS)}")
        if kind == "constant" and "value" in spec:
            if "start" in spec:
                raise ValueError(f"{name}: a constant schedule takes 'start' or 'value', "
                                 "not both")
            spec["start"] = spec.pop("value")
        values: dict[str, float | int] = {}
        for key in FIELDS[kind]:
            if key not in spec:
                if key not in OPTIONAL:
                    raise ValueError(f"{name}: a {kind} schedule needs {key!r}")
                values[key] = OPTIONAL[key]
                continue
            value = spec.pop(key)
            if key == "episodes":
                values[key] = _episodes(value, name, episodes, shown)
            elif isinstance(value, bool) or not isinstance(
                    value, int | float | np.floating | np.integer):
                raise ValueError(f"{name}: schedule field {key!r} must be a number, got "
                                 f"{_show(value)}")
            else:
                values[key] = float(value)
        if spec:
            raise ValueError(f"{name}: unknown schedule field(s) {', '.join(map(repr, spec))} "
                             f"for a {kind} schedule")
        if kind == "constant":
            return cls.constant(values["start"])
        if kind == "linear":
            return cls("linear", float(values["start"]), end=float(values["end"]),
                       episodes=int(values["episodes"]))
        if kind == "exponential":
            return cls.exponential(values["start"], values["decay"], values["floor"])
        return cls.visit_count(values["power"])

    def label(self) -> str:
        """The schedule's label, the text a setting id holds and :meth:`coerce` reads back to
        this schedule: ``0.1``, ``linear:1:0.01:5000``, ``exponential:1:0.999:0.01``,
        ``visit_count`` (power 1) or ``visit_count:0.8``; numbers by :func:`number_label`."""
        if self.kind == "constant":
            return number_label(self.start)
        if self.kind == "visit_count":
            power = 1.0 if self.power is None else self.power
            return "visit_count" if power == 1.0 else f"visit_count:{number_label(power)}"
        numbers = ((self.start, self.end, self.episodes) if self.kind == "linear" else
                   (self.start, self.decay, self.floor))
        return ":".join([self.kind, *(number_label(x) for x in numbers)])

    # ----------------------------------------------------------------- checks
    def validate(self, name: str, low: float, high: float, low_open: bool = False) -> Schedule:
        """Check every value the schedule can take lies in [low, high] (or (low, high])."""
        def check(v, what):
            if not isinstance(v, float) or not math.isfinite(v):
                raise ValueError(f"{name}: {what} must be a finite number, got {v!r}")
            bad = v <= low if low_open else v < low
            if bad or v > high:
                lo = "(" if low_open else "["
                raise ValueError(f"{name}: {what} = {v:g} is outside {lo}{low:g}, {high:g}]")

        if self.kind == "visit_count":
            if name != "alpha":
                raise ValueError(f"{name}: a visit_count schedule is for alpha only")
            if not (isinstance(self.power, float) and 0.5 < self.power <= 1.0):
                raise ValueError(f"{name}: visit_count power must be in (0.5, 1], "
                                 f"got {self.power!r}")
            return self
        check(self.start, "start" if self.kind != "constant" else "value")
        if self.kind == "linear":
            check(self.end, "end")
            if not isinstance(self.episodes, int) or self.episodes < 1:
                raise ValueError(f"{name}: linear episodes must be an integer >= 1, "
                                 f"got {self.episodes!r}")
        elif self.kind == "exponential":
            if not (isinstance(self.decay, float) and 0.0 < self.decay <= 1.0):
                raise ValueError(f"{name}: exponential decay must be in (0, 1], got {self.decay!r}")
            check(self.floor, "floor")
        return self

    # ----------------------------------------------------------------- use
    def encode(self) -> tuple[int, float, float, float]:
        """(kind code, a, b, c) for :func:`schedule_value`."""
        if self.kind == "constant":
            return CONSTANT, self.start, 0.0, 0.0
        if self.kind == "linear":
            if self.end is None or self.episodes is None:
                raise ValueError("a linear schedule needs end and episodes")
            return LINEAR, self.start, float(self.end), float(self.episodes)
        if self.kind == "exponential":
            if self.decay is None or self.floor is None:
                raise ValueError("an exponential schedule needs decay and floor")
            return EXPONENTIAL, self.start, float(self.decay), float(self.floor)
        if self.power is None:
            raise ValueError("a visit_count schedule needs power")
        return VISIT_COUNT, float(self.power), 0.0, 0.0

    def values(self, episodes: int) -> np.ndarray:
        """The value in each of the first ``episodes`` episodes (NaN for ``visit_count``, whose
        value depends on the state-action pair)."""
        if self.kind == "visit_count":
            return np.full(episodes, np.nan)
        kind, a, b, c = self.encode()
        k = np.arange(episodes)
        if kind == CONSTANT:
            return np.full(episodes, a)
        if kind == LINEAR:
            return np.where(k >= c, b, a + (b - a) * (k / c))
        v = a * _integer_powers(b, episodes)
        return np.where(v > c, v, c)

    def to_dict(self) -> dict:
        """The fields that define the schedule; ``Schedule.coerce`` reads it back."""
        if self.kind == "visit_count":
            return {"kind": "visit_count", "power": self.power}
        if self.kind == "constant":
            return {"kind": "constant", "start": self.start}
        return {k: v for k, v in self.__dict__.items() if v is not None}

    def __str__(self) -> str:
        if self.kind == "constant":
            return f"{self.start:g}"
        if self.kind == "linear":
            return f"linear {self.start:g}→{self.end:g} over {self.episodes}"
        if self.kind == "exponential":
            return f"{self.start:g}·{self.decay:g}^k, floor {self.floor:g}"
        return "1/n" if self.power == 1.0 else f"1/n^{self.power:g}"


def number_label(value) -> str:
    """A number as a label writes it: an integral value without a fraction (``1.0`` → ``1``),
    any other in its shortest round-trip form (Python's ``repr``: ``0.01``, ``1e-05``), so
    that ``float(number_label(x)) == x``; booleans ``true`` and ``false``. No locale."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    x = float(value)
    if x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return repr(x)


def has_share(spec) -> bool:
    """Whether a schedule spec gives a linear schedule's episodes as a share (``"50%"``), so
    that what it resolves to depends on the training length."""
    if isinstance(spec, dict):
        return isinstance(spec.get("episodes"), str)
    return isinstance(spec, str) and "%" in spec


def _show(value) -> str:
    """A value as an error line quotes it, at most 60 characters (``validate.show``'s rule;
    this base module imports nothing of the package)."""
    text = repr(value) if not isinstance(value, dict | list) else json.dumps(value, default=str)
    return text if len(text) <= 60 else text[:57] + "..."


def parse_number(text: str) -> float | None:
    """The number ``text`` spells, or None when it spells none."""
    try:
        return float(text)
    except ValueError:
        return None


def _read_label(text: str, name: str) -> dict:
    """A schedule's label (``kind:field:...``, or a number) as the mapping it stands for; the
    fields as numbers, a linear schedule's episodes as an integer or a share text."""
    parts = [p.strip() for p in text.strip().split(":")]
    kind = parts[0].replace("-", "_")  # "visit-count"; a number keeps its "-" ("1e-05")
    if len(parts) == 1 and kind not in FIELDS:
        value = parse_number(parts[0])
        if value is None:
            raise ValueError(f"{name}: cannot read schedule {text!r}; {_EXAMPLES}")
        return {"kind": "constant", "start": value}
    if kind not in FIELDS:
        raise ValueError(f"{name}: unknown schedule kind {kind!r}, expected one of "
                         f"{', '.join(FIELDS)}")
    fields = FIELDS[kind]
    if len(parts) - 1 > len(fields):
        raise ValueError(f"{name}: schedule {text!r} has too many numbers for {kind} "
                         f"({', '.join(fields)})")
    out: dict = {"kind": kind}
    for key, part in zip(fields, parts[1:], strict=False):
        if key == "episodes" and "%" in part:
            out[key] = part  # a share, resolved (or refused) with the table's fields
            continue
        value = parse_number(part)
        if value is None:
            raise ValueError(f"{name}: cannot read schedule {text!r} ({key} {part!r} is not a "
                             f"number); {_EXAMPLES}")
        if key == "episodes" and value.is_integer():
            out[key] = int(value)
        else:
            out[key] = value
    return out


def _episodes(value, name: str, episodes: int | None, shown) -> int:
    """A linear schedule's ``episodes``: an integer, or a share of ``episodes`` (the run's
    training length) such as ``"50%"``."""
    if isinstance(value, str):
        m = SHARE.match(value)
        if not m:
            raise ValueError(f"{name}: linear episodes must be an integer >= 1 or a share of the "
                             f"training length such as '50%', got {value!r}")
        share = float(m.group(1))
        if not 0.0 < share <= 100.0:
            raise ValueError(f"{name}: linear episodes share must be in (0%, 100%], got "
                             f"{value!r}")
        if episodes is None:
            raise ValueError(f"{name}: {_show(shown)} gives its episodes as a share of the "
                             f"training length ({value.strip()}), but no training length was "
                             "given to read it against; give a number of episodes instead")
        return max(1, round(episodes * share / 100.0))
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name}: linear episodes must be an integer >= 1 or a share of the "
                         f"training length such as '50%', got {_show(value)}")
    return int(value)


def _integer_powers(b: float, n: int) -> np.ndarray:
    """``b ** k`` for k = 0 .. n - 1, bit for bit as numba computes a float to an integer power
    (``numba.cpython.numbers.int_power_impl``): for k up to ``_SQUARING_MAX``, r = 1 and, for
    each bit of k from the lowest, r *= x when the bit is set, with x = b, b², b⁴, ... (each the
    square of the last); above it, ``math.pow(b, float(k))``."""
    k = np.arange(n)
    out = np.ones(n)
    x = b
    for bit in range(min(n - 1, _SQUARING_MAX).bit_length()):
        odd = ((k >> bit) & 1).astype(bool) & (k <= _SQUARING_MAX)
        out[odd] *= x
        x *= x
    if n > _SQUARING_MAX + 1:
        out[_SQUARING_MAX + 1:] = [math.pow(b, float(j)) for j in range(_SQUARING_MAX + 1, n)]
    return out
