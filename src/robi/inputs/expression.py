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
)

__all__ = ["MAX_EXPRESSION_LENGTH", "Expression"]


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
            raise InputError(f"expression = {self.text!r}: syntax error: {exc.msg}") from None
        object.__setattr__(self, "_tree", tree)
        self.emit(Builder())  # validate now, not at run time
        depth = _stack_depth(tree)
        if depth > STACK_SIZE:
            raise InputError(f"expression = {self.text!r}: nested too deeply")

    def describe(self) -> str:
        """Return the text form."""
        return self.text

    def emit(self, b: Builder) -> None:
        """Emit the postfix program into ``b``."""
        self._emit(self._tree, b)

    def _fail(self, node: ast.AST, what: str) -> InputError:
        return InputError(f"expression = {self.text!r}: {what} is not allowed; {_ALLOWED}")

    def _emit(self, node: ast.AST, b: Builder) -> None:  # noqa: C901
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
            table = (UNARY, 1) if name in UNARY else (BINARY_FUNCS, 2) if name in \
                BINARY_FUNCS else (TERNARY_FUNCS, 3) if name in TERNARY_FUNCS else (None, 0)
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
    + ", ".join(sorted([*UNARY, *BINARY_FUNCS, *TERNARY_FUNCS]))
)


def _stack_depth(node: ast.AST) -> int:
    children = list(ast.iter_child_nodes(node))
    if not children:
        return 1
    return max(_stack_depth(c) + i for i, c in enumerate(children))
