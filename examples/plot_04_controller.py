"""
Balancing: an LQR holds the Whipple bicycle up below its self-stable range
==========================================================================

At 2.5 m/s the bicycle falls on its own. An LQR designed at that speed, sampled every 2 ms and
acting on the steer torque alone (as a rider does), brings it back from 10° of lean.
"""

import math

import matplotlib.pyplot as plt

import robi
from robi.control import lqr
from robi.simulation import simulate

whipple = robi.model_of(robi.load("robi-components"), "whipple")
free = simulate(whipple, t_end=6.0, speed=2.5, lean0=math.radians(10))
held = simulate(whipple, t_end=6.0, speed=2.5, lean0=math.radians(10),
                controller=lqr(whipple, 2.5))
fig, (lean_ax, torque_ax) = plt.subplots(2, 1, sharex=True, figsize=(8, 6),
                                         layout="constrained")
lean_ax.plot(free.time, free.lean, label=f"no controller: {free.attrs['message']}")
lean_ax.plot(held.time, held.lean, label="LQR at 2.5 m/s")
torque_ax.plot(held.time, held.control_torque[:, 1])
lean_ax.set_ylabel("lean / rad")
torque_ax.set_ylabel("steer torque / (N m)")
torque_ax.set_xlabel("time t / s")
lean_ax.legend(loc="upper right", fontsize=8)
for ax in (lean_ax, torque_ax):
    ax.grid(True, alpha=0.3)
print(f"final lean with the LQR: {held.lean[-1]:.2e} rad; peak steer torque "
      f"{abs(held.control_torque[:, 1]).max():.2f} N m")
