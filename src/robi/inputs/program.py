"""Compiling per-actuator inputs into one program, and reading inputs from text."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from robi.inputs.expression import Expression
from robi.inputs.kinds import (
    Constant,
    Input,
    PiecewiseLinear,
    PulseTrain,
    Ramp,
    Sine,
    Step,
    _finite,
)
from robi.inputs.machine import (
    OP,
    STACK_SIZE,
    Builder,
    InputError,
    eval_program,
    program_depth,
)

__all__ = ["ACTUATORS", "InputProgram", "compile_inputs", "parse_input"]

#: the one table of the actuators' names, in order, for every model: lean (roll), steer and
#: wheel (drive) torque, N m (ROBI's joints carry the same names)
ACTUATORS = ("lean", "steer", "wheel")


@dataclass(frozen=True)
class InputProgram:
    """Postfix programs for n joints: joint i's program is ops[starts[i]:starts[i+1]]."""

    ops: np.ndarray
    args: np.ndarray
    starts: np.ndarray
    pool: np.ndarray
    descriptions: tuple[str, ...]
    #: with ``compile_inputs(..., held=True)``: per joint, the index into ``args`` of the held
    #: torque that its input adds to (a controller rewrites it every period); else None
    slots: np.ndarray | None = None

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ops, args, starts, pool): the program as the compiled code takes it."""
        return (self.ops, self.args, self.starts, self.pool)

    def evaluate(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Torques (N m) of every joint at t (s) and state (q, q̇)."""
        stack = np.zeros(STACK_SIZE)
        n = len(self.starts) - 1
        y = np.concatenate([np.asarray(q, float), np.asarray(qd, float)])
        return np.array([
            eval_program(self.ops, self.args, self.starts[i], self.starts[i + 1], self.pool,
                         float(t), y, n, stack) for i in range(n)
        ])


def _as_input(value: object, field_name: str) -> Input:
    if isinstance(value, Input):
        return value
    if value is None:
        return Constant(0.0)
    if isinstance(value, int | float) and not isinstance(value, bool):
        return Constant(_finite(field_name, value))
    if isinstance(value, str):
        try:
            return parse_input(value)
        except InputError as exc:
            raise InputError(f"{field_name}: {exc}") from None
    raise InputError(
        f"{field_name} = {value!r}: allowed: a number (N m), an input such as Sine(...), or a "
        "string (an expression or 'kind:key=value,...')"
    )


def compile_inputs(
    torques: Mapping[str, object] | Sequence[object] | None, n: int = 3,
    held: bool = False, field_name: str = "torques", names: Sequence[str] | None = None,
) -> InputProgram:
    """Compile per-joint torque inputs into one :class:`InputProgram`.

    ``torques`` is None (all zero), a sequence of n inputs, or a mapping from joint name
    (``names``; default ``lean``, ``steer``, ``wheel`` for three joints, else ``joint1``, …) to
    input. Numbers mean constants; strings are parsed by :func:`parse_input`. With ``held``,
    each joint's torque is a held value (0 until rewritten, at ``InputProgram.slots``) plus its
    input. ``field_name`` names the argument in messages.
    """
    if names is not None:
        names, n = tuple(names), len(names)
    else:
        names = ACTUATORS if n == 3 else tuple(f"joint{i + 1}" for i in range(n))
    if torques is None:
        items: list[object] = [None] * n
    elif isinstance(torques, Mapping):
        unknown = set(torques) - set(names)
        if unknown:
            raise InputError(
                f"{field_name} has unknown joint(s) {sorted(unknown)}; allowed: "
                f"{', '.join(names)}"
            )
        items = [torques.get(k) for k in names]
    else:
        items = list(torques)
        if len(items) != n:
            raise InputError(f"{field_name} has {len(items)} entries; allowed: {n} (one per "
                             "joint)")
    b, starts, descr, slots = Builder(), [0], [], []
    for name, item in zip(names, items, strict=True):
        inp = _as_input(item, f"{field_name}.{name}")
        if held:
            slots.append(len(b.ops))
            b.emit("const", 0.0)
        inp.emit(b)
        if held:
            b.emit("add")
        _check_variables(b, starts[-1], n, f"{field_name}.{name}")
        need = program_depth(b.ops[starts[-1]:])
        if need > STACK_SIZE:  # every evaluation would write past the machine's stack
            raise InputError(f"{field_name}.{name}: needs {need} stack slots"
                             f"{' with the held torque' if held else ''}; allowed: at most "
                             f"{STACK_SIZE}")
        starts.append(len(b.ops))
        descr.append(f"held + {inp.describe()}" if held else inp.describe())
    return InputProgram(
        np.array(b.ops, dtype=np.int64), np.array(b.args, dtype=np.float64),
        np.array(starts, dtype=np.int64), np.array(b.pool or [0.0], dtype=np.float64),
        tuple(descr), np.array(slots, dtype=np.int64) if held else None,
    )


def _check_variables(b: Builder, start: int, n: int, field_name: str) -> None:
    """Refuse a joint's program that reads a joint the model does not have (rider_lean)."""
    for op, arg in zip(b.ops[start:], b.args[start:], strict=True):
        if op in (OP["q"], OP["qd"]) and int(arg) >= n:
            name = "rider_lean" + ("_rate" if op == OP["qd"] else "")
            raise InputError(f"{field_name}: reads {name}, which this model does not have (a "
                             "leaning rider's: give the bicycle's rider a hip hinge)")


_KINDS: dict[str, type[Input]] = {
    "const": Constant, "constant": Constant, "step": Step, "ramp": Ramp, "sine": Sine,
    "pulse": PulseTrain, "pulse_train": PulseTrain, "table": PiecewiseLinear,
    "piecewise_linear": PiecewiseLinear,
}
_SPEC = re.compile(r"^\s*([a-z_]+)\s*:(.*)$")


def parse_input(text: str) -> Input:
    """Read an input from text, as the CLI and the GUI take it.

    ``"const:2.5"``, ``"step:time=1,value=2"``, ``"ramp:start=0,slope=0.5,end=4"``,
    ``"sine:amplitude=1,frequency=0.5,phase=0,offset=0"``,
    ``"pulse:amplitude=5,period=2,width=0.1,start=1"``, ``"table:0=0;1=2;3=0"`` (time=value
    pairs), or any expression (``"0.2*sin(2*pi*t) - 3*lean_rate"``).

    >>> parse_input("step:time=1,value=2")
    Step(time=1.0, value=2.0, initial=0.0)
    """
    m = _SPEC.match(text)
    if not m or m.group(1) not in _KINDS:
        return Expression(text)
    kind, body = _KINDS[m.group(1)], m.group(2).strip()
    if kind is Constant:
        return Constant(_number("value", body))
    if kind is PiecewiseLinear:
        pairs = [p.split("=") for p in body.split(";") if p.strip()]
        if any(len(p) != 2 for p in pairs):
            raise InputError(f"table = {body!r}: allowed: time=value pairs separated by ';'")
        return PiecewiseLinear(tuple(_number("times", p[0]) for p in pairs),
                               tuple(_number("values", p[1]) for p in pairs))
    kwargs: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in body.split(","))):
        key, sep, val = part.partition("=")
        if not sep:
            raise InputError(f"{m.group(1)}: {part!r} is not key=value")
        kwargs[key.strip()] = _number(key.strip(), val)
    try:
        return kind(**kwargs)
    except TypeError:
        fields = [f for f in kind.__dataclass_fields__ if not f.startswith("_")]
        raise InputError(
            f"{m.group(1)}: got {sorted(kwargs)}; allowed keys: {', '.join(fields)}"
        ) from None


def _number(name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name} = {text.strip()!r}: must be a number") from None
    return _finite(name, value)
