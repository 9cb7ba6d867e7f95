"""The compiled fast path (numba): recursive Newton–Euler, composite rigid body, forward dynamics.

The same quantities as the textbook Lagrange–Euler reference (:mod:`robi.arm.chain`), for revolute
DH chains and trees of any size n (a parent array; each joint's fixed placement in its parent's
frame), computed in O(n) (RNEA) and O(n·depth) (CRBA) in the base frame:

* ``rnea``: τ = D(q) q̈ + h(q, q̇) + c(q), with gravity entering as a base acceleration −g;
* ``crba``: the joint-space inertia D(q) from composite bodies' momenta;
* forward dynamics q̈ = D⁻¹(τ − h − c) by an in-place Cholesky solve.

Every joint i has a point o_i on its axis z_i (base frame); it is a point of link i and of its
parent, so its acceleration passes from parent to child. Hot functions take a preallocated
workspace (:func:`make_work`) so a right-hand-side evaluation allocates nothing. Units: SI and
radians; base-frame vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from robi._jit import jit

__all__ = ["ChainKernel", "ChainWork", "make_work"]

# small hot kernels are inlined into their callers: a call that passes the whole workspace
# costs more than the arithmetic of a 3-link chain


class ChainWork(NamedTuple):
    """Scratch arrays of the RNEA/CRBA kernels for an n-joint tree, by name (base frame)."""

    R: np.ndarray  # (n + 1, 3, 3) rotation of frame i in base (row 0: the base)
    p: np.ndarray  # (n + 1, 3) origin of frame i in base
    z: np.ndarray  # (n, 3) axis of joint i in base
    o: np.ndarray  # (n, 3) a point on joint i's axis (its frame's origin) in base
    com_w: np.ndarray  # (n, 3) COM of link i in base
    I_w: np.ndarray  # (n, 3, 3) inertia of link i about its COM, base axes
    w: np.ndarray  # (n, 3) angular velocity of link i
    wd: np.ndarray  # (n, 3) angular acceleration of link i
    a_o: np.ndarray  # (n, 3) acceleration of o_i (incl. −g) / velocity of o_i (energies)
    a_c: np.ndarray  # (n, 3) COM acceleration of link i (incl. −g)
    f: np.ndarray  # (n, 3) force on link i from its children
    m: np.ndarray  # (n, 3) moment on link i from its children, about o_i
    comp: np.ndarray  # (n, 10) composite body of subtree i: mass, Σ m c, inertia about base
    D: np.ndarray  # (n, n) mass matrix / its Cholesky factor
    b: np.ndarray  # (n,) right-hand side / solution


@jit
def make_work(n):
    """Scratch arrays for an n-joint tree (:class:`ChainWork`)."""
    return ChainWork(np.zeros((n + 1, 3, 3)), np.zeros((n + 1, 3)), np.zeros((n, 3)),
                     np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3)),
                     np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)),
                     np.zeros((n, 3)), np.zeros((n, 10)), np.zeros((n, n)), np.zeros(n))


@jit(inline=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@jit(inline=True)
def kinematics(q, dh, com, inertia, parent, place, work):
    """Fill R, p, z, o, com_w and I_w of ``work`` for joint angles q (rad).

    ``dh`` rows are (theta_offset, d, a, alpha, cos alpha, sin alpha): see ``ChainKernel``;
    ``place[i]`` is joint i's placement [R | p] (3×4) in its parent's frame.
    """
    R, p, z, o, cw, Iw = work.R, work.p, work.z, work.o, work.com_w, work.I_w
    n = q.shape[0]
    for a in range(3):
        for b in range(3):
            R[0, a, b] = 1.0 if a == b else 0.0
        p[0, a] = 0.0
    for i in range(n):
        th = q[i] + dh[i, 0]
        d, al_a = dh[i, 1], dh[i, 2]
        ct, st, ca, sa = np.cos(th), np.sin(th), dh[i, 4], dh[i, 5]
        # local rotation rows of Rz(th)·Rx(al) and translation (a ct, a st, d)
        L00, L01, L02 = ct, -st * ca, st * sa
        L10, L11, L12 = st, ct * ca, -ct * sa
        L20, L21, L22 = 0.0, sa, ca
        t0, t1, t2 = al_a * ct, al_a * st, d
        k = parent[i] + 1  # the parent's frame
        # a DH joint's placement is the identity (a rotation with a unit diagonal is I)
        plain = (place[i, 0, 0] == 1.0 and place[i, 1, 1] == 1.0 and place[i, 2, 2] == 1.0
                 and place[i, 0, 3] == 0.0 and place[i, 1, 3] == 0.0 and place[i, 2, 3] == 0.0)
        for r in range(3):
            P0, P1, P2 = R[k, r, 0], R[k, r, 1], R[k, r, 2]
            if plain:
                R0, R1, R2 = P0, P1, P2
                o[i, r] = p[k, r]
            else:  # the joint's frame B = R_parent·X: row r
                R0 = P0 * place[i, 0, 0] + P1 * place[i, 1, 0] + P2 * place[i, 2, 0]
                R1 = P0 * place[i, 0, 1] + P1 * place[i, 1, 1] + P2 * place[i, 2, 1]
                R2 = P0 * place[i, 0, 2] + P1 * place[i, 1, 2] + P2 * place[i, 2, 2]
                o[i, r] = (p[k, r] + P0 * place[i, 0, 3] + P1 * place[i, 1, 3]
                           + P2 * place[i, 2, 3])
            R[i + 1, r, 0] = R0 * L00 + R1 * L10 + R2 * L20
            R[i + 1, r, 1] = R0 * L01 + R1 * L11 + R2 * L21
            R[i + 1, r, 2] = R0 * L02 + R1 * L12 + R2 * L22
            p[i + 1, r] = o[i, r] + R0 * t0 + R1 * t1 + R2 * t2
            z[i, r] = R2
        for r in range(3):
            cw[i, r] = (
                p[i + 1, r]
                + R[i + 1, r, 0] * com[i, 0]
                + R[i + 1, r, 1] * com[i, 1]
                + R[i + 1, r, 2] * com[i, 2]
            )
        # I_w = (R I) Rᵀ, symmetric: the upper triangle, mirrored
        for r in range(3):
            M0 = R[i + 1, r, 0] * inertia[i, 0, 0] + R[i + 1, r, 1] * inertia[i, 1, 0] \
                + R[i + 1, r, 2] * inertia[i, 2, 0]
            M1 = R[i + 1, r, 0] * inertia[i, 0, 1] + R[i + 1, r, 1] * inertia[i, 1, 1] \
                + R[i + 1, r, 2] * inertia[i, 2, 1]
            M2 = R[i + 1, r, 0] * inertia[i, 0, 2] + R[i + 1, r, 1] * inertia[i, 1, 2] \
                + R[i + 1, r, 2] * inertia[i, 2, 2]
            for c in range(r, 3):
                v = M0 * R[i + 1, c, 0] + M1 * R[i + 1, c, 1] + M2 * R[i + 1, c, 2]
                Iw[i, r, c] = v
                Iw[i, c, r] = v


@jit(inline=True)
def rnea(qd, qdd, mass, gravity, parent, work, tau):
    """Inverse dynamics τ = D q̈ + h + c into ``tau`` (N m); ``kinematics`` must have run.

    Pass gravity = 0 to leave out c, qd = 0 to leave out h.
    """
    z, o, cw, Iw, w, wd = work.z, work.o, work.com_w, work.I_w, work.w, work.wd
    ao, ac, f, mo = work.a_o, work.a_c, work.f, work.m
    n = qd.shape[0]
    for i in range(n):
        k = parent[i]
        if k < 0:  # on the fixed base: o_i accelerates with −g
            w0 = w1 = w2 = 0.0
            e0 = e1 = e2 = 0.0
            a0, a1, a2 = -gravity[0], -gravity[1], -gravity[2]
        else:  # o_i as a point of the parent
            w0, w1, w2 = w[k, 0], w[k, 1], w[k, 2]
            e0, e1, e2 = wd[k, 0], wd[k, 1], wd[k, 2]
            r0, r1, r2 = o[i, 0] - o[k, 0], o[i, 1] - o[k, 1], o[i, 2] - o[k, 2]
            t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
            u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
            v0, v1, v2 = _cross(e0, e1, e2, r0, r1, r2)
            a0, a1, a2 = ao[k, 0] + v0 + u0, ao[k, 1] + v1 + u1, ao[k, 2] + v2 + u2
        ao[i, 0], ao[i, 1], ao[i, 2] = a0, a1, a2
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        cx, cy, cz = _cross(w0, w1, w2, zx, zy, zz)
        e0 += zx * qdd[i] + cx * qd[i]
        e1 += zy * qdd[i] + cy * qd[i]
        e2 += zz * qdd[i] + cz * qd[i]
        w0 += zx * qd[i]
        w1 += zy * qd[i]
        w2 += zz * qd[i]
        w[i, 0], w[i, 1], w[i, 2] = w0, w1, w2
        wd[i, 0], wd[i, 1], wd[i, 2] = e0, e1, e2
        # COM acceleration
        r0, r1, r2 = cw[i, 0] - o[i, 0], cw[i, 1] - o[i, 1], cw[i, 2] - o[i, 2]
        t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
        u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
        v0, v1, v2 = _cross(e0, e1, e2, r0, r1, r2)
        ac[i, 0], ac[i, 1], ac[i, 2] = a0 + v0 + u0, a1 + v1 + u1, a2 + v2 + u2
        f[i, 0] = f[i, 1] = f[i, 2] = 0.0
        mo[i, 0] = mo[i, 1] = mo[i, 2] = 0.0
    for i in range(n - 1, -1, -1):
        # the force and moment (about o_i) the parent exerts on link i and its subtree
        F0, F1, F2 = mass[i] * ac[i, 0], mass[i] * ac[i, 1], mass[i] * ac[i, 2]
        x0, x1, x2 = w[i, 0], w[i, 1], w[i, 2]
        y0, y1, y2 = wd[i, 0], wd[i, 1], wd[i, 2]
        Iw0 = Iw[i, 0, 0] * x0 + Iw[i, 0, 1] * x1 + Iw[i, 0, 2] * x2
        Iw1 = Iw[i, 1, 0] * x0 + Iw[i, 1, 1] * x1 + Iw[i, 1, 2] * x2
        Iw2 = Iw[i, 2, 0] * x0 + Iw[i, 2, 1] * x1 + Iw[i, 2, 2] * x2
        g0, g1, g2 = _cross(x0, x1, x2, Iw0, Iw1, Iw2)
        rc0, rc1, rc2 = cw[i, 0] - o[i, 0], cw[i, 1] - o[i, 1], cw[i, 2] - o[i, 2]
        s0, s1, s2 = _cross(rc0, rc1, rc2, F0, F1, F2)
        m0 = mo[i, 0] + s0 + g0 + Iw[i, 0, 0] * y0 + Iw[i, 0, 1] * y1 + Iw[i, 0, 2] * y2
        m1 = mo[i, 1] + s1 + g1 + Iw[i, 1, 0] * y0 + Iw[i, 1, 1] * y1 + Iw[i, 1, 2] * y2
        m2 = mo[i, 2] + s2 + g2 + Iw[i, 2, 0] * y0 + Iw[i, 2, 1] * y1 + Iw[i, 2, 2] * y2
        f0, f1, f2 = f[i, 0] + F0, f[i, 1] + F1, f[i, 2] + F2
        tau[i] = m0 * z[i, 0] + m1 * z[i, 1] + m2 * z[i, 2]
        k = parent[i]
        if k >= 0:  # passed to the parent, the moment moved to o_parent
            r0, r1, r2 = o[i, 0] - o[k, 0], o[i, 1] - o[k, 1], o[i, 2] - o[k, 2]
            k0, k1, k2 = _cross(r0, r1, r2, f0, f1, f2)
            f[k, 0] += f0
            f[k, 1] += f1
            f[k, 2] += f2
            mo[k, 0] += m0 + k0
            mo[k, 1] += m1 + k1
            mo[k, 2] += m2 + k2


@jit(inline=True)
def crba(mass, parent, work):
    """Joint-space inertia D(q) (kg m²) into work's D; ``kinematics`` must have run.

    D_ki (k joint i's ancestor, or i) is the momentum about joint axis k of link i's subtree
    turning at unit rate about joint axis i; zero between joints on different branches.
    """
    o, z, cw, Iw, D, C = work.o, work.z, work.com_w, work.I_w, work.D, work.comp
    n = mass.shape[0]
    for i in range(n):
        m = mass[i]
        c0, c1, c2 = cw[i, 0], cw[i, 1], cw[i, 2]
        cc = c0 * c0 + c1 * c1 + c2 * c2
        C[i, 0] = m
        C[i, 1], C[i, 2], C[i, 3] = m * c0, m * c1, m * c2
        # inertia about the base origin: xx, xy, xz, yy, yz, zz
        C[i, 4] = Iw[i, 0, 0] + m * (cc - c0 * c0)
        C[i, 5] = Iw[i, 0, 1] - m * c0 * c1
        C[i, 6] = Iw[i, 0, 2] - m * c0 * c2
        C[i, 7] = Iw[i, 1, 1] + m * (cc - c1 * c1)
        C[i, 8] = Iw[i, 1, 2] - m * c1 * c2
        C[i, 9] = Iw[i, 2, 2] + m * (cc - c2 * c2)
        for k in range(n):
            D[i, k] = 0.0
    for i in range(n - 1, -1, -1):  # children first: C[i] is link i's whole subtree
        M, s0, s1, s2 = C[i, 0], C[i, 1], C[i, 2], C[i, 3]
        I00, I01, I02, I11, I12, I22 = C[i, 4], C[i, 5], C[i, 6], C[i, 7], C[i, 8], C[i, 9]
        zx, zy, zz = z[i, 0], z[i, 1], z[i, 2]
        px, py, pz = o[i, 0], o[i, 1], o[i, 2]
        # unit rotation about z through p: v(x) = z × (x − p); v at the base origin: p × z
        vo0, vo1, vo2 = _cross(px, py, pz, zx, zy, zz)
        L0, L1, L2 = _cross(zx, zy, zz, s0 - M * px, s1 - M * py, s2 - M * pz)
        k0, k1, k2 = _cross(s0, s1, s2, vo0, vo1, vo2)
        H0 = I00 * zx + I01 * zy + I02 * zz + k0
        H1 = I01 * zx + I11 * zy + I12 * zz + k1
        H2 = I02 * zx + I12 * zy + I22 * zz + k2
        k = i
        while k >= 0:  # i and its ancestors
            # momentum about o_k: H_O − o_k × L
            q0, q1, q2 = _cross(o[k, 0], o[k, 1], o[k, 2], L0, L1, L2)
            val = (H0 - q0) * z[k, 0] + (H1 - q1) * z[k, 1] + (H2 - q2) * z[k, 2]
            D[k, i] = val
            D[i, k] = val
            k = parent[k]
        k = parent[i]
        if k >= 0:
            for c in range(10):
                C[k, c] += C[i, c]


@jit(inline=True)
def cholesky_solve(D, b):
    """Solve D x = b in place (D overwritten by its Cholesky factor, b by x)."""
    n = b.shape[0]
    for j in range(n):
        s = D[j, j]
        for k in range(j):
            s -= D[j, k] * D[j, k]
        if s <= 0.0:
            raise ValueError("mass matrix is not positive definite")
        djj = np.sqrt(s)
        D[j, j] = djj
        for i in range(j + 1, n):
            s = D[i, j]
            for k in range(j):
                s -= D[i, k] * D[j, k]
            D[i, j] = s / djj
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= D[i, k] * b[k]
        b[i] = s / D[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= D[k, i] * b[k]
        b[i] = s / D[i, i]


@jit
def forward_dynamics_into(q, qd, tau, dh, mass, com, inertia, gravity, parent, place, work,
                          zeros, qdd):
    """q̈ = D⁻¹(τ − h − c) into ``qdd`` (rad/s²); ``zeros`` is an n-vector of zeros."""
    kinematics(q, dh, com, inertia, parent, place, work)
    rnea(qd, zeros, mass, gravity, parent, work, qdd)
    for i in range(qdd.shape[0]):
        qdd[i] = tau[i] - qdd[i]
    crba(mass, parent, work)
    cholesky_solve(work.D, qdd)


@jit(inline=True)
def energies_after_kinematics(qd, mass, gravity, parent, work, K, P):
    """Per-link kinetic K_i = ½ m v_c² + ½ ωᵀ I ω and potential P_i = −m g·c_i (J)."""
    o, z, cw, Iw, w, vo = work.o, work.z, work.com_w, work.I_w, work.w, work.a_o
    n = qd.shape[0]
    for i in range(n):
        k = parent[i]
        if k < 0:
            w0 = w1 = w2 = 0.0
            v0 = v1 = v2 = 0.0  # velocity of o_i
        else:
            w0, w1, w2 = w[k, 0], w[k, 1], w[k, 2]
            r0, r1, r2 = o[i, 0] - o[k, 0], o[i, 1] - o[k, 1], o[i, 2] - o[k, 2]
            t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
            v0, v1, v2 = vo[k, 0] + t0, vo[k, 1] + t1, vo[k, 2] + t2
        vo[i, 0], vo[i, 1], vo[i, 2] = v0, v1, v2
        w0 += z[i, 0] * qd[i]
        w1 += z[i, 1] * qd[i]
        w2 += z[i, 2] * qd[i]
        w[i, 0], w[i, 1], w[i, 2] = w0, w1, w2
        r0, r1, r2 = cw[i, 0] - o[i, 0], cw[i, 1] - o[i, 1], cw[i, 2] - o[i, 2]
        t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
        vc0, vc1, vc2 = v0 + t0, v1 + t1, v2 + t2
        Iw0 = Iw[i, 0, 0] * w0 + Iw[i, 0, 1] * w1 + Iw[i, 0, 2] * w2
        Iw1 = Iw[i, 1, 0] * w0 + Iw[i, 1, 1] * w1 + Iw[i, 1, 2] * w2
        Iw2 = Iw[i, 2, 0] * w0 + Iw[i, 2, 1] * w1 + Iw[i, 2, 2] * w2
        K[i] = 0.5 * mass[i] * (vc0 * vc0 + vc1 * vc1 + vc2 * vc2) + 0.5 * (
            w0 * Iw0 + w1 * Iw1 + w2 * Iw2
        )
        P[i] = -mass[i] * (gravity[0] * cw[i, 0] + gravity[1] * cw[i, 1] + gravity[2] * cw[i, 2])


@jit
def link_energies_into(q, qd, dh, mass, com, inertia, gravity, parent, place, work, K, P):
    """Per-link kinetic and potential energies (J) into K and P."""
    kinematics(q, dh, com, inertia, parent, place, work)
    energies_after_kinematics(qd, mass, gravity, parent, work, K, P)


@jit
def terms_batch(Y, tau, dh, mass, com, inertia, gravity, parent, place, out_qdd, out_h, out_c,
                out_K, out_P):
    """For each row of Y = [q, q̇] and τ: q̈, h (Coriolis/centrifugal), c (gravity), K_i, P_i."""
    n = Y.shape[1] // 2
    work = make_work(n)
    zeros = np.zeros(n)
    g0 = np.zeros(3)
    D, b = work.D, work.b
    for k in range(Y.shape[0]):
        q = Y[k, :n]
        qd = Y[k, n:]
        kinematics(q, dh, com, inertia, parent, place, work)
        rnea(qd, zeros, mass, g0, parent, work, out_h[k])
        rnea(zeros, zeros, mass, gravity, parent, work, out_c[k])
        energies_after_kinematics(qd, mass, gravity, parent, work, out_K[k], out_P[k])
        crba(mass, parent, work)
        for i in range(n):
            b[i] = tau[k, i] - out_h[k, i] - out_c[k, i]
        cholesky_solve(D, b)
        for i in range(n):
            out_qdd[k, i] = b[i]


@dataclass(frozen=True)
class ChainKernel:
    """Constants of a DH chain or tree laid out for the compiled kernels, with wrappers.

    ``dh`` has rows (theta_offset, d, a, alpha, cos alpha, sin alpha): the twist's cosine and
    sine are constants, so they are computed once here rather than at every evaluation.
    ``parent`` (int64) and ``place`` (n, 3, 4: each joint's [R | p] in its parent's frame)
    describe the tree (:class:`robi.arm.chain.DHChain`).
    """

    dh: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    parent: np.ndarray
    place: np.ndarray
    #: parameter vector of a generated closed-form kernel (``robi.arm._kernel``), or empty
    closed_form: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_chain(cls, chain, closed_form: np.ndarray | None = None) -> ChainKernel:
        """From a :class:`robi.arm.chain.DHChain`.

        ``closed_form`` is the parameter vector of the generated ROBI kernel when the chain has the
        ROBI structure.
        """
        arr = np.ascontiguousarray
        dh = np.asarray(chain.dh, float)
        dh6 = np.column_stack([dh, np.cos(dh[:, 3]), np.sin(dh[:, 3])])
        return cls(
            arr(dh6), arr(chain.link_mass, float), arr(chain.link_com, float),
            arr(chain.link_inertia, float), arr(chain.gravity, float),
            arr(chain.parent, np.int64), arr(chain.placement[:, :3, :], float),
            np.zeros(0) if closed_form is None else arr(closed_form, float),
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.mass.shape[0]

    @property
    def args(self) -> tuple[np.ndarray, ...]:
        """(dh, mass, com, inertia, gravity, parent, place), the order the kernels take them."""
        return (self.dh, self.mass, self.com, self.inertia, self.gravity, self.parent,
                self.place)

    def _q(self, x) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ValueError(f"state vector has shape {x.shape}; allowed: ({self.n},)")
        return x

    def mass_matrix(self, q) -> np.ndarray:
        """D(q) (kg m²)."""
        return _mass_matrix(self._q(q), *self.args)

    def inverse_dynamics(self, q, qd, qdd, with_gravity: bool = True) -> np.ndarray:
        """τ = D q̈ + h + c (N m); without c if ``with_gravity`` is False."""
        g = self.gravity if with_gravity else np.zeros(3)
        return _inverse_dynamics(self._q(q), self._q(qd), self._q(qdd), self.dh, self.mass,
                                 self.com, self.inertia, g, self.parent, self.place)

    def bias(self, q, qd) -> np.ndarray:
        """h(q, q̇): Coriolis and centrifugal torques (N m)."""
        return self.inverse_dynamics(q, qd, np.zeros(self.n), with_gravity=False)

    def gravity_torque(self, q) -> np.ndarray:
        """c(q) (N m)."""
        z = np.zeros(self.n)
        return self.inverse_dynamics(q, z, z)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """q̈ (rad/s²)."""
        return _forward_dynamics(self._q(q), self._q(qd), self._q(tau), *self.args)

    def link_energies(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """Per-link kinetic and potential energies (J)."""
        return _link_energies(self._q(q), self._q(qd), *self.args)


# The Python API's entry points: each makes its workspace in compiled code (a workspace handed
# to Python and back costs more than the computation).
@jit
def _mass_matrix(q, dh, mass, com, inertia, gravity, parent, place):
    work = make_work(mass.shape[0])
    kinematics(q, dh, com, inertia, parent, place, work)
    crba(mass, parent, work)
    return work.D.copy()


@jit
def _inverse_dynamics(q, qd, qdd, dh, mass, com, inertia, gravity, parent, place):
    work, tau = make_work(mass.shape[0]), np.zeros(mass.shape[0])
    kinematics(q, dh, com, inertia, parent, place, work)
    rnea(qd, qdd, mass, gravity, parent, work, tau)
    return tau


@jit
def _forward_dynamics(q, qd, tau, dh, mass, com, inertia, gravity, parent, place):
    n = mass.shape[0]
    out = np.zeros(n)
    forward_dynamics_into(q, qd, tau, dh, mass, com, inertia, gravity, parent, place,
                          make_work(n), np.zeros(n), out)
    return out


@jit
def _link_energies(q, qd, dh, mass, com, inertia, gravity, parent, place):
    n = mass.shape[0]
    K, P = np.zeros(n), np.zeros(n)
    link_energies_into(q, qd, dh, mass, com, inertia, gravity, parent, place, make_work(n), K, P)
    return K, P
