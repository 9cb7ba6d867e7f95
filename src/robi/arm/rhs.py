"""ROBI's right-hand sides for the integrator, registered with :mod:`robi.integrate.rk`.

Two kinds of compiled constants, each a named tuple the integrator is compiled for:
:class:`ChainDynamics` (any revolute DH chain: RNEA for h + c, CRBA for D, a Cholesky solve) and
:class:`ClosedFormDynamics` (the generated closed-form ROBI kernel, :mod:`robi.arm._kernel`).
The state is y = [q, q̇] (rad, rad/s); the torque programs give τ (N m) per joint.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robi._jit import jit
from robi.arm._kernel import robi_forward_dynamics, robi_rider_forward_dynamics
from robi.arm.kernels import ChainKernel, forward_dynamics_into, make_work
from robi.inputs import input_value
from robi.integrate.rk import register_dynamics

__all__ = ["ARM_FLOATS", "ChainDynamics", "ClosedFormDynamics", "RiderClosedFormDynamics",
           "arm_torques_into", "dynamics_of", "make_arm_work", "pack_arms"]

#: the packed arms: k (N/m), c (N s/m), rest length (m), then each arm's shoulder (in the
#: shoulder link's frame) and grip (in the grip link's frame) (m), then those two links
ARM_FLOATS = 3 + 12 + 2


def pack_arms(stiffness: float, damping: float, rest_length: float, shoulders: np.ndarray,
              grips: np.ndarray, shoulder_link: int, grip_link: int) -> np.ndarray:
    """Pack the rider's arms for :class:`RiderClosedFormDynamics` (SI units).

    ``shoulders`` and ``grips`` (2×3): right and left, each in its link's DH frame (m).
    """
    out = np.zeros(ARM_FLOATS)
    out[:3] = stiffness, damping, rest_length
    for side in range(2):
        out[3 + 6 * side:6 + 6 * side] = shoulders[side]
        out[6 + 6 * side:9 + 6 * side] = grips[side]
    out[15:] = shoulder_link, grip_link
    return out


@jit
def _dh_into(q, theta, d, a, alpha, out):
    ct, st = math.cos(q + theta), math.sin(q + theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = ct, -st * ca, st * sa, a * ct
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = st, ct * ca, -ct * sa, a * st
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = 0.0, sa, ca, d
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@jit(inline=True)
def _matmul4_into(X, Y, out):
    """Multiply 4×4 rigid transforms into out = X Y (no allocation in the right-hand side)."""
    for r in range(4):
        for c in range(4):
            out[r, c] = X[r, 0] * Y[0, c] + X[r, 1] * Y[1, c] + X[r, 2] * Y[2, c] \
                + X[r, 3] * Y[3, c]


@jit
def make_arm_work():
    """Make the scratch memory of :func:`arm_torques_into`.

    Lengths (2), T (5,4,4), B (4,4,4), A (4,4), points and velocities (4, 3).
    """
    return (np.zeros(2), np.zeros((5, 4, 4)), np.zeros((4, 4, 4)), np.zeros((4, 4)),
            np.zeros((4, 3)))


@jit
def arm_torques_into(y, dynamics, tau, work):
    """Add the rider's arms' joint torques to tau (N m, the model's signs) at y = [q, q̇].

    Each arm pulls its shoulder towards its grip with F = −(k (L − L0) + c L̇) along the line
    between them (N); a point p on link i moves with v = Σ_j q̇_j z_j × (p − o_j) over the
    joints j that carry link i (z_j, o_j: joint j's axis and a point of it, from the tree's
    transforms), so the joints feel τ_j = F e·(z_j × (p_s − o_j)) − F e·(z_j × (p_g − o_j)).
    Leaves the arms' lengths (m) in ``work[0]`` (2); ``work`` is :func:`make_arm_work`'s.
    """
    arm = dynamics.arms
    lengths, T, B, A, pv = work
    if arm[0] == 0.0 and arm[1] == 0.0 and arm[2] == 0.0:
        return
    n = 4
    s, dh, parent, place = dynamics.sign, dynamics.dh, dynamics.parent, dynamics.place
    T[0, :, :] = 0.0
    for i in range(4):
        T[0, i, i] = 1.0
    for i in range(n):
        _matmul4_into(T[parent[i] + 1], place[i], B[i])
        _dh_into(s[i] * y[i], dh[i, 0], dh[i, 1], dh[i, 2], dh[i, 3], A)
        _matmul4_into(B[i], A, T[i + 1])
    ls, lg = int(arm[15]), int(arm[16])
    k, c, rest = arm[0], arm[1], arm[2]
    ps, pg, vs, vg = pv[0], pv[1], pv[2], pv[3]
    for side in range(2):
        rs, rg = arm[3 + 6 * side:6 + 6 * side], arm[6 + 6 * side:9 + 6 * side]
        for r in range(3):
            ps[r] = T[ls + 1, r, 3] + T[ls + 1, r, 0] * rs[0] + T[ls + 1, r, 1] * rs[1] \
                + T[ls + 1, r, 2] * rs[2]
            pg[r] = T[lg + 1, r, 3] + T[lg + 1, r, 0] * rg[0] + T[lg + 1, r, 1] * rg[1] \
                + T[lg + 1, r, 2] * rg[2]
        vs[:] = 0.0
        vg[:] = 0.0
        for which in range(2):
            j = ls if which == 0 else lg
            p, v = (ps, vs) if which == 0 else (pg, vg)
            while j >= 0:
                z, o = B[j, :3, 2], B[j, :3, 3]
                w = s[j] * y[n + j]
                v[0] += w * (z[1] * (p[2] - o[2]) - z[2] * (p[1] - o[1]))
                v[1] += w * (z[2] * (p[0] - o[0]) - z[0] * (p[2] - o[2]))
                v[2] += w * (z[0] * (p[1] - o[1]) - z[1] * (p[0] - o[0]))
                j = parent[j]
        d0, d1, d2 = ps[0] - pg[0], ps[1] - pg[1], ps[2] - pg[2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        lengths[side] = length
        e0, e1, e2 = d0 / length, d1 / length, d2 / length
        rate = e0 * (vs[0] - vg[0]) + e1 * (vs[1] - vg[1]) + e2 * (vs[2] - vg[2])
        pull = -(k * (length - rest) + c * rate)
        for which in range(2):
            j = ls if which == 0 else lg
            p = ps if which == 0 else pg
            f = pull if which == 0 else -pull
            while j >= 0:
                z, o = B[j, :3, 2], B[j, :3, 3]
                cx = z[1] * (p[2] - o[2]) - z[2] * (p[1] - o[1])
                cy = z[2] * (p[0] - o[0]) - z[0] * (p[2] - o[2])
                cz = z[0] * (p[1] - o[1]) - z[1] * (p[0] - o[0])
                tau[j] += s[j] * f * (e0 * cx + e1 * cy + e2 * cz)
                j = parent[j]


class ChainDynamics(NamedTuple):
    """A DH chain's or tree's constants, as the RNEA/CRBA kernels take them (SI units, rad).

    ``sign`` maps the model's joint values to the chain's (±1 each: the state and torques are
    the model's); ``stiffness`` (N m/rad) and ``damping`` (N m s/rad) are each joint's torsional
    spring and damper, τ_i += −k_i q_i − c_i q̇_i (the model's coordinates).
    """

    dh: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    parent: np.ndarray
    place: np.ndarray
    sign: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray


class ClosedFormDynamics(NamedTuple):
    """The parameter vector of the generated ROBI kernel (``_kernel.PARAMETERS``).

    The kernel takes and gives the model's signs (``_kernel.SIGN``: steer positive to the right).
    """

    P: np.ndarray


class RiderClosedFormDynamics(NamedTuple):
    """The leaning rider's tree by its generated kernel (``_kernel.RIDER_PARAMETERS``).

    With the hip hinge's stiffness (N m/rad) and damping (N m s/rad) per joint; the model's
    signs. ``arms`` packs the rider's arms (:func:`arm_torques_into`; all zero: none), with the
    tree's DH table, parents, placements and signs for their kinematics.
    """

    P: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    arms: np.ndarray = np.zeros(ARM_FLOATS)
    dh: np.ndarray = np.zeros((4, 4))
    parent: np.ndarray = np.array([-1, 0, 1, 0])
    place: np.ndarray = np.tile(np.eye(4), (4, 1, 1))
    sign: np.ndarray = np.ones(4)


def dynamics_of(kernel: ChainKernel, sign: np.ndarray | None = None,
                stiffness: np.ndarray | None = None,
                damping: np.ndarray | None = None
                ) -> ChainDynamics | ClosedFormDynamics | RiderClosedFormDynamics:
    """Return what the integrator runs for a chain.

    Its closed form when it has one (the model's signs), else RNEA/CRBA with ``sign`` (default
    all +1: the chain's own coordinates); with the joints' springs and dampers (default none;
    the three-joint closed form has none).
    """
    n = kernel.n

    def vector(x, default: float) -> np.ndarray:
        return np.full(n, default) if x is None else np.ascontiguousarray(x, dtype=float)

    if kernel.closed_form.size and n == 4:
        return RiderClosedFormDynamics(kernel.closed_form, vector(stiffness, 0.0),
                                       vector(damping, 0.0))
    if kernel.closed_form.size:
        if (stiffness is not None and np.any(stiffness)) or (damping is not None
                                                             and np.any(damping)):
            raise ValueError("the closed form has no joint springs; use the RNEA/CRBA kernels")
        return ClosedFormDynamics(kernel.closed_form)

    return ChainDynamics(*kernel.args, vector(sign, 1.0), vector(stiffness, 0.0),
                         vector(damping, 0.0))


@jit(inline=True)
def _joint_torques(t, y, ops, args, starts, pool, tau, stack, n):
    """τ_i of the n joints' programs at (t, y), skipping the stack machine for constants."""
    for i in range(n):
        tau[i] = input_value(ops, args, starts[i], starts[i + 1], pool, t, y, n, stack)


@jit(inline=True)
def chain_rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """out[row] = [q̇, q̈(t, q, q̇, τ)] by RNEA/CRBA, joint springs and dampers added.

    y, τ and q̈ in the model's signs, the kernels in the chain's; ``work`` = (ChainWork,
    zeros(n), q, q̇, q̈ in the chain's signs).
    """
    n = tau.shape[0]
    _joint_torques(t, y, ops, args, starts, pool, tau, stack, n)
    chain, zeros, q, qd, qdd = work
    s, k, c = dynamics.sign, dynamics.stiffness, dynamics.damping
    for i in range(n):
        out[row, i] = y[n + i]
        q[i] = s[i] * y[i]
        qd[i] = s[i] * y[n + i]
        tau[i] = s[i] * (tau[i] - k[i] * y[i] - c[i] * y[n + i])
    forward_dynamics_into(q, qd, tau, dynamics.dh, dynamics.mass, dynamics.com,
                          dynamics.inertia, dynamics.gravity, dynamics.parent, dynamics.place,
                          chain, zeros, qdd)
    for i in range(n):
        out[row, n + i] = s[i] * qdd[i]


@jit
def chain_workspace(dynamics):
    """Scratch memory of :func:`chain_rhs`."""
    n = dynamics.mass.shape[0]
    return make_work(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)


@jit(inline=True)
def closed_form_rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """out[row] = [q̇, q̈] by the generated closed-form kernel (three joints, model's signs)."""
    # the torque loop written out for three joints: through _joint_torques the whole
    # integration measured 7–50 % slower (benchmarks/bench_simulate.py)
    for i in range(3):
        tau[i] = input_value(ops, args, starts[i], starts[i + 1], pool, t, y, 3, stack)
    for i in range(3):
        out[row, i] = y[3 + i]
    robi_forward_dynamics(y, tau, dynamics.P, out, row)


@jit
def closed_form_workspace(dynamics):
    """Make no scratch memory: the closed form needs none."""
    return np.zeros(1)


@jit
def rider_workspace(dynamics):
    """Scratch memory of the leaning rider's right-hand side: the arms' (:func:`make_arm_work`)."""
    return make_arm_work()


@jit(inline=True)
def rider_closed_form_rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """out[row] = [q̇, q̈] by the leaning rider's generated kernel, the hip's spring added."""
    _joint_torques(t, y, ops, args, starts, pool, tau, stack, 4)
    k, c = dynamics.stiffness, dynamics.damping
    for i in range(4):
        out[row, i] = y[4 + i]
        tau[i] -= k[i] * y[i] + c[i] * y[4 + i]
    arm = dynamics.arms
    if arm[0] != 0.0 or arm[1] != 0.0:  # the arms: called only then (merely being there
        # doubled the right-hand side's time)
        arm_torques_into(y, dynamics, tau, work)
    robi_rider_forward_dynamics(y, tau, dynamics.P, out, row)


register_dynamics(ChainDynamics, chain_rhs, chain_workspace)
register_dynamics(RiderClosedFormDynamics, rider_closed_form_rhs, rider_workspace)
register_dynamics(ClosedFormDynamics, closed_form_rhs, closed_form_workspace)
