"""The stack machine every torque input compiles to.

Opcodes, the compiled evaluator that runs inside the integrator's right-hand side, and the builder
that emits programs. Units: t in s, angles in rad, rates in rad/s, torques in N m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from robi._jit import jit

__all__ = ["BINARY_FUNCS", "OP", "STACK_SIZE", "TERNARY_FUNCS", "UNARY", "Builder", "InputError",
           "eval_program", "input_value", "program_depth"]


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
UNARY = {k: OP[k] for k in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "atan",
                             "asin", "acos", "sinh", "cosh", "sign", "floor", "ceil",
                             "heaviside", "log10")}
BINARY_FUNCS = {k: OP[k] for k in ("min", "max", "atan2", "hypot", "mod")}
TERNARY_FUNCS = {"where": OP["where"], "clip": OP["clip"]}
STACK_SIZE = 64
_CONST, _ADD = OP["const"], OP["add"]  # module ints: compile-time constants to numba


@jit
def input_value(ops, args, start, stop, pool, t, y, n, stack):
    """Evaluate one input, ops[start:stop], at (t, y): :func:`eval_program`'s value.

    The two programs nearly every run has are read off without the stack machine: a constant
    (one op) and a controller's held torque plus a constant disturbance (const, const, add:
    the same sum, in the same order). The models' right-hand sides call it for each actuator.
    Not inlined: inlined into the Whipple right-hand side, itself inlined through an overload,
    its branches made numba print six NumbaIRAssumptionWarnings at every fresh compilation
    (numba issue #9489), and as a call the closed-loop runs measured the same.
    """
    if stop == start + 1 and ops[start] == _CONST:
        return args[start]
    if (stop == start + 3 and ops[start] == _CONST and ops[start + 1] == _CONST
            and ops[start + 2] == _ADD):
        return args[start] + args[start + 1]
    return eval_program(ops, args, start, stop, pool, t, y, n, stack)


@jit
def eval_program(ops, args, start, stop, pool, t, y, n, stack):  # noqa: C901
    """Evaluate the program ops[start:stop] at time t (s) and state y = [q, q̇] (n joints)."""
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
            stack[sp - 1] = _interp(stack[sp - 1], pool, int(args[k]))
    return stack[0]


@jit
def _interp(x, pool, off):
    """``np.interp(x, xs, ys)`` over the table at ``pool[off]`` (npts, xs…, ys…), bit for bit.

    numpy's formula, written out: numba's own ``np.interp`` lives in ``numba.np.arraymath``,
    which a cached kernel using it must import in every process, and that module imports
    scipy.linalg (to check for a BLAS): 0.2-0.4 s of each command's start. ``xs`` is strictly
    increasing (:class:`robi.inputs.kinds.PiecewiseLinear` checks it).
    """
    npts = int(pool[off])
    xs = off + 1
    ys = xs + npts
    if x != x:
        return x
    if x < pool[xs]:
        return pool[ys]
    last = npts - 1
    if x >= pool[xs + last]:
        return pool[ys + last]
    lo, hi = 0, last  # xs[lo] <= x < xs[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if pool[xs + mid] <= x:
            lo = mid
        else:
            hi = mid
    slope = (pool[ys + lo + 1] - pool[ys + lo]) / (pool[xs + lo + 1] - pool[xs + lo])
    r = slope * (x - pool[xs + lo]) + pool[ys + lo]
    if r != r:  # as numpy: an infinite slope at x = xs[lo] (ys overflowing their difference)
        r = slope * (x - pool[xs + lo + 1]) + pool[ys + lo + 1]
        if r != r and pool[ys + lo] == pool[ys + lo + 1]:
            r = pool[ys + lo]
    return r


def program_depth(ops: Sequence[int]) -> int:
    """Count the stack slots a program uses at its deepest: what :func:`eval_program` writes.

    Parameters
    ----------
    ops : sequence of int
        Opcodes (:data:`OP`).

    Returns
    -------
    int
        The largest number of values on the stack at once.
    """
    sp = deepest = 0
    for op in ops:
        sp += _STACK_EFFECT[op]
        deepest = max(deepest, sp)
    return deepest


#: how each opcode changes the stack's height
_STACK_EFFECT = {code: (1 if code < 10 else 0 if code == 15 or 20 <= code < 40 or code == 62
                        else -2 if code in (60, 61) else -1) for code in OP.values()}


@dataclass
class Builder:
    """Accumulates (op, arg) pairs and a constant pool for tables."""

    ops: list[int] = field(default_factory=list)
    args: list[float] = field(default_factory=list)
    pool: list[float] = field(default_factory=list)

    def emit(self, name: str, arg: float = 0.0) -> None:
        """Append one instruction: the opcode's name and its argument."""
        self.ops.append(OP[name])
        self.args.append(float(arg))

    def since(self, t0: float) -> None:
        """Push t − t0."""
        self.emit("t")
        self.emit("const", t0)
        self.emit("sub")

    def table(self, xs: Sequence[float], ys: Sequence[float]) -> int:
        """Add a table (xs, ys) to the constant pool; return its offset."""
        off = len(self.pool)
        self.pool += [float(len(xs)), *map(float, xs), *map(float, ys)]
        return off
