"""
A first run: the thesis' bicycle falls, and oscillates before it does at speed
===============================================================================

ROBI of the thesis' Table 2 bicycle, from upright with no torques, at three front-wheel rates.
At 20 rad/s it falls to one side; from about 30 rad/s lean and steer oscillate, which delays the
fall (the thesis' finding). Lean is positive to the right (rad).
"""

import matplotlib.pyplot as plt

import robi

model = robi.RobiModel(robi.load("thesis-2006"))
fig, (lean_ax, steer_ax) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), layout="constrained")
for omega0 in (20.0, 40.0, 60.0):
    run = robi.simulate(model, t_end=10.0, omega0=omega0, method="DOP853", rtol=1e-9,
                        atol=1e-9)
    label = f"ω0 = {omega0:g} rad/s, falls at {run.attrs['t_event']:.2f} s"
    lean_ax.plot(run.time, run.lean, label=label)
    steer_ax.plot(run.time, run.steer)
    print(f"{label}; energy drift {abs(run.total_energy - run.total_energy[0]).max():.1e} J")
lean_ax.set_ylabel(f"lean / {run.units('lean')}")
steer_ax.set_ylabel(f"steer / {run.units('steer')}")
steer_ax.set_xlabel("time t / s")
lean_ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
for ax in (lean_ax, steer_ax):
    ax.grid(True, alpha=0.3)
