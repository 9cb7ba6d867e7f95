"""The nonlinear Whipple–Carvallo bicycle: knife-edge wheels rolling without slip on flat ground.

Moore's coordinates and Meijaard's axes (x forward, y right, z down), all in SI units and rad:

====  =====================================  ====  ==========================================
q1    rear contact x on the ground (m)       q5    rear frame pitch (rad; = λ when nominal)
q2    rear contact y on the ground (m)       q6    rear wheel angle (rad)
q3    yaw, heading of the rear frame (rad)   q7    steer angle δ (rad, positive to the right)
q4    roll φ (lean, rad, positive right)     q8    front wheel angle (rad)
====  =====================================  ====  ==========================================

Generalised speeds u_i = q̇_i. Rolling forward turns the wheels *negatively* about their axles
(the axles point right): forward speed v = −r_R (u5 + u6) at the rear contact. The pitch q5 is
fixed by roll and steer through the front contact touching the ground (the holonomic
constraint, solved by Newton's method); the four rolling constraints and the differentiated
pitch constraint fix the dependent speeds u1, u2, u3, u5, u8 from the independent ones u4 (roll
rate), u6 (rear wheel rate) and u7 (steer rate). The rider is rigidly part of the rear frame,
unless it leans: then its upper body U turns on a hip hinge about the rear frame's roll axis by
q9 (rad, positive to the right), a ninth coordinate with its own independent speed u9, a spring
and damper (N m/rad, N m s/rad) and the rider's torque T9 (N m) between rear frame and U
(:class:`~robi.whipple.linear.UpperBodyParameters`).

Inputs (N m): T4 roll torque on the rear frame (from the ground, about the heading axis a1), T6
drive torque between rear frame and rear wheel (about the axle), T7 steer torque between rear and
front frames (about the steer axis).

The equations come from :mod:`robi._codegen.whipple` (sympy, Kane's method, generated numba code
with common subexpressions eliminated); this module solves the constraints and projects the
equations onto the independent speeds, in compiled code.

>>> bike = WhippleBicycle()
>>> q, u = bike.upright(speed=5.0)
>>> bool(abs(bike.accelerations(q, u)[3]) < 1e-12)  # upright, straight: stays upright
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from robi._jit import jit
from robi.inputs import input_value
from robi.integrate.rk import register_dynamics
from robi.whipple import _kernel as K
from robi.whipple.linear import (
    BenchmarkParameters,
    UpperBodyParameters,
    benchmark_parameters,
    lower_body,
)

__all__ = ["DEPENDENT", "INDEPENDENT", "RIDER_STATE", "STATE", "WhippleBicycle",
           "WhippleDynamics", "moore_parameters"]

#: indices (0-based) into u = (u1 … u8) of the dependent and independent speeds
DEPENDENT = (0, 1, 2, 4, 7)
INDEPENDENT = (3, 5, 6)
#: the integrated state: every coordinate but the pitch (solved), and the independent speeds
STATE = ("q1", "q2", "q3", "q4", "q6", "q7", "q8", "u4", "u6", "u7")
#: with a leaning rider: q9 its lean on the hip hinge, u9 its rate (independent)
RIDER_STATE = ("q1", "q2", "q3", "q4", "q6", "q7", "q8", "q9", "u4", "u6", "u7", "u9")


def moore_parameters(p: BenchmarkParameters, rider: UpperBodyParameters | None = None
                     ) -> np.ndarray:
    """Convert Meijaard's 25 benchmark parameters into the kernel's parameter vector.

    Moore's d1, d2, d3, l1 … l4 and the inertias in the rear-frame and front-frame axes C and E;
    see :data:`robi.whipple._kernel.PARAMETERS`. With a leaning rider the rear frame C is the
    rear body less the upper body (:func:`~robi.whipple.linear.lower_body`), and the upper
    body's entries follow (:data:`~robi.whipple._kernel.RIDER_PARAMETERS`).
    """
    sl, cl = math.sin(p.lam), math.cos(p.lam)
    d1 = (p.w + p.c) * cl - p.rR * sl  # rear wheel centre to steer axis, perpendicular
    d2 = p.w * sl + (p.rR - p.rF) * cl  # along the steer axis between the two perpendiculars
    d3 = -p.c * cl + p.rF * sl  # steer axis to front wheel centre (the fork offset)

    def axes(x: float, z: float) -> tuple[float, float]:
        """(x, z) in the benchmark axes as (c1, c3) components.

        c1 = (cos λ, −sin λ), c3 = (sin λ, cos λ) in (x, z).
        """
        return x * cl - z * sl, x * sl + z * cl

    def tensor(ixx: float, iyy: float, izz: float, ixz: float) -> tuple[float, ...]:
        c1 = np.array([cl, 0.0, -sl])
        c3 = np.array([sl, 0.0, cl])
        inertia = np.array([[ixx, 0.0, ixz], [0.0, iyy, 0.0], [ixz, 0.0, izz]])
        return (c1 @ inertia @ c1, iyy, c3 @ inertia @ c3, c3 @ inertia @ c1)

    mB, xB, zB, IB = p.mB, p.xB, p.zB, (p.IBxx, p.IByy, p.IBzz, p.IBxz)
    if rider is not None:
        mB, xB, zB, low = lower_body(p, rider)
        IB = (low[0, 0], low[1, 1], low[2, 2], low[0, 2])
    l1, l2 = axes(xB, zB + p.rR)
    l3, l4 = axes(p.xH - p.w, p.zH + p.rF)
    Ic = tensor(*IB)
    Ie = tensor(p.IHxx, p.IHyy, p.IHzz, p.IHxz)
    values = {"g": p.g, "rR": p.rR, "rF": p.rF, "d1": d1, "d2": d2, "d3": d3, "mc": mB,
              "md": p.mR, "me": p.mH, "mf": p.mF, "l1": l1, "l2": l2, "l3": l3, "l4": l4,
              "Ic11": Ic[0], "Ic22": Ic[1], "Ic33": Ic[2], "Ic31": Ic[3], "Id11": p.IRxx,
              "Id22": p.IRyy, "Ie11": Ie[0], "Ie22": Ie[1], "Ie33": Ie[2], "Ie31": Ie[3],
              "If11": p.IFxx, "If22": p.IFyy}
    if rider is None:
        return np.array([values[name] for name in K.PARAMETERS], dtype=float)
    u = rider
    values.update(lam=p.lam, xu=u.xU, zu=u.zU, zh=u.zh, mu=u.mU, Iu11=u.IUxx, Iu22=u.IUyy,
                  Iu33=u.IUzz, Iu31=u.IUxz)
    # the arms: the shoulder from the hinge point (x = xU, z = zh) in U's axes, which are the
    # benchmark's at rest; the grip from the front wheel centre in E's axes (C's at rest);
    # without arms a slack pair of points (no force; the kernel divides by their distance)
    arms = u.arms
    s = arms.shoulder if arms else np.array([u.xU, 0.2, u.zh - 0.5])
    g = arms.grip if arms else np.array([p.w - 0.1, 0.3, -p.rF - 0.5])
    fo = np.array([p.w, 0.0, -p.rF])
    gx, gz = axes(*(g - fo)[[0, 2]])
    values.update(sx=s[0] - u.xU, sy=s[1], sz=s[2] - u.zh, gx=gx, gy=g[1], gz=gz,
                  ka=arms.k if arms else 0.0, ca=arms.c if arms else 0.0,
                  La=arms.rest_length if arms else float(np.linalg.norm(s - g)))
    return np.array([values[name] for name in K.RIDER_PARAMETERS], dtype=float)


# ------------------------------------------------------------------ compiled core ------------
class WhippleWork(NamedTuple):
    """Scratch arrays of the compiled core (one set per thread), by name.

    n = 8 coordinates and speeds (9 with a leaning rider), ni = 3 independent speeds (4).
    """

    u: np.ndarray  # speeds u (n)
    ud: np.ndarray  # accelerations u̇ (n)
    A: np.ndarray  # constraint matrix (5, n)
    M: np.ndarray  # mass matrix (n, n)
    f: np.ndarray  # forcing (n)
    b: np.ndarray  # constraint right-hand side (5)
    X: np.ndarray  # A_d⁻¹ [A_i | rhs] (5, ni + 1)
    MB: np.ndarray  # M [B | −w], then f added to its last column (n, ni + 1)
    R: np.ndarray  # projected system Bᵀ M B | rhs (ni, ni + 1)
    q: np.ndarray  # coordinates (n)
    T: np.ndarray  # torques (T4, T6, T7, T9)
    s: np.ndarray  # the inputs' view of the state (2 ni)
    LU: np.ndarray  # A_d's block factors (5, 5; _factor_dependent)
    perm: np.ndarray  # the row order of its Schur complement's (first 3 of 5)
    ind: np.ndarray  # indices of the independent speeds (ni)
    qs: np.ndarray  # indices into q of the integrated coordinates (n − 1)
    pos: np.ndarray  # a leaning rider's shoulders and grips (4, 3)
    J: np.ndarray  # their Jacobians (4, 9, 3)


@jit
def make_workspace(n=8):
    """Scratch arrays for :func:`accelerations_into` (:class:`WhippleWork`), n = 8 or 9."""
    ni = n - 5
    ind = (IND_RIDER_ if n == 9 else IND_).copy()
    qs = np.zeros(n - 1, dtype=np.int64)
    for k in range(n - 1):
        qs[k] = k if k < 4 else k + 1
    return WhippleWork(np.zeros(n), np.zeros(n), np.zeros((5, n)), np.zeros((n, n)), np.zeros(n),
                       np.zeros(5), np.zeros((5, ni + 1)), np.zeros((n, ni + 1)),
                       np.zeros((ni, ni + 1)), np.zeros(n), np.zeros(4), np.zeros(2 * ni),
                       np.zeros((5, 5)), np.zeros(5, dtype=np.int64), ind, qs,
                       np.zeros((4, 3)), np.zeros((4, 9, 3)))


@jit(fma=True)
def _newton_pitch(q, P):
    """Solve for the pitch q[4] by Newton's method, from its value in q.

    So that the front wheel touches the ground.
    """
    for _ in range(50):
        h, dh = K.pitch_residual(q, P)
        step = h / dh
        q[4] -= step
        if abs(step) < 1e-15 * (1.0 + abs(q[4])):
            break


@jit
def solve_pitch(q, P):
    """:func:`_newton_pitch`, then the final |residual| (m), for callers that check it."""
    _newton_pitch(q, P)
    h, _ = K.pitch_residual(q, P)
    return abs(h)


@jit(inline=True)
def _factor_dependent(A, F, perm):
    """Factor A_d = A[:, DEPENDENT] (5×5) by blocks into F (5×5) and perm (its first 3).

    The rear contact's rows 0–1 of A give u1, u2 through a rotation by the yaw (A11, 2×2,
    determinant 1 at every q); eliminating them leaves the 3×3 Schur complement S = A22 −
    A21 A11⁻¹ A12 for (u3, u5, u8), factored with partial pivoting. F holds A11⁻¹ (rows 0–1,
    columns 0–1), A12 (rows 0–1, columns 2–4), G = A21 A11⁻¹ (rows 2–4, columns 0–1) and S's
    LU factors (rows and columns 2–4: unit lower triangle, and the upper triangle with the
    reciprocals of its pivots on the diagonal); perm[:3] S's row order.
    """
    a, b = A[0, DEPENDENT_[0]], A[0, DEPENDENT_[1]]
    c, d = A[1, DEPENDENT_[0]], A[1, DEPENDENT_[1]]
    inv = 1.0 / (a * d - b * c)
    F[0, 0], F[0, 1], F[1, 0], F[1, 1] = d * inv, -b * inv, -c * inv, a * inv
    for r in range(2):
        for k in range(3):
            F[r, 2 + k] = A[r, DEPENDENT_[2 + k]]
    for r in range(3):
        e, g = A[2 + r, DEPENDENT_[0]], A[2 + r, DEPENDENT_[1]]
        F[2 + r, 0] = e * F[0, 0] + g * F[1, 0]
        F[2 + r, 1] = e * F[0, 1] + g * F[1, 1]
        for k in range(3):
            F[2 + r, 2 + k] = (A[2 + r, DEPENDENT_[2 + k]] - F[2 + r, 0] * F[0, 2 + k]
                               - F[2 + r, 1] * F[1, 2 + k])
    for k in range(3):
        perm[k] = k
    for k in range(3):  # S's LU with partial pivoting, in F[2:, 2:]
        p = k
        for i in range(k + 1, 3):
            if abs(F[2 + i, 2 + k]) > abs(F[2 + p, 2 + k]):
                p = i
        if p != k:
            for j in range(3):
                F[2 + k, 2 + j], F[2 + p, 2 + j] = F[2 + p, 2 + j], F[2 + k, 2 + j]
            perm[k], perm[p] = perm[p], perm[k]
        pivot = 1.0 / F[2 + k, 2 + k]
        F[2 + k, 2 + k] = pivot
        for i in range(k + 1, 3):
            F[2 + i, 2 + k] *= pivot
            for j in range(k + 1, 3):
                F[2 + i, 2 + j] -= F[2 + i, 2 + k] * F[2 + k, 2 + j]


@jit(inline=True)
def _solve_dependent(F, perm, r, out):
    """Solve A_d out = r (5) with the factors of :func:`_factor_dependent`."""
    r0, r1 = r[0], r[1]
    z0 = r[2 + perm[0]] - F[2 + perm[0], 0] * r0 - F[2 + perm[0], 1] * r1
    z1 = r[2 + perm[1]] - F[2 + perm[1], 0] * r0 - F[2 + perm[1], 1] * r1
    z2 = r[2 + perm[2]] - F[2 + perm[2], 0] * r0 - F[2 + perm[2], 1] * r1
    z1 -= F[3, 2] * z0
    z2 -= F[4, 2] * z0 + F[4, 3] * z1
    z2 *= F[4, 4]
    z1 = (z1 - F[3, 4] * z2) * F[3, 3]
    z0 = (z0 - F[2, 3] * z1 - F[2, 4] * z2) * F[2, 2]
    s0 = r0 - F[0, 2] * z0 - F[0, 3] * z1 - F[0, 4] * z2
    s1 = r1 - F[1, 2] * z0 - F[1, 3] * z1 - F[1, 4] * z2
    out[0] = F[0, 0] * s0 + F[0, 1] * s1
    out[1] = F[1, 0] * s0 + F[1, 1] * s1
    out[2] = z0
    out[3] = z1
    out[4] = z2


@jit(fma=True)
def dependent_speeds_into(q, ui, P, W):
    """Solve u (n, in W.u) from the independent speeds ui (W.ind) at a consistent q.

    ui = (u4, u6, u7), and u9 with a leaning rider. Leaves X = A_d⁻¹ A_i in W.X[:, :ni] (A_d:
    columns of A for the dependent speeds) and the factors of A_d in W.LU, W.perm
    (:func:`_factor_dependent`).
    """
    u, A, X, LU, perm, ind = W.u, W.A, W.X, W.LU, W.perm, W.ind
    ni = ind.shape[0]
    col, sol = W.f, W.b  # f and b: not yet in use
    K.constraint_matrix(q, P, A)  # q9 enters no constraint: A's ninth column stays zero
    _factor_dependent(A, LU, perm)
    for k in range(ni):
        for r in range(5):
            col[r] = A[r, ind[k]]
        _solve_dependent(LU, perm, col, sol)
        for r in range(5):
            X[r, k] = sol[r]
    for k in range(ni):
        u[ind[k]] = ui[k]
    for r in range(5):
        acc = 0.0
        for k in range(ni):
            acc -= X[r, k] * ui[k]
        u[DEPENDENT_[r]] = acc


DEPENDENT_ = np.array(DEPENDENT, dtype=np.int64)


@jit(fma=True)
def accelerations_into(q, ui, T, P, W):
    """Solve u (W.u) and u̇ (W.ud) for a consistent q (pitch solved).

    Independent speeds ui = (u4, u6, u7) rad/s (and u9 with a leaning rider) and torques T =
    (T4, T6, T7, T9) N m (T9 the rider's, spring and damper included; unread without one).

    Kane's equations of the constrained system: with u = B u_i, u̇ = B u̇_i + w from A u = 0
    and A u̇ + Ȧu = 0, the generalised forces projected on the independent speeds give
    (Bᵀ M B) u̇_i = Bᵀ (f − M w).
    """
    dependent_speeds_into(q, ui, P, W)
    u, ud, M, f, b, X, MB, R, ind = W.u, W.ud, W.M, W.f, W.b, W.X, W.MB, W.R, W.ind
    n, ni = u.shape[0], ind.shape[0]
    K.constraint_rate(q, u, P, b)
    # w_d = −A_d⁻¹ b, with the factors of A_d already made for the dependent speeds
    _solve_dependent(W.LU, W.perm, b, f)
    for r in range(5):
        X[r, ni] = -f[r]
    if n == 9:
        K.mass_forcing_rider(q, u, T, P, M, f)
        if P[_KA] != 0.0 or P[_CA] != 0.0:  # arms: their own function, called only then
            add_arm_forces(q, u, P, f, W.pos, W.J)
    else:
        K.mass_forcing(q, u, T, P, M, f)
    # the sizes as constants, so that the projection's loops are unrolled
    if n == 9:
        _project(M, f, X, MB, R, ud, IND_RIDER_, 9, 4)
    else:
        _project(M, f, X, MB, R, ud, IND_, 8, 3)


@jit(inline=True)
def _project(M, f, X, MB, R, ud, ind, n, ni):
    """Solve the projected equations (Bᵀ M B) u̇_i = Bᵀ (f − M w) into ud (n).

    B (n×ni) has the rows −X[:, :ni] for the dependent speeds and the identity for the
    independent ones (``ind``), w the dependent part X[:, ni]. Bᵀ M B is symmetric positive
    definite (the kinetic energy of the independent speeds): its upper triangle is formed and
    solved by Cholesky's method.
    """
    # MB = M [B | −w], its last column −(f − M w) once f is added
    for i in range(n):
        for j in range(ni + 1):
            acc = M[i, ind[j]] if j < ni else 0.0
            for r in range(5):
                acc -= M[i, DEPENDENT_[r]] * X[r, j]
            MB[i, j] = acc
        MB[i, ni] = f[i] + MB[i, ni]
    # R = [Bᵀ M B | Bᵀ (f − M w)], the upper triangle and the right-hand side
    for a in range(ni):
        for j in range(a, ni + 1):
            acc = MB[ind[a], j]
            for r in range(5):
                acc -= X[r, a] * MB[DEPENDENT_[r], j]
            R[a, j] = acc
    # R = Uᵀ U in place (U upper, the reciprocals of its diagonal kept), then the two solves
    for k in range(ni):
        acc = R[k, k]
        for m in range(k):
            acc -= R[m, k] * R[m, k]
        d = 1.0 / math.sqrt(acc)
        R[k, k] = d
        for j in range(k + 1, ni + 1):
            acc = R[k, j]
            for m in range(k):
                acc -= R[m, k] * R[m, j]
            R[k, j] = acc * d
    for k in range(ni - 1, -1, -1):
        acc = R[k, ni]
        for j in range(k + 1, ni):
            acc -= R[k, j] * ud[ind[j]]
        ud[ind[k]] = acc * R[k, k]
    for r in range(5):
        acc = X[r, ni]
        for k in range(ni):
            acc -= X[r, k] * ud[ind[k]]
        ud[DEPENDENT_[r]] = acc


IND_ = np.array(INDEPENDENT, dtype=np.int64)
IND_RIDER_ = np.array((*INDEPENDENT, 8), dtype=np.int64)
_KA = K.RIDER_PARAMETERS.index("ka")
_CA = K.RIDER_PARAMETERS.index("ca")
_LA = K.RIDER_PARAMETERS.index("La")


@jit
def add_arm_forces(q, u, P, f, pos, J):
    """Add a leaning rider's arms to the generalised forces f (9) at (q, u).

    Each arm pulls its shoulder towards its grip with F = −(k_a (L − L0) + c_a L̇) along the
    line between them (N), the grip the other way; Q_r = F e·(∂p_s/∂q_r − ∂p_g/∂q_r). Nothing
    without arms (k_a = c_a = 0).
    """
    ka, ca, La = P[_KA], P[_CA], P[_LA]
    if ka == 0.0 and ca == 0.0:
        return
    K.arm_points(q, P, pos, J)
    for side in range(2):
        s, g = 2 * side, 2 * side + 1
        d0, d1, d2 = pos[s, 0] - pos[g, 0], pos[s, 1] - pos[g, 1], pos[s, 2] - pos[g, 2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        e0, e1, e2 = d0 / length, d1 / length, d2 / length
        rate = 0.0
        for r in range(9):
            rate += u[r] * ((J[s, r, 0] - J[g, r, 0]) * e0 + (J[s, r, 1] - J[g, r, 1]) * e1
                            + (J[s, r, 2] - J[g, r, 2]) * e2)
        pull = -(ka * (length - La) + ca * rate)
        for r in range(9):
            f[r] += pull * ((J[s, r, 0] - J[g, r, 0]) * e0 + (J[s, r, 1] - J[g, r, 1]) * e1
                            + (J[s, r, 2] - J[g, r, 2]) * e2)


@jit
def arm_lengths_of(q, P):
    """Give the right and left arms' lengths (m) at q (9), from the kernel's points."""
    pos, J = np.zeros((4, 3)), np.zeros((4, 9, 3))
    K.arm_points(q, P, pos, J)
    out = np.zeros(2)
    for side in range(2):
        acc = 0.0
        for c in range(3):
            acc += (pos[2 * side, c] - pos[2 * side + 1, c]) ** 2
        out[side] = math.sqrt(acc)
    return out


@jit
def state_to_q(y, pitch_guess, P, q):
    """Complete q (n) from the integrated state y (see :data:`STATE`).

    The pitch solved from ``pitch_guess``; q9 (a leaning rider's) from y[7] when n = 9.
    """
    q[0] = y[0]
    q[1] = y[1]
    q[2] = y[2]
    q[3] = y[3]
    q[4] = pitch_guess
    for k in range(5, q.shape[0]):
        q[k] = y[k - 1]
    _newton_pitch(q, P)


@jit(inline=True)
def whipple_rhs_into(t, y, out, row, dynamics, ops, args, starts, pool, W, tau, stack):
    """out[row] = y'(t, y) for the integrated state y (:data:`STATE`, :data:`RIDER_STATE`).

    ``dynamics`` is (P, pitch guess, stiffness, damping). Torque inputs are programs for the
    actuators (lean, steer, wheel[, rider_lean]) = (T4, T7, −T6[, T9]) — a positive wheel torque
    drives forward, as in every model — reading the state as lean = q4, steer = q7, wheel = −q6
    (rider_lean = q9) and their rates u4, u7, −u6 (u9) (the axles point right: rolling forward
    turns the wheels negatively about them). The hinge's spring and damper add −k q9 − c u9 to T9.
    """
    P, pitch_guess, stiffness, damping = dynamics
    q, T, s, qs, ind = W.q, W.T, W.s, W.qs, W.ind
    n, ni = q.shape[0], ind.shape[0]
    state_to_q(y, pitch_guess, P, q)
    s[0] = y[3]
    s[1] = y[5]
    s[2] = -y[4]
    s[ni] = y[n - 1]
    s[ni + 1] = y[n + 1]
    s[ni + 2] = -y[n]
    if ni == 4:
        s[3] = y[7]
        s[7] = y[11]
    for i in range(ni):
        tau[i] = input_value(ops, args, starts[i], starts[i + 1], pool, t, s, ni, stack)
    T[0] = tau[0]
    T[1] = -tau[2]
    T[2] = tau[1]
    if ni == 4:
        T[3] = tau[3] - stiffness * y[7] - damping * y[11]
    ui = s[ni:]  # the inputs are evaluated: reuse the rates' slots for (u4, u6, u7[, u9])
    for a in range(ni):
        ui[a] = y[n - 1 + a]
    accelerations_into(q, ui, T, P, W)
    u, ud = W.u, W.ud
    for k in range(n - 1):
        out[row, k] = u[qs[k]]
    for a in range(ni):
        out[row, n - 1 + a] = ud[ind[a]]


class WhippleDynamics(NamedTuple):
    """The compiled constants the integrator runs.

    Moore's parameter vector P (:data:`~robi.whipple._kernel.RIDER_PARAMETERS` with a leaning
    rider), the pitch (rad) Newton's method starts from, and the rider's hip hinge stiffness
    (N m/rad) and damping (N m s/rad) (zero without one).
    """

    P: np.ndarray
    nominal_pitch: float
    stiffness: float = 0.0
    damping: float = 0.0


@jit
def _rhs_workspace(dynamics):
    return make_workspace(9 if dynamics.P.shape[0] == N_RIDER_PARAMETERS else 8)


N_RIDER_PARAMETERS = len(K.RIDER_PARAMETERS)
register_dynamics(WhippleDynamics, whipple_rhs_into, _rhs_workspace)


@jit
def kinetic_energy(u, M):
    """½ uᵀ M u (J)."""
    e = 0.0
    n = u.shape[0]
    for i in range(n):
        for j in range(n):
            e += u[i] * M[i, j] * u[j]
    return 0.5 * e


@jit
def samples(Y, T, P, pitch_guess, out_q, out_u, out_ud, out_energy, out_points):
    """Per sample k of the state rows Y[k] and torques T[k] (T4, T6, T7, T9).

    Q, u, u̇ (n each), (kinetic energy J, gravitational potential energy J, front contact height
    below the ground m) and the ground positions of :func:`_kernel.points` (and, with a leaning
    rider, of the upper body's mass centre as a sixth row).
    """
    n = out_q.shape[1]
    ni = n - 5
    W = make_workspace(n)
    q = np.zeros(n)
    ui = np.zeros(ni)
    for k in range(Y.shape[0]):
        state_to_q(Y[k], pitch_guess, P, q)
        for a in range(ni):
            ui[a] = Y[k, n - 1 + a]
        accelerations_into(q, ui, T[k], P, W)
        out_q[k, :] = q
        out_u[k, :] = W.u
        out_ud[k, :] = W.ud
        out_energy[k, 0] = kinetic_energy(W.u, W.M)  # the M that u̇ was solved with
        if n == 9:
            out_energy[k, 1] = K.potential_energy_rider(q, P)
            K.upper_body_point(q, P, out_points[k, 5])
        else:
            out_energy[k, 1] = K.potential_energy(q, P)
        out_energy[k, 2] = K.pitch_residual(q, P)[0]
        K.points(q, P, out_points[k, :5])


@jit
def _dependent_speeds(q, ui, P):
    """Run :func:`dependent_speeds_into` with its own workspace.

    For the Python API: a workspace handed to Python costs more than the call.
    """
    W = make_workspace(q.shape[0])
    dependent_speeds_into(q, ui, P, W)
    return W.u.copy()


@jit
def _accelerations(q, ui, T, P):
    """Run :func:`accelerations_into` with its own workspace (see :func:`_dependent_speeds`)."""
    W = make_workspace(q.shape[0])
    accelerations_into(q, ui, T, P, W)
    return W.ud.copy()


# ------------------------------------------------------------------ Python API ---------------
class WhippleBicycle:
    """The nonlinear Whipple bicycle for one set of benchmark parameters.

    By default the benchmark bicycle of Meijaard et al. (2007); with ``rider`` (an
    :class:`~robi.whipple.linear.UpperBodyParameters`) the rear body's upper body leans on a hip
    hinge, a ninth coordinate q9 (rad, positive to the right) with its rate u9 (rad/s).

    Coordinates q (n) and speeds u (n) in Moore's order (module docstring), n = 8 or 9; every
    array is SI and rad.
    """

    def __init__(self, params: BenchmarkParameters | None = None,
                 rider: UpperBodyParameters | None = None) -> None:
        self.params = params if params is not None else benchmark_parameters()
        self.rider = rider
        self.P = moore_parameters(self.params, rider)
        self.nominal_pitch = float(self.params.lam)

    @property
    def n(self) -> int:
        """Number of coordinates (and speeds): 8, or 9 with a leaning rider."""
        return 8 if self.rider is None else 9

    @property
    def dynamics(self) -> WhippleDynamics:
        """The compiled constants the integrator runs (:class:`WhippleDynamics`)."""
        if self.rider is None:
            return WhippleDynamics(self.P, self.nominal_pitch)
        return WhippleDynamics(self.P, self.nominal_pitch, float(self.rider.k),
                               float(self.rider.c))

    # --- configuration -----------------------------------------------------------------
    def pitch(self, roll: float, steer: float, guess: float | None = None) -> float:
        """Return the rear-frame pitch q5 (rad) at which the front wheel touches the ground."""
        q = np.zeros(8)
        q[3], q[6] = roll, steer
        q[4] = self.nominal_pitch if guess is None else guess
        residual = solve_pitch(q, self.P)
        if not residual < 1e-9:
            raise ValueError(f"pitch: no configuration with the front wheel on the ground for "
                             f"roll={roll!r} rad, steer={steer!r} rad")
        return float(q[4])

    def configuration(self, roll: float = 0.0, steer: float = 0.0, *, x: float = 0.0,
                      y: float = 0.0, yaw: float = 0.0, rider_lean: float = 0.0) -> np.ndarray:
        """Give q (n) with the pitch solved; wheel angles zero (rad; positions m)."""
        q = [x, y, yaw, roll, self.pitch(roll, steer), 0.0, steer, 0.0]
        return np.array(q + [rider_lean] * (self.n - 8))

    def upright(self, speed: float, roll: float = 0.0, steer: float = 0.0,
                roll_rate: float = 0.0, steer_rate: float = 0.0, rider_lean: float = 0.0,
                rider_lean_rate: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Give (q, u) of a start at forward speed ``speed`` (m/s, rear contact).

        With the given roll and steer (rad) and their rates (rad/s), and a leaning rider's lean
        (rad) and its rate (rad/s).
        """
        q = self.configuration(roll, steer, rider_lean=rider_lean)
        u6 = self.rear_wheel_rate(q, speed, roll_rate, steer_rate)
        return q, self.dependent_speeds(q, self._independent(roll_rate, u6, steer_rate,
                                                             rider_lean_rate))

    def _independent(self, u4: float, u6: float, u7: float, u9: float = 0.0) -> list[float]:
        return [u4, u6, u7, u9][: self.n - 5]

    def rear_wheel_rate(self, q: Sequence[float], speed: float, roll_rate: float = 0.0,
                        steer_rate: float = 0.0) -> float:
        """u6 (rad/s) giving forward speed ``speed`` (m/s) at the rear contact.

        v = −r_R(u5+u6), with the pitch rate u5 that the roll and steer rates imply.
        """
        u_no_spin = self.dependent_speeds(q, self._independent(roll_rate, 0.0, steer_rate))
        u_spin = self.dependent_speeds(q, self._independent(roll_rate, 1.0, steer_rate))
        du5 = u_spin[4] - u_no_spin[4]  # u5 is linear in u6
        # v = −rR (u5(u6) + u6) = −rR (u5₀ + u6 (1 + du5))
        return float((-speed / self.params.rR - u_no_spin[4]) / (1.0 + du5))

    # --- speeds and accelerations -----------------------------------------------------------
    def dependent_speeds(self, q: Sequence[float], u_independent: Sequence[float]) -> np.ndarray:
        """Give u (n): the independent speeds (u4, u6, u7[, u9]) and the dependent ones.

        The dependent speeds (u1, u2 m/s; u3, u5, u8 rad/s) are those the rolling and pitch
        constraints require; the independent ones are in rad/s.
        """
        q, ui = np.asarray(q, float), np.asarray(u_independent, float)
        if q.shape != (self.n,) or ui.shape != (self.n - 5,):
            raise ValueError(f"dependent_speeds: q must have {self.n} entries and the "
                             f"independent speeds {self.n - 5}, got {q.shape} and {ui.shape}")
        return _dependent_speeds(q, ui, self.P)

    def accelerations(self, q: Sequence[float], u: Sequence[float],
                      torques: Sequence[float] | None = None) -> np.ndarray:
        """Give u̇ (n) at the configuration q and speeds u, under torques (N m).

        q (n): its pitch q5 must satisfy the contact constraint; u (n): only the independent
        u4, u6, u7 (u9) are read, the others follow from the constraints; torques: T4 roll, T6
        rear drive, T7 steer (Moore's signs), and T9 the rider's hip torque (its spring and
        damper added here, as in a run); default zero.

        Units: u̇1, u̇2 m/s², the others rad/s².
        """
        n = self.n
        q = np.asarray(q, float)
        u = np.asarray(u, float)
        if q.shape != (n,) or u.shape != (n,):
            raise ValueError(f"accelerations: q and u must have {n} entries each, got "
                             f"{q.shape} and {u.shape}")
        torques = np.zeros(n - 5) if torques is None else np.asarray(torques, float)
        if torques.shape != (n - 5,):
            names = "(T4, T6, T7)" if n == 8 else "(T4, T6, T7, T9)"
            raise ValueError(f"accelerations: torques must be {names}, got {torques!r}")
        T = np.zeros(4)
        T[: n - 5] = torques
        if self.rider is not None:
            T[3] -= self.rider.k * q[8] + self.rider.c * u[8]
        ind = [3, 5, 6, 8][: n - 5]
        return _accelerations(q, u[ind], T, self.P)

    # --- checks and outputs --------------------------------------------------------------
    def constraint_residuals(self, q: Sequence[float], u: Sequence[float]) -> np.ndarray:
        """(front contact height (m), A u (5, m/s)): all zero on a valid state."""
        q = np.asarray(q, float)
        A = np.zeros((5, self.n))
        K.constraint_matrix(q, self.P, A)
        h, _ = K.pitch_residual(q, self.P)
        return np.concatenate([[h], A @ np.asarray(u, float)])

    def energy(self, q: Sequence[float], u: Sequence[float]) -> tuple[float, float]:
        """(kinetic, gravitational potential) energy (J).

        The potential is zero with all mass centres on the ground; a leaning rider's spring is
        :meth:`spring_energy`.
        """
        q = np.asarray(q, float)
        u = np.asarray(u, float)
        M = np.zeros((self.n, self.n))
        f = np.zeros(self.n)
        if self.rider is None:
            K.mass_forcing(q, u, np.zeros(4), self.P, M, f)
            return float(kinetic_energy(u, M)), float(K.potential_energy(q, self.P))
        K.mass_forcing_rider(q, u, np.zeros(4), self.P, M, f)
        return float(kinetic_energy(u, M)), float(K.potential_energy_rider(q, self.P))

    def spring_energy(self, q: Sequence[float]) -> float:
        """Give ½ k q9² + ½ k_a Σ (L − L0)² (J): the hip hinge's spring and the arms'.

        Zero without a leaning rider.
        """
        if self.rider is None:
            return 0.0
        energy = 0.5 * self.rider.k * float(q[8]) ** 2
        if self.rider.arms is not None:
            lengths = arm_lengths_of(np.asarray(q, float), self.P)
            energy += 0.5 * self.rider.arms.k * float(
                np.sum((lengths - self.rider.arms.rest_length) ** 2))
        return energy

    def arm_lengths(self, q: Sequence[float]) -> np.ndarray:
        """Give the right and left arms' lengths (m) at q (the kernel's points).

        ValueError without arms.
        """
        if self.rider is None or self.rider.arms is None:
            raise ValueError("arm_lengths: this bicycle's rider has no arms (rider.hinge.arms)")
        return arm_lengths_of(np.asarray(q, float), self.P)

    def contact_points(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Rear and front contact points (x, y) on the ground (m)."""
        q = np.asarray(q, float)
        out = np.zeros((5, 3))
        K.points(q, self.P, out)
        return q[:2].copy(), out[0, :2].copy()

    def state_matrix(self, speed: float, h: float = 1e-6) -> np.ndarray:
        """Linearise numerically: the 4×4 A of x = (roll, steer, roll rate, steer rate).

        About upright straight running at ``speed`` (m/s), by central differences of the
        nonlinear equations — to compare with :class:`robi.whipple.LinearWhipple`. With a
        leaning rider 6×6, x = (roll, steer, rider lean, their rates).
        """
        m = self.n - 6  # 2 or 3 coordinates
        A = np.zeros((2 * m, 2 * m))
        for j in range(2 * m):
            cols = []
            for sign in (1.0, -1.0):
                x = np.zeros(2 * m)
                x[j] = sign * h
                lean = x[2] if m == 3 else 0.0
                q = self.configuration(x[0], x[1], rider_lean=lean)
                rates = x[m:]
                u6 = self.rear_wheel_rate(q, speed, rates[0], rates[1])
                u = self.dependent_speeds(q, self._independent(
                    rates[0], u6, rates[1], rates[2] if m == 3 else 0.0))
                ud = self.accelerations(q, u)
                idx = [3, 6, 8][:m]
                cols.append(np.concatenate([u[idx], ud[idx]]))
            A[:, j] = (cols[0] - cols[1]) / (2 * h)
        return A
