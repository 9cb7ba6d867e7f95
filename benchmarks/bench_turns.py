"""Steady turns of the nonlinear benchmark bicycle: a steer-torque map of 50 speeds × 50 leans
(each turn and the largest real part of its eigenvalues) and the hands-free branch, beside the
plain SciPy way on the same compiled equations (``scipy.optimize.fsolve`` for (steer, torque)
at each grid point from the linear model's guess; the branch as fsolve for (steer, speed) lean
after lean, which cannot pass its fold). Run: ``make bench`` or
``.venv/bin/python benchmarks/bench_turns.py``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

from robi.models import model_of
from robi.study.turns import _equations, hands_free_branch, turn_map
from robi.whipple.measured import measured_bicycle
from timing import median_time

SPEEDS, LEANS = np.linspace(1.0, 10.0, 50), np.linspace(0.01, 0.5, 50)


def main() -> None:
    model = model_of(measured_bicycle("Benchmark"), "whipple")
    eq = _equations(model)
    turn_map(model, [4.0], [0.1])  # the compiled code loaded, outside the timing
    t_map, ds = median_time(lambda: turn_map(model, SPEEDS, LEANS), 3)

    def plain_map() -> int:
        solved = 0
        for v in SPEEDS:
            A, B = model.linearise(v)
            K, Bq = A[2:, :2], B[2:, 1]
            for lean in LEANS:
                x0 = np.linalg.solve(np.column_stack([K[:, 1], Bq]), -K[:, 0] * lean)

                def f(x, v=v, lean=lean):
                    return eq.accelerations(eq.state(v, lean, x[0]), x[1])[:2]

                x, _, ok, _ = fsolve(f, x0, xtol=1e-13, full_output=True)
                if ok == 1:
                    y = eq.state(v, lean, x[0])
                    J = np.column_stack([  # its stability, by central differences
                        (f_all(eq, y + e, x[1]) - f_all(eq, y - e, x[1])) / 2e-5
                        for e in _steps(model, y)])
                    np.linalg.eigvals(J)
                    solved += 1
        return solved

    t_plain, solved = median_time(plain_map, 3)
    t_branch, branch = median_time(lambda: hands_free_branch(model), 3)

    def plain_branch() -> int:
        x, found = np.array([0.0003, 6.02]), 0
        for lean in np.linspace(1e-3, 0.6, 600):
            def g(z, lean=lean):
                return eq.accelerations(eq.state(z[1], lean, z[0]), 0.0)[:2]

            x = fsolve(g, x, xtol=1e-13)
            if np.max(np.abs(g(x))) > 1e-9 or x[1] < 4.0:
                break  # at the fold natural continuation in the lean cannot go on (it stalls,
                # or jumps to the slow side)
            found += 1
        return found

    t_plain_branch, reached = median_time(plain_branch, 3)
    print(f"steady turns of the benchmark bicycle ({SPEEDS.size} speeds × {LEANS.size} leans, "
          "each with the largest real part of its eigenvalues)")
    print(f"  robi.study.turns.turn_map       {t_map:7.3f} s  "
          f"({SPEEDS.size * LEANS.size - ds.attrs['failed']} turns)")
    print(f"  fsolve per point (SciPy)        {t_plain:7.3f} s  ({solved} turns)")
    print(f"  ratio {t_plain / t_map:.1f}x")
    print(f"hands-free branch: hands_free_branch {t_branch:.3f} s ({branch.lean.size} points, "
          f"past its fold at lean {branch.lean[branch.folds[0]]:.3f} rad); fsolve lean after "
          f"lean {t_plain_branch:.3f} s ({reached} leans of 600, to lean "
          f"{np.linspace(1e-3, 0.6, 600)[max(reached - 1, 0)]:.3f} rad)")


def _steps(model, y: np.ndarray, h: float = 1e-5) -> list[np.ndarray]:
    out = []
    for name in ("lean", "steer", "lean_rate", "steer_rate"):
        e = np.zeros_like(y)
        e[model.state.index(name)] = h
        out.append(e)
    return out


def f_all(eq, y: np.ndarray, torque: float) -> np.ndarray:
    base, steer = eq.rates(y)
    f = base + torque * steer
    names = ("lean", "steer", "lean_rate", "steer_rate")
    return f[[eq.model.state.index(n) for n in names]]


if __name__ == "__main__":
    main()
