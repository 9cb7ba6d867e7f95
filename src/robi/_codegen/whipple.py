"""Derive the nonlinear Whipple bicycle with sympy (Kane's method) and print it as numba code.

Moore's formulation (J. K. Moore, *Human Control of a Bicycle*, PhD thesis, UC Davis 2012), in
Meijaard's axes (x forward, y right, z down):

- N ground; A = N turned by the yaw q3 about n3; B = A turned by the roll q4 about a1; the rear
  frame C = B turned by the pitch q5 about b2, so that c3 lies along the steer axis (q5 = λ at
  the nominal configuration); the rear wheel D = C turned by q6 about c2; the front frame E = C
  turned by the steer q7 about c3; the front wheel F = E turned by q8 about e2.
- The rear contact is (q1, q2) on the ground; the rear wheel centre is r_R above it along −b3;
  the steer axis passes d1 ahead of it along c1; the front wheel centre is d2 down the steer axis
  and d3 ahead of it along e1; the front contact is r_F from there, in the front wheel's plane,
  straight down as far as that plane allows.
- Generalised speeds u_i = q̇_i (i = 1…8). Kane's method (sympy's ``KanesMethod``) gives the
  equations of the unconstrained 8-speed system, M(q) u̇ = f(q, u, T). The four nonholonomic
  rolling constraints and the differentiated pitch constraint, A(q) u = 0, choose the dependent
  speeds (u1, u2, u3, u5, u8) given the independent ones (u4 roll rate, u6 rear wheel rate, u7
  steer rate). Projecting the equations onto the constrained speeds — Kane's nonholonomic
  generalised forces F̃_r = F_r + Σ_s A_sr F_s — is done numerically at run time in
  :mod:`robi.whipple.nonlinear`; symbolic elimination would be larger and slower code.

The outputs are straight-line numba functions after common-subexpression elimination, written to
``robi/whipple/_kernel.py`` by ``python -m robi._codegen`` (a test checks the committed file is
current).
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp
import sympy.physics.mechanics as me

from robi._codegen.printing import straight_line

__all__ = ["OUTPUT", "PARAMETERS", "RIDER_PARAMETERS", "generate_source"]

OUTPUT = Path(__file__).parents[1] / "whipple" / "_kernel.py"

#: Names of the parameter vector entries (Moore's names), in order. Units: m, kg, kg m², m/s².
PARAMETERS = ("g", "rR", "rF", "d1", "d2", "d3", "mc", "md", "me", "mf", "l1", "l2", "l3", "l4",
              "Ic11", "Ic22", "Ic33", "Ic31", "Id11", "Id22", "Ie11", "Ie22", "Ie33", "Ie31",
              "If11", "If22")
#: the leaning rider's extra entries of P (after :data:`PARAMETERS`): the benchmark's steer axis
#: tilt λ (rad; G = C pitched back by λ has the benchmark's axes at rest), the upper body U's
#: mass centre (xu, zu) and the hinge axis' height zh (m, benchmark axes from the rear contact),
#: its mass mu (kg) and its inertia about its mass centre in G's axes (kg m²). The rear frame
#: C's entries are then the lower part's (B less U).
#: then its arms: the right shoulder relative to the hinge point in U's axes (sx, sy, sz), the
#: right grip relative to the front wheel centre in E's axes (gx, gy, gz) (m; the left ones
#: mirrored, y → −y), each arm's stiffness ka (N/m), damping ca (N s/m) and rest length La (m)
RIDER_PARAMETERS = ("lam", "xu", "zu", "zh", "mu", "Iu11", "Iu22", "Iu33", "Iu31",
                    "sx", "sy", "sz", "gx", "gy", "gz", "ka", "ca", "La")
TORQUES = ("T4", "T6", "T7")


def _derive(rider: bool = False) -> dict:
    names = PARAMETERS + (RIDER_PARAMETERS if rider else ())
    n = 9 if rider else 8
    P = {name: sp.Symbol(name, real=True) for name in names}
    T4, T6, T7, T9 = sp.symbols((*TORQUES, "T9"), real=True)
    q = me.dynamicsymbols(f"q1:{n + 1}")
    u = me.dynamicsymbols(f"u1:{n + 1}")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (q[2], N.z))
    B = A.orientnew("B", "Axis", (q[3], A.x))
    C = B.orientnew("C", "Axis", (q[4], B.y))
    D = C.orientnew("D", "Axis", (q[5], C.y))
    E = C.orientnew("E", "Axis", (q[6], C.z))
    F = E.orientnew("F", "Axis", (q[7], E.y))
    origin = me.Point("O")
    origin.set_vel(N, 0)
    dn = origin.locatenew("dn", q[0] * N.x + q[1] * N.y)
    do = dn.locatenew("do", -P["rR"] * B.z)
    ce = do.locatenew("ce", P["d1"] * C.x)
    fo = ce.locatenew("fo", P["d2"] * C.z + P["d3"] * E.x)
    co = do.locatenew("co", P["l1"] * C.x + P["l2"] * C.z)
    eo = fo.locatenew("eo", P["l3"] * E.x + P["l4"] * E.z)
    # Front contact: from the wheel centre, along the downward direction within the wheel plane.
    # The normalisation is 1/cos(front-wheel lean): finite for every upright-ish configuration,
    # zero steer included (no atan2 or division by sin δ anywhere).
    e2n3 = me.dot(E.y, N.z)
    fn = fo.locatenew("fn", P["rF"] * (N.z - e2n3 * E.y) / sp.sqrt(1 - e2n3**2))
    for pt in (dn, do, co, fo, eo):
        pt.set_vel(N, pt.pos_from(origin).dt(N))
    qd_to_u = dict(zip([qi.diff() for qi in q], u, strict=True))
    v_rear = (do.vel(N) + me.cross(D.ang_vel_in(N), dn.pos_from(do))).subs(qd_to_u)
    v_front = (fo.vel(N) + me.cross(F.ang_vel_in(N), fn.pos_from(fo))).subs(qd_to_u)
    # constraint rows in A's axes (yaw drops out); the rear n3 component vanishes identically
    cons = [me.dot(v_rear, A.x), me.dot(v_rear, A.y), me.dot(v_front, A.x),
            me.dot(v_front, A.y), me.dot(v_front, A.z)]
    inertia = me.inertia
    extra_bodies, extra_loads = [], []
    if rider:
        # the hip hinge: U turns by q9 about g1, the rear frame's roll axis (horizontal at rest)
        G = C.orientnew("G", "Axis", (-P["lam"], C.y))
        U = G.orientnew("U", "Axis", (q[8], G.x))
        hinge = do.locatenew("hp", P["xu"] * G.x + (P["zh"] + P["rR"]) * G.z)
        uo = hinge.locatenew("uo", (P["zu"] - P["zh"]) * U.z)
        uo.set_vel(N, uo.pos_from(origin).dt(N))
        extra_bodies = [me.RigidBody("U", uo, U, P["mu"], (
            inertia(U, P["Iu11"], P["Iu22"], P["Iu33"], 0, 0, P["Iu31"]), uo))]
        # the rider's lean torque acts between rear frame and upper body, about g1
        extra_loads = [(uo, P["mu"] * P["g"] * N.z), (U, T9 * G.x), (C, -T9 * G.x)]
        # the arms' points: right shoulder, right grip, left shoulder, left grip (their
        # spring–dampers act at run time, from these points and their Jacobians: a symbolic
        # force along a square root makes Kane's forcing too large to print)
        arm_points = []
        for side in (1, -1):
            arm_points.append(hinge.locatenew(f"s{side}", P["sx"] * U.x + side * P["sy"] * U.y
                                              + P["sz"] * U.z))
            arm_points.append(fo.locatenew(f"g{side}", P["gx"] * E.x + side * P["gy"] * E.y
                                           + P["gz"] * E.z))
    bodies = [
        me.RigidBody("C", co, C, P["mc"], (inertia(C, P["Ic11"], P["Ic22"], P["Ic33"], 0, 0,
                                                   P["Ic31"]), co)),
        me.RigidBody("D", do, D, P["md"], (inertia(D, P["Id11"], P["Id22"], P["Id11"]), do)),
        me.RigidBody("E", eo, E, P["me"], (inertia(E, P["Ie11"], P["Ie22"], P["Ie33"], 0, 0,
                                                   P["Ie31"]), eo)),
        me.RigidBody("F", fo, F, P["mf"], (inertia(F, P["If11"], P["If22"], P["If11"]), fo)),
    ]
    g = P["g"]
    loads = [(co, P["mc"] * g * N.z), (do, P["md"] * g * N.z), (eo, P["me"] * g * N.z),
             (fo, P["mf"] * g * N.z),
             # roll torque on the rear frame about a1 (from the ground); drive torque between
             # rear frame and rear wheel; steer torque between rear and front frames
             (C, T4 * A.x - T6 * C.y - T7 * C.z), (D, T6 * C.y), (E, T7 * C.z)] + extra_loads
    kane = me.KanesMethod(N, q_ind=q, u_ind=u,
                          kd_eqs=[qi.diff() - ui for qi, ui in zip(q, u, strict=True)])
    kane.kanes_equations(bodies + extra_bodies, loads)
    qs = sp.symbols(f"q1:{n + 1}", real=True)
    us = sp.symbols(f"u1:{n + 1}", real=True)
    plain = dict(zip(list(q) + list(u), list(qs) + list(us), strict=True))

    def flat(e):
        return sp.sympify(e).subs(plain)

    Amat = sp.Matrix([[flat(c).diff(ui) for ui in us] for c in cons])
    Au = Amat * sp.Matrix(us)
    rate = [sum(Au[r].diff(qs[k]) * us[k] for k in range(n)) for r in range(5)]
    hol = flat(me.dot(fn.pos_from(dn), N.z))
    massive = [(P["mc"], co), (P["md"], do), (P["me"], eo), (P["mf"], fo)]
    arms = []
    if rider:
        massive.append((P["mu"], uo))
        arms = [[flat(me.dot(pt.pos_from(origin), ax)) for ax in (N.x, N.y, N.z)]
                for pt in arm_points]
    potential = g * sum(m * -flat(me.dot(pt.pos_from(origin), N.z)) for m, pt in massive)
    points = {name: [flat(me.dot(pt.pos_from(origin), ax)) for ax in (N.x, N.y, N.z)]
              for name, pt in (("fn", fn), ("do", do), ("fo", fo), ("co", co), ("eo", eo))
              + ((("uo", uo),) if rider else ())}
    return {"P": P, "q": qs, "u": us, "T": (T4, T6, T7, T9), "names": names, "arms": arms,
            "M": kane.mass_matrix.subs(plain), "f": kane.forcing.subs(plain),
            "A": Amat, "rate": rate, "hol": hol, "dhol": hol.diff(qs[4]),
            "potential": potential, "points": points}


def generate_source() -> str:
    """Return the text of ``robi/whipple/_kernel.py``: the bicycle's, then the leaning rider's."""
    d = _derive()
    head = [f"    {name} = P[{k}]" for k, name in enumerate(PARAMETERS)]
    qa = [f"    q{i + 1} = q[{i}]" for i in range(8)]
    ua = [f"    u{i + 1} = u[{i}]" for i in range(8)]
    A = d["A"]
    blocks = []
    counts: dict[str, int] = {}

    def func(signature, doc, assigns, exprs, targets, ret=None):
        body, n_ops = straight_line(exprs, targets, symbol_prefix="x")
        counts[signature.split("(")[0]] = n_ops
        used = "\n".join(body) + (ret or "")
        pre = [a for a in assigns if a.split(" = ")[0].strip() in _names(used)]
        lines = ['@jit(fma=True)',  # the long expressions: 20 % quicker with fused multiply-adds
                 f"def {signature}:  # noqa: C901", f'    """{doc}"""', *pre, *body]
        if ret:
            lines.append(f"    return {ret}")
        blocks.append("\n".join(lines))

    def mass_forcing(name, d, n, head, qa, ua, doc):
        M, f = d["M"], d["f"]
        tri = [(i, j) for i in range(n) for j in range(i + 1)]
        torques = ["    T4 = T[0]", "    T6 = T[1]", "    T7 = T[2]", "    T9 = T[3]"][: n - 5]
        func(f"{name}(q, u, T, P, M, f)", doc, qa + ua + torques + head,
             [M[i, j] for i, j in tri] + list(f),
             [f"M[{i}, {j}] = M[{j}, {i}]" if i != j else f"M[{i}, {i}]" for i, j in tri]
             + [f"f[{i}]" for i in range(n)])

    func("pitch_residual(q, P)",
         "(h, ∂h/∂q5): the front contact's height below the ground (m) and its pitch derivative.",
         qa + head, [d["hol"], d["dhol"]], ["h", "dh"], ret="h, dh")
    func("constraint_matrix(q, P, A)",
         "A(q) (5×8) of the constraints A u = 0: rear and front contact velocities in A's axes.",
         qa + head, [A[r, c] for r in range(5) for c in range(8)],
         [f"A[{r}, {c}]" for r in range(5) for c in range(8)])
    mass_forcing("mass_forcing", d, 8, head, qa, ua,
                 "M (8×8) and f (8) of the unconstrained Kane equations M u̇ = f; T = (T4, T6, "
                 "T7) N m.")
    func("constraint_rate(q, u, P, b)", "b = Ȧ(q, u) u, so that A u̇ + b = 0.",
         qa + ua + head, d["rate"], [f"b[{r}]" for r in range(5)])
    func("potential_energy(q, P)", "Gravitational potential energy (J), zero with all mass "
         "centres on the ground.", qa + head, [d["potential"]], ["V"], ret="V")
    pts = d["points"]
    func("points(q, P, out)", "Ground-frame positions (m, z down) of the front contact, rear and "
         "front wheel centres, rear and front frame mass centres: rows of out (5×3).",
         qa + head, [c for name in ("fn", "do", "fo", "co", "eo") for c in pts[name]],
         [f"out[{r}, {c}]" for r in range(5) for c in range(3)])
    # the leaning rider: its constraints, pitch and contact points are the bicycle's (q9 enters
    # none of them; A's ninth column is zero), so only these differ
    r = _derive(rider=True)
    head_r = [f"    {name} = P[{k}]" for k, name in enumerate(r["names"])]
    qa_r = qa + ["    q9 = q[8]"]
    ua_r = ua + ["    u9 = u[8]"]
    mass_forcing("mass_forcing_rider", r, 9, head_r, qa_r, ua_r,
                 "M (9×9) and f (9) with a leaning rider (q9 its lean on the hip hinge); T = (T4, "
                 "T6, T7, T9) N m, T9 the rider's torque on the upper body (spring and damper "
                 "included by the caller).")
    func("potential_energy_rider(q, P)", "Gravitational potential energy (J) with a leaning "
         "rider, zero with all mass centres on the ground.", qa_r + head_r, [r["potential"]],
         ["V"], ret="V")
    func("upper_body_point(q, P, out)", "Ground-frame position (m, z down) of the upper body's "
         "mass centre, in out (3).", qa_r + head_r, r["points"]["uo"],
         [f"out[{c}]" for c in range(3)])
    pts = r["arms"]
    func("arm_points(q, P, pos, J)", "Ground-frame positions (m, z down) of the right shoulder, "
         "right grip, left shoulder and left grip (rows of pos, 4×3) and their Jacobians "
         "J[p, r, :] = ∂pos[p]/∂q_r (4×9×3), the partial velocities of u_r = q̇_r.",
         qa_r + head_r,
         [c for p in pts for c in p] + [c.diff(r["q"][k]) for p in pts for k in range(9)
                                        for c in p],
         [f"pos[{i}, {c}]" for i in range(4) for c in range(3)]
         + [f"J[{i}, {k}, {c}]" for i in range(4) for k in range(9) for c in range(3)])
    header = [
        '"""Nonlinear Whipple bicycle (Moore\'s coordinates), GENERATED by ``python -m '
        'robi._codegen``',
        'from :mod:`robi._codegen.whipple`; do not edit. ``PARAMETERS`` (``RIDER_PARAMETERS``',
        'with a leaning rider) names the entries of P."""',
        "",
        "import math",
        "",
        "from robi._jit import jit",
        "",
        f"PARAMETERS = {PARAMETERS!r}",
        f"RIDER_PARAMETERS = PARAMETERS + {RIDER_PARAMETERS!r}",
        f"N_OPERATIONS = {counts!r}",
        "",
    ]
    return "\n".join(header) + "\n\n" + "\n\n\n".join(blocks) + "\n"


def _names(text: str) -> set[str]:
    import re

    return set(re.findall(r"[A-Za-z_][A-Za-z_0-9]*", text))
