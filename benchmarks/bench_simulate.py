"""ROBI's fast path against the textbook reference and Pinocchio, in one run.

A 10 s trajectory of the thesis-2006 bicycle from upright at ω0 = 60 rad/s, DOP853,
rtol = atol = 1e-9, ending at the fall event (|lean| = 90°, at t ≈ 6.50 s) for every contender:

  (a) robi fast path: the compiled integrator and kernels (integration alone, and the whole
      ``robi.simulate`` call that also builds the Dataset of every output)
  (b) textbook Lagrange–Euler reference (robi.arm.chain) with scipy.integrate.solve_ivp
  (c) Pinocchio ABA with scipy.integrate.solve_ivp — the peer a user would pick

and the wall time of a second ``robi simulate`` CLI call (kernels cached).
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_simulate.py``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import robi
from robi.arm.pinocchio_bridge import to_pinocchio
from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.integrate.checks import output_times
from timing import median_time

T_END, OMEGA0, TOL = 10.0, 60.0, 1e-9
Y0 = np.array([0, 0, 0, 0, 0, OMEGA0], float)


def fall(t, y):
    return abs(y[0]) - np.pi / 2


fall.terminal, fall.direction = True, 1


def main() -> None:
    model = robi.RobiModel(robi.load("thesis-2006"))
    prog = compile_inputs(None)
    times = output_times(T_END, None, 0.01)

    def fast_integrate():
        return rk.integrate(
            Y0, 0.0, T_END, times, TOL, TOL, np.inf, 0.0, np.array([np.pi / 2]),
            np.array([0]), rk.TABLEAUX["DOP853"], model.dynamics, prog.arrays, 10**7)

    def fast_simulate():
        """What a user of the thesis run reads: status, fall time, lean and steer."""
        run = robi.simulate(model, T_END, OMEGA0, method="DOP853", rtol=TOL, atol=TOL)
        run.attrs["status"], run.attrs["t_event"], run.lean, run.steer  # noqa: B018
        return run

    def every_output():
        """The run with every output of spec §3 computed (joint terms, energies)."""
        run = robi.simulate(model, T_END, OMEGA0, method="DOP853", rtol=TOL, atol=TOL)
        run.variables  # noqa: B018
        return run

    def as_dataset():
        return robi.simulate(model, T_END, OMEGA0, method="DOP853", rtol=TOL,
                             atol=TOL).to_dataset()

    zero = np.zeros(3)

    def reference():
        ref = model.reference
        return solve_ivp(lambda t, y: np.concatenate([y[3:], ref.forward_dynamics(y[:3], y[3:],
                                                                                  zero)]),
                         (0, T_END), Y0, method="DOP853", rtol=TOL, atol=TOL, events=fall,
                         t_eval=times)

    import pinocchio as pin

    pm = to_pinocchio(model.reference)
    pdata = pm.createData()

    def pinocchio_aba():
        return solve_ivp(lambda t, y: np.concatenate([y[3:], pin.aba(pm, pdata, y[:3], y[3:],
                                                                     zero)]),
                         (0, T_END), Y0, method="DOP853", rtol=TOL, atol=TOL, events=fall,
                         t_eval=times)

    t_int, r_int = median_time(fast_integrate, 51)
    t_sim, ds = median_time(fast_simulate, 31)
    t_all, _ = median_time(every_output, 31)
    t_ds, _ = median_time(as_dataset, 11)
    t_pin, sol_pin = median_time(pinocchio_aba, 5)
    t_ref, sol_ref = median_time(reference, 1)
    # the contenders compute the same trajectory
    assert abs(ds.attrs["t_event"] - sol_pin.t_events[0][0]) < 1e-6
    assert abs(ds.attrs["t_event"] - sol_ref.t_events[0][0]) < 1e-6

    print(f"10 s trajectory, thesis-2006, ω0 = {OMEGA0:g} rad/s, DOP853, rtol = atol = {TOL:g};"
          f" falls at t = {ds.attrs['t_event']:.4f} s ({ds.attrs['nfev']} RHS evaluations)")
    print(f"  (a) robi fast path, integration        {t_int * 1e3:9.3f} ms  (median of 51)")
    print(f"  (a) robi.simulate, lean/steer/status   {t_sim * 1e3:9.3f} ms  (median of 31)")
    print(f"  (a) robi.simulate, every output        {t_all * 1e3:9.3f} ms  (median of 31)")
    print(f"  (a) robi.simulate, as xarray Dataset   {t_ds * 1e3:9.3f} ms  (median of 11)")
    print(f"  (b) textbook L-E + solve_ivp            {t_ref * 1e3:9.1f} ms  "
          f"({sol_ref.nfev} evals)")
    print(f"  (c) Pinocchio ABA + solve_ivp           {t_pin * 1e3:9.1f} ms  "
          f"({sol_pin.nfev} evals)")
    print(f"  ratio (c)/(a): {t_pin / t_int:7.1f}x  integration, {t_pin / t_sim:6.1f}x  simulate, "
          f"{t_pin / t_all:6.1f}x  every output, {t_pin / t_ds:6.1f}x  Dataset")
    print(f"  ratio (b)/(a): {t_ref / t_int:7.0f}x  integration, {t_ref / t_sim:6.0f}x  simulate")

    exe = shutil.which("robi") or str(Path(sys.executable).with_name("robi"))
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [exe, "simulate", "--omega0", "60", "--method", "DOP853", "--rtol", "1e-9",
               "--atol", "1e-9", "-o", f"{tmp}/run.nc"]
        walls = []
        for _ in range(4):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            walls.append(time.perf_counter() - t0)
    print("  robi simulate CLI (NetCDF + PNG), calls 2-4 wall: "
          + ", ".join(f"{w:.2f} s" for w in walls[1:]) + f"  (first: {walls[0]:.2f} s)")
    del r_int


if __name__ == "__main__":
    main()
