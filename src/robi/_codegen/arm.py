"""Generate the closed-form ROBI forward-dynamics kernels with sympy (``robi.arm._kernel``).

The ROBI chain always has the same structure (spec §4.2): a_1 = a_3 = 0, θ offsets (−π/2, +π/2,
0), twists (−(π/2 + α), +π/2, 0), d_3 = 0. What varies between bicycles — d_1, d_2, a_2 (minus
the fork offset; zero in the spec), the tilt α, the three links' masses, centres of mass and full
inertia tensors, gravity — stays symbolic and is read from a parameter vector, so one compiled
kernel serves every ROBI bicycle (rider included).

A leaning rider makes the chain a tree (:mod:`robi.arm.model`): a fourth joint off link 1 with
a fixed placement (its rotation and position symbolic too) and a fourth link, the upper body.
The derivation takes any tree (a parent array; a placement for some joints) and runs the same
base-frame Newton–Euler (for h + c) and composite-rigid-body (for D) recursions as
:mod:`robi.arm.kernels`, on sympy expressions; common subexpressions are then eliminated and
the result printed as straight-line numba code with the n×n Cholesky solve written out. The
generated module is committed; ``python -m robi._codegen`` rewrites it, and a test checks that
the committed file is what the generator produces.
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp

from robi._codegen.printing import straight_line

__all__ = ["OUTPUT", "PARAMETERS", "RIDER_PARAMETERS", "generate_source"]


def _parameters(n: int, placed: tuple[int, ...]) -> list[str]:
    """Name the parameter vector's entries for n links, the joints in ``placed`` placed."""
    names = (["d1", "d2", "a2", "cos_alpha1", "sin_alpha1"]
             + [f"m{i}" for i in range(1, n + 1)]
             + [f"c{i}{a}" for i in range(1, n + 1) for a in "xyz"]
             + [f"I{i}{ab}" for i in range(1, n + 1)
                for ab in ("xx", "xy", "xz", "yy", "yz", "zz")]
             + ["gx", "gy", "gz"])
    for j in placed:  # the joint's placement in its parent's frame: rotation rows, position
        names += [f"X{j + 1}_{r}{c}" for r in range(3) for c in range(3)]
        names += [f"X{j + 1}_{a}" for a in "xyz"]
    return names


#: Names of the parameter vector entries, in order (the three-joint chain).
PARAMETERS = tuple(_parameters(3, ()))
#: the leaning rider's tree: joint 4 (the hip) off link 1, placed; link 4 the upper body
RIDER_PARENT = (-1, 0, 1, 0)
RIDER_PARAMETERS = tuple(_parameters(4, (3,)))
OUTPUT = Path(__file__).parents[1] / "arm" / "_kernel.py"
#: the model's joint values = SIGN × the DH chain's (the one sign convention: steer positive to
#: the right; the thesis' DH steer axis points up), applied in the kernel at no cost
SIGN = (1, -1, 1)
RIDER_SIGN = (1, -1, 1, 1)


def _cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return a.cross(b)


def _kinematics(P: dict, q, parent: tuple[int, ...], placed: tuple[int, ...]):
    """Frames (R, p), joint points o and axes z of the ROBI chain or a tree grown from it.

    Joints beyond the third turn about the z of their placement (θ = d = a = α = 0).
    """
    n = len(parent)
    ca, sa = P["cos_alpha1"], P["sin_alpha1"]
    one, zero = sp.Integer(1), sp.Integer(0)
    twists = [(ca, sa), (zero, one)] + [(one, zero)] * (n - 2)
    offsets = [-sp.pi / 2, sp.pi / 2] + [0] * (n - 2)
    ds = [P["d1"], P["d2"]] + [zero] * (n - 2)
    as_ = [zero, P["a2"]] + [zero] * (n - 2)
    R, p, o, z = [sp.eye(3)], [sp.zeros(3, 1)], [], []
    for i in range(n):
        k = parent[i] + 1
        if i in placed:
            X = sp.Matrix(3, 3, [P[f"X{i + 1}_{r}{c}"] for r in range(3) for c in range(3)])
            B = R[k] * X
            o.append(p[k] + R[k] * sp.Matrix([P[f"X{i + 1}_{a}"] for a in "xyz"]))
        else:
            B = R[k]
            o.append(p[k])
        th = q[i] + offsets[i]
        ct, st = sp.cos(th), sp.sin(th)
        c, s = twists[i]
        L = sp.Matrix([[ct, -st * c, st * s], [st, ct * c, -ct * s], [0, s, c]])
        R.append(B * L)
        p.append(o[i] + B * sp.Matrix([as_[i] * ct, as_[i] * st, ds[i]]))
        z.append(B[:, 2])
    return R, p, o, z


def _derive(parent: tuple[int, ...] = (-1, 0, 1), placed: tuple[int, ...] = ()):
    """D (n×n) and b = h + c, symbolically, with the parameters and joint symbols."""
    n = len(parent)
    P = {name: sp.Symbol(name, real=True) for name in _parameters(n, placed)}
    q = sp.symbols(f"q0:{n}", real=True)
    qd = sp.symbols(f"qd0:{n}", real=True)
    R, p, o, z = _kinematics(P, q, parent, placed)
    mass = [P[f"m{i + 1}"] for i in range(n)]
    com_w, I_w = [], []
    for i in range(n):
        c = sp.Matrix([P[f"c{i + 1}{a}"] for a in "xyz"])
        com_w.append(p[i + 1] + R[i + 1] * c)
        g = lambda ab, i=i: P[f"I{i + 1}{ab}"]  # noqa: E731
        inertia = sp.Matrix([[g("xx"), g("xy"), g("xz")], [g("xy"), g("yy"), g("yz")],
                             [g("xz"), g("yz"), g("zz")]])
        I_w.append(R[i + 1] * inertia * R[i + 1].T)
    grav = sp.Matrix([P["gx"], P["gy"], P["gz"]])
    # Newton–Euler with q̈ = 0: b = h + c
    ws, wds, aos, acs = [], [], [], []
    for i in range(n):
        k = parent[i]
        if k < 0:
            w, wd, a_o = sp.zeros(3, 1), sp.zeros(3, 1), -grav
        else:
            r = o[i] - o[k]
            w, wd = ws[k], wds[k]
            a_o = aos[k] + _cross(wd, r) + _cross(w, _cross(w, r))
        wd = wd + _cross(w, z[i]) * qd[i]
        w = w + z[i] * qd[i]
        rc = com_w[i] - o[i]
        acs.append(a_o + _cross(wd, rc) + _cross(w, _cross(w, rc)))
        ws.append(w)
        wds.append(wd)
        aos.append(a_o)
    f = [sp.zeros(3, 1) for _ in range(n)]  # on link i from its children
    m = [sp.zeros(3, 1) for _ in range(n)]  # their moment about o_i
    b = [sp.Integer(0)] * n
    for i in reversed(range(n)):
        F = mass[i] * acs[i]
        mi = m[i] + _cross(com_w[i] - o[i], F) + I_w[i] * wds[i] + _cross(ws[i], I_w[i] * ws[i])
        fi = f[i] + F
        b[i] = (mi.T * z[i])[0]
        k = parent[i]
        if k >= 0:
            f[k] = f[k] + fi
            m[k] = m[k] + mi + _cross(o[i] - o[k], fi)
    # composite rigid bodies: D
    D = sp.zeros(n, n)
    M = list(mass)
    s1 = [mass[i] * com_w[i] for i in range(n)]
    Io = [I_w[i] + mass[i] * ((com_w[i].T * com_w[i])[0] * sp.eye(3) - com_w[i] * com_w[i].T)
          for i in range(n)]
    for i in reversed(range(n)):
        vo = _cross(o[i], z[i])
        lin = _cross(z[i], s1[i] - M[i] * o[i])
        H = Io[i] * z[i] + _cross(s1[i], vo)
        k = i
        while k >= 0:
            D[k, i] = D[i, k] = ((H - _cross(o[k], lin)).T * z[k])[0]
            k = parent[k]
        k = parent[i]
        if k >= 0:
            M[k], s1[k], Io[k] = M[k] + M[i], s1[k] + s1[i], Io[k] + Io[i]
    return list(P), D, b


def _cholesky_solve(n: int, sign: tuple[int, ...]) -> list[str]:
    """Lines of an n×n Cholesky solve of D a = τ − b (D's upper triangle as Dki), into out."""
    def ratio(terms: list[str], den: str) -> str:
        return f"({' - '.join(terms)}) / {den}" if len(terms) > 1 else f"{terms[0]} / {den}"

    lines = ["    # Cholesky factor of D and two triangular solves, for r = τ − b",
             *[f"    r{i} = {'-' if sign[i] < 0 else ''}tau[{i}] - b{i}" for i in range(n)]]
    for j in range(n):
        diag = " - ".join([f"D{j}{j}"] + [f"l{j}{k} * l{j}{k}" for k in range(j)])
        lines.append(f"    l{j}{j} = math.sqrt({diag})")
        for i in range(j + 1, n):
            terms = [f"D{j}{i}"] + [f"l{i}{k} * l{j}{k}" for k in range(j)]
            lines.append(f"    l{i}{j} = {ratio(terms, f'l{j}{j}')}")
    for i in range(n):
        terms = [f"r{i}"] + [f"l{i}{k} * s{k}" for k in range(i)]
        lines.append(f"    s{i} = {ratio(terms, f'l{i}{i}')}")
    for i in reversed(range(n)):
        terms = [f"s{i}"] + [f"l{k}{i} * a{k}" for k in range(i + 1, n)]
        lines.append(f"    a{i} = {ratio(terms, f'l{i}{i}')}")
    lines += [f"    out[row, {n + i}] = {'-' if sign[i] < 0 else ''}a{i}" for i in range(n)]
    return lines


def _function(name: str, parent: tuple[int, ...], placed: tuple[int, ...],
              sign: tuple[int, ...], doc: str) -> tuple[list[str], int]:
    """Write one generated kernel: its lines and its operation count."""
    names, D, b = _derive(parent, placed)
    n = len(parent)
    pairs = [(k, i) for k in range(n) for i in range(k, n)]
    outputs = [D[k, i] for k, i in pairs] + list(b)
    targets = [f"D{k}{i}" for k, i in pairs] + [f"b{i}" for i in range(n)]
    body, n_ops = straight_line(outputs, targets)
    lines = ["", "", "@jit", f"def {name}(y, tau, P, out, row):  # noqa: C901", doc]
    for i in range(n):
        minus = "-" if sign[i] < 0 else ""
        lines.append(f"    q{i} = {minus}y[{i}]")
        lines.append(f"    qd{i} = {minus}y[{n + i}]")
    lines += [f"    {symbol} = P[{k}]" for k, symbol in enumerate(names)]
    lines += body
    lines += _cholesky_solve(n, sign)
    return lines, n_ops


def generate_source() -> str:
    """Return the text of ``robi/arm/_kernel.py``."""
    chain, n_chain = _function(
        "robi_forward_dynamics", (-1, 0, 1), (), SIGN,
        '    """q̈ = D⁻¹(τ − h − c) into out[row, 3:6] for y = [q, q̇] and parameters P, in the\n'
        "    model's signs (steer positive to the right: the DH chain's steer with the opposite\n"
        '    sign, converted on the way in and out)."""')
    tree, n_tree = _function(
        "robi_rider_forward_dynamics", RIDER_PARENT, (3,), RIDER_SIGN,
        '    """q̈ = D⁻¹(τ − h − c) into out[row, 4:8] for y = [q, q̇] (lean, steer, wheel, rider\n'
        "    lean) of the leaning rider's tree and parameters P (``RIDER_PARAMETERS``), in the\n"
        "    model's signs; τ includes the hip hinge's spring and damper.\"\"\"")
    lines = [
        '"""Closed-form ROBI forward dynamics. GENERATED by ``python -m robi._codegen``; do not',
        "edit. ``PARAMETERS`` names the entries of the parameter vector P, in order; the leaning",
        "rider's tree (``robi_rider_forward_dynamics``) takes ``RIDER_PARAMETERS``.\"\"\"",
        "",
        "import math",
        "",
        "from robi._jit import jit",
        "",
        f"PARAMETERS = {tuple(PARAMETERS)!r}",
        f"RIDER_PARAMETERS = {tuple(RIDER_PARAMETERS)!r}",
        f"N_OPERATIONS = {n_chain}",
        f"RIDER_N_OPERATIONS = {n_tree}",
        "#: the model's (lean, steer, wheel) = SIGN × the DH chain's",
        f"SIGN = {SIGN!r}",
        f"RIDER_SIGN = {RIDER_SIGN!r}",
        "#: the leaning rider's tree: each link's parent (−1: the base)",
        f"RIDER_PARENT = {RIDER_PARENT!r}",
        *chain,
        *tree,
        "",
    ]
    return "\n".join(lines)
