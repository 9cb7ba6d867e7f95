"""The ROBI model against the check values of robi-model.md §7 (α = 20°) and its structure."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.arm.model import robi_dh_table

Q1 = np.array([0.2, -0.3, 0.7])
QD1 = np.array([0.5, -1.0, 30.0])


class _ThesisSigns:
    """The model seen in the spec's sign convention (its check values are the thesis' DH chain's:
    steer positive to the left), converting at that edge; the model itself has steer positive
    to the right."""

    def __init__(self, model: robi.RobiModel) -> None:
        self.model, self.s = model, model.THESIS_SIGN

    def mass_matrix(self, q):
        return self.s[:, None] * self.model.mass_matrix(self.s * q) * self.s

    def gravity_torque(self, q):
        return self.s * self.model.gravity_torque(self.s * q)

    def bias(self, q, qd):
        return self.s * self.model.bias(self.s * q, self.s * qd)

    def energies(self, q, qd):
        return self.model.energies(self.s * q, self.s * qd)


def test_dh_table_follows_the_spec(model):
    R, alpha = 0.355, math.radians(20)
    expected = [
        [-math.pi / 2, 1.02 + R * math.tan(alpha), 0, -(math.pi / 2 + alpha)],
        [math.pi / 2, R / math.cos(alpha), 0, math.pi / 2],
        [0, 0, 0, 0],
    ]
    np.testing.assert_allclose(model.dh, expected, atol=1e-15)
    np.testing.assert_array_equal(model.gravity, [-9.81, 0, 0])
    assert model.link_mass.shape == (3,) and model.link_com.shape == (3, 3)
    assert model.link_inertia.shape == (3, 3, 3)


def test_transform_of_link1_has_the_spec_signs(model):
    chi, a = 0.3, math.radians(20)
    A = model.reference.transforms(np.array([chi, 0, 0]))[1]
    s, c, sa, ca = math.sin(chi), math.cos(chi), math.sin(a), math.cos(a)
    expected = [[s, -sa * c, ca * c, 0], [-c, -sa * s, ca * s, 0], [0, -ca, -sa, 1.02 + 0.355 *
                                                                     math.tan(a)], [0, 0, 0, 1]]
    np.testing.assert_allclose(A, expected, atol=1e-14)


def test_front_wheel_centre_is_at_wheel_height_one_wheelbase_ahead(model):
    T = model.reference.transforms(np.zeros(3))
    np.testing.assert_allclose(T[3][:3, 3], [0.355, 0.0, 1.02], atol=1e-12)


@pytest.mark.parametrize(("alpha", "offset"), [(0.35, 0.0), (0.3, 0.045), (0.25, -0.03)])
def test_fork_offset_keeps_the_axle_in_place_and_sets_the_trail(alpha, offset):
    from robi.arm.chain import DHChain

    R, w = 0.34, 1.05
    dh = robi_dh_table(R, w, alpha, fork_offset=offset)
    chain = DHChain(dh, np.ones(3), np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1)),
                    np.array([-9.81, 0, 0]))
    T = chain.transforms(np.zeros(3))
    np.testing.assert_allclose(T[3][:3, 3], [R, 0.0, w], atol=1e-12)  # (up, right, forward)
    steer_ground = T[1][:3, 3]
    trail = steer_ground[2] - w
    assert trail == pytest.approx((R * math.sin(alpha) - offset) / math.cos(alpha), abs=1e-12)
    # the axle lies `offset` ahead of the steer axis, perpendicular to it
    axis = T[1][:3, 2]
    rel = T[3][:3, 3] - steer_ground
    perp = rel - (rel @ axis) * axis
    assert np.linalg.norm(perp) == pytest.approx(abs(offset), abs=1e-12)
    if offset:
        assert np.sign(perp[2]) == np.sign(offset)  # ahead (z0 is forward)


@pytest.mark.parametrize("path", ["fast", "reference"])
def test_check_values_at_upright(model, path):
    m = _ThesisSigns(model) if path == "fast" else model.reference
    D = m.mass_matrix(np.zeros(3))
    np.testing.assert_allclose(
        D, [[10.19073, -0.00147, 0], [-0.00147, 0.16160, 0], [0, 0, 0.2527]], atol=6e-6)
    np.testing.assert_allclose(m.gravity_torque(np.zeros(3)), [-1.12339, 0, 0], atol=6e-6)


def test_coriolis_coefficients_at_upright(model):
    h = model.reference.coriolis_coefficients(np.zeros(3))
    v = 0.11873
    assert 0.2527 * math.cos(math.radians(20)) / 2 == pytest.approx(v, abs=1e-5)
    for (i, k, m), sign in {(0, 1, 2): -1, (0, 2, 1): -1, (1, 0, 2): 1, (1, 2, 0): 1,
                            (2, 0, 1): -1, (2, 1, 0): -1}.items():
        assert h[i, k, m] == pytest.approx(sign * v, abs=6e-6)
    mask = np.ones_like(h, bool)
    for idx in [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]:
        mask[idx] = False
    assert np.max(np.abs(h[mask])) < 1e-12


def test_gravity_stiffness_at_upright(model):
    eps = 1e-6
    m = _ThesisSigns(model)
    K = np.array([(m.gravity_torque(eps * e) - m.gravity_torque(-eps * e))[:2] / (2 * eps)
                  for e in np.eye(3)[:2]]).T
    np.testing.assert_allclose(K, [[-156.27, -0.5024], [-0.5024, 0.1718]], atol=6e-3)
    assert np.linalg.det(K) == pytest.approx(-27.1, abs=0.06)


@pytest.mark.parametrize("path", ["fast", "reference"])
def test_check_values_at_a_general_state(model, path):
    m = _ThesisSigns(model) if path == "fast" else model.reference
    np.testing.assert_allclose(
        m.mass_matrix(Q1),
        [[10.20043, -0.00388, 0.07017], [-0.00388, 0.1616, 0], [0.07017, 0, 0.2527]], atol=6e-6)
    np.testing.assert_allclose(m.gravity_torque(Q1), [-32.00306, -0.14513, 0], atol=6e-6)
    np.testing.assert_allclose(m.bias(Q1, QD1), [6.85302, 3.41069, 0.11343], atol=6e-6)


def test_check_energies(model):
    e = _ThesisSigns(model).energies(Q1, QD1)
    assert e["kinetic_total"] == pytest.approx(116.1254, abs=6e-5)
    assert e["potential_total"] == pytest.approx(152.9688, abs=6e-5)
    e0 = model.energies(np.zeros(3), np.array([0, 0, 10.0]))
    assert e0["kinetic_total"] == pytest.approx(12.635, abs=6e-4)
    assert e0["potential_total"] == pytest.approx(156.270, abs=6e-4)
    # COM heights of the spec: rear 0.5725 m, front part 0.7514 m, wheel 0.355 m
    heights = e0["potential"] / (model.link_mass * 9.81)
    np.testing.assert_allclose(heights, [0.5725, 0.7514, 0.355], atol=6e-5)
    assert e["total"] == pytest.approx(e["kinetic_total"] + e["potential_total"])


def test_mass_matrix_is_symmetric_positive_definite(model, rng):
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 3)
        D = model.mass_matrix(q)
        np.testing.assert_allclose(D, D.T, atol=1e-14)
        assert np.linalg.eigvalsh(D)[0] > 0


def test_wheel_angle_is_cyclic_and_wheelbase_has_no_effect(bicycle, model, rng):
    data = bicycle.model_dump()
    data["geometry"]["wheelbase"] = 1.60
    other = robi.RobiModel(robi.Bicycle.model_validate(data))
    for _ in range(20):
        q, qd = rng.uniform(-1, 1, 3), rng.normal(0, 5, 3)
        q2 = q + np.array([0, 0, rng.uniform(-3, 3)])
        for a, b in [(model.mass_matrix(q), model.mass_matrix(q2)),
                     (model.bias(q, qd), model.bias(q2, qd)),
                     (model.gravity_torque(q), other.gravity_torque(q)),
                     (model.bias(q, qd), other.bias(q, qd)),
                     (model.mass_matrix(q), other.mass_matrix(q))]:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_fast_path_and_reference_agree_on_the_bicycle(model, rng):
    for _ in range(50):
        q, qd, tau = rng.uniform(-2, 2, 3), rng.normal(0, 5, 3), rng.normal(0, 5, 3)
        chain = model.to_chain  # the reference chain's (thesis DH) signs
        np.testing.assert_allclose(chain(model.forward_dynamics(chain(q), chain(qd), chain(tau))),
                                   model.reference.forward_dynamics(q, qd, tau), rtol=1e-10,
                                   atol=1e-10)


def test_the_model_steers_right_where_the_thesis_chain_steers_left(model, rng):
    """One sign convention: the model's steer (and its rate, torque and acceleration) is the
    DH chain's with the opposite sign; lean and wheel agree."""
    q, qd, tau = rng.uniform(-1, 1, 3), rng.normal(0, 3, 3), rng.normal(0, 3, 3)
    flip = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(model.forward_dynamics(q, qd, tau),
                               flip * model.reference.forward_dynamics(flip * q, flip * qd,
                                                                       flip * tau), atol=1e-10)
    assert not np.allclose(model.forward_dynamics(q, qd, tau),
                           model.reference.forward_dynamics(q, qd, tau), atol=1e-6)


def test_dh_table_function_matches_model(model):
    geo = model.bicycle.geometry
    np.testing.assert_array_equal(
        robi_dh_table(geo.wheel_radius, geo.wheelbase, geo.steer_axis_tilt), model.dh)


def test_describe_reports_upright_terms(model):
    text = model.describe()
    assert "10.19073" in text and "-1.12339" in text and "rear_part" in text
