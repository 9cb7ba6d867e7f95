"""
Validation, measured at every build
===================================

Each number below is computed now, by the code the documentation describes, against an
independent reference: the published benchmark (Meijaard et al. 2007), an independent
rigid-body library (Pinocchio), and conservation of energy. The test suite holds every one
of them to its tolerance (see the validation page).
"""

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import robi
from robi.whipple.linear import LinearWhipple, benchmark_parameters
from robi.whipple.nonlinear import WhippleBicycle

rows = []

# %%
# The benchmark bicycle against the published tables
# --------------------------------------------------
# Meijaard et al. (2007), Table 2 and the eigenvalues at 5 m/s (the repository's copy of the
# published numbers, ``tests/data/meijaard2007-benchmark.json``).
try:
    here = Path(__file__).resolve().parent
except NameError:  # sphinx-gallery runs the example in its own folder
    here = Path.cwd()
ref = json.loads((here.parent / "tests" / "data" / "meijaard2007-benchmark.json")
                 .read_text(encoding="utf-8"))
bike = LinearWhipple(benchmark_parameters())
M, C1, K0, K2 = bike.matrices
for name, ours in (("M", M), ("C1", C1), ("K0", K0), ("K2", K2)):
    rows.append((f"benchmark {name} against the published matrix", "max |Δ|",
                 float(np.max(np.abs(ours - np.array(ref[name]))))))
want = np.array([complex(*e) for e in ref["eigenvalues_at_5_m_per_s"]])
got = bike.eigenvalues(5.0)
rows.append(("benchmark eigenvalues at 5 m/s", "max |Δ| (1/s)",
             float(max(np.min(np.abs(got - w)) for w in want))))
rows.append(("weave speed", "|Δ| (m/s)", abs(bike.weave_speed - ref["weave_speed"])))
rows.append(("capsize speed", "|Δ| (m/s)", abs(bike.capsize_speed - ref["capsize_speed"])))

# %%
# The nonlinear Whipple bicycle linearised, against the linear model
# ------------------------------------------------------------------
nonlinear = WhippleBicycle()
worst = 0.0
for v in (1.0, 3.0, 4.6, 6.0, 9.0):
    ours = np.sort_complex(np.linalg.eigvals(nonlinear.state_matrix(v)))
    worst = max(worst, float(np.max(np.abs(ours - np.sort_complex(bike.eigenvalues(v))))))
rows.append(("nonlinear Whipple, numerically linearised, 1–9 m/s", "max |Δλ| (1/s)", worst))

# %%
# ROBI against Pinocchio
# ----------------------
# The thesis' bicycle as a DH chain in Pinocchio: mass matrix, gravity, h + c and forward
# dynamics at random states.
import pinocchio as pin  # noqa: E402

from robi.arm.pinocchio_bridge import to_pinocchio  # noqa: E402

model = robi.RobiModel(robi.load("thesis-2006"))
chain = model.reference
pm = to_pinocchio(chain)
data = pm.createData()
rng = np.random.default_rng(0)
err = {"D": 0.0, "c": 0.0, "h + c": 0.0, "q̈": 0.0}
for _ in range(20):
    q, qd, tau = rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3), rng.uniform(-3, 3, 3)
    D = pin.crba(pm, data, q).copy()
    D = np.triu(D) + np.triu(D, 1).T
    err["D"] = max(err["D"], float(np.max(np.abs(chain.mass_matrix(q) - D))))
    err["c"] = max(err["c"], float(np.max(np.abs(
        chain.gravity_torque(q) - pin.computeGeneralizedGravity(pm, data, q)))))
    err["h + c"] = max(err["h + c"], float(np.max(np.abs(
        chain.bias(q, qd) + chain.gravity_torque(q) - pin.nonLinearEffects(pm, data, q, qd)))))
    err["q̈"] = max(err["q̈"], float(np.max(np.abs(
        chain.forward_dynamics(q, qd, tau) - pin.aba(pm, data, q, qd, tau)))))
for name, value in err.items():
    rows.append((f"ROBI {name} against Pinocchio, 20 random states", "max |Δ|", value))

# %%
# Energy, without torques
# -----------------------
run = robi.simulate(model, t_end=10.0, omega0=60.0, method="DOP853", rtol=1e-12, atol=1e-12,
                    fall_angle=1.5)
drift = np.abs(run.total_energy - run.total_energy[0]) / abs(run.total_energy[0])
rows.append(("ROBI total energy over the run, no torques", "max relative drift",
             float(drift.max())))
whipple = robi.simulation.simulate(robi.model_of(robi.load("robi-components"), "whipple"),
                                   t_end=10.0, speed=5.0, lean0=0.05, rtol=1e-12, atol=1e-12)
e = whipple.total_energy
rows.append(("Whipple (robi-components) energy over 10 s at 5 m/s, no torques",
             "max relative drift", float(np.max(np.abs(e - e[0])) / abs(e[0]))))

# %%
# The leaning rider in the Whipple bicycle
# ----------------------------------------
# The 3×3 linear model (derived by hand) against the Kane model's numerical linearisation, and
# the energy with the hip hinge's spring over 10 s.
leaning = robi.model_of(robi.load("thesis-2006").with_rider(
    mass=70.0, hinge={"stiffness": 400.0, "damping": 20.0}), "whipple")
worst = 0.0
for v in (1.0, 3.0, 5.0, 7.0, 9.0):
    ours = np.sort_complex(np.linalg.eigvals(leaning.state_matrix(v)))
    theirs = np.sort_complex(leaning.linear.eigenvalues(v))
    worst = max(worst, float(np.max(np.abs(ours - theirs))))
rows.append(("leaning rider (Whipple), nonlinear linearised vs 3×3 model", "max |Δλ| (1/s)",
             worst))
springy = robi.model_of(robi.load("thesis-2006").with_rider(
    mass=70.0, hinge={"stiffness": 400.0}), "whipple")
lean_run = robi.simulation.simulate(springy, t_end=10.0, speed=5.0, lean0=0.05, rtol=1e-12,
                                    atol=1e-12, start={"rider_lean": 0.05})
e = lean_run.total_energy
rows.append(("leaning rider (Whipple) energy with the spring, 10 s", "drift / max kinetic",
             float(np.max(np.abs(e - e[0])) / np.max(lean_run.kinetic_energy))))

# %%
# The benchmark bicycle as a bicycle file
# ---------------------------------------
# Its rear wheel given apart (``rear_wheel``: 0.3 m beside the front wheel's 0.35 m), the
# file gives back the published parameters, and its weave and capsize speeds (the GUI's
# *Benchmark* preset).
from robi.whipple.convert import benchmark_from_bicycle  # noqa: E402
from robi.whipple.measured import measured_bicycle  # noqa: E402

back = benchmark_from_bicycle(robi.Bicycle.from_toml(measured_bicycle("Benchmark").to_toml()))
published = benchmark_parameters().model_dump()
rows.append(("benchmark bicycle file back to its parameters", "max relative |Δ|",
             max(abs(v - getattr(back.parameters, k)) / max(abs(v), 1.0)
                 for k, v in published.items())))
file_bike = LinearWhipple(back.parameters)
rows.append(("benchmark bicycle file, weave and capsize speeds", "max |Δ| (m/s)",
             max(abs(file_bike.weave_speed - ref["weave_speed"]),
                 abs(file_bike.capsize_speed - ref["capsize_speed"]))))

width = max(len(r[0]) for r in rows)
for name, what, value in rows:
    print(f"{name:<{width}}  {what:<22} {value:.2e}")

fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
ax.semilogy(run.time, np.maximum(drift, 1e-17))
ax.set_xlabel("time t / s")
ax.set_ylabel("|E − E(0)| / |E(0)|")
ax.set_title("ROBI, ω0 = 60 rad/s, no torques: energy is conserved to round-off")
ax.grid(True, alpha=0.3)
