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
rate), u6 (rear wheel rate) and u7 (steer rate). The rider is rigidly part of the rear frame.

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
from robi.inputs import eval_program
from robi.integrate.rk import register_dynamics
from robi.whipple import _kernel as K
from robi.whipple.linear import BenchmarkParameters, benchmark_parameters

__all__ = ["DEPENDENT", "INDEPENDENT", "STATE", "WhippleBicycle", "WhippleDynamics",
           "moore_parameters"]

#: indices (0-based) into u = (u1 … u8) of the dependent and independent speeds
DEPENDENT = (0, 1, 2, 4, 7)
INDEPENDENT = (3, 5, 6)
#: the integrated state: every coordinate but the pitch (solved), and the independent speeds
STATE = ("q1", "q2", "q3", "q4", "q6", "q7", "q8", "u4", "u6", "u7")
_Q_OF_STATE = (0, 1, 2, 3, 5, 6, 7)


def moore_parameters(p: BenchmarkParameters) -> np.ndarray:
    """Convert Meijaard's 25 benchmark parameters into the kernel's parameter vector.

    Moore's d1, d2, d3, l1 … l4 and the inertias in the rear-frame and front-frame axes C and E;
    see :data:`robi.whipple._kernel.PARAMETERS`.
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

    l1, l2 = axes(p.xB, p.zB + p.rR)
    l3, l4 = axes(p.xH - p.w, p.zH + p.rF)
    Ic = tensor(p.IBxx, p.IByy, p.IBzz, p.IBxz)
    Ie = tensor(p.IHxx, p.IHyy, p.IHzz, p.IHxz)
    values = {"g": p.g, "rR": p.rR, "rF": p.rF, "d1": d1, "d2": d2, "d3": d3, "mc": p.mB,
              "md": p.mR, "me": p.mH, "mf": p.mF, "l1": l1, "l2": l2, "l3": l3, "l4": l4,
              "Ic11": Ic[0], "Ic22": Ic[1], "Ic33": Ic[2], "Ic31": Ic[3], "Id11": p.IRxx,
              "Id22": p.IRyy, "Ie11": Ie[0], "Ie22": Ie[1], "Ie33": Ie[2], "Ie31": Ie[3],
              "If11": p.IFxx, "If22": p.IFyy}
    return np.array([values[name] for name in K.PARAMETERS], dtype=float)


# ------------------------------------------------------------------ compiled core ------------
class WhippleWork(NamedTuple):
    """Scratch arrays of the compiled core (one set per thread), by name."""

    u: np.ndarray  # speeds u (8)
    ud: np.ndarray  # accelerations u̇ (8)
    A: np.ndarray  # constraint matrix (5, 8)
    M: np.ndarray  # mass matrix (8, 8)
    f: np.ndarray  # forcing (8)
    b: np.ndarray  # constraint right-hand side (5)
    X: np.ndarray  # A_d⁻¹ [A_i | rhs] (5, 4)
    MB: np.ndarray  # M B (8, 3)
    R: np.ndarray  # projected system Bᵀ M B | rhs (3, 4)
    q: np.ndarray  # coordinates (8)
    T: np.ndarray  # torques (T4, T6, T7)
    s: np.ndarray  # the inputs' view of the state (6)
    LU: np.ndarray  # LU factors of A_d (5, 5)
    perm: np.ndarray  # their row permutation (5)


@jit
def make_workspace():
    """Scratch arrays for :func:`accelerations_into` (:class:`WhippleWork`)."""
    return WhippleWork(np.zeros(8), np.zeros(8), np.zeros((5, 8)), np.zeros((8, 8)), np.zeros(8),
                       np.zeros(5), np.zeros((5, 4)), np.zeros((8, 3)), np.zeros((3, 4)),
                       np.zeros(8), np.zeros(3), np.zeros(6), np.zeros((5, 5)),
                       np.zeros(5, dtype=np.int64))


@jit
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


@jit
def _gauss(Mat, n, m):
    """Solve Mat[:, :n] X = Mat[:, n:n+m] in place (partial pivoting): X lands in Mat[:, n:]."""
    for k in range(n):
        p = k
        best = abs(Mat[k, k])
        for i in range(k + 1, n):
            if abs(Mat[i, k]) > best:
                best = abs(Mat[i, k])
                p = i
        if p != k:
            for j in range(k, n + m):
                tmp = Mat[k, j]
                Mat[k, j] = Mat[p, j]
                Mat[p, j] = tmp
        inv = 1.0 / Mat[k, k]
        for i in range(k + 1, n):
            factor = Mat[i, k] * inv
            if factor != 0.0:
                for j in range(k + 1, n + m):
                    Mat[i, j] -= factor * Mat[k, j]
    for c in range(n, n + m):
        for i in range(n - 1, -1, -1):
            acc = Mat[i, c]
            for j in range(i + 1, n):
                acc -= Mat[i, j] * Mat[j, c]
            Mat[i, c] = acc / Mat[i, i]


@jit
def _lu(LU, perm):
    """LU factors of the square LU in place (partial pivoting, unit lower triangle).

    The row order in perm.
    """
    n = LU.shape[0]
    for k in range(n):
        perm[k] = k
    for k in range(n):
        p = k
        best = abs(LU[k, k])
        for i in range(k + 1, n):
            if abs(LU[i, k]) > best:
                best = abs(LU[i, k])
                p = i
        if p != k:
            for j in range(n):
                tmp = LU[k, j]
                LU[k, j] = LU[p, j]
                LU[p, j] = tmp
            tmp_i = perm[k]
            perm[k] = perm[p]
            perm[p] = tmp_i
        inv = 1.0 / LU[k, k]
        for i in range(k + 1, n):
            LU[i, k] *= inv
            factor = LU[i, k]
            if factor != 0.0:
                for j in range(k + 1, n):
                    LU[i, j] -= factor * LU[k, j]


@jit
def _lu_solve(LU, perm, rhs, out):
    """Solve into out = LU⁻¹ rhs with the factors of :func:`_lu` (rhs, out of length n)."""
    n = LU.shape[0]
    for i in range(n):
        acc = rhs[perm[i]]
        for j in range(i):
            acc -= LU[i, j] * out[j]
        out[i] = acc
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * out[j]
        out[i] = acc / LU[i, i]


@jit
def dependent_speeds_into(q, ui, P, W):
    """Solve u (8, in W.u) from the independent speeds ui = (u4, u6, u7) at a consistent q.

    Leaves X = A_d⁻¹ A_i in W.X[:, :3] (A_d: columns of A for the dependent speeds) and the LU
    factors of A_d in W.LU, W.perm.
    """
    u, A, X, LU, perm = W.u, W.A, W.X, W.LU, W.perm
    col, sol = W.f, W.b  # f and b: not yet in use
    K.constraint_matrix(q, P, A)
    for r in range(5):
        for k in range(5):
            LU[r, k] = A[r, DEPENDENT_[k]]
    _lu(LU, perm)
    for k in range(3):
        for r in range(5):
            col[r] = A[r, INDEPENDENT_[k]]
        _lu_solve(LU, perm, col, sol)
        for r in range(5):
            X[r, k] = sol[r]
    for k in range(3):
        u[INDEPENDENT_[k]] = ui[k]
    for r in range(5):
        acc = 0.0
        for k in range(3):
            acc -= X[r, k] * ui[k]
        u[DEPENDENT_[r]] = acc


DEPENDENT_ = np.array(DEPENDENT, dtype=np.int64)
INDEPENDENT_ = np.array(INDEPENDENT, dtype=np.int64)


@jit
def accelerations_into(q, ui, T, P, W):
    """Solve u (W.u) and u̇ (W.ud) for a consistent q (pitch solved).

    Independent speeds ui = (u4, u6, u7) (rad/s) and torques T = (T4, T6, T7) (N m).

    Kane's equations of the constrained system: with u = B u_i, u̇ = B u̇_i + w from A u = 0
    and A u̇ + Ȧu = 0, the generalised forces projected on the independent speeds give
    (Bᵀ M B) u̇_i = Bᵀ (f − M w).
    """
    dependent_speeds_into(q, ui, P, W)
    u, ud, M, f, b, X, MB, R = W.u, W.ud, W.M, W.f, W.b, W.X, W.MB, W.R
    K.constraint_rate(q, u, P, b)
    # w_d = −A_d⁻¹ b, with the factors of A_d already made for the dependent speeds
    _lu_solve(W.LU, W.perm, b, f)
    for r in range(5):
        X[r, 3] = -f[r]
    K.mass_forcing(q, u, T, P, M, f)
    # B (8×3): rows of dependent speeds −X, identity on the independent ones; MB = M B
    for i in range(8):
        for j in range(3):
            acc = M[i, INDEPENDENT_[j]]
            for r in range(5):
                acc -= M[i, DEPENDENT_[r]] * X[r, j]
            MB[i, j] = acc
    # reduced system R = [Bᵀ M B | Bᵀ (f − M w)]
    for i in range(8):
        acc = f[i]
        for r in range(5):
            acc -= M[i, DEPENDENT_[r]] * X[r, 3]
        ud[i] = acc  # f − M w, temporarily
    for a in range(3):
        ia = INDEPENDENT_[a]
        for j in range(3):
            acc = MB[ia, j]
            for r in range(5):
                acc -= X[r, a] * MB[DEPENDENT_[r], j]
            R[a, j] = acc
        acc = ud[ia]
        for r in range(5):
            acc -= X[r, a] * ud[DEPENDENT_[r]]
        R[a, 3] = acc
    _gauss(R, 3, 1)
    for a in range(3):
        ud[INDEPENDENT_[a]] = R[a, 3]
    for r in range(5):
        acc = X[r, 3]
        for k in range(3):
            acc -= X[r, k] * R[k, 3]
        ud[DEPENDENT_[r]] = acc


@jit
def state_to_q(y, pitch_guess, P, q):
    """Complete q (8) from the integrated state y (see :data:`STATE`).

    The pitch solved from ``pitch_guess``.
    """
    q[0] = y[0]
    q[1] = y[1]
    q[2] = y[2]
    q[3] = y[3]
    q[4] = pitch_guess
    q[5] = y[4]
    q[6] = y[5]
    q[7] = y[6]
    _newton_pitch(q, P)


@jit(inline=True)
def whipple_rhs_into(t, y, out, row, dynamics, ops, args, starts, pool, W, tau, stack):
    """out[row] = y'(t, y) for the integrated state y (:data:`STATE`).

    ``dynamics`` is (P, pitch guess). Torque inputs are programs for the actuators (lean, steer,
    wheel) = (T4, T7, −T6) — a positive wheel torque drives forward, as in every model — reading the
    state as lean = q4, steer = q7, wheel = −q6 and their rates u4, u7, −u6 (the axles point right:
    rolling forward turns the wheels negatively about them).
    """
    P, pitch_guess = dynamics
    q, T, s = W.q, W.T, W.s
    state_to_q(y, pitch_guess, P, q)
    s[0] = y[3]
    s[1] = y[5]
    s[2] = -y[4]
    s[3] = y[7]
    s[4] = y[9]
    s[5] = -y[8]
    for i in range(3):
        a = starts[i]
        if starts[i + 1] == a + 1 and ops[a] == 0:  # a constant: skip the stack machine
            tau[i] = args[a]
        else:
            tau[i] = eval_program(ops, args, a, starts[i + 1], pool, t, s, 3, stack)
    T[0] = tau[0]
    T[1] = -tau[2]
    T[2] = tau[1]
    ui = s[3:6]  # the inputs are evaluated: reuse the rates' slots for (u4, u6, u7)
    ui[0] = y[7]
    ui[1] = y[8]
    ui[2] = y[9]
    accelerations_into(q, ui, T, P, W)
    u, ud = W.u, W.ud
    for k in range(7):
        out[row, k] = u[_Q_OF_STATE_[k]]
    out[row, 7] = ud[3]
    out[row, 8] = ud[5]
    out[row, 9] = ud[6]


_Q_OF_STATE_ = np.array(_Q_OF_STATE, dtype=np.int64)


class WhippleDynamics(NamedTuple):
    """The compiled constants the integrator runs.

    Moore's parameter vector P and the pitch (rad) Newton's method starts from.
    """

    P: np.ndarray
    nominal_pitch: float


@jit
def _rhs_workspace(dynamics):
    return make_workspace()


register_dynamics(WhippleDynamics, whipple_rhs_into, _rhs_workspace)


@jit
def kinetic_energy(u, M):
    """½ uᵀ M u (J)."""
    e = 0.0
    for i in range(8):
        for j in range(8):
            e += u[i] * M[i, j] * u[j]
    return 0.5 * e


@jit
def samples(Y, T, P, pitch_guess, out_q, out_u, out_ud, out_energy, out_points):
    """Per sample k of the state rows Y[k] and torques T[k].

    Q, u, u̇ (8 each), (kinetic energy J, potential energy J, front contact height below the ground
    m) and the ground positions of :func:`_kernel.points`.
    """
    W = make_workspace()
    q = np.zeros(8)
    ui = np.zeros(3)
    for k in range(Y.shape[0]):
        state_to_q(Y[k], pitch_guess, P, q)
        ui[0] = Y[k, 7]
        ui[1] = Y[k, 8]
        ui[2] = Y[k, 9]
        accelerations_into(q, ui, T[k], P, W)
        out_q[k, :] = q
        out_u[k, :] = W.u
        out_ud[k, :] = W.ud
        out_energy[k, 0] = kinetic_energy(W.u, W.M)  # the M that u̇ was solved with
        out_energy[k, 1] = K.potential_energy(q, P)
        out_energy[k, 2] = K.pitch_residual(q, P)[0]
        K.points(q, P, out_points[k])


@jit
def _dependent_speeds(q, ui, P):
    """Run :func:`dependent_speeds_into` with its own workspace.

    For the Python API: a workspace handed to Python costs more than the call.
    """
    W = make_workspace()
    dependent_speeds_into(q, ui, P, W)
    return W.u.copy()


@jit
def _accelerations(q, ui, T, P):
    """Run :func:`accelerations_into` with its own workspace (see :func:`_dependent_speeds`)."""
    W = make_workspace()
    accelerations_into(q, ui, T, P, W)
    return W.ud.copy()


# ------------------------------------------------------------------ Python API ---------------
class WhippleBicycle:
    """The nonlinear Whipple bicycle for one set of benchmark parameters.

    By default the benchmark bicycle of Meijaard et al. (2007).

    Coordinates q (8) and speeds u (8) in Moore's order (module docstring); every array is SI
    and rad.
    """

    def __init__(self, params: BenchmarkParameters | None = None) -> None:
        self.params = params if params is not None else benchmark_parameters()
        self.P = moore_parameters(self.params)
        self.nominal_pitch = float(self.params.lam)

    @property
    def dynamics(self) -> WhippleDynamics:
        """The compiled constants the integrator runs (:class:`WhippleDynamics`)."""
        return WhippleDynamics(self.P, self.nominal_pitch)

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
                      y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
        """Give q (8) with the pitch solved; wheel angles zero."""
        return np.array([x, y, yaw, roll, self.pitch(roll, steer), 0.0, steer, 0.0])

    def upright(self, speed: float, roll: float = 0.0, steer: float = 0.0,
                roll_rate: float = 0.0, steer_rate: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Give (q, u) of a start at forward speed ``speed`` (m/s, rear contact).

        With the given roll and steer (rad) and their rates (rad/s).
        """
        q = self.configuration(roll, steer)
        u6 = self.rear_wheel_rate(q, speed, roll_rate, steer_rate)
        return q, self.dependent_speeds(q, [roll_rate, u6, steer_rate])

    def rear_wheel_rate(self, q: Sequence[float], speed: float, roll_rate: float = 0.0,
                        steer_rate: float = 0.0) -> float:
        """u6 (rad/s) giving forward speed ``speed`` (m/s) at the rear contact.

        v = −r_R(u5+u6), with the pitch rate u5 that the roll and steer rates imply.
        """
        u_no_spin = self.dependent_speeds(q, [roll_rate, 0.0, steer_rate])
        u_spin = self.dependent_speeds(q, [roll_rate, 1.0, steer_rate])
        du5 = u_spin[4] - u_no_spin[4]  # u5 is linear in u6
        # v = −rR (u5(u6) + u6) = −rR (u5₀ + u6 (1 + du5))
        return float((-speed / self.params.rR - u_no_spin[4]) / (1.0 + du5))

    # --- speeds and accelerations -----------------------------------------------------------
    def dependent_speeds(self, q: Sequence[float], u_independent: Sequence[float]) -> np.ndarray:
        """Give u (8): the independent speeds (u4, u6, u7) and the dependent ones.

        The dependent speeds (u1, u2 m/s; u3, u5, u8 rad/s) are those the rolling and pitch
        constraints require; the independent ones are in rad/s.
        """
        return _dependent_speeds(np.asarray(q, float), np.asarray(u_independent, float), self.P)

    def accelerations(self, q: Sequence[float], u: Sequence[float],
                      torques: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Give u̇ (8) at the configuration q and speeds u, under torques (N m).

        q (8): its pitch q5 must satisfy the contact constraint; u (8): only the independent
        u4, u6, u7 are read, the others follow from the constraints; torques: T4 roll, T6 rear
        drive, T7 steer (Moore's signs).

        Units: u̇1, u̇2 m/s², the others rad/s².
        """
        q = np.asarray(q, float)
        u = np.asarray(u, float)
        if q.shape != (8,) or u.shape != (8,):
            raise ValueError(f"accelerations: q and u must have 8 entries each, got "
                             f"{q.shape} and {u.shape}")
        torques = np.asarray(torques, float)
        if torques.shape != (3,):
            raise ValueError(f"accelerations: torques must be (T4, T6, T7), got {torques!r}")
        return _accelerations(q, u[list(INDEPENDENT)], torques, self.P)

    # --- checks and outputs --------------------------------------------------------------
    def constraint_residuals(self, q: Sequence[float], u: Sequence[float]) -> np.ndarray:
        """(front contact height (m), A u (5, m/s)): all zero on a valid state."""
        q = np.asarray(q, float)
        A = np.zeros((5, 8))
        K.constraint_matrix(q, self.P, A)
        h, _ = K.pitch_residual(q, self.P)
        return np.concatenate([[h], A @ np.asarray(u, float)])

    def energy(self, q: Sequence[float], u: Sequence[float]) -> tuple[float, float]:
        """(kinetic, potential) energy (J); potential zero with all mass centres on the ground."""
        q = np.asarray(q, float)
        u = np.asarray(u, float)
        M = np.zeros((8, 8))
        f = np.zeros(8)
        K.mass_forcing(q, u, np.zeros(3), self.P, M, f)
        return float(kinetic_energy(u, M)), float(K.potential_energy(q, self.P))

    def contact_points(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Rear and front contact points (x, y) on the ground (m)."""
        q = np.asarray(q, float)
        out = np.zeros((5, 3))
        K.points(q, self.P, out)
        return q[:2].copy(), out[0, :2].copy()

    def state_matrix(self, speed: float, h: float = 1e-6) -> np.ndarray:
        """Linearise numerically: the 4×4 A of x = (roll, steer, roll rate, steer rate).

        About upright straight running at ``speed`` (m/s), by central differences of the
        nonlinear equations — to compare with :class:`robi.whipple.LinearWhipple`.
        """
        base = np.array([0.0, 0.0, 0.0, 0.0])
        A = np.zeros((4, 4))
        for j in range(4):
            cols = []
            for sign in (1.0, -1.0):
                x = base.copy()
                x[j] = sign * h
                q = self.configuration(x[0], x[1])
                u6 = self.rear_wheel_rate(q, speed, x[2], x[3])
                u = self.dependent_speeds(q, [x[2], u6, x[3]])
                ud = self.accelerations(q, u)
                cols.append(np.array([u[3], u[6], ud[3], ud[6]]))
            A[:, j] = (cols[0] - cols[1]) / (2 * h)
        return A
