"""
The benchmark bicycle's eigenvalues against speed: weave, capsize and the self-stable range
============================================================================================

The linear Whipple bicycle of Meijaard et al. (2007). Between the weave speed (the oscillating
mode becomes stable) and the capsize speed (the slow lean mode becomes unstable) the bicycle
steers itself upright. Real and imaginary parts are drawn apart (1/s).
"""

import matplotlib.pyplot as plt
import numpy as np

from robi.whipple.linear import LinearWhipple, benchmark_parameters

bike = LinearWhipple(benchmark_parameters())
v = np.linspace(0.0, 10.0, 401)
ev = bike.eigenvalues(v)
fig, (re, im) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), layout="constrained")
re.plot(v, ev.real, "k.", ms=2)
im.plot(v, np.abs(ev.imag), "k.", ms=2)
low, high = bike.stable_speed_range
for ax in (re, im):
    ax.axvspan(low, high, color="tab:green", alpha=0.15, label="self-stable")
    ax.grid(True, alpha=0.3)
re.axhline(0.0, color="0.4", lw=0.8)
re.set_ylim(-10, 10)
re.set_ylabel("real part / (1/s)")
im.set_ylabel("|imaginary part| / (1/s)")
im.set_xlabel("forward speed v / (m/s)")
re.legend(loc="upper right")
print(f"weave speed {bike.weave_speed:.6f} m/s (published 4.292383), "
      f"capsize speed {bike.capsize_speed:.6f} m/s (published 6.024262)")
