"""The leaning rider's cost: the four-joint ROBI tree beside the rigid-rider chain and Pinocchio.

One right-hand-side evaluation (q̈ from q, q̇, τ), median per call over a compiled integration
of a 2 s run (thesis-2006 with a 70 kg rider, ω0 = 40 rad/s, lean0 = 0.02 rad, DOP853,
rtol = atol = 1e-10):

  (a) rigid rider, the generated closed form (three joints) — what ROBI ran before;
  (b) rigid rider, the RNEA/CRBA kernels on the three-joint chain;
  (c) leaning rider (k = 400 N m/rad, c = 20 N m s/rad), the tree's generated closed form
      (what ROBI runs);
  (d) leaning rider, the RNEA/CRBA kernels on the tree;
  (e) leaning rider, Pinocchio's ABA on the same tree, called from Python (the peer's path);

each as integration time / RHS evaluations, and the ratios. Then the Whipple bicycle of the same
bicycle (5 m/s, roll0 = 0.02 rad, 2 s, same tolerances):

  (f) rigid rider: Moore's eight coordinates, three independent speeds;
  (g) leaning rider: the ninth coordinate and its independent speed (what the Whipple model
      runs with ``rider.hinge``);
  (h) leaning rider with arms (3000 N/m, 50 N s/m shoulders to grips; robi-components, which
      has a handlebar), beside (g) on the same bicycle; and ROBI's tree with and without them.

Run:
``.venv/bin/python benchmarks/bench_leaning_rider.py``.
"""

from __future__ import annotations

import math

import numpy as np

import robi
from robi.arm.kernels import ChainKernel
from robi.arm.model import RobiModel
from robi.arm.pinocchio_bridge import to_pinocchio
from robi.arm.rhs import dynamics_of
from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.integrate.checks import output_times
from timing import median_time

T_END, OMEGA0, TOL = 2.0, 40.0, 1e-10


def per_rhs(model: RobiModel, dynamics) -> tuple[float, int]:
    """Median integration time per RHS evaluation (s) and the evaluations of one run."""
    prog = compile_inputs(None, names=model.actuators)
    y0 = model.initial_state(OMEGA0 * model.wheel_radius, lean=0.02)
    times = output_times(T_END, None, 0.01)

    def go():
        return rk.integrate(y0, 0.0, T_END, times, TOL, TOL, np.inf, 0.0, np.array([math.pi]),
                            np.array([0]), rk.TABLEAUX["DOP853"], dynamics, prog.arrays, 10**7)

    wall, out = median_time(go, 21)
    nfev = int(out[5])
    return wall / nfev, nfev


def main() -> None:
    bike = robi.load("thesis-2006")
    rigid = RobiModel(bike.with_rider(mass=70.0))
    leaning = RobiModel(bike.with_rider(mass=70.0, hinge={"stiffness": 400.0, "damping": 20.0}))
    a, na = per_rhs(rigid, rigid.dynamics)
    chain = ChainKernel.from_chain(rigid.reference)
    b, nb = per_rhs(rigid, dynamics_of(chain, rigid.sign))
    c, nc = per_rhs(leaning, leaning.dynamics)
    tree = ChainKernel.from_chain(leaning.reference)
    d, nd = per_rhs(leaning, dynamics_of(tree, leaning.sign, leaning.stiffness,
                                         leaning.damping))

    import pinocchio as pin

    pm = to_pinocchio(leaning.reference)
    data = pm.createData()
    s = leaning.sign
    rng = np.random.default_rng(0)
    states = [(rng.normal(size=4), rng.normal(size=4)) for _ in range(200)]

    def pin_calls():
        for q, qd in states:
            tau = leaning.joint_springs(q, qd)
            s * pin.aba(pm, data, s * q, s * qd, s * tau)

    e = median_time(pin_calls, 21)[0] / len(states)
    print(f"one RHS evaluation, {T_END:g} s run, DOP853, rtol = atol = {TOL:g}")
    print(f"  (a) rigid rider, closed form (3 joints)      {a * 1e9:8.0f} ns  ({na} evaluations)")
    print(f"  (b) rigid rider, RNEA/CRBA on the chain      {b * 1e9:8.0f} ns  ({nb} evaluations)")
    print(f"  (c) leaning rider, closed form (the tree)    {c * 1e9:8.0f} ns  ({nc} evaluations)")
    print(f"  (d) leaning rider, RNEA/CRBA on the tree     {d * 1e9:8.0f} ns  ({nd} evaluations)")
    print(f"  (e) leaning rider, Pinocchio ABA (Python)    {e * 1e9:8.0f} ns")
    print(f"  ratios: (c)/(a) {c / a:5.2f}x   (d)/(c) {d / c:5.2f}x   (e)/(c) {e / c:6.1f}x")

    from robi.whipple.model import WhippleModel

    w_rigid = WhippleModel.from_bicycle(bike.with_rider(mass=70.0))
    w_lean = WhippleModel.from_bicycle(bike.with_rider(
        mass=70.0, hinge={"stiffness": 400.0, "damping": 20.0}))
    f, nf = per_rhs_whipple(w_rigid)
    g, ng = per_rhs_whipple(w_lean)
    print(f"Whipple bicycle, 5 m/s, {T_END:g} s run")
    print(f"  (f) rigid rider, 8 coordinates               {f * 1e9:8.0f} ns  ({nf} evaluations)")
    print(f"  (g) leaning rider, 9 coordinates             {g * 1e9:8.0f} ns  ({ng} evaluations)")
    print(f"  ratio: (g)/(f) {g / f:5.2f}x")

    comp = robi.load("robi-components")
    hinge = {"stiffness": 400.0, "damping": 20.0}
    no_arms = comp.with_rider(mass=70.0, hinge=hinge)
    arms = comp.with_rider(mass=70.0, hinge={**hinge, "arms": {"stiffness": 3000.0,
                                                                "damping": 50.0}})
    g2, _ = per_rhs_whipple(WhippleModel.from_bicycle(no_arms))
    h, nh = per_rhs_whipple(WhippleModel.from_bicycle(arms))
    r0, _ = per_rhs(RobiModel(no_arms), RobiModel(no_arms).dynamics)
    r1, nr = per_rhs(RobiModel(arms), RobiModel(arms).dynamics)
    print("arms (robi-components, 70 kg leaning rider)")
    print(f"  Whipple, no arms / arms                    {g2 * 1e9:8.0f} / {h * 1e9:.0f} ns  "
          f"({h / g2:4.2f}x; {nh} evaluations)")
    print(f"  ROBI closed form, no arms / arms           {r0 * 1e9:8.0f} / {r1 * 1e9:.0f} ns  "
          f"({r1 / r0:4.2f}x; {nr} evaluations)")


def per_rhs_whipple(model) -> tuple[float, int]:
    """Median integration time per RHS evaluation (s) of a Whipple model, and the evaluations."""
    prog = compile_inputs(None, names=model.actuators)
    y0 = model.initial_state(5.0, lean=0.02)
    times = output_times(T_END, None, 0.01)
    limits, idx = model.events(1.0)

    def go():
        return rk.integrate(y0, 0.0, T_END, times, TOL, TOL, np.inf, 0.0, limits, idx,
                            rk.TABLEAUX["DOP853"], model.dynamics, prog.arrays, 10**7)

    wall, out = median_time(go, 21)
    nfev = int(out[5])
    return wall / nfev, nfev


if __name__ == "__main__":
    main()
