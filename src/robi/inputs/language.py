"""Torque inputs as functions of time and state, compiled to a tiny stack machine.

Every input kind — constant, step, ramp, sine, pulse train, piecewise-linear table and an
arithmetic expression of ``t`` and the state — compiles to the same postfix program, evaluated by
one numba function inside the integrator's right-hand side. Expressions are read with Python's
:mod:`ast` *parser* only (nothing is ever evaluated by Python): each node is checked against a
whitelist and translated to the stack machine, so user text can never run code.

Units: t in s; angles in rad; rates in rad/s; torques in N m; frequencies in Hz.

Variables an expression may use: ``t``, ``lean``, ``steer``, ``wheel`` (angles, rad),
``lean_rate``, ``steer_rate``, ``wheel_rate`` (= ``omega``) (rad/s), and ``pi``, ``e``.
Functions: sin cos tan asin acos atan atan2 sinh cosh tanh exp log log10 sqrt abs sign floor
ceil min max clip heaviside where mod hypot. Operators: + − * / ** %, comparisons (1.0 true,
0.0 false), ``a if cond else b``.

>>> Expression("2*sin(pi*t) - 3*lean_rate").evaluate(0.5, [0, 0, 0], [1, 0, 0])
-1.0
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from robi._jit import jit

__all__ = [
    "Constant",
    "Expression",
    "Input",
    "InputError",
    "PiecewiseLinear",
    "PulseTrain",
    "Ramp",
    "Sine",
    "Step",
    "compile_inputs",
    "parse_input",
]

JOINT_NAMES = ("lean", "steer", "wheel")


class InputError(ValueError):
    """A torque input that cannot be used; the message names the field, value and rule."""


# ---------------------------------------------------------------- the stack machine ----------
OP = {
    "const": 0, "t": 1, "q": 2, "qd": 3,
    "add": 10, "sub": 11, "mul": 12, "div": 13, "pow": 14, "neg": 15, "mod": 16,
    "sin": 20, "cos": 21, "tan": 22, "exp": 23, "log": 24, "sqrt": 25, "abs": 26, "tanh": 27,
    "atan": 28, "asin": 29, "acos": 30, "sinh": 31, "cosh": 32, "sign": 33, "floor": 34,
    "ceil": 35, "heaviside": 36, "log10": 37,
    "min": 40, "max": 41, "atan2": 42, "hypot": 43,
    "lt": 50, "le": 51, "gt": 52, "ge": 53, "eq": 54, "ne": 55,
    "where": 60, "clip": 61, "interp": 62,
}
_UNARY = {k: OP[k] for k in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "atan",
                             "asin", "acos", "sinh", "cosh", "sign", "floor", "ceil",
                             "heaviside", "log10")}
_BINARY_FUNCS = {k: OP[k] for k in ("min", "max", "atan2", "hypot", "mod")}
_TERNARY_FUNCS = {"where": OP["where"], "clip": OP["clip"]}
STACK_SIZE = 64


@jit
def eval_program(ops, args, start, stop, pool, t, y, n, stack):  # noqa: C901
    """Evaluate the postfix program ops[start:stop] at time t (s) and state y = [q, q̇] (n
    joints)."""
    sp = 0
    for k in range(start, stop):
        op = ops[k]
        if op == 0:
            stack[sp] = args[k]
            sp += 1
        elif op == 1:
            stack[sp] = t
            sp += 1
        elif op == 2:
            stack[sp] = y[int(args[k])]
            sp += 1
        elif op == 3:
            stack[sp] = y[n + int(args[k])]
            sp += 1
        elif op < 20:
            b = stack[sp - 1]
            a = stack[sp - 2]
            if op == 15:
                stack[sp - 1] = -b
                continue
            sp -= 1
            if op == 10:
                stack[sp - 1] = a + b
            elif op == 11:
                stack[sp - 1] = a - b
            elif op == 12:
                stack[sp - 1] = a * b
            elif op == 13:
                stack[sp - 1] = a / b  # ±inf or nan at b = 0 (numpy error model)
            elif op == 14:
                stack[sp - 1] = a**b
            else:
                stack[sp - 1] = a - b * np.floor(a / b)
        elif op < 40:
            x = stack[sp - 1]
            if op == 20:
                r = np.sin(x)
            elif op == 21:
                r = np.cos(x)
            elif op == 22:
                r = np.tan(x)
            elif op == 23:
                r = np.exp(x)
            elif op == 24:
                r = np.log(x) if x > 0 else (-np.inf if x == 0 else np.nan)
            elif op == 25:
                r = np.sqrt(x) if x >= 0 else np.nan
            elif op == 26:
                r = abs(x)
            elif op == 27:
                r = np.tanh(x)
            elif op == 28:
                r = np.arctan(x)
            elif op == 29:
                r = np.arcsin(x) if abs(x) <= 1 else np.nan
            elif op == 30:
                r = np.arccos(x) if abs(x) <= 1 else np.nan
            elif op == 31:
                r = np.sinh(x)
            elif op == 32:
                r = np.cosh(x)
            elif op == 33:
                r = 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)
            elif op == 34:
                r = np.floor(x)
            elif op == 35:
                r = np.ceil(x)
            elif op == 36:
                r = 1.0 if x >= 0 else 0.0
            else:
                r = np.log10(x) if x > 0 else (-np.inf if x == 0 else np.nan)
            stack[sp - 1] = r
        elif op < 60:
            b = stack[sp - 1]
            a = stack[sp - 2]
            sp -= 1
            if op == 40:
                r = min(a, b)
            elif op == 41:
                r = max(a, b)
            elif op == 42:
                r = np.arctan2(a, b)
            elif op == 43:
                r = np.hypot(a, b)
            elif op == 50:
                r = 1.0 if a < b else 0.0
            elif op == 51:
                r = 1.0 if a <= b else 0.0
            elif op == 52:
                r = 1.0 if a > b else 0.0
            elif op == 53:
                r = 1.0 if a >= b else 0.0
            elif op == 54:
                r = 1.0 if a == b else 0.0
            else:
                r = 1.0 if a != b else 0.0
            stack[sp - 1] = r
        elif op == 60:  # where(cond, a, b)
            b = stack[sp - 1]
            a = stack[sp - 2]
            c = stack[sp - 3]
            sp -= 2
            stack[sp - 1] = a if c != 0.0 else b
        elif op == 61:  # clip(x, lo, hi)
            hi = stack[sp - 1]
            lo = stack[sp - 2]
            x = stack[sp - 3]
            sp -= 2
            stack[sp - 1] = min(max(x, lo), hi)
        else:  # interp(x) over the table at pool[off]: npts, xs..., ys...
            off = int(args[k])
            npts = int(pool[off])
            xs = pool[off + 1 : off + 1 + npts]
            ys = pool[off + 1 + npts : off + 1 + 2 * npts]
            stack[sp - 1] = np.interp(stack[sp - 1], xs, ys)
    return stack[0]


@dataclass
class _Builder:
    """Accumulates (op, arg) pairs and a constant pool for tables."""

    ops: list[int] = field(default_factory=list)
    args: list[float] = field(default_factory=list)
    pool: list[float] = field(default_factory=list)

    def emit(self, name: str, arg: float = 0.0) -> None:
        self.ops.append(OP[name])
        self.args.append(float(arg))

    def since(self, t0: float) -> None:
        """Push t − t0."""
        self.emit("t")
        self.emit("const", t0)
        self.emit("sub")

    def table(self, xs: Sequence[float], ys: Sequence[float]) -> int:
        off = len(self.pool)
        self.pool += [float(len(xs)), *map(float, xs), *map(float, ys)]
        return off


# ---------------------------------------------------------------- input kinds ----------------
class Input:
    """Base of all torque inputs: something that compiles to a postfix program."""

    def emit(self, b: _Builder) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def describe(self) -> str:
        """A short text form (used in result metadata)."""
        return repr(self)

    def evaluate(self, t: float, q: Sequence[float], qd: Sequence[float]) -> float:
        """The torque (N m) at time t (s) and state (q rad, q̇ rad/s)."""
        prog = compile_inputs([self, *[None] * (len(q) - 1)], n=len(q))
        y = np.concatenate([np.asarray(q, float), np.asarray(qd, float)])
        return float(eval_program(prog.ops, prog.args, prog.starts[0], prog.starts[1], prog.pool,
                                  float(t), y, len(q), np.zeros(STACK_SIZE)))


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{name} = {value!r}: must be a finite number")
    return float(value)


@dataclass(frozen=True)
class Constant(Input):
    """τ(t) = value (N m)."""

    value: float

    def __post_init__(self) -> None:
        _finite("value", self.value)

    def emit(self, b: _Builder) -> None:
        b.emit("const", self.value)


@dataclass(frozen=True)
class Step(Input):
    """τ = initial before ``time`` (s), ``value`` from then on (N m)."""

    time: float
    value: float
    initial: float = 0.0

    def __post_init__(self) -> None:
        for k in ("time", "value", "initial"):
            _finite(k, getattr(self, k))

    def emit(self, b: _Builder) -> None:
        b.emit("const", self.initial)
        b.emit("const", self.value - self.initial)
        b.since(self.time)
        b.emit("heaviside")
        b.emit("mul")
        b.emit("add")


@dataclass(frozen=True)
class Ramp(Input):
    """τ = initial + slope·clip(t − start, 0, end − start): rises at ``slope`` (N m/s) from
    ``start`` (s) and holds from ``end`` (s; default never)."""

    start: float
    slope: float
    end: float = math.inf
    initial: float = 0.0

    def __post_init__(self) -> None:
        for k in ("start", "slope", "initial"):
            _finite(k, getattr(self, k))
        if not (self.end > self.start):
            raise InputError(f"end = {self.end!r}: must be later than start = {self.start!r}")

    def emit(self, b: _Builder) -> None:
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
        for k in ("amplitude", "frequency", "phase", "offset"):
            _finite(k, getattr(self, k))

    def emit(self, b: _Builder) -> None:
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
    """Rectangular pulses: ``amplitude`` (N m) for ``width`` s out of every ``period`` s, from
    ``start`` (s); ``base`` otherwise."""

    amplitude: float
    period: float
    width: float
    start: float = 0.0
    base: float = 0.0

    def __post_init__(self) -> None:
        for k in ("amplitude", "period", "width", "start", "base"):
            _finite(k, getattr(self, k))
        if self.period <= 0:
            raise InputError(f"period = {self.period!r}: must be > 0 s")
        if not 0 < self.width <= self.period:
            raise InputError(f"width = {self.width!r}: must be in (0, period = {self.period}] s")

    def emit(self, b: _Builder) -> None:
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
    """Linear interpolation in a table of ``times`` (s, increasing) and ``values`` (N m); the
    end values hold outside the table."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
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

    def emit(self, b: _Builder) -> None:
        off = b.table(self.times, self.values)
        b.emit("t")
        b.emit("interp", off)


_VARIABLES = {
    "t": ("t", 0),
    "lean": ("q", 0), "steer": ("q", 1), "wheel": ("q", 2),
    "lean_rate": ("qd", 0), "steer_rate": ("qd", 1), "wheel_rate": ("qd", 2), "omega": ("qd", 2),
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINOPS = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow",
           ast.Mod: "mod"}
_CMPOPS = {ast.Lt: "lt", ast.LtE: "le", ast.Gt: "gt", ast.GtE: "ge", ast.Eq: "eq",
           ast.NotEq: "ne"}
MAX_EXPRESSION_LENGTH = 2000


@dataclass(frozen=True)
class Expression(Input):
    """An arithmetic expression of ``t`` and the state, e.g. ``"-30*lean - 5*lean_rate"``.

    Parsed with :func:`ast.parse` and translated node by node; anything outside the whitelist
    (attributes, subscripts, unknown names, strings, lambdas, …) is refused with
    :class:`InputError`. Never evaluated by Python.
    """

    text: str
    _tree: ast.expr = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.text, str) or not self.text.strip():
            raise InputError(f"expression = {self.text!r}: must be a non-empty string")
        if len(self.text) > MAX_EXPRESSION_LENGTH:
            raise InputError(
                f"expression of {len(self.text)} characters: at most {MAX_EXPRESSION_LENGTH}"
            )
        try:
            tree = ast.parse(self.text.strip(), mode="eval").body
        except SyntaxError as exc:
            raise InputError(f"expression = {self.text!r}: syntax error: {exc.msg}") from None
        object.__setattr__(self, "_tree", tree)
        self.emit(_Builder())  # validate now, not at run time
        depth = _stack_depth(tree)
        if depth > STACK_SIZE:
            raise InputError(f"expression = {self.text!r}: nested too deeply")

    def describe(self) -> str:
        return self.text

    def emit(self, b: _Builder) -> None:
        self._emit(self._tree, b)

    def _fail(self, node: ast.AST, what: str) -> InputError:
        return InputError(f"expression = {self.text!r}: {what} is not allowed; {_ALLOWED}")

    def _emit(self, node: ast.AST, b: _Builder) -> None:  # noqa: C901
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise self._fail(node, f"the constant {node.value!r}")
            b.emit("const", float(node.value))
        elif isinstance(node, ast.Name):
            if node.id in _VARIABLES:
                kind, idx = _VARIABLES[node.id]
                b.emit(kind, idx)
            elif node.id in _CONSTANTS:
                b.emit("const", _CONSTANTS[node.id])
            else:
                raise self._fail(node, f"the name {node.id!r}")
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            self._emit(node.left, b)
            self._emit(node.right, b)
            b.emit(_BINOPS[type(node.op)])
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            self._emit(node.operand, b)
            if isinstance(node.op, ast.USub):
                b.emit("neg")
        elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMPOPS:
            self._emit(node.left, b)
            self._emit(node.comparators[0], b)
            b.emit(_CMPOPS[type(node.ops[0])])
        elif isinstance(node, ast.IfExp):
            self._emit(node.test, b)
            self._emit(node.body, b)
            self._emit(node.orelse, b)
            b.emit("where")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            name, nargs = node.func.id, len(node.args)
            table = (_UNARY, 1) if name in _UNARY else (_BINARY_FUNCS, 2) if name in \
                _BINARY_FUNCS else (_TERNARY_FUNCS, 3) if name in _TERNARY_FUNCS else (None, 0)
            if table[0] is None:
                raise self._fail(node, f"the function {name!r}")
            if nargs != table[1]:
                raise InputError(
                    f"expression = {self.text!r}: {name}() takes {table[1]} argument(s), "
                    f"got {nargs}"
                )
            for a in node.args:
                self._emit(a, b)
            b.emit(name)
        else:
            raise self._fail(node, f"the construct {type(node).__name__}")


_ALLOWED = (
    "allowed: numbers, + - * / ** %, comparisons, 'a if c else b', the variables "
    + ", ".join(_VARIABLES)
    + ", pi, e and the functions "
    + ", ".join(sorted([*_UNARY, *_BINARY_FUNCS, *_TERNARY_FUNCS]))
)


def _stack_depth(node: ast.AST) -> int:
    children = list(ast.iter_child_nodes(node))
    if not children:
        return 1
    return max(_stack_depth(c) + i for i, c in enumerate(children))


# ---------------------------------------------------------------- compiling ------------------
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
    held: bool = False, field_name: str = "torques",
) -> InputProgram:
    """Compile per-joint torque inputs into one :class:`InputProgram`.

    ``torques`` is None (all zero), a sequence of n inputs, or a mapping from joint name
    (``lean``, ``steer``, ``wheel``) to input. Numbers mean constants; strings are parsed by
    :func:`parse_input`. With ``held``, each joint's torque is a held value (0 until rewritten,
    at ``InputProgram.slots``) plus its input. ``field_name`` names the argument in messages.
    """
    names = JOINT_NAMES if n == 3 else tuple(f"joint{i + 1}" for i in range(n))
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
    b, starts, descr, slots = _Builder(), [0], [], []
    for name, item in zip(names, items, strict=True):
        inp = _as_input(item, f"{field_name}.{name}")
        if held:
            slots.append(len(b.ops))
            b.emit("const", 0.0)
        inp.emit(b)
        if held:
            b.emit("add")
        starts.append(len(b.ops))
        descr.append(f"held + {inp.describe()}" if held else inp.describe())
    return InputProgram(
        np.array(b.ops, dtype=np.int64), np.array(b.args, dtype=np.float64),
        np.array(starts, dtype=np.int64), np.array(b.pool or [0.0], dtype=np.float64),
        tuple(descr), np.array(slots, dtype=np.int64) if held else None,
    )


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
