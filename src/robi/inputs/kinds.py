"""The input kinds.

Constant, step, ramp, sine, pulse train and piecewise-linear table (N m of t in s), each emitting
its postfix program.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robi.inputs.machine import STACK_SIZE, Builder, InputError, eval_program

__all__ = ["Constant", "Input", "PiecewiseLinear", "PulseTrain", "Ramp", "Sine", "Step"]


class Input:
    """Base of all torque inputs: something that compiles to a postfix program."""

    def emit(self, b: Builder) -> None:  # pragma: no cover - interface
        """Emit the postfix program into ``b``."""
        raise NotImplementedError

    def describe(self) -> str:
        """Return a short text form (used in result metadata)."""
        return repr(self)

    def evaluate(self, t: float, q: Sequence[float], qd: Sequence[float]) -> float:
        """Return the torque (N m) at time t (s) and state (q rad, q̇ rad/s)."""
        b = Builder()
        self.emit(b)
        y = np.concatenate([np.asarray(q, float), np.asarray(qd, float)])
        return float(eval_program(np.array(b.ops, dtype=np.int64), np.array(b.args, float), 0,
                                  len(b.ops), np.array(b.pool or [0.0], float), float(t), y,
                                  len(q), np.zeros(STACK_SIZE)))


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{name} = {value!r}: must be a finite number")
    return float(value)


@dataclass(frozen=True)
class Constant(Input):
    """τ(t) = value (N m)."""

    value: float

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        _finite("value", self.value)

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        b.emit("const", self.value)


@dataclass(frozen=True)
class Step(Input):
    """τ = initial before ``time`` (s), ``value`` from then on (N m)."""

    time: float
    value: float
    initial: float = 0.0

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        for k in ("time", "value", "initial"):
            _finite(k, getattr(self, k))

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        b.emit("const", self.initial)
        b.emit("const", self.value - self.initial)
        b.since(self.time)
        b.emit("heaviside")
        b.emit("mul")
        b.emit("add")


@dataclass(frozen=True)
class Ramp(Input):
    """τ = initial + slope·clip(t − start, 0, end − start).

    Rises at ``slope`` (N m/s) from ``start`` (s) and holds from ``end`` (s; default never).
    """

    start: float
    slope: float
    end: float = math.inf
    initial: float = 0.0

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        for k in ("start", "slope", "initial"):
            _finite(k, getattr(self, k))
        if not (self.end > self.start):
            raise InputError(f"end = {self.end!r}: must be later than start = {self.start!r}")

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        b.emit("const", self.initial)
        b.emit("const", self.slope)
        b.since(self.start)
        b.emit("const", 0.0)
        b.emit("const", min(self.end - self.start, 1e300))
        b.emit("clip")
        b.emit("mul")
        b.emit("add")


@dataclass(frozen=True)
class Sine(Input):
    """τ = offset + amplitude·sin(2π·frequency·t + phase); frequency in Hz, phase in rad."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        for k in ("amplitude", "frequency", "phase", "offset"):
            _finite(k, getattr(self, k))

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        b.emit("const", self.offset)
        b.emit("const", self.amplitude)
        b.emit("const", 2 * math.pi * self.frequency)
        b.emit("t")
        b.emit("mul")
        b.emit("const", self.phase)
        b.emit("add")
        b.emit("sin")
        b.emit("mul")
        b.emit("add")


@dataclass(frozen=True)
class PulseTrain(Input):
    """Rectangular pulses.

    ``amplitude`` (N m) for ``width`` s out of every ``period`` s, from ``start`` (s); ``base``
    otherwise.
    """

    amplitude: float
    period: float
    width: float
    start: float = 0.0
    base: float = 0.0

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        for k in ("amplitude", "period", "width", "start", "base"):
            _finite(k, getattr(self, k))
        if self.period <= 0:
            raise InputError(f"period = {self.period!r}: must be > 0 s")
        if not 0 < self.width <= self.period:
            raise InputError(f"width = {self.width!r}: must be in (0, period = {self.period}] s")

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        # base + (amplitude − base)·H(t − start)·[mod(t − start, period) < width]
        b.emit("const", self.base)
        b.emit("const", self.amplitude - self.base)
        b.since(self.start)
        b.emit("heaviside")
        b.emit("mul")
        b.since(self.start)
        b.emit("const", self.period)
        b.emit("mod")
        b.emit("const", self.width)
        b.emit("lt")
        b.emit("mul")
        b.emit("add")


@dataclass(frozen=True)
class PiecewiseLinear(Input):
    """Linear interpolation in a table of ``times`` (s, increasing) and ``values`` (N m).

    The end values hold outside the table.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        """Check the fields; an InputError names the one refused."""
        times = tuple(_finite("times", v) for v in self.times)
        values = tuple(_finite("values", v) for v in self.values)
        if len(times) < 1 or len(times) != len(values):
            raise InputError(
                f"times has {len(times)} entries and values {len(values)}: "
                "need the same number, at least one"
            )
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise InputError(f"times = {list(times)!r}: must be strictly increasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        off = b.table(self.times, self.values)
        b.emit("t")
        b.emit("interp", off)
