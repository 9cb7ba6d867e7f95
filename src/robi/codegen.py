"""Generate the closed-form ROBI forward-dynamics kernel with sympy (``robi._robi_kernel``).

The ROBI chain always has the same structure (spec §4.2): a_1 = a_3 = 0, θ offsets (−π/2, +π/2,
0), twists (−(π/2 + α), +π/2, 0), d_3 = 0. What varies between bicycles — d_1, d_2, a_2 (minus
the fork offset; zero in the spec), the tilt α, the three links' masses, centres of mass and full
inertia tensors, gravity — stays symbolic and is read from a parameter vector, so one compiled
kernel serves every ROBI bicycle (rider included).

The derivation runs the same base-frame Newton–Euler (for h + c) and composite-rigid-body (for
D) recursions as :mod:`robi.kernels`, on sympy expressions; common subexpressions are then
eliminated and the result printed as straight-line numba code with a 3×3 Cholesky solve. The
generated module is committed; ``python -m robi.codegen`` rewrites it, and a test checks that
the committed file is what the generator produces.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["PARAMETERS", "generate_source", "generate_tableaux_source", "scipy_tableaux",
           "straight_line"]

N = 3
#: Names of the parameter vector entries, in order.
PARAMETERS = (
    ["d1", "d2", "a2", "cos_alpha1", "sin_alpha1"]
    + [f"m{i}" for i in range(1, N + 1)]
    + [f"c{i}{a}" for i in range(1, N + 1) for a in "xyz"]
    + [f"I{i}{ab}" for i in range(1, N + 1) for ab in ("xx", "xy", "xz", "yy", "yz", "zz")]
    + ["gx", "gy", "gz"]
)
OUTPUT = Path(__file__).with_name("_robi_kernel.py")


def _cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return a.cross(b)


def _derive():
    P = {name: sp.Symbol(name, real=True) for name in PARAMETERS}
    q = sp.symbols("q0:3", real=True)
    qd = sp.symbols("qd0:3", real=True)
    # local rotations and translations: Rz(q + θ)·Tz(d)·Tx(a)·Rx(α), with a_1 = a_3 = 0
    ca, sa = P["cos_alpha1"], P["sin_alpha1"]
    twists = [(ca, sa), (sp.Integer(0), sp.Integer(1)), (sp.Integer(1), sp.Integer(0))]
    offsets = [-sp.pi / 2, sp.pi / 2, 0]
    ds = [P["d1"], P["d2"], sp.Integer(0)]
    as_ = [sp.Integer(0), P["a2"], sp.Integer(0)]
    R = [sp.eye(3)]
    p = [sp.zeros(3, 1)]
    for i in range(N):
        th = q[i] + offsets[i]
        ct, st = sp.cos(th), sp.sin(th)
        c, s = twists[i]
        L = sp.Matrix([[ct, -st * c, st * s], [st, ct * c, -ct * s], [0, s, c]])
        R.append(R[i] * L)
        p.append(p[i] + R[i] * sp.Matrix([as_[i] * ct, as_[i] * st, ds[i]]))
    z = [R[i][:, 2] for i in range(N)]
    mass = [P[f"m{i + 1}"] for i in range(N)]
    com_w, I_w = [], []
    for i in range(N):
        c = sp.Matrix([P[f"c{i + 1}{a}"] for a in "xyz"])
        com_w.append(p[i + 1] + R[i + 1] * c)
        g = lambda ab, i=i: P[f"I{i + 1}{ab}"]  # noqa: E731
        inertia = sp.Matrix([[g("xx"), g("xy"), g("xz")], [g("xy"), g("yy"), g("yz")],
                             [g("xz"), g("yz"), g("zz")]])
        I_w.append(R[i + 1] * inertia * R[i + 1].T)
    grav = sp.Matrix([P["gx"], P["gy"], P["gz"]])
    # Newton–Euler with q̈ = 0: b = h + c
    w, a_o = sp.zeros(3, 1), -grav
    wd = sp.zeros(3, 1)
    ws, wds, acs = [], [], []
    for i in range(N):
        wd = wd + _cross(w, z[i]) * qd[i]
        w = w + z[i] * qd[i]
        rc = com_w[i] - p[i]
        acs.append(a_o + _cross(wd, rc) + _cross(w, _cross(w, rc)))
        rp = p[i + 1] - p[i]
        a_o = a_o + _cross(wd, rp) + _cross(w, _cross(w, rp))
        ws.append(w)
        wds.append(wd)
    f, n = sp.zeros(3, 1), sp.zeros(3, 1)
    b = [None] * N
    for i in reversed(range(N)):
        F = mass[i] * acs[i]
        n = (n + _cross(com_w[i] - p[i], F) + _cross(p[i + 1] - p[i], f) + I_w[i] * wds[i]
             + _cross(ws[i], I_w[i] * ws[i]))
        f = f + F
        b[i] = (n.T * z[i])[0]
    # composite rigid bodies: D
    D = sp.zeros(N, N)
    M, s1, Io = sp.Integer(0), sp.zeros(3, 1), sp.zeros(3, 3)
    for i in reversed(range(N)):
        c = com_w[i]
        M = M + mass[i]
        s1 = s1 + mass[i] * c
        Io = Io + I_w[i] + mass[i] * ((c.T * c)[0] * sp.eye(3) - c * c.T)
        vo = _cross(p[i], z[i])
        lin = _cross(z[i], s1 - M * p[i])
        H = Io * z[i] + _cross(s1, vo)
        for k in range(i + 1):
            D[k, i] = D[i, k] = ((H - _cross(p[k], lin)).T * z[k])[0]
    return P, q, qd, D, b


def straight_line(exprs: list, targets: list[str],
                  symbol_prefix: str = "x") -> tuple[list[str], int]:
    """Indented numba/Python lines computing ``targets[k] = exprs[k]`` after common-subexpression
    elimination (temporaries ``x0, x1, …``), and the number of operations they do."""
    replacements, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols(symbol_prefix),
                                   optimizations="basic")
    printer = PythonCodePrinter({"standard": "python3"})
    lines = [f"    {sym} = {printer.doprint(expr)}" for sym, expr in replacements]
    lines += [f"    {name} = {printer.doprint(expr)}"
              for name, expr in zip(targets, reduced, strict=True)]
    return lines, sp.count_ops(replacements) + sp.count_ops(reduced)


def generate_source() -> str:
    """The text of ``_robi_kernel.py``."""
    P, q, qd, D, b = _derive()
    outputs = [D[0, 0], D[0, 1], D[0, 2], D[1, 1], D[1, 2], D[2, 2], *b]
    names = ["D00", "D01", "D02", "D11", "D12", "D22", "b0", "b1", "b2"]
    body, n_ops = straight_line(outputs, names)
    lines = [
        '"""Closed-form ROBI forward dynamics. GENERATED by ``python -m robi.codegen``; do not',
        'edit. ``PARAMETERS`` names the entries of the parameter vector P, in order."""',
        "",
        "import math",
        "",
        "import numba as nb",
        "",
        f"PARAMETERS = {tuple(PARAMETERS)!r}",
        f"N_OPERATIONS = {n_ops}",
        "",
        "",
        '@nb.njit(cache=True, nogil=True, error_model="numpy")',
        "def robi_forward_dynamics(y, tau, P, out, row):  # noqa: C901",
        '    """q̈ = D⁻¹(τ − h − c) into out[row, 3:6] for y = [q, q̇] and parameters P."""',
    ]
    for i in range(N):
        lines.append(f"    q{i} = y[{i}]")
        lines.append(f"    qd{i} = y[{N + i}]")
    for k, name in enumerate(PARAMETERS):
        lines.append(f"    {name} = P[{k}]")
    lines += body
    lines += [
        "    # Cholesky factor of D and two triangular solves, for r = τ − b",
        "    r0 = tau[0] - b0",
        "    r1 = tau[1] - b1",
        "    r2 = tau[2] - b2",
        "    l00 = math.sqrt(D00)",
        "    l10 = D01 / l00",
        "    l20 = D02 / l00",
        "    l11 = math.sqrt(D11 - l10 * l10)",
        "    l21 = (D12 - l20 * l10) / l11",
        "    l22 = math.sqrt(D22 - l20 * l20 - l21 * l21)",
        "    s0 = r0 / l00",
        "    s1 = (r1 - l10 * s0) / l11",
        "    s2 = (r2 - l20 * s0 - l21 * s1) / l22",
        "    a2 = s2 / l22",
        "    a1 = (s1 - l21 * a2) / l11",
        "    out[row, 3] = (s0 - l10 * a1 - l20 * a2) / l00",
        "    out[row, 4] = a1",
        "    out[row, 5] = a2",
        "",
    ]
    return "\n".join(lines)


def scipy_tableaux() -> dict[str, dict]:
    """The RK23, RK45 and DOP853 coefficients as SciPy's ``solve_ivp`` uses them, as plain data
    for :class:`robi.integrator.Tableau`."""
    from scipy.integrate._ivp import dop853_coefficients as dop
    from scipy.integrate._ivp.rk import RK23, RK45

    out: dict[str, dict] = {}
    for name, cls in (("RK23", RK23), ("RK45", RK45)):
        s = cls.n_stages
        out[name] = {"kind": 0, "n_stages": s, "error_order": cls.error_estimator_order,
                     "A": cls.A.tolist(), "B": cls.B.tolist(), "C": cls.C.tolist(),
                     "E": cls.E.tolist(), "E3": [0.0] * (s + 1), "P": cls.P.tolist()}
    out["DOP853"] = {"kind": 1, "n_stages": dop.N_STAGES, "error_order": 7,
                     "A": dop.A.tolist(), "B": dop.B.tolist(), "C": dop.C.tolist(),
                     "E": dop.E5.tolist(), "E3": dop.E3.tolist(), "P": dop.D.tolist()}
    return out


def generate_tableaux_source() -> str:
    """The text of ``_tableaux.py``."""
    return (
        '"""Runge–Kutta tableaux of SciPy\'s solve_ivp (RK23: Bogacki & Shampine 1989; RK45:\n'
        "Dormand & Prince 1980; DOP853: Hairer, Nørsett & Wanner). GENERATED by\n"
        '``python -m robi.codegen`` from the installed SciPy; do not edit."""\n\n'
        f"TABLEAUX = {scipy_tableaux()!r}\n"
    )


TABLEAUX_OUTPUT = Path(__file__).with_name("_tableaux.py")


WHIPPLE_OUTPUT = Path(__file__).parent / "whipple" / "_whipple_kernel.py"


def main() -> None:
    """Rewrite ``_robi_kernel.py``, ``_tableaux.py`` and ``whipple/_whipple_kernel.py``."""
    from robi.whipple.codegen import generate_source as whipple_source

    OUTPUT.write_text(generate_source(), encoding="utf-8")
    TABLEAUX_OUTPUT.write_text(generate_tableaux_source(), encoding="utf-8")
    WHIPPLE_OUTPUT.write_text(whipple_source(), encoding="utf-8")
    print(f"wrote {OUTPUT}, {TABLEAUX_OUTPUT} and {WHIPPLE_OUTPUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
