"""ROBI's right-hand sides for the integrator, registered with :mod:`robi.integrate.rk`.

Two kinds of compiled constants, each a named tuple the integrator is compiled for:
:class:`ChainDynamics` (any revolute DH chain: RNEA for h + c, CRBA for D, a Cholesky solve) and
:class:`ClosedFormDynamics` (the generated closed-form ROBI kernel, :mod:`robi.arm._kernel`).
The state is y = [q, q̇] (rad, rad/s); the torque programs give τ (N m) per joint.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from robi._jit import jit
from robi.arm._kernel import robi_forward_dynamics, robi_rider_forward_dynamics
from robi.arm.kernels import ChainKernel, forward_dynamics_into, make_work
from robi.inputs import eval_program
from robi.integrate.rk import register_dynamics

__all__ = ["ChainDynamics", "ClosedFormDynamics", "RiderClosedFormDynamics", "dynamics_of"]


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
    signs.
    """

    P: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray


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
        a = starts[i]
        if starts[i + 1] == a + 1 and ops[a] == 0:
            tau[i] = args[a]
        else:
            tau[i] = eval_program(ops, args, a, starts[i + 1], pool, t, y, n, stack)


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
        a = starts[i]
        if starts[i + 1] == a + 1 and ops[a] == 0:
            tau[i] = args[a]
        else:
            tau[i] = eval_program(ops, args, a, starts[i + 1], pool, t, y, 3, stack)
    for i in range(3):
        out[row, i] = y[3 + i]
    robi_forward_dynamics(y, tau, dynamics.P, out, row)


@jit
def closed_form_workspace(dynamics):
    """Make no scratch memory: the closed form needs none."""
    return np.zeros(1)


@jit(inline=True)
def rider_closed_form_rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """out[row] = [q̇, q̈] by the leaning rider's generated kernel, the hip's spring added."""
    _joint_torques(t, y, ops, args, starts, pool, tau, stack, 4)
    k, c = dynamics.stiffness, dynamics.damping
    for i in range(4):
        out[row, i] = y[4 + i]
        tau[i] -= k[i] * y[i] + c[i] * y[4 + i]
    robi_rider_forward_dynamics(y, tau, dynamics.P, out, row)


register_dynamics(ChainDynamics, chain_rhs, chain_workspace)
register_dynamics(RiderClosedFormDynamics, rider_closed_form_rhs, closed_form_workspace)
register_dynamics(ClosedFormDynamics, closed_form_rhs, closed_form_workspace)
