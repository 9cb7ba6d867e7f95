"""
The rigid rider: the same bicycle with and without a 50.5 kg rider on the saddle
=================================================================================

The thesis' question: how does the rider change the fall? A rider raises the centre of mass;
the oscillating regime starts later (onset about 30 rad/s without the rider, 70 rad/s with it,
``robi study``).
"""

import matplotlib.pyplot as plt

import robi

bike = robi.load("thesis-2006")
fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
for name, b in (("no rider", bike), ("rider 50.5 kg", bike.with_rider(mass=50.5))):
    run = robi.simulate(robi.RobiModel(b), t_end=10.0, omega0=60.0)
    ax.plot(run.time, run.lean, label=f"{name}: falls at {run.attrs['t_event']:.2f} s")
    print(f"{name}: rear part {b.links[0].mass:.2f} kg, falls at {run.attrs['t_event']:.3f} s")
ax.set_xlabel("time t / s")
ax.set_ylabel("lean / rad")
ax.set_title("ω0 = 60 rad/s from upright")
ax.grid(True, alpha=0.3)
ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
