"""
What a run does: the sampled loop, not the continuous one
=========================================================

An LQR designed at 5 m/s has closed-loop eigenvalues in the left half-plane whatever period it
is sampled at; a run holds its torques over each period. The sampled loop's eigenvalues z
(zero-order hold, :func:`robi.control.sampled_loop_eigenvalues`) say what the run does: stable
while every ``|z| < 1``. Here the largest ``|z|`` against the period, and the nonlinear runs
from 1° of lean at three periods: where every ``|z| < 1`` the run recovers, where not it does
not.
"""

import math

import matplotlib.pyplot as plt
import numpy as np

import robi
from robi.control import closed_loop_eigenvalues, make_controller, sampled_loop_eigenvalues
from robi.simulation import simulate

whipple = robi.model_of(robi.load("robi-components"), "whipple")
periods = np.geomspace(1e-3, 0.15, 40)
largest = [abs(sampled_loop_eigenvalues(whipple, make_controller("lqr", whipple, 5.0,
                                                                  period=T), 5.0)[0])
           for T in periods]
cont = closed_loop_eigenvalues(whipple, make_controller("lqr", whipple, 5.0), 5.0)
fig, (z_ax, lean_ax) = plt.subplots(2, 1, figsize=(8, 7), layout="constrained")
z_ax.semilogx(periods * 1e3, largest)
z_ax.axhline(1.0, color="k", lw=0.8)
z_ax.set_xlabel("sampling period / ms")
z_ax.set_ylabel("largest |z| of the sampled loop")
z_ax.set_title(f"continuous loop: largest Re λ = {cont.real.max():.2f} 1/s at every period")
for T in (0.002, 0.02, 0.1):
    ctrl = make_controller("lqr", whipple, 5.0, period=T)
    run = simulate(whipple, t_end=4.0, speed=5.0, lean0=math.radians(1.0), controller=ctrl)
    top = abs(sampled_loop_eigenvalues(whipple, ctrl, 5.0)[0])
    lean_ax.plot(run.time, np.degrees(run.lean), label=f"every {T * 1e3:g} ms: |z| = {top:.3f}")
    print(f"period {T * 1e3:5.1f} ms: largest |z| {top:.4f}; {run.attrs['message']}")
lean_ax.set_xlabel("time t / s")
lean_ax.set_ylabel("lean / °")
lean_ax.legend(fontsize=8)
for ax in (z_ax, lean_ax):
    ax.grid(True, alpha=0.3)
