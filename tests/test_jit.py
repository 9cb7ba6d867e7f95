"""The one numba decorator: every compiled function is cached under a key over every compiled
source, so an edit to a file that is inlined elsewhere cannot leave stale machine code."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import robi
from robi import _jit
from robi.arm import kernels
from robi.inputs import language
from robi.integrate import rk

PACKAGE = Path(robi.__file__).parent


def _copy(tmp_path: Path) -> Path:
    root = tmp_path / "robi"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "static"))
    return root


def test_editing_an_inlined_module_gives_a_new_cache_key(tmp_path):
    root = _copy(tmp_path)
    before = _jit.cache_key(root)
    assert before == _jit.cache_key(PACKAGE)  # the key depends on the text, not the folder
    inlined = root / Path(rk.__file__).relative_to(PACKAGE)
    inlined.write_text(inlined.read_text() + "\n# an edit\n")
    assert _jit.cache_key(root) != before


def test_editing_a_module_that_compiles_nothing_keeps_the_key(tmp_path):
    root = _copy(tmp_path)
    before = _jit.cache_key(root)
    plain = root / Path(robi.bicycle.__file__).relative_to(PACKAGE)
    assert plain not in _jit.compiled_sources(root)
    plain.write_text(plain.read_text() + "\n# an edit\n")
    assert _jit.cache_key(root) == before


def test_compiled_sources_are_found_in_every_subpackage():
    found = {p.relative_to(PACKAGE).as_posix() for p in _jit.compiled_sources()}
    for module in (rk, kernels, language):
        assert Path(module.__file__).relative_to(PACKAGE).as_posix() in found
    from robi.whipple import nonlinear

    assert Path(nonlinear.__file__).relative_to(PACKAGE).as_posix() in found


def test_kernels_that_inline_others_are_cached_under_the_key():
    from robi.integrate import sampled
    from robi.study import sweep
    from robi.whipple import nonlinear

    for dispatcher in (rk.integrate, sampled.closed_loop, sweep._batch,
                       nonlinear.whipple_rhs_into):
        assert dispatcher._cache._cache_path.startswith(_jit.CACHE_DIR), dispatcher


def test_nothing_but_the_decorator_module_calls_numba_jit():
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "_jit.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in ("njit", "jit", "generated_jit"):
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
            if isinstance(node, ast.ImportFrom) and node.module == "numba" and any(
                    a.name in ("njit", "jit") for a in node.names):
                offenders.append(f"{path.relative_to(PACKAGE)}:{node.lineno}")
    assert offenders == []
