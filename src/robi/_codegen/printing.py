"""Printing sympy expressions as straight-line numba code (shared by the generators)."""

from __future__ import annotations

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["straight_line"]


def straight_line(exprs: list, targets: list[str],
                  symbol_prefix: str = "x") -> tuple[list[str], int]:
    """Print ``targets[k] = exprs[k]`` as indented straight-line numba/Python code.

    After common-subexpression elimination (temporaries ``x0, x1, …``); returns the lines and the
    number of operations they do.
    """
    replacements, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols(symbol_prefix),
                                   optimizations="basic")
    printer = PythonCodePrinter({"standard": "python3"})
    lines = [f"    {sym} = {printer.doprint(expr)}" for sym, expr in replacements]
    lines += [f"    {name} = {printer.doprint(expr)}"
              for name, expr in zip(targets, reduced, strict=True)]
    return lines, sp.count_ops(replacements) + sp.count_ops(reduced)
