"""Steady turns of the nonlinear benchmark bicycle: a steer-torque map of 50 speeds × 50 leans
(each turn and the largest real part of its eigenvalues) and the hands-free branch, beside the
plain SciPy way on the same compiled equations (``scipy.optimize.fsolve`` for (steer, torque)
at each grid point from the linear model's guess; the branch as fsolve for (steer, speed) lean
after lean, which cannot pass its fold). Then a 20 s slalom ridden by the path-following
controller (steer and hip) on the nonlinear Whipple bicycle with a leaning rider, beside the
same loop in Python with ``scipy.integrate.solve_ivp`` (RK45, the same tolerances) between
samples on the same compiled right-hand side. Run: ``make bench`` or
``.venv/bin/python benchmarks/bench_turns.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import robi
from robi.course import preset
from robi.inputs import STACK_SIZE, compile_inputs
from robi.integrate import rk
from robi.models import model_of
from robi.study.courses import design_path_controller, ride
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
    course()


def course() -> None:
    """A 20 s slalom: robi.study.courses.ride beside a Python loop with solve_ivp."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    model = model_of(bike, "whipple")
    slalom = preset("slalom")
    path = slalom.path()
    speed = path.length / 20.0
    ctrl = design_path_controller(model, speed, actuators=("steer", "rider_lean"))
    limits = [50.0, 150.0]
    ride(model, slalom, speed, controller=ctrl, limits=limits)  # compiled code loaded
    t_ours, run = median_time(lambda: ride(model, slalom, speed, controller=ctrl,
                                           limits=limits), 5)
    names = list(model.actuators)
    at = [model.state.index(n) for n in ctrl.states[:-2]]
    ix, iy, iyaw = (model.state.index(g) for g in ("x_rear", "y_rear", "yaw"))
    index, scale = model.sensors
    dyn = model.dynamics
    work, stack = rk.workspace(dyn), np.zeros(STACK_SIZE)

    def plain() -> float:
        y = np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0), float)
        y[ix], y[iy], y[iyaw] = path.x[0], path.y[0], path.heading[0]
        progress, worst = 0.0, 0.0
        for _ in range(int(1.2 * 20.0 / 0.01)):
            s, lat, heading = path.nearest(y[ix], y[iy], near=progress, window=2.0)
            progress, worst = float(s[0]), max(worst, abs(float(lat[0])))
            if progress >= path.length - 0.05:
                break
            kappa = float(np.mean(np.interp(s[0] + np.linspace(0, 0.75 * speed, 9), path.s,
                                            path.curvature)))
            z = np.append(y[at], [math.remainder(y[iyaw] - heading[0], 2 * math.pi), lat[0]])
            u = np.clip(ctrl.torques(z, kappa), -np.array(limits), limits)
            torques = {a: float(v) for a, v in zip(ctrl.actuators, u, strict=True)}
            torques["wheel"] = 50.0 * (speed - y[int(index[4])] * scale)
            prog = compile_inputs(torques, names=names)
            tau = np.zeros(prog.starts.size - 1)

            def f(t, q, prog=prog, tau=tau):
                out = np.empty((1, q.size))
                rk.rhs_into(t, q, out, 0, dyn, *prog.arrays, work, tau, stack)
                return out[0]

            y = solve_ivp(f, (0.0, 0.01), y, rtol=1e-9, atol=1e-9).y[:, -1]
        return worst

    t_plain, worst = median_time(plain, 3)
    print(f"a {float(run.time[-1]):.1f} s slalom at {speed:.2f} m/s, steer and hip, leaning "
          f"rider (largest lateral error {run.attrs['lateral_max']:.4f} m; the Python loop's "
          f"{worst:.4f} m)")
    print(f"  robi.study.courses.ride         {t_ours * 1e3:7.1f} ms")
    print(f"  Python loop + solve_ivp (SciPy) {t_plain * 1e3:7.1f} ms")
    print(f"  ratio {t_plain / t_ours:.0f}x")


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
