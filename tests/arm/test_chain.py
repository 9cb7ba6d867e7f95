"""Chain and tree dynamics: the textbook L-E reference, the compiled kernels and Pinocchio agree."""

from __future__ import annotations

import numpy as np
import pytest

from _helpers import random_chain
from robi.arm.chain import Q, dh_transform, pseudo_inertia
from robi.arm.kernels import ChainKernel
from robi.arm.pinocchio_bridge import to_pinocchio

pin = pytest.importorskip("pinocchio")

RTOL = 1e-10


def _close(a, b, rtol=RTOL):
    """Relative agreement, measured against the largest entry (a structurally zero entry,
    e.g. h of a single joint, then compares at round-off of 1 N m)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.max(np.abs(b)), 1.0)
    assert np.max(np.abs(a - b)) <= rtol * scale, (a, b)


def _state(rng, n):
    return rng.uniform(-np.pi, np.pi, n), rng.normal(0, 3, n), rng.normal(0, 10, n)


@pytest.mark.parametrize(("n", "tree"), [(1, ""), (2, ""), (3, ""), (4, ""), (6, ""), (8, ""),
                                         (2, "any"), (4, "any"), (6, "any"),
                                         (5, "depth-first")])
def test_kernels_match_textbook_lagrange_euler(rng, n, tree):
    for _ in range(4):
        chain = random_chain(rng, n, tree)
        fast = ChainKernel.from_chain(chain)
        q, qd, tau = _state(rng, n)
        _close(fast.mass_matrix(q), chain.mass_matrix(q))
        _close(fast.bias(q, qd), chain.bias(q, qd))
        _close(fast.gravity_torque(q), chain.gravity_torque(q))
        _close(fast.forward_dynamics(q, qd, tau), chain.forward_dynamics(q, qd, tau))
        for a, b in zip(fast.link_energies(q, qd), chain.link_energies(q, qd), strict=True):
            _close(a, b)


@pytest.mark.parametrize(("n", "tree"), [(1, ""), (3, ""), (5, ""), (7, ""), (3, "depth-first"),
                                         (5, "depth-first"), (7, "depth-first")])
def test_both_paths_match_pinocchio(rng, n, tree):
    for _ in range(4):
        chain = random_chain(rng, n, tree)
        fast = ChainKernel.from_chain(chain)
        pm = to_pinocchio(chain)
        data = pm.createData()
        q, qd, tau = _state(rng, n)
        D_pin = pin.crba(pm, data, q).copy()
        D_pin = np.triu(D_pin) + np.triu(D_pin, 1).T
        _close(chain.mass_matrix(q), D_pin)
        _close(fast.mass_matrix(q), D_pin)
        c_pin = pin.computeGeneralizedGravity(pm, data, q).copy()
        _close(chain.gravity_torque(q), c_pin)
        _close(fast.gravity_torque(q), c_pin)
        nle = pin.nonLinearEffects(pm, data, q, qd).copy()  # h + c
        _close(chain.bias(q, qd) + chain.gravity_torque(q), nle)
        _close(fast.bias(q, qd) + fast.gravity_torque(q), nle)
        qdd_pin = pin.aba(pm, data, q, qd, tau).copy()
        _close(fast.forward_dynamics(q, qd, tau), qdd_pin, 1e-9)
        _close(chain.forward_dynamics(q, qd, tau), qdd_pin, 1e-9)
        K_pin = pin.computeKineticEnergy(pm, data, q, qd)
        assert fast.link_energies(q, qd)[0].sum() == pytest.approx(K_pin, rel=1e-10)
        P_pin = pin.computePotentialEnergy(pm, data, q)
        # Pinocchio's potential is −Σ m g·c; ours the same sum per link
        assert fast.link_energies(q, qd)[1].sum() == pytest.approx(P_pin, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize(("n", "tree"), [(3, ""), (4, "any"), (6, "any")])
def test_frames_of_many_samples_at_once_match_pinocchio(rng, n, tree):
    """transforms_at (the 3D view's batched frames) against Pinocchio's forward kinematics."""
    chain = random_chain(rng, n, tree)
    pm = to_pinocchio(chain)
    data = pm.createData()
    q = rng.uniform(-np.pi, np.pi, (7, n))
    batch = chain.transforms_at(q)
    assert batch.shape == (7, n + 1, 4, 4)
    for k in range(7):
        pin.forwardKinematics(pm, data, q[k])
        for i in range(1, n + 1):  # DH frame i: Pinocchio's joint frame, then the DH constants
            _close(batch[k, i], chain.transforms(q[k])[i], 1e-13)
            _close(batch[k, i], data.oMi[i].homogeneous @ dh_transform(0.0, *chain.dh[i - 1]),
                   1e-12)


def test_trees_in_any_order_match_pinocchio_recursive_newton_euler(rng):
    """A tree numbered out of depth-first order (Pinocchio's CRBA needs that order; its RNEA
    does not): D column by column from Pinocchio's RNEA, and its h + c."""
    for _ in range(4):
        chain = random_chain(rng, 6, "any")
        pm = to_pinocchio(chain)
        data = pm.createData()
        q, qd, _ = _state(rng, 6)
        z = np.zeros(6)
        c_pin = pin.rnea(pm, data, q, z, z).copy()
        D_pin = np.column_stack([pin.rnea(pm, data, q, z, e) - c_pin for e in np.eye(6)])
        fast = ChainKernel.from_chain(chain)
        _close(fast.mass_matrix(q), D_pin)
        _close(chain.mass_matrix(q), D_pin)
        _close(fast.gravity_torque(q), c_pin)
        nle = pin.rnea(pm, data, q, qd, z).copy()
        _close(fast.bias(q, qd) + fast.gravity_torque(q), nle)
        _close(chain.bias(q, qd) + chain.gravity_torque(q), nle)


def test_a_tree_is_checked():
    from robi.arm.chain import DHChain

    args = (np.zeros((3, 4)), np.ones(3), np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1)),
            np.zeros(3))
    with pytest.raises(ValueError, match=r"parent\[1\] = 1: allowed: −1 \(the base\) to 0"):
        DHChain(*args, parent=[-1, 1, 0])
    bad = np.tile(np.eye(4), (3, 1, 1))
    bad[2, 0, 0] = 2.0
    with pytest.raises(ValueError, match=r"placement\[2\]: allowed: a rigid transform"):
        DHChain(*args, placement=bad)
    assert DHChain(*args).is_serial and not DHChain(*args, parent=[-1, 0, 0]).is_serial


def test_joint_derivative_is_Q_times_transform(rng):
    for _ in range(5):
        q, th, d, a, al = rng.uniform(-3, 3, 5)
        eps = 1e-6
        num = (dh_transform(q + eps, th, d, a, al) - dh_transform(q - eps, th, d, a, al)) / (
            2 * eps)
        np.testing.assert_allclose(num, Q @ dh_transform(q, th, d, a, al), atol=1e-9)


def test_pseudo_inertia_is_second_moment_of_a_point_cloud(rng):
    pts = rng.normal(size=(500, 3)) * [0.3, 0.1, 0.5] + [0.1, -0.2, 0.3]
    m = rng.uniform(0.1, 1.0, 500)
    com = (m[:, None] * pts).sum(0) / m.sum()
    r = pts - com
    inertia = sum(mi * (ri @ ri * np.eye(3) - np.outer(ri, ri))
                  for mi, ri in zip(m, r, strict=True))
    J = pseudo_inertia(m.sum(), com, inertia)
    h = np.column_stack([pts, np.ones(len(pts))])
    np.testing.assert_allclose(J, (m[:, None, None] * h[:, :, None] * h[:, None, :]).sum(0),
                               rtol=1e-12, atol=1e-12)


def test_kinetic_energy_is_quadratic_form_of_mass_matrix(rng):
    chain = random_chain(rng, 4)
    q, qd, _ = _state(rng, 4)
    K, _ = chain.link_energies(q, qd)
    assert K.sum() == pytest.approx(0.5 * qd @ chain.mass_matrix(q) @ qd, rel=1e-12)


def test_coriolis_is_consistent_with_mass_matrix_derivative(rng):
    """h_ikm from U_ijk against finite differences of D (Christoffel symbols)."""
    chain = random_chain(rng, 3)
    q, qd, _ = _state(rng, 3)
    eps = 1e-6
    dD = np.array([(chain.mass_matrix(q + eps * e) - chain.mass_matrix(q - eps * e)) / (2 * eps)
                   for e in np.eye(3)])  # dD[k, i, j] = ∂D_ij/∂q_k
    h_num = np.einsum("kij,j,k->i", dD, qd, qd) - 0.5 * np.einsum("ijk,j,k->i", dD, qd, qd)
    np.testing.assert_allclose(chain.bias(q, qd), h_num, rtol=1e-6, atol=1e-8)


def test_bad_shapes_are_refused():
    from robi.arm.chain import DHChain

    with pytest.raises(ValueError, match="link_mass has shape"):
        DHChain(np.zeros((2, 4)), np.ones(3), np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros(3))
