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

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Schedule", "schedule_value", "CONSTANT", "LINEAR", "EXPONENTIAL", "VISIT_COUNT"]

CONSTANT, LINEAR, EXPONENTIAL, VISIT_COUNT = 0, 1, 2, 3
KIND_NAMES = {"constant": CONSTANT, "linear": LINEAR, "exponential": EXPONENTIAL,
              "visit_count": VISIT_COUNT}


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
    def coerce(cls, spec, name: str) -> Schedule:
        """A schedule from a number (constant), a :class:`Schedule`, a mapping such as
        ``{"kind": "linear", "start": 1, "end": 0.01, "episodes": 5000}``, or a string
        ``"linear:1:0.01:5000"``, ``"exponential:1:0.999:0.01"``, ``"visit_count"``, ``"0.1"``."""
        if isinstance(spec, Schedule):
            return spec
        if isinstance(spec, bool):
            raise ValueError(f"{name}: expected a number or a schedule, got {spec!r}")
        if isinstance(spec, int | float | np.floating | np.integer):
            return cls.constant(float(spec))
        if isinstance(spec, str):
            parts = spec.strip().split(":")
            kind = parts[0].strip().replace("-", "_")
            try:
                if len(parts) == 1 and kind not in KIND_NAMES:
                    return cls.constant(float(kind))
                nums = [float(p) for p in parts[1:]]
            except ValueError:
                raise ValueError(
                    f"{name}: cannot read schedule {spec!r}; expected e.g. '0.1', "
                    "'linear:1:0.01:5000', 'exponential:1:0.999:0.01' or 'visit_count'"
                ) from None
            fields = {"constant": ("start",), "linear": ("start", "end", "episodes"),
                      "exponential": ("start", "decay", "floor"), "visit_count": ("power",)}
            if kind not in fields:
                raise ValueError(f"{name}: unknown schedule kind {kind!r}, expected one of "
                                 f"{', '.join(fields)}")
            if len(nums) > len(fields[kind]):
                raise ValueError(f"{name}: schedule {spec!r} has too many numbers for {kind} "
                                 f"({', '.join(fields[kind])})")
            spec = {"kind": kind, **dict(zip(fields[kind], nums, strict=False))}
        if isinstance(spec, dict):
            spec = dict(spec)
            kind = str(spec.pop("kind", "constant")).replace("-", "_")
            try:
                if kind == "constant":
                    sched = cls.constant(spec.pop("value", spec.pop("start", None)))
                elif kind == "linear":
                    sched = cls.linear(spec.pop("start"), spec.pop("end"), spec.pop("episodes"))
                elif kind == "exponential":
                    sched = cls.exponential(spec.pop("start"), spec.pop("decay"),
                                            spec.pop("floor", 0.0))
                elif kind == "visit_count":
                    sched = cls.visit_count(spec.pop("power", 1.0))
                else:
                    raise ValueError(f"{name}: unknown schedule kind {kind!r}, expected one of "
                                     f"{', '.join(KIND_NAMES)}")
            except KeyError as exc:
                raise ValueError(f"{name}: a {kind} schedule needs {exc.args[0]!r}") from None
            except TypeError:
                raise ValueError(f"{name}: schedule values must be numbers, got {spec!r}") from None
            if spec:
                raise ValueError(f"{name}: unknown schedule field(s) {', '.join(map(repr, spec))} "
                                 f"for a {kind} schedule")
            return sched
        raise ValueError(f"{name}: expected a number or a schedule, got {spec!r}")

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
