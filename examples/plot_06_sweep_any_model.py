"""
A sweep of the nonlinear Whipple bicycle beside its linear self-stable range
============================================================================

Any registered model sweeps the same way (``robi.study.sweep.sweep(..., model=KIND)``, or
``robi sweep --model KIND``): a grid of starts, every run through the compiled batch
integrator, one summary per run. Here the nonlinear benchmark bicycle of Meijaard et al.
(2007) starts leaned by 0.01 and 0.05 rad at forward speeds from 1 to 8 m/s, rides for 10 s
with no input, and its largest lean (relative to the start) is compared with the self-stable
range of the same model linearised (``robi.study.compare.self_stable``): inside the range the
lean swings out a little (the weave's first overshoot) and dies away; below it the weave grows
until the bicycle falls or its steer reaches the limit; above it the capsize mode drifts.
"""

import matplotlib.pyplot as plt
import numpy as np

from robi.models import model_of
from robi.study.compare import self_stable
from robi.study.sweep import sweep
from robi.whipple.measured import measured_bicycle

bike = measured_bicycle("Benchmark")
speeds = np.arange(1.0, 8.01, 0.25)
ds = sweep(bike, {"speed": speeds, "lean0": [0.01, 0.05]}, t_end=10.0, model="whipple")
((low, high),) = self_stable(model_of(bike, "whipple"), np.linspace(0.0, 10.0, 101))

fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
for lean0 in ds.lean0.values:
    row = ds.sel(lean0=lean0)
    ended = row.status.values != 0  # fell, or the steer reached its limit, within 10 s
    grew = row.max_abs_lean.values / lean0
    ax.semilogy(speeds, grew, "o-", ms=4, label=f"lean0 = {lean0:g} rad")
    ax.semilogy(speeds[ended], grew[ended], "kx", ms=8)
ax.axvspan(low, high, color="tab:green", alpha=0.15,
           label=f"linear self-stable {low:.3f}–{high:.3f} m/s")
ax.set_xlabel("forward speed v / (m/s)")
ax.set_ylabel("largest |lean| in 10 s / lean0")
ax.set_title("Benchmark bicycle, nonlinear runs (× the run ended: fell or steer limit)")
ax.grid(True, which="both", alpha=0.3)
ax.legend(loc="upper right", fontsize=8)
inside = (speeds > low) & (speeds < high)
grew = ds.max_abs_lean.sel(lean0=0.05).values / 0.05
print(f"self-stable {low:.6f}–{high:.6f} m/s (published 4.292383–6.024262); the largest lean "
      f"inside it {grew[inside].max():.2f}× the start, outside at least {grew[~inside].min():.2f}×")
