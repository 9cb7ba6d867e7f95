"""The one numba decorator: every compiled function is cached under a key over every compiled
source, so an edit to a file that is inlined elsewhere cannot leave stale machine code."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import robi
import robi.bicycle
from robi import _jit
from robi.arm import kernels
from robi.inputs import machine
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
    for module in (rk, kernels, machine):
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_model_from_outside_the_package_does_not_poison_the_shared_cache(tmp_path):
    """A user's model (a type from their own module) compiles the integrator in their process;
    another process, without that module, still loads the package's cached kernels."""
    import subprocess
    import sys
    import textwrap

    (tmp_path / "user").mkdir()
    user = tmp_path / "user" / "my_model.py"
    user.write_text(textwrap.dedent('''
        from typing import NamedTuple
        import numpy as np
        from robi._jit import jit
        from robi.inputs import compile_inputs
        from robi.integrate import rk

        class Decay(NamedTuple):
            k: np.ndarray

        @jit(inline=True)
        def rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
            out[row, 0] = -dynamics.k[0] * y[0]

        @jit
        def workspace(dynamics):
            return np.zeros(1)

        rk.register_dynamics(Decay, rhs, workspace)
        out = rk.run(np.ones(1), 1.0, np.array([1.0]), 1e-9, 1e-9, np.inf, np.array([2.0]),
                     rk.LEAN_EVENT, "DOP853", Decay(np.array([1.0])),
                     compile_inputs(None, n=1).arrays, 10_000)
        assert abs(out[2][-1, 0] - np.exp(-1.0)) < 1e-8
    '''))
    probe = ("import robi; from robi.integrate import rk; "
             "r = robi.simulate(robi.RobiModel(robi.load('thesis-2006')), 0.5, 40.0,"
             " method='DOP853'); assert r.attrs['status'] == 0; "
             "print(sum(rk.integrate.stats.cache_hits.values()), "
             "sum(rk.integrate.stats.cache_misses.values()))")

    def hits_and_misses() -> list[int]:
        elsewhere = tmp_path / "elsewhere"  # where my_model cannot be imported
        elsewhere.mkdir(exist_ok=True)
        out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                             text=True, cwd=elsewhere).stdout
        return [int(v) for v in out.split()]

    hits_and_misses()  # the package's own kernels are in the cache
    subprocess.run([sys.executable, "-c", "import my_model"], check=True, cwd=user.parent)
    assert hits_and_misses() == [1, 0]  # read from the index the user's run left behind


@pytest.mark.slow
def test_a_fresh_installs_first_run_says_it_compiles_and_prints_no_numba_warnings(tmp_path):
    # numba's inliner leaves variables out of scope when a branching function is inlined
    # into the Whipple right-hand side, itself inlined through an overload (numba issue
    # #9489, Python 3.11): a fresh cache's first run then printed six NumbaIRAssumptionWarnings
    # ("an internal pedantic check ... please report") on the user's terminal. And the minutes
    # a first run compiles are said, once: before, nothing was to be seen meanwhile.
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "ROBI_NO_FORK": "1"}
    said = "compiling ROBI's numerical code for this machine, once per version"

    def whipple_run() -> str:
        proc = subprocess.run([sys.executable, "-m", "robi", "whipple-run", "--t-end", "0.1",
                               "--no-plot", "-o", str(tmp_path / "w.nc")], capture_output=True,
                              text=True, timeout=900, env=env, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return proc.stderr

    first = whipple_run()
    assert list((tmp_path / "cache").rglob("*.nbi")), "nothing was compiled afresh"
    assert "Numba" not in first and "pedantic" not in first, first[-3000:]
    assert said in first and str(tmp_path / "cache" / "robi") in first
    assert said not in whipple_run()
    # a damaged cache (data files truncated, indexes garbled) is a cache miss, said in a line
    # each, and filed anew: it was an UnpicklingError traceback on every run (issue 33)
    for f in sorted((tmp_path / "cache").rglob("*.nbc")):
        f.write_bytes(f.read_bytes()[: max(1, f.stat().st_size // 3)])
    for f in sorted((tmp_path / "cache").rglob("*.nbi"))[::2]:
        f.write_bytes(b"garbage, not a pickle")
    damaged = whipple_run()
    assert "damaged compile-cache entry" in damaged and "Traceback" not in damaged
    assert "damaged" not in whipple_run()


def _read_only(folder: Path):
    """Make ``folder`` read-only for this process: a read-only bind mount (root ignores file
    modes), else its modes; None, with the reason, if neither holds."""
    import contextlib

    @contextlib.contextmanager
    def mounted():
        subprocess.run(["mount", "--bind", "-o", "ro", str(folder), str(folder)], check=True,
                       capture_output=True)
        try:
            yield folder
        finally:
            subprocess.run(["umount", str(folder)], check=False, capture_output=True)

    @contextlib.contextmanager
    def modes():
        for p in [folder, *folder.rglob("*")]:
            p.chmod(p.stat().st_mode & ~0o222)
        try:
            yield folder
        finally:
            for p in [folder, *folder.rglob("*")]:
                p.chmod(p.stat().st_mode | 0o200)

    if os.geteuid() != 0:
        return modes()
    if shutil.which("mount") and subprocess.run(
            ["mount", "--bind", "-o", "ro", str(folder), str(folder)],
            capture_output=True).returncode == 0:
        subprocess.run(["umount", str(folder)], check=False, capture_output=True)
        return mounted()
    return None


@pytest.mark.slow
@pytest.mark.parametrize("filled", [True, False])
def test_a_read_only_cache_is_read_and_nothing_is_written_elsewhere(tmp_path, filled):
    """numba fell back, when the cache folder could not be written, to the source tree's
    ``__pycache__``, keyed by each file's time stamp alone (stale code for inlined callers);
    the filled read-only cache was not even read. Issue 33, item 3."""
    base = tmp_path / "cache"
    base.mkdir()
    if filled:  # this version's compiled code, copied
        shutil.copytree(_jit.CACHE_DIR, base / "robi" / Path(_jit.CACHE_DIR).name)
    guard = _read_only(base)
    if guard is None:
        pytest.skip("no way to make a folder read-only for root here (no bind mount)")
    before = sorted(PACKAGE.rglob("*.nb[ic]"))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(base), "ROBI_NO_FORK": "1"}
    with guard:
        proc = subprocess.run([sys.executable, "-m", "robi", "simulate", "-m", "whipple",
                               "--t-end", "0.1", "--no-plot", "-o", str(tmp_path / "w.nc")],
                              capture_output=True, text=True, timeout=900, env=env,
                              cwd=tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert sorted(PACKAGE.rglob("*.nb[ic]")) == before  # nothing filed in the source tree
    if filled:
        assert "compiling" not in proc.stderr  # read from the read-only folder
    else:
        assert "cannot be written" in proc.stderr and "kept in" not in proc.stderr
