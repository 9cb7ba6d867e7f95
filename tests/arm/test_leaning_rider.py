"""A leaning rider in ROBI: the four-joint tree against Pinocchio, energy, the locked hinge."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.arm.linearise import lean_steer_eigenvalues, linearise
from robi.arm.model import RobiModel
from robi.arm.pinocchio_bridge import to_pinocchio
from robi.integrate.checks import SimulationError

pin = pytest.importorskip("pinocchio")

MASS = 70.0


def _leaning(k: float = 400.0, c: float = 0.0, preset: str = "thesis-2006", **rider):
    return RobiModel(robi.load(preset).with_rider(mass=MASS, **rider,
                                                  hinge={"stiffness": k, "damping": c}))


@pytest.fixture(scope="module")
def leaning() -> RobiModel:
    return _leaning()


@pytest.fixture(scope="module")
def rigid() -> RobiModel:
    return RobiModel(robi.load("thesis-2006").with_rider(mass=MASS))


def _close(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    assert np.max(np.abs(a - b)) <= rtol * max(np.max(np.abs(b)), 1.0), (a, b)


@pytest.mark.parametrize("preset", ["thesis-2006", "robi-components"])
def test_the_tree_matches_pinocchio_with_the_rider_leaning(rng, preset):
    model = _leaning(350.0, 25.0, preset)
    pm = to_pinocchio(model.reference)  # the tree, in the chain's signs
    data = pm.createData()
    s = model.sign
    for _ in range(8):
        q, qd = rng.uniform(-1.0, 1.0, 4), rng.normal(0, 3, 4)
        qd[2] = rng.uniform(-60, 60)  # a spinning wheel
        tau = rng.normal(0, 20, 4)
        D = pin.crba(pm, data, s * q).copy()
        D = np.triu(D) + np.triu(D, 1).T
        _close(model.mass_matrix(q), s[:, None] * D * s, 1e-10)
        _close(model.gravity_torque(q), s * pin.computeGeneralizedGravity(pm, data, s * q), 1e-10)
        nle = s * pin.nonLinearEffects(pm, data, s * q, s * qd)
        _close(model.bias(q, qd) + model.gravity_torque(q), nle, 1e-10)
        # the hinge's spring and damper are a joint torque
        springs = np.array([0.0, 0.0, 0.0, -350.0 * q[3] - 25.0 * qd[3]])
        qdd = s * pin.aba(pm, data, s * q, s * qd, s * (tau + springs))
        _close(model.forward_dynamics(q, qd, tau), qdd, 1e-10)
        # and the textbook L-E reference on the same tree
        ref = model.reference
        _close(ref.mass_matrix(s * q), D, 1e-10)


def test_a_locked_hinge_is_the_rigid_rider(rng, leaning, rigid):
    """At φ = φ̇ = 0 the tree's first three equations are the rigid rider's, to round-off."""
    for _ in range(6):
        q3, qd3 = rng.uniform(-1.0, 1.0, 3), rng.normal(0, 5, 3)
        q, qd = np.append(q3, 0.0), np.append(qd3, 0.0)
        _close(leaning.mass_matrix(q)[:3, :3], rigid.mass_matrix(q3), 1e-12)
        _close(leaning.bias(q, qd)[:3], rigid.bias(q3, qd3), 1e-12)
        _close(leaning.gravity_torque(q)[:3], rigid.gravity_torque(q3), 1e-12)
        E1, E0 = leaning.energies(q, qd), rigid.energies(q3, qd3)
        assert E1["total"] == pytest.approx(E0["total"], rel=1e-12)


def test_an_upper_body_of_no_mass_changes_nothing(rng, rigid):
    """Nor does it carry any torque: a spring on it would act on the rear frame alone."""
    whole = robi.load("thesis-2006").with_rider(mass=MASS).rider_mass_properties()
    tiny = {"mass": 1e-9, "com": tuple(whole.com + [0.0, 0.0, 0.3]),
            "inertia": ((1e-12, 0.0, 0.0), (0.0, 1e-12, 0.0), (0.0, 0.0, 1e-12))}
    model = RobiModel(robi.load("thesis-2006").with_rider(
        mass=MASS, hinge={"upper_body": tiny, "hinge_point": tuple(whole.com)}))
    for _ in range(6):
        q, qd = rng.uniform(-1.0, 1.0, 4), rng.normal(0, 5, 4)
        tau = np.append(rng.normal(0, 10, 3), 0.0)
        _close(model.mass_matrix(q)[:3, :3], rigid.mass_matrix(q[:3]), 1e-9)
        h = model.bias(q, qd) + model.gravity_torque(q)
        _close(h[:3], rigid.bias(q[:3], qd[:3]) + rigid.gravity_torque(q[:3]), 1e-9)
        # the bicycle's accelerations, whatever the massless upper body does
        D = model.mass_matrix(q)
        rhs = tau + model.joint_springs(q, qd) - h
        qdd = np.linalg.solve(D, rhs)
        _close(qdd[:3], rigid.forward_dynamics(q[:3], qd[:3], tau[:3]), 1e-6)


def test_energy_with_the_hinge_spring_is_conserved():
    """No damping, no torques: K + P + ½kφ² drifts ≤ 1e-9 (relative) over 10 s.

    ROBI has no ground: the bicycle falls and swings through below it like a pendulum, the
    upper body swinging on its spring, so the run is integrated without the fall event.
    """
    from robi.inputs import compile_inputs
    from robi.integrate import rk

    model = _leaning(400.0, 0.0)
    y0 = model.initial_state(40.0 * model.wheel_radius, lean=0.02)
    y0[3] = 0.05  # the rider leant
    program = compile_inputs(None, names=model.actuators)
    times = np.linspace(0.0, 10.0, 1001)
    status, T, Y, _, stats = rk.run(y0, 10.0, times, 1e-12, 1e-12, math.inf, np.array([1e9]),
                                    rk.LEAN_EVENT, "DOP853", model.dynamics, program.arrays,
                                    10_000_000)
    assert status == 0 and T[-1] == 10.0
    assert np.abs(Y[:, 0]).max() > 2.0  # it fell and swung
    run = model.outputs(T, Y, program, {})
    E = np.asarray(run.total_energy)
    K = np.asarray(run.kinetic_energy_total)
    assert np.asarray(run.spring_energy).max() > 1.0  # the spring takes part (J)
    # relative to the largest kinetic energy (potential energy's zero is a choice)
    assert np.abs(E - E[0]).max() <= 1e-9 * K.max()


def test_work_energy_with_damping_and_torques():
    """dE/dt = τ·q̇ − c φ̇²: the energy's change equals the work done, integrated."""
    from scipy.integrate import cumulative_simpson

    c = 30.0
    model = _leaning(300.0, c)
    torques = {"lean": "2*sin(3*t)", "steer": "0.5*cos(2*t)", "wheel": 1.0,
               "rider_lean": "4*sin(5*t)"}
    run = robi.simulate(model, t_end=2.0, omega0=30.0, lean0=0.02, torques=torques,
                        method="DOP853", rtol=1e-12, atol=1e-12, fall_angle=math.pi,
                        output_dt=0.0005)
    t = np.asarray(run.time)
    rates = np.column_stack([run.lean_rate, run.steer_rate, run.wheel_rate,
                             run.rider_lean_rate])
    power = (np.asarray(run.torque) * rates).sum(1) - c * rates[:, 3] ** 2
    work = cumulative_simpson(power, x=t, initial=0.0)
    E = np.asarray(run.total_energy)
    assert np.abs(work).max() > 1.0  # the inputs did work
    assert np.abs((E - E[0]) - work).max() <= 1e-7 * np.abs(E).max()


@pytest.mark.slow
def test_a_stiff_hinge_gives_back_the_rigid_rider(rigid):
    """k → ∞: the lean/steer eigenvalues to 1e-6; a run to 1e-6 rad."""
    stiff = _leaning(1e10, 0.0)
    speeds = np.array([5.0, 20.0, 40.0, 80.0])
    ev_rigid = lean_steer_eigenvalues(rigid, speeds)
    ev_stiff = lean_steer_eigenvalues(stiff, speeds)
    for row, ref in zip(ev_stiff, ev_rigid, strict=True):
        slow = row[np.argsort(np.abs(row))][:4]  # the hinge's pair is ±i·√(k/I), far away
        slow = slow[np.lexsort((slow.imag, slow.real))]
        np.testing.assert_allclose(slow, ref, rtol=0, atol=1e-6 * max(1.0, np.abs(ref).max()))
    kw = {"t_end": 1.0, "omega0": 40.0, "lean0": 0.05, "method": "DOP853", "rtol": 1e-10,
          "atol": 1e-12, "fall_angle": math.pi}
    a, b = robi.simulate(stiff, **kw), robi.simulate(rigid, **kw)
    assert np.abs(np.asarray(a.lean) - np.asarray(b.lean)).max() <= 1e-6
    assert np.abs(np.asarray(a.steer) - np.asarray(b.steer)).max() <= 1e-6
    assert np.abs(np.asarray(a.rider_lean)).max() <= 1e-6


def test_the_jacobian_with_spring_and_damper_matches_differences():
    model = _leaning(400.0, 30.0)
    for w in (0.0, 25.0, 60.0):
        A, N = linearise(model, w), linearise(model, w, method="numeric")
        np.testing.assert_allclose(A, N, atol=1e-8 * np.abs(A).max())
    A, B = model.linearise(5.0)
    assert A.shape == (6, 6) and B.shape == (6, 4) and not B[:, 2].any()


def test_a_spring_as_a_torque_input_is_the_hinge_spring():
    """The same hinge two ways: k, c in the file, or −k φ − c φ̇ as the rider's torque input."""
    kw = {"t_end": 3.0, "omega0": 35.0, "lean0": 0.03, "rider_lean0": -0.04, "method": "DOP853",
          "rtol": 1e-11, "atol": 1e-12, "fall_angle": math.pi}
    a = robi.simulate(_leaning(250.0, 15.0), **kw)
    b = robi.simulate(_leaning(0.0, 0.0), torques={
        "rider_lean": "-250*rider_lean - 15*rider_lean_rate"}, **kw)
    for name in ("lean", "steer", "rider_lean", "wheel_rate"):
        np.testing.assert_allclose(np.asarray(a[name]), np.asarray(b[name]), rtol=0,
                                   atol=1e-8)


def test_a_leaning_rider_is_said_where_it_is_missing(rigid, leaning):
    with pytest.raises(SimulationError, match="unknown joint.*rider_lean"):
        robi.simulate(rigid, t_end=0.1, omega0=30.0, torques={"rider_lean": 1.0})
    with pytest.raises(SimulationError, match=r"torques\.lean: reads rider_lean, which this "
                                               "model does not have"):
        robi.simulate(rigid, t_end=0.1, omega0=30.0, torques={"lean": "-3*rider_lean"})
    with pytest.raises(SimulationError, match="rider_lean0, rider_lean_rate0: allowed: 0"):
        robi.simulate(rigid, t_end=0.1, omega0=30.0, rider_lean0=0.1)
    with pytest.raises(SimulationError, match="controller: made for a bicycle with no leaning "
                                              "rider"):
        from robi.control import lqr

        robi.simulate(leaning, t_end=0.1, omega0=30.0, controller=lqr(rigid, 10.0))


def test_a_leaning_run_has_its_outputs_with_units(leaning, tmp_path):
    run = robi.simulate(leaning, t_end=0.5, omega0=40.0, lean0=0.01, rider_lean0=0.02,
                        torques={"rider_lean": 3.0})
    assert list(run["joint"]) == ["lean", "steer", "wheel", "rider_lean"]
    assert list(run["link"])[-1] == "upper_body"
    assert run.units("rider_lean") == "rad" and run.units("rider_lean_rate") == "rad/s"
    assert run.units("spring_energy") == "J"
    assert run.attrs["rider_lean0"] == 0.02 and run.attrs["torque_rider_lean"]
    path = tmp_path / "lean.nc"
    run.to_netcdf(path)
    back = robi.read_netcdf(path)
    np.testing.assert_array_equal(np.asarray(back["rider_lean"]), np.asarray(run.rider_lean))


def test_a_hip_torque_that_blows_up_is_named(leaning):
    """The failure says which torque became infinite, the rider's included."""
    run = robi.simulate(leaning, t_end=1.0, omega0=30.0, torques={"rider_lean": "1/(t - t)"})
    assert run.attrs["status"] == -1
    assert "rider_lean = inf N m" in run.attrs["message"]
