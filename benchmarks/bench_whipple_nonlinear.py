"""Nonlinear Whipple bicycle: one right-hand side and a 10 s run, ROBI beside sympy.lambdify.

Ours: the generated numba kernel (``robi.whipple._kernel``) with the compiled constraint
projection (``robi.whipple.nonlinear``), timed in a compiled loop (no Python call per
evaluation) and through the Python API; the 10 s run through ``robi.integrate.rk``.
The peer: the *same* sympy derivation (``robi._codegen.whipple._derive``: M, f, A, Ȧu and the
pitch constraint) turned into numpy functions by ``sympy.lambdify(..., cse=True)``, with the same
projection written in numpy and SciPy's ``solve_ivp`` (DOP853, same tolerances) — the route of
PyDy's default (lambdify) code generator. Both give the same accelerations (printed).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_whipple_nonlinear.py``.
"""

from __future__ import annotations

import time

import numba as nb
import numpy as np

from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.whipple.nonlinear import (
    DEPENDENT,
    INDEPENDENT,
    WhippleBicycle,
    make_workspace,
    whipple_rhs_into,
)
from robi.whipple.simulate import simulate_whipple
from timing import median_time

SPEED, ROLL0, T_END, TOL = 4.0, 0.05, 10.0, 1e-9


@nb.njit  # not cached: numba would keep the inlined right-hand side of the tree it first saw
def _loop(y, dynamics, prog, n):
    ops, args, starts, pool = prog
    out = np.zeros((1, y.shape[0]))
    W = make_workspace()
    tau = np.zeros(3)
    stack = np.zeros(64)
    acc = 0.0
    for _ in range(n):
        whipple_rhs_into(0.0, y, out, 0, dynamics, ops, args, starts, pool, W, tau, stack)
        acc += out[0, 7]
    return acc


def _lambdified():
    import sympy as sp

    from robi._codegen.whipple import _derive

    d = _derive()
    P = [d["P"][name] for name in d["P"]]
    T = list(d["T"])
    q, u = list(d["q"]), list(d["u"])
    M = sp.lambdify([q, u, T, P], d["M"], cse=True)
    f = sp.lambdify([q, u, T, P], d["f"], cse=True)
    A = sp.lambdify([q, P], d["A"], cse=True)
    b = sp.lambdify([q, u, P], sp.Matrix(d["rate"]), cse=True)
    h = sp.lambdify([q, P], [d["hol"], d["dhol"]], cse=True)
    dep, ind = list(DEPENDENT), list(INDEPENDENT)
    zero_torques = [0.0] * len(T)

    def rhs(t, y, Pv, pitch):
        qv = np.array([y[0], y[1], y[2], y[3], pitch, y[4], y[5], y[6]])
        for _ in range(50):
            r, dr = h(qv, Pv)
            step = r / dr
            qv[4] -= step
            if abs(step) < 1e-15:
                break
        Am = np.asarray(A(qv, Pv), float)
        X = np.linalg.solve(Am[:, dep], Am[:, ind])
        uv = np.zeros(8)
        uv[ind] = y[7:10]
        uv[dep] = -X @ y[7:10]
        w = np.linalg.solve(Am[:, dep], np.asarray(b(qv, uv, Pv), float).ravel())
        Mm = np.asarray(M(qv, uv, zero_torques, Pv), float)
        fm = np.asarray(f(qv, uv, zero_torques, Pv), float).ravel()
        B = np.zeros((8, 3))
        B[ind] = np.eye(3)
        B[dep] = -X
        wf = np.zeros(8)
        wf[dep] = -w
        udi = np.linalg.solve(B.T @ Mm @ B, B.T @ (fm - Mm @ wf))
        return np.concatenate([uv[[0, 1, 2, 3, 5, 6, 7]], udi])

    return rhs


def main() -> None:
    bike = WhippleBicycle()
    q, u = bike.upright(SPEED, roll=ROLL0, steer_rate=0.3)
    y = np.array([q[0], q[1], q[2], q[3], q[5], q[6], q[7], u[3], u[5], u[6]])
    prog = compile_inputs(None)
    ptuple = (prog.ops, prog.args, prog.starts, prog.pool)
    dyn = bike.dynamics
    n = 200_000
    t_loop, _ = median_time(lambda: _loop(y, dyn, ptuple, n), 5)
    t_api, _ = median_time(lambda: bike.accelerations(q, u), 2000)
    t_eval = np.linspace(0.0, T_END, 1001)

    def integrate():
        return rk.integrate(
            y, 0.0, T_END, t_eval, TOL, TOL, np.inf, 0.0, np.array([1.0, 1.4]),
            np.array([3, 5]), rk.TABLEAUX["DOP853"], dyn, ptuple, 10_000_000)

    t_int, res = median_time(integrate, 21)
    t_sim, _ = median_time(lambda: simulate_whipple(bike, T_END, SPEED, lean0=ROLL0,
                                                    steer_rate0=0.3), 11)
    print(f"nonlinear Whipple bicycle (benchmark parameters, {SPEED} m/s)")
    print(f"  robi RHS, compiled loop          {t_loop / n * 1e6:8.3f} µs per evaluation")
    print(f"  robi accelerations() from Python {t_api * 1e6:8.3f} µs per call")
    print(f"  robi 10 s run, integration       {t_int * 1e3:8.3f} ms  ({res[5]} RHS evaluations)")
    print(f"  robi 10 s run, simulate_whipple  {t_sim * 1e3:8.3f} ms  (outputs included)")

    t0 = time.perf_counter()
    rhs = _lambdified()
    print(f"  (peer: derivation + lambdify took {time.perf_counter() - t0:.1f} s)")
    t_peer, f_peer = median_time(lambda: rhs(0.0, y, bike.P, bike.nominal_pitch), 200)
    ours = np.zeros((1, 10))
    W = make_workspace()
    whipple_rhs_into(0.0, y, ours, 0, dyn, *ptuple, W, np.zeros(3), np.zeros(64))
    err = np.max(np.abs(f_peer - ours[0]))
    print(f"  sympy.lambdify + numpy RHS       {t_peer * 1e6:8.3f} µs per evaluation "
          f"(same result to {err:.1e})")
    from scipy.integrate import solve_ivp

    def peer_run():
        return solve_ivp(rhs, (0.0, T_END), y, method="DOP853", rtol=TOL, atol=TOL,
                         t_eval=t_eval, args=(bike.P, bike.nominal_pitch))

    t_peer_run, sol = median_time(peer_run, 1)
    final = np.max(np.abs(sol.y[:, -1] - res[2][res[3] - 1]))
    print(f"  lambdify + solve_ivp 10 s run    {t_peer_run * 1e3:8.1f} ms  (final states agree "
          f"to {final:.1e})")
    print(f"  ratios: RHS {t_peer / (t_loop / n):.0f}x (compiled loop), "
          f"{t_peer / t_api:.0f}x (Python API); 10 s run {t_peer_run / t_int:.0f}x "
          f"(integration), {t_peer_run / t_sim:.0f}x (simulate_whipple)")
    print("  floors (issue 5): RHS ≤ 3 µs (PyDy's Cython backend: about 16 µs here), 10 s run "
          "≤ 10 ms")


if __name__ == "__main__":
    main()
