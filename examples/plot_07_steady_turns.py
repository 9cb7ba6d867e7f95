"""
Steady turns of the benchmark bicycle: the torque that holds them, the hands-free circles
=========================================================================================

The nonlinear equations of a steady turn solved for each speed and lean
(``robi.study.turns.turn_map``): the steer torque that holds the turn changes sign near the
capsize speed (at small lean exactly there, where det K(v) = 0): below it the rider steers out
of the turn, above it into it. Where it is zero the bicycle circles with no hands: the branch of
those circles (``hands_free_branch``, pseudo-arclength continuation) leaves straight running at
the capsize speed, folds back at its largest lean, and returns to upright at low speed with a
large steer.
"""

import matplotlib.pyplot as plt
import numpy as np

from robi.models import model_of
from robi.study.turns import hands_free_branch, turn_map
from robi.whipple.measured import measured_bicycle

bike = model_of(measured_bicycle("Benchmark"), "whipple")
speeds = np.linspace(2.0, 9.0, 36)
leans = [0.05, 0.1, 0.2, 0.3]
ds = turn_map(bike, speeds, leans)
branch = hands_free_branch(bike, lean_max=0.6)

fig, (torque, circles) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
for lean in leans:
    torque.plot(speeds, ds.steer_torque.sel(lean=lean), label=f"lean {lean:g} rad")
torque.axhline(0.0, color="0.3", lw=0.8)
torque.axvline(branch.start_speed, color="tab:green", ls="--",
               label=f"capsize speed {branch.start_speed:.3f} m/s")
torque.set_xlabel("forward speed v / (m/s)")
torque.set_ylabel("steady steer torque / (N m)")
torque.set_title("the torque that holds a right turn")
torque.legend(fontsize=8)
torque.grid(True, alpha=0.3)
circles.plot(branch.speed, branch.lean, "k-")
for k in branch.folds:
    circles.plot(branch.speed[k], branch.lean[k], "ro",
                 label=f"fold: lean {branch.lean[k]:.3f} rad")
circles.set_xlabel("forward speed v / (m/s)")
circles.set_ylabel("lean / rad")
circles.set_title("hands-free circles (no steer torque)")
circles.legend(fontsize=8)
circles.grid(True, alpha=0.3)
for lean in (0.1, 0.2, 0.3):
    said = ", ".join(f"{c.speed:.4f} m/s" for c in branch.turns_at(bike, lean))
    print(f"hands-free at lean {lean} rad: {said}")
held = turn_map(bike, [4.0, 8.0], [0.2]).steer_torque.values[:, 0]
print(f"steer torque at lean 0.2 rad: {held[0]:.4f} N m at 4 m/s, {held[1]:.4f} N m at 8 m/s")
