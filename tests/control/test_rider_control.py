"""Controllers for a bicycle whose rider leans (issue 15, item 7): the rider's hip torque as an
actuator, hands-free balance, and the sampled loop's plumbing for four torques and seven
measured states — each test can fail (the uncontrolled bicycle falls)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.control import Controller, closed_loop_eigenvalues, lqr, pid
from robi.control.controller import RIDER_STATE
from robi.integrate.checks import SimulationError
from robi.models import model_of
from robi.simulation import simulate, simulate_controlled

THREE_DEG = math.radians(3.0)


def _bike(k: float = 400.0, c: float = 20.0):
    return robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": k, "damping": c})


@pytest.fixture(scope="module")
def whipple():
    return model_of(_bike(), "whipple")


def test_a_leaning_riders_controller_is_4_by_7():
    ctrl = Controller(np.zeros((4, 7)))
    assert ctrl.leaning and ctrl.actuators == 4 and len(RIDER_STATE) == 7
    assert ctrl.limits.shape == (4,) and ctrl.noise.shape == (7,) and ctrl.reference.shape == (7,)
    assert ctrl.with_sensors(delay=2).noise.shape == (7,)
    with pytest.raises(ValueError, match=r"gains: allowed: .*\(4, 7\).*got shape \(4, 5\)"):
        Controller(np.zeros((4, 5)))
    with pytest.raises(ValueError, match=r"limits = .*allowed: 4 numbers"):
        Controller(np.zeros((4, 7)), limits=(1.0, 1.0, 1.0))
    K = pid(30.0, 5.0, actuator="rider_lean").gains[0]
    assert K.shape == (4, 7) and K[3, 0] == -30.0 and K[3, 2] == -5.0 and not K[:3].any()


def test_hands_free_lqr_balances_the_whipple_bicycle_with_the_hip_alone(whipple):
    """At 4 m/s (outside the self-stable range of this bicycle and rider): the closed loop of
    the hip torque alone is stable, computed here from the linear model's own matrices, and the
    nonlinear bicycle recovers from 3° with neither steer nor lean torque."""
    v = 4.0
    ctrl = lqr(whipple, v, actuators=("rider_lean",))
    K = ctrl.gain_at(v)
    assert np.count_nonzero(K[:3]) == 0 and np.count_nonzero(K[3]) > 0
    M, C1, K0, K2 = whipple.linear.matrices
    Kh, Ch = whipple.linear.hinge
    g = whipple.params.g
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-Minv @ (g * K0 + v * v * K2 + Kh), -Minv @ (v * C1 + Ch)]])
    B = np.vstack([np.zeros((3, 1)), Minv[:, 2:3]])  # the hip torque drives the third equation
    Kx = K[3, [0, 1, 5, 2, 3, 6]][None]
    Acl = np.block([[A - B @ Kx, -B * K[3, 4]], [np.eye(1, 6), np.zeros((1, 1))]])
    if not K[3, 4]:  # no lean integral in the design: no seventh state
        Acl = Acl[:6, :6]
    ours = np.sort_complex(closed_loop_eigenvalues(whipple, ctrl, v))
    np.testing.assert_allclose(ours, np.sort_complex(np.linalg.eigvals(Acl)), atol=1e-9)
    assert np.linalg.eigvals(A).real.max() > 0 > ours.real.max()  # unstable, then balanced
    run = simulate_controlled(whipple, ctrl, 8.0, v, lean0=THREE_DEG, output_dt=0.01)
    assert run.attrs["status"] == 0
    lean = np.abs(np.asarray(run.lean))
    assert lean[np.asarray(run.time) > 6.0].max() < math.radians(0.5)
    u = np.asarray(run.control_torque)
    assert not u[:, :3].any() and np.abs(u[:, 3]).max() > 1.0
    assert np.abs(np.asarray(run.rider_lean)).max() > 0.01  # the rider did lean
    free = simulate(whipple, 8.0, v, lean0=THREE_DEG)
    assert free.attrs["status"] == 1 or np.abs(free.lean[-1]) > math.radians(3.0)


def test_an_idle_controller_is_the_open_loop_run(whipple):
    """Four zero torques every 2 ms, seven sensors read: the same run as without a controller,
    the rider's start included."""
    kw = {"lean0": 0.03, "output_dt": 0.01}
    off = simulate_controlled(whipple, Controller(np.zeros((4, 7))), 2.0, 5.0,
                              further={"rider_lean": 0.05}, rtol=1e-10, atol=1e-10, **kw)
    ref = simulate(whipple, 2.0, 5.0, rtol=1e-10, atol=1e-10, start={"rider_lean": 0.05}, **kw)
    for name in ("lean", "steer", "rider_lean", "speed"):
        np.testing.assert_allclose(np.asarray(off[name]), np.asarray(ref[name]), rtol=0,
                                   atol=1e-7, err_msg=name)
    assert off.attrs["rider_lean0"] == 0.05


@pytest.mark.parametrize("kind", ["whipple", "robi"])
def test_feedback_on_the_riders_lean_is_a_stiffer_hinge(kind):
    """u_hip = −300 φ_r − 15 φ̇_r sampled every 0.1 ms ≈ the hinge with k + 300 and c + 15: the
    sensors' rider lean and rate, and the fourth torque slot, are the right ones."""
    ctrl = Controller(np.zeros((4, 7)), period=1e-4)
    K = ctrl.gains.copy()
    K[0, 3, 5], K[0, 3, 6] = 300.0, 15.0
    ctrl = Controller(K, period=1e-4)
    a = simulate_controlled(model_of(_bike(100.0, 5.0), kind), ctrl, 1.0, 3.0, lean0=0.02,
                            further={"rider_lean": 0.1}, output_dt=0.01)
    b = simulate(model_of(_bike(400.0, 20.0), kind), 1.0, 3.0, lean0=0.02,
                 start={"rider_lean": 0.1}, output_dt=0.01)
    assert np.abs(np.asarray(a.rider_lean) - np.asarray(b.rider_lean)).max() < 2e-3
    assert np.abs(np.asarray(a.lean) - np.asarray(b.lean)).max() < 2e-3
    far = simulate(model_of(_bike(100.0, 5.0), kind), 1.0, 3.0, lean0=0.02,
                   start={"rider_lean": 0.1}, output_dt=0.01)
    assert np.abs(np.asarray(far.rider_lean) - np.asarray(b.rider_lean)).max() > 2e-2


def test_what_does_not_fit_is_said(whipple):
    rigid = model_of(robi.load("thesis-2006").with_rider(mass=70.0), "whipple")
    with pytest.raises(ValueError, match="rider_lean needs a leaning rider"):
        lqr(rigid, 4.0, actuators=("rider_lean",))
    with pytest.raises(SimulationError, match="controller: made for a bicycle with a leaning "
                                              "rider .4 actuators.; this whipple model has none"):
        simulate_controlled(rigid, pid(1.0, actuator="rider_lean"), 0.1, 4.0)
    with pytest.raises(SimulationError, match="made for a bicycle with no leaning rider"):
        simulate_controlled(whipple, lqr(rigid, 4.0), 0.1, 4.0)
    with pytest.raises(ValueError, match=r"Q = \(1.0, 1.0, 1.0, 1.0\): allowed: 6 weights"):
        lqr(whipple, 4.0, Q=(1.0, 1.0, 1.0, 1.0))
