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
from robi.arm._kernel import robi_forward_dynamics
from robi.arm.kernels import ChainKernel, forward_dynamics_into, make_work
from robi.inputs import eval_program
from robi.integrate.rk import register_dynamics

__all__ = ["ChainDynamics", "ClosedFormDynamics", "dynamics_of"]


class ChainDynamics(NamedTuple):
    """A DH chain's or tree's constants, as the RNEA/CRBA kernels take them (SI units, rad)."""

    dh: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    parent: np.ndarray
    place: np.ndarray


class ClosedFormDynamics(NamedTuple):
    """The parameter vector of the generated ROBI kernel (``_kernel.PARAMETERS``).

    The kernel takes and gives the model's signs (``_kernel.SIGN``: steer positive to the right).
    """

    P: np.ndarray


def dynamics_of(kernel: ChainKernel) -> ChainDynamics | ClosedFormDynamics:
    """Return what the integrator runs for a chain.

    Its closed form when it has one (the model's signs), else RNEA/CRBA (the chain's own
    coordinates).
    """
    if kernel.closed_form.size:
        return ClosedFormDynamics(kernel.closed_form)
    return ChainDynamics(*kernel.args)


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
    """out[row] = [q̇, q̈(t, q, q̇, τ)] by RNEA/CRBA; ``work`` = (ChainWork, zeros(n))."""
    n = tau.shape[0]
    _joint_torques(t, y, ops, args, starts, pool, tau, stack, n)
    for i in range(n):
        out[row, i] = y[n + i]
    forward_dynamics_into(y[:n], y[n:], tau, dynamics.dh, dynamics.mass, dynamics.com,
                          dynamics.inertia, dynamics.gravity, dynamics.parent, dynamics.place,
                          work[0], work[1], out[row, n:])


@jit
def chain_workspace(dynamics):
    """Scratch memory of :func:`chain_rhs`."""
    n = dynamics.mass.shape[0]
    return make_work(n), np.zeros(n)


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


register_dynamics(ChainDynamics, chain_rhs, chain_workspace)
register_dynamics(ClosedFormDynamics, closed_form_rhs, closed_form_workspace)
