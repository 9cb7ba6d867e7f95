"""Closed-loop runs: ROBI's compiled sampled-data loop beside the same loop written in Python.

A 10 s run from 10° of lean under LQR sampled every 2 ms (5,000 samples), for ROBI and the
Whipple bicycle (robi-components). Ours: ``robi.simulation.simulate_controlled`` (controller,
integrator and right-hand side all compiled). The peer: the textbook way — a Python loop that
computes the controller's torques each period and calls ``scipy.integrate.solve_ivp`` (DOP853,
same tolerances) over the period with the torques held, on the *same* compiled right-hand side
(so the ratio is the loop's, not the dynamics'). Both end at the same state (printed).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_control.py``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from robi import load
from robi.control import lqr
from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.models import model_of
from robi.protocol import BicycleModel
from robi.simulation import simulate_controlled
from timing import median_time

T_END, PERIOD, TOL = 10.0, 0.002, 1e-8
SPEED = {"robi": 5.0, "whipple": 2.5}


def _python_loop(plant: BicycleModel, K: np.ndarray, speed: float) -> np.ndarray:
    prog = compile_inputs([0.0, 0.0, 0.0])
    args = prog.args.copy()
    ptuple = (prog.ops, args, prog.starts, prog.pool)
    y = plant.initial_state(speed, math.radians(10.0), 0.0, 0.0, 0.0)
    sense, _ = plant.sensors
    N = y.size
    dynamics = plant.dynamics
    work, tau, stack = rk.workspace(dynamics), np.zeros(3), np.zeros(64)
    out = np.zeros((1, N))

    def f(t, yy):
        rk.rhs_into(t, yy, out, 0, dynamics, *ptuple, work, tau, stack)
        return out[0].copy()

    integral = 0.0
    for k in range(int(round(T_END / PERIOD))):
        x = np.array([y[sense[0]], y[sense[1]], y[sense[2]], y[sense[3]], integral])
        u = -K @ x
        args[prog.starts[:3]] = u
        sol = solve_ivp(f, (k * PERIOD, (k + 1) * PERIOD), y, method="DOP853", rtol=TOL,
                        atol=TOL)
        y = sol.y[:, -1]
        integral += x[0] * PERIOD
    return y


def main() -> None:
    bike = load("robi-components")
    print(f"closed-loop 10 s runs, LQR sampled every {PERIOD * 1e3:g} ms, from 10° of lean")
    for model in ("robi", "whipple"):
        plant = model_of(bike, model)
        v = SPEED[model]
        ctrl = lqr(plant, v)
        t_ours, ds = median_time(lambda plant=plant, ctrl=ctrl, v=v: simulate_controlled(
            plant, ctrl, T_END, v, lean0=math.radians(10.0), rtol=TOL, atol=TOL), 5)
        t_peer, y_peer = median_time(lambda plant=plant, ctrl=ctrl, v=v: _python_loop(
            plant, ctrl.gains[0], v), 1)
        lean_index = plant.sensors[0][0]
        diff = abs(float(ds["lean"][-1]) - float(y_peer[lean_index]))
        print(f"  {model:8s} compiled loop {t_ours * 1e3:8.1f} ms   Python loop + solve_ivp "
              f"{t_peer * 1e3:8.0f} ms   ratio {t_peer / t_ours:5.0f}x   final lean differs by "
              f"{diff:.1e} rad")


if __name__ == "__main__":
    main()
