"""Linear stability of ROBI about upright against the spec's table (robi-model.md §10)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.arm.linearise import growth_rate_and_frequency, lean_steer_eigenvalues, linearise

OMEGA = np.arange(10, 101, 10)
# spec §10: b (1/s), ω (rad/s) of the linearised model, Table 2 with the asymmetry removed
TABLE = {
    18: ([3.431, 2.064, 0.943, 0.613, 0.462, 0.374, 0.315, 0.273, 0.241, 0.215],
         [1.10, 1.83, 4.01, 6.17, 8.18, 10.11, 12.00, 13.86, 15.71, 17.55]),
    20: ([3.492, 2.087, 0.970, 0.634, 0.480, 0.388, 0.327, 0.283, 0.250, 0.224],
         [1.16, 1.94, 4.18, 6.40, 8.46, 10.45, 12.39, 14.32, 16.22, 18.12]),
    22: ([3.557, 2.107, 0.993, 0.653, 0.495, 0.401, 0.338, 0.293, 0.258, 0.231],
         [1.22, 2.06, 4.36, 6.64, 8.76, 10.81, 12.81, 14.80, 16.76, 18.72]),
}


def symmetric(bicycle, tilt_deg: float) -> robi.Bicycle:
    data = bicycle.model_dump(mode="python", exclude_none=True)
    data["rear_part"]["com"] = (0.0, *data["rear_part"]["com"][1:])
    data["rear_part"]["Ixy"] = data["rear_part"]["Izx"] = 0.0
    data["geometry"]["steer_axis_tilt"] = math.radians(tilt_deg)
    return robi.Bicycle.from_dict(data)


@pytest.mark.parametrize("tilt", sorted(TABLE))
def test_growth_rates_and_frequencies_match_the_spec_table(bicycle, tilt):
    model = robi.RobiModel(symmetric(bicycle, tilt))
    b, w = growth_rate_and_frequency(lean_steer_eigenvalues(model, OMEGA))
    np.testing.assert_allclose(b, TABLE[tilt][0], atol=6e-4)
    np.testing.assert_allclose(w, TABLE[tilt][1], atol=6e-3)


def test_never_stable_and_the_spec_asymptotes(model):
    """det K < 0: one real root stays positive (Kelvin–Tait–Chetaev); b ≈ 21.9/θ̇ and
    ω ≈ 0.185 θ̇ at high speed (spec §9)."""
    speeds = np.array([5.0, 50.0, 200.0, 1000.0])
    ev = lean_steer_eigenvalues(model, speeds)
    b, w = growth_rate_and_frequency(ev)
    assert np.all(b > 0)
    assert b[-1] * 1000.0 == pytest.approx(21.9, rel=0.02)
    assert w[-1] / 1000.0 == pytest.approx(0.185, rel=0.02)


@pytest.mark.parametrize("omega0", [5.0, 40.0, 120.0])
def test_analytic_and_numeric_linearisations_agree(model, omega0):
    A = linearise(model, omega0)
    N = linearise(model, omega0, method="numeric")
    np.testing.assert_allclose(A, N, atol=1e-8 * np.abs(A).max())


@pytest.mark.parametrize("tree", ["", "any"])
def test_analytic_linearisation_of_random_chains_at_general_states(rng, tree):
    from _helpers import random_chain

    for n in (2, 3, 4):
        chain = random_chain(rng, n, tree)
        q, qd, tau = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        A = chain.linearisation(q, qd, tau)
        y0 = np.concatenate([q, qd])

        def f(y, chain=chain, tau=tau, n=n):
            return np.concatenate([y[n:], chain.forward_dynamics(y[:n], y[n:], tau)])

        h = 1e-4
        N = np.column_stack([(8 * (f(y0 + h * e) - f(y0 - h * e)) - (f(y0 + 2 * h * e)
                              - f(y0 - 2 * h * e))) / (12 * h) for e in np.eye(2 * n)])
        np.testing.assert_allclose(A, N, atol=1e-8 * np.abs(A).max())


def test_linearisation_matches_the_model_terms(model):
    """The Jacobian's stiffness and gyroscopic blocks are −D⁻¹K and −D⁻¹G from the L-E terms."""
    omega0 = 40.0
    s = np.tile(model.THESIS_SIGN, 2)  # the L-E terms are the DH chain's: its signs
    J = s[:, None] * linearise(model, omega0) * s
    ref = model.reference
    D = ref.mass_matrix(np.zeros(3))[:2, :2]
    eps = 1e-6
    K = np.array([(ref.gravity_torque(eps * e) - ref.gravity_torque(-eps * e))[:2] / (2 * eps)
                  for e in np.eye(3)[:2]]).T
    h = ref.coriolis_coefficients(np.zeros(3))
    G = np.array([[2 * h[i, m, 2] * omega0 for m in range(2)] for i in range(2)])
    np.testing.assert_allclose(J[3:5, 0:2], -np.linalg.solve(D, K), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(J[3:5, 3:5], -np.linalg.solve(D, G), rtol=1e-6, atol=1e-6)


def test_the_jacobian_is_a_quadratic_in_the_wheel_rate_exactly(model):
    """RobiModel.jacobian evaluates J0 + ω J1 + ω² J2: equal to the textbook linearisation."""
    rng = np.random.default_rng(7)
    s = np.tile(model.THESIS_SIGN, 2)
    for w in rng.uniform(-300, 300, 12):
        direct = s[:, None] * model.reference.linearisation(
            np.zeros(3), np.array([0.0, 0.0, w]), np.zeros(3)) * s
        np.testing.assert_allclose(model.jacobian(w), direct, rtol=0,
                                   atol=1e-12 * np.abs(direct).max())
