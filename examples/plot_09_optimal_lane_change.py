"""
The least-effort lane change: optimal torques, a rigid and a leaning rider
==========================================================================

The reference problem of ``robi.optimal``: the benchmark bicycle (Meijaard et al. 2007) from
upright straight running at 5 m/s to upright straight running 3 m to the right after 4 s,
minimising ∫ T² dt, solved by Hermite-Simpson collocation with IPOPT (through CasADi) on the
compiled kernel's own equations. Beside it the same bicycle with the reference problem's
leaning rider (51 kg upper body on a 200 N m/rad hip hinge), steered; steered and leaning; and
hands-free (the hip alone). Each optimum is replayed open loop through ``robi.simulate``: the
replayed track lies on the collocation's nodes.
"""

import matplotlib.pyplot as plt
import numpy as np

from robi.models import model_of
from robi.optimal import lane_change
from robi.whipple.linear import UpperBodyParameters, benchmark_parameters
from robi.whipple.measured import measured_bicycle
from robi.whipple.model import WhippleModel

rider = UpperBodyParameters(mU=51.0, xU=0.35, zU=-1.1, IUxx=2.0, IUyy=2.2, IUzz=0.8,
                            IUxz=0.3, zh=-0.8, k=200.0, c=20.0)
leaning = WhippleModel(benchmark_parameters(), rider=rider)
cases = [("benchmark, steer", model_of(measured_bicycle("Benchmark"), "whipple"), ("steer",)),
         ("leaning rider, steer", leaning, ("steer",)),
         ("leaning rider, steer + hip", leaning, ("steer", "rider_lean")),
         ("hands-free (hip alone)", leaning, ("rider_lean",))]
fig, (track, steer, hip) = plt.subplots(3, 1, figsize=(9, 9), layout="constrained")
for label, model, actuators in cases:
    best = lane_change(model, actuators=actuators, nodes=61)
    replayed, error = best.replay()
    names = list(model.actuators)
    nodes = best.run()
    line, = track.plot(nodes.x_rear, nodes.y_rear, "o", ms=2.5,
                       label=f"{label}: J = {best.cost:.4g} N² m² s")
    track.plot(replayed.x_rear, replayed.y_rear, "-", color=line.get_color(), lw=0.8)
    steer.plot(best.time, best.torques[:, names.index("steer")], color=line.get_color())
    if "rider_lean" in names:
        hip.plot(best.time, best.torques[:, names.index("rider_lean")],
                 color=line.get_color(), label=label)
    print(f"{label:28s} J = {best.cost:10.5f} N² m² s, {best.iterations} iterations, "
          f"replay error {error:.1e}")
track.invert_yaxis()  # y to the right, as seen from above
track.set_xlabel("x / m")
track.set_ylabel("y / m (right)")
track.set_title("rear contact: the nodes (dots) and the optimal torques replayed (lines)")
track.legend(fontsize=8)
steer.set_ylabel("steer torque / (N m)")
hip.set_ylabel("hip torque / (N m)")
hip.set_xlabel("time / s")
hip.set_yscale("symlog", linthresh=1.0)
hip.legend(fontsize=8)
for ax in (track, steer, hip):
    ax.grid(True, alpha=0.3)
print("peak hands-free hip torque", np.abs(best.torques[:, 3]).max().round(2), "N m")
plt.show()
