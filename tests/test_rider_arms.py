"""The leaning rider's arms (issue 15, item 2): a spring–damper from each shoulder to its grip,
in both models.

ROBI's arms come from its tree's transforms and twists (:mod:`robi.arm.rhs`), the Whipple
bicycle's from the Kane kernel's points and their Jacobians, and its linear model's from a hand
derivation (:mod:`robi.whipple.linear`): they are held to each other, to the bicycle file's
points, to numerical linearisations and to conservation of energy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.arm.linearise import linearise
from robi.arm.model import RobiModel
from robi.bicycle import BicycleError
from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.whipple.model import WhippleModel
from robi.whipple.simulate import simulate_whipple


def _bike(k_arm: float = 3000.0, c_arm: float = 0.0, k: float = 300.0, c: float = 0.0,
          preset: str = "robi-components"):
    return robi.load(preset).with_rider(mass=70.0, hinge={
        "stiffness": k, "damping": c, "arms": {"stiffness": k_arm, "damping": c_arm}})


@pytest.fixture(scope="module")
def bike():
    return _bike()


def test_both_models_put_the_arms_where_the_file_does(bike):
    shoulder, grip = bike.rider_arm_points()
    rest = float(np.linalg.norm(shoulder - grip))
    assert 0.3 < rest < 1.2 and shoulder[1] < 0 and grip[1] < 0  # the right arm (y left)
    robi_lengths = RobiModel(bike).arm_torques(np.zeros(8))[1][0]
    whipple = WhippleModel.from_bicycle(bike)
    np.testing.assert_allclose(robi_lengths, [rest, rest], rtol=1e-13)
    np.testing.assert_allclose(whipple.arm_lengths(whipple.configuration()), [rest, rest],
                               rtol=1e-13)


def test_the_arms_stretch_alike_in_both_models(bike):
    """∂L/∂(steer, rider lean) at rest: ROBI's tree twists against the Whipple bicycle's hand
    derivation; the bicycle's roll turns shoulders and grips together and stretches nothing."""
    a_robi = RobiModel(bike).arm_lengthening()  # (lean, steer, wheel, rider lean)
    a_whip = WhippleModel.from_bicycle(bike).linear.arm_lengthening  # (φ, δ, φ_r)
    np.testing.assert_allclose(a_robi[:, [1, 3]], a_whip[:, 1:], rtol=1e-12, atol=1e-15)
    assert np.abs(a_robi[:, [0, 2]]).max() < 1e-15 and np.abs(a_whip[:, 0]).max() < 1e-15
    # the two arms stretch oppositely, by steer and by the rider's lean alike
    assert a_robi[0, 1] == pytest.approx(-a_robi[1, 1]) and abs(a_robi[0, 1]) > 0.05
    assert a_robi[0, 3] == pytest.approx(-a_robi[1, 3]) and abs(a_robi[0, 3]) > 0.05


@pytest.mark.parametrize("c_arm", [0.0, 80.0])
def test_the_linear_models_have_the_arms(bike, c_arm):
    """Whipple: the 3×3 model with k aᵀa and c aᵀa against the Kane model's numerical
    linearisation; ROBI: its exact Jacobian against differences (both to 1e-8)."""
    b = _bike(c_arm=c_arm, c=10.0)
    whipple = WhippleModel.from_bicycle(b)
    for v in (1.0, 4.0, 7.0):
        A_lin, A_num = whipple.linear.state_matrix(v), whipple.state_matrix(v)
        np.testing.assert_allclose(A_lin, A_num, rtol=0, atol=1e-8 * np.abs(A_lin).max())
    plain = WhippleModel.from_bicycle(b.with_rider(**{**b.rider.model_dump(exclude_none=True),
                                                      "hinge": {"stiffness": 300.0,
                                                                "damping": 10.0}}))
    assert plain.linear.hinge[0][1, 2] == 0.0  # no arms: no spring between steer and lean
    assert whipple.linear.hinge[0][1, 2] != 0.0 and whipple.linear.hinge[0][1, 1] > 0.0
    model = RobiModel(b)
    for w in (0.0, 30.0):
        A, N = linearise(model, w), linearise(model, w, method="numeric")
        np.testing.assert_allclose(A, N, rtol=0, atol=1e-8 * np.abs(A).max())


def test_energy_with_the_arms_is_conserved(bike):
    """No damping, no torques, 10 s: kinetic + potential + the hinge's and the arms' springs
    drift ≤ 1e-9 of the kinetic energy, in both models."""
    whipple = simulate_whipple(WhippleModel.from_bicycle(bike), t_end=10.0, speed=5.0,
                               lean0=0.05, rider_lean0=0.05, rtol=1e-12, atol=1e-12)
    E, K = np.asarray(whipple.total_energy), np.asarray(whipple.kinetic_energy)
    stretch = np.asarray(whipple.arm_length_right) - bike_rest(bike)
    assert np.abs(stretch).max() > 1e-3  # the arms do stretch
    assert np.abs(E - E[0]).max() <= 1e-9 * K.max()
    model = RobiModel(bike)
    y0 = model.initial_state(40.0 * model.wheel_radius, lean=0.02)
    y0[3] = 0.05
    program = compile_inputs(None, names=model.actuators)
    status, T, Y, _, _ = rk.run(y0, 10.0, np.linspace(0.0, 10.0, 1001), 1e-12, 1e-12, math.inf,
                                np.array([1e9]), rk.LEAN_EVENT, "DOP853", model.dynamics,
                                program.arrays, 10_000_000)
    assert status == 0
    run = model.outputs(T, Y, program, {})
    E, K = np.asarray(run.total_energy), np.asarray(run.kinetic_energy_total)
    assert np.abs(np.asarray(run.arm_length_left) - bike_rest(bike)).max() > 1e-3
    assert np.abs(E - E[0]).max() <= 1e-9 * K.max()


def bike_rest(bike) -> float:
    shoulder, grip = bike.rider_arm_points()
    return float(np.linalg.norm(shoulder - grip))


def test_damped_arms_only_take_energy_away(bike):
    run = simulate_whipple(WhippleModel.from_bicycle(_bike(c_arm=100.0)), t_end=3.0,
                           speed=5.0, lean0=0.05, rider_lean0=0.1, rtol=1e-11, atol=1e-11)
    E = np.asarray(run.total_energy)
    assert np.all(np.diff(E) <= 1e-9 * np.abs(E).max()) and E[0] - E[-1] > 0.1


def test_slack_arms_are_no_arms():
    """Arms of no stiffness and no damping change nothing, in either model."""
    none = robi.load("robi-components").with_rider(mass=70.0, hinge={"stiffness": 300.0})
    slack = _bike(0.0, 0.0)
    kw = {"t_end": 2.0, "speed": 4.0, "lean0": 0.05, "rider_lean0": 0.05}
    a = simulate_whipple(WhippleModel.from_bicycle(slack), **kw)
    b = simulate_whipple(WhippleModel.from_bicycle(none), **kw)
    np.testing.assert_array_equal(np.asarray(a.lean), np.asarray(b.lean))
    a = robi.simulate(RobiModel(slack), t_end=1.0, omega0=30.0, lean0=0.05, rider_lean0=0.05)
    b = robi.simulate(RobiModel(none), t_end=1.0, omega0=30.0, lean0=0.05, rider_lean0=0.05)
    np.testing.assert_allclose(np.asarray(a.lean), np.asarray(b.lean), rtol=0, atol=1e-12)


def test_where_the_arms_cannot_be_placed_it_says_so():
    with pytest.raises(BicycleError, match=r"rider\.hinge\.arms\.grip: needed for a bicycle "
                                           "without a frame"):
        _bike(preset="thesis-2006").rider_arm_points()
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={
        "stiffness": 300.0, "arms": {"grip": (0.8, -0.25, 1.0)}})
    assert bike.rider_arm_points()[1][2] == 1.0
    with pytest.raises(BicycleError, match="must be off the mid-plane"):
        robi.load("thesis-2006").with_rider(mass=70.0, hinge={
            "stiffness": 300.0, "arms": {"grip": (0.8, 0.0, 1.0)}}).rider_arm_points()
    with pytest.raises(BicycleError, match=r"rider\.hinge\.arms\.stiffness"):
        _bike(k_arm=-1.0)
