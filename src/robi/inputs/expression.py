"""Safe expressions of ``t`` and the state.

Read with Python's :mod:`ast` parser only (nothing is ever evaluated by Python): each node is
checked against a whitelist and translated to the stack machine, so user text can never run code.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass, field

from robi.inputs.kinds import Input
from robi.inputs.machine import (
    BINARY_FUNCS,
    STACK_SIZE,
    TERNARY_FUNCS,
    UNARY,
    Builder,
    InputError,
    program_depth,
)

__all__ = ["MAX_DEPTH", "MAX_EXPRESSION_LENGTH", "MAX_NESTING", "Expression"]


_VARIABLES = {
    "t": ("t", 0),
    "lean": ("q", 0), "steer": ("q", 1), "wheel": ("q", 2),
    "lean_rate": ("qd", 0), "steer_rate": ("qd", 1), "wheel_rate": ("qd", 2), "omega": ("qd", 2),
    # a leaning rider's (a model with a fourth joint; refused elsewhere when compiled)
    "rider_lean": ("q", 3), "rider_lean_rate": ("qd", 3),
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINOPS = {ast.Add: "add", ast.Sub: "sub", ast.Mult: "mul", ast.Div: "div", ast.Pow: "pow",
           ast.Mod: "mod"}
_CMPOPS = {ast.Lt: "lt", ast.LtE: "le", ast.Gt: "gt", ast.GtE: "ge", ast.Eq: "eq",
           ast.NotEq: "ne"}
MAX_EXPRESSION_LENGTH = 2000
#: the deepest syntax tree (operators, calls and operands nested in one another)
MAX_NESTING = 200
#: the most stack slots an expression may use: one of the machine's is kept for the held
#: torque a controlled run adds beneath every input (robi.inputs.program.compile_inputs)
MAX_DEPTH = STACK_SIZE - 1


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
        """Parse and check the text; an InputError says what is refused."""
        if not isinstance(self.text, str) or not self.text.strip():
            raise InputError(f"expression = {self.text!r}: must be a non-empty string")
        if len(self.text) > MAX_EXPRESSION_LENGTH:
            raise InputError(
                f"expression of {len(self.text)} characters: at most {MAX_EXPRESSION_LENGTH}"
            )
        try:
            tree = ast.parse(self.text.strip(), mode="eval").body
        except SyntaxError as exc:
            raise InputError(f"expression = {self._short()}: syntax error: {exc.msg}") from None
        except (RecursionError, MemoryError):  # the parser's own limit on nesting
            raise self._too_deep(MAX_NESTING + 1) from None
        nesting = _nesting(tree)
        if nesting > MAX_NESTING:  # before the recursive translation below
            raise self._too_deep(nesting)
        object.__setattr__(self, "_tree", tree)
        b = Builder()
        self.emit(b)  # validate now, not at run time
        slots = program_depth(b.ops)
        if slots > MAX_DEPTH:
            raise InputError(f"expression = {self._short()}: needs {slots} stack slots; "
                             f"allowed: at most {MAX_DEPTH} (nest fewer operations)")

    def _short(self) -> str:
        """Quote the text for a message (a long one cut in the middle)."""
        text = self.text
        return repr(text) if len(text) <= 80 else repr(text[:40] + " … " + text[-30:])

    def _too_deep(self, nesting: int) -> InputError:
        return InputError(f"expression = {self._short()}: nested {nesting} levels deep; "
                          f"allowed: at most {MAX_NESTING}")

    def describe(self) -> str:
        """Return the text form."""
        return self.text

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        self._emit(self._tree, b)

    def _fail(self, node: ast.AST, what: str) -> InputError:
        return InputError(f"expression = {self._short()}: {what} is not allowed; {_ALLOWED}")

    def _emit(self, node: ast.AST, b: Builder) -> None:  # noqa: C901
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                raise self._fail(node, f"the constant {node.value!r}")
            try:
                value = float(node.value)
            except OverflowError:  # an integer literal past the largest float
                value = math.inf
            if not math.isfinite(value):
                what = (f"a number of {len(str(node.value))} digits" if isinstance(
                    node.value, int) else "a number")
                raise InputError(f"expression = {self._short()}: {what} too large for a "
                                 "floating-point number; allowed: numbers of magnitude below "
                                 "1.8e308")
            b.emit("const", value)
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
            table = (UNARY, 1) if name in UNARY else (BINARY_FUNCS, 2) if name in \
                BINARY_FUNCS else (TERNARY_FUNCS, 3) if name in TERNARY_FUNCS else (None, 0)
            if table[0] is None:
                raise self._fail(node, f"the function {name!r}")
            if nargs != table[1]:
                raise InputError(
                    f"expression = {self._short()}: {name}() takes {table[1]} argument(s), "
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
    + ", ".join(sorted([*UNARY, *BINARY_FUNCS, *TERNARY_FUNCS]))
)


def _nesting(tree: ast.AST) -> int:
    """Count the levels of the syntax tree, without recursion."""
    deepest, todo = 0, [(tree, 1)]
    while todo:
        node, level = todo.pop()
        deepest = max(deepest, level)
        if level <= MAX_NESTING:  # no need to walk further down than the limit
            todo.extend((child, level + 1) for child in ast.iter_child_nodes(node))
    return deepest
