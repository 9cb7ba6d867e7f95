"""The nonlinear Whipple bicycle against Basu-Mandal et al. (2007), Moore's parameters
(DynamicistToolKit), the linear benchmark model, conservation laws and independent kinematics."""

from __future__ import annotations

import math

import dtk.bicycle as dtk  # DynamicistToolKit: Basu-Mandal's Table 1 and Moore's conversions
import numpy as np
import pytest

from robi.whipple import LinearWhipple
from robi.whipple import _kernel as K
from robi.whipple.nonlinear import WhippleBicycle
from robi.whipple.simulate import simulate_whipple


@pytest.fixture(scope="module")
def bike() -> WhippleBicycle:
    return WhippleBicycle()


def test_parameters_match_dynamicist_toolkit(bike):
    moore = dtk.benchmark_to_moore(dtk.benchmark_parameters())
    ours = dict(zip(K.PARAMETERS, bike.P, strict=True))
    for name in ("g", "rR", "rF", "d1", "d2", "d3", "l1", "l2", "l3", "l4", "mc", "md", "me", "mf",
                 "Ic11", "Ic22", "Ic33", "Ic31", "Id11", "Id22", "Ie11", "Ie22", "Ie33", "Ie31",
                 "If11", "If22"):
        assert ours[name] == pytest.approx(moore[name.lower()], rel=1e-13, abs=1e-15), name


def _basu_state():
    basu = dtk.basu_table_one_input()
    moore = dtk.basu_to_moore_input(basu, 0.3, math.pi / 10)
    q = np.array([moore[f"q{i}"] for i in range(1, 9)])
    u = np.array([moore[f"u{i}"] for i in range(1, 9)])
    return moore, q, u


def test_basu_mandal_table_one(bike):
    """Basu-Mandal, Chatterjee & Papadopoulos (2007), Table 1: every acceleration to better than
    10 significant digits (measured: about 12)."""
    moore, q, u = _basu_state()
    assert np.all(np.abs(bike.constraint_residuals(q, u)) < 1e-12)
    assert np.allclose(bike.dependent_speeds(q, u[[3, 5, 6]]), u, rtol=0, atol=1e-12)
    ud = bike.accelerations(q, u)
    for i in range(8):
        moore[f"u{i + 1}p"] = ud[i]
    ours = dtk.moore_to_basu(moore, 0.3, math.pi / 10)
    for name, value in dtk.basu_table_one_output().items():
        assert ours[name] == pytest.approx(value, rel=1e-10), name


def test_accelerations_check_their_arguments(bike):
    _, q, u = _basu_state()
    with pytest.raises(ValueError, match="8 entries"):
        bike.accelerations(q[:7], u)
    with pytest.raises(ValueError, match="torques"):
        bike.accelerations(q, u, torques=(1.0, 2.0))


@pytest.mark.parametrize("speed, lean0", [(5.0, 0.05), (3.0, 0.02), (1.5, 0.05)])
def test_energy_is_conserved_without_inputs(bike, speed, lean0):
    ds = simulate_whipple(bike, 10.0, speed, lean0=lean0, rtol=1e-11, atol=1e-11)
    energy = ds["total_energy"]
    assert np.ptp(energy) / abs(energy[0]) < 1e-9
    assert ds.attrs["status"] in (0, 1, 2)  # ran on, fell, or turned the fork to its limit


def test_work_energy_with_torques(bike):
    """ΔE = ∫ (T4 u4 + T6 u6 + T7 u7) dt: the drive torque acts on the wheel's rate relative to
    the rear frame (u6), the steer torque on the steer rate."""
    from scipy.integrate import simpson

    torques = {"lean": "0.5*sin(3*t)", "steer": "0.3*cos(2*t) - 2*steer_rate",
               "wheel": "1 + tanh(5*(t - 1))"}
    ds = simulate_whipple(bike, 4.0, 4.5, lean0=0.02, torques=torques, rtol=1e-11, atol=1e-11,
                          output_dt=1e-3)
    assert ds.attrs["status"] == 0
    T = ds["torque"]
    power = T[:, 0] * ds["lean_rate"] + T[:, 1] * ds["steer_rate"] + T[:, 2] * ds[
        "rear_wheel_rate"]
    t = ds["time"]
    work = simpson(power, x=t)
    delta = ds["total_energy"][-1] - ds["total_energy"][0]
    assert abs(work) > 1.0  # the inputs do real work
    assert delta == pytest.approx(work, rel=1e-8)


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _geometry(q, P):
    """Independent numpy kinematics: (rotation of the rear wheel D, of the front wheel F, rear
    contact, rear wheel centre, front wheel centre, downward unit vector g in the front wheel's
    plane) from plain rotation matrices and Moore's lengths."""
    p = dict(zip(K.PARAMETERS, P, strict=True))
    B = _rz(q[2]) @ _rx(q[3])
    C = B @ _ry(q[4])
    E = C @ _rz(q[6])
    dn = np.array([q[0], q[1], 0.0])
    do = dn - p["rR"] * B[:, 2]
    fo = do + p["d1"] * C[:, 0] + p["d2"] * C[:, 2] + p["d3"] * E[:, 0]
    n3 = np.array([0.0, 0.0, 1.0])
    e2 = E[:, 1]
    g = n3 - (n3 @ e2) * e2
    return C @ _ry(q[5]), E @ _ry(q[7]), dn, do, fo, g / np.linalg.norm(g)


def _omega(R_plus, R_minus, R, eps):
    w = (R_plus - R_minus) / (2 * eps) @ R.T
    return np.array([w[2, 1], w[0, 2], w[1, 0]])


def test_rolling_without_slip_by_independent_kinematics(bike):
    """Along a run with all three inputs, checked with plain rotation matrices and central
    differences (not the generated constraint code): the wheels' material points at the contacts
    are at rest, the front contact is on the ground, the pitch residual is below 1e-10."""
    torques = {"lean": "0.4*sin(2*t)", "steer": "0.2*sin(5*t)", "wheel": 1.0}
    ds = simulate_whipple(bike, 3.0, 4.0, lean0=0.1, steer0=0.05, torques=torques,
                          output_dt=0.05)
    assert ds.attrs["status"] == 0
    assert np.max(np.abs(ds["pitch_residual"])) < 1e-10
    names = ["x_rear", "y_rear", "yaw", "lean", "pitch", "rear_wheel_angle", "steer",
             "front_wheel_angle"]
    rR, rF = bike.params.rR, bike.params.rF
    eps = 1e-6
    moore = np.array([1, 1, 1, 1, 1, -1, 1, -1])  # the wheels turn negatively rolling forward
    for k in range(0, len(ds["time"]), 3):
        q = moore * np.array([ds[n][k] for n in names])
        u = bike.dependent_speeds(q, [ds["lean_rate"][k], -ds["rear_wheel_rate"][k],
                                      ds["steer_rate"][k]])
        D, F, dn, do, fo, g = _geometry(q, bike.P)
        Dp, Fp, dnp, dop, fop, _ = _geometry(q + eps * u, bike.P)
        Dm, Fm, dnm, dom, fom, _ = _geometry(q - eps * u, bike.P)
        v_rear = (dop - dom) / (2 * eps) + np.cross(_omega(Dp, Dm, D, eps), dn - do)
        v_front = (fop - fom) / (2 * eps) + np.cross(_omega(Fp, Fm, F, eps), rF * g)
        assert np.max(np.abs(v_rear)) < 1e-8 * max(1.0, rR)
        assert np.max(np.abs(v_front)) < 1e-8
        assert abs((fo + rF * g)[2]) < 1e-10  # the front contact is on the ground
        assert (dnp - dnm)[0] / (2 * eps) > 3.0  # and the bicycle is moving forward (yaw ≈ 0)


@pytest.mark.parametrize("speed", [1.0, 3.0, 4.6, 6.0, 9.0])
def test_linearisation_equals_the_linear_benchmark_model(bike, speed):
    ours = np.sort_complex(np.linalg.eigvals(bike.state_matrix(speed)))
    ref = np.sort_complex(LinearWhipple(bike.params).eigenvalues(speed))
    assert np.allclose(ours, ref, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("name", ["Browser", "Pista", "robi-components", "thesis-2006+rider"])
def test_the_same_bicycle_in_both_whipple_models(name):
    """Measured bicycles and ROBI bicycles (components, rider) converted to benchmark parameters:
    the nonlinear model linearises to the linear model's eigenvalues at every speed tried."""
    from robi import load
    from robi.whipple.convert import benchmark_from_bicycle
    from robi.whipple.measured import measured_parameters

    if name in ("Browser", "Pista"):
        params = measured_parameters(name)[0]
    else:
        bicycle = load(name.split("+")[0])
        if name.endswith("+rider"):
            bicycle = bicycle.with_rider(mass=50.5)
        params = benchmark_from_bicycle(bicycle).parameters
    nonlinear, linear = WhippleBicycle(params), LinearWhipple(params)
    for speed in (2.0, 5.0, 8.0):
        ours = np.sort_complex(np.linalg.eigvals(nonlinear.state_matrix(speed)))
        ref = np.sort_complex(linear.eigenvalues(speed))
        assert np.allclose(ours, ref, rtol=1e-6, atol=1e-6), (name, speed)


@pytest.mark.parametrize("speed, mode", [(3.0, "weave"), (4.6, "weave"), (6.0, "weave"),
                                         (8.0, "capsize"), (2.0, "capsize")])
def test_small_perturbations_grow_at_the_linear_eigenvalues(bike, speed, mode):
    """Start on one eigenvector of the linear model (amplitude 1e-6 rad), run the nonlinear
    model, fit the roll history: growth rate and weave frequency within 1e-4 relative."""
    from scipy.optimize import least_squares

    lin = LinearWhipple(bike.params)
    A = lin.state_matrix(speed)
    ev, vecs = np.linalg.eig(A)
    if mode == "weave":
        k = [i for i in range(4) if ev[i].imag > 1e-6][0]
    else:
        real = [i for i in range(4) if abs(ev[i].imag) < 1e-9]
        k = max(real, key=lambda i: ev[i].real)  # capsize: the slowest real mode
    lam = ev[k]
    x0 = np.real(vecs[:, k])
    x0 = 1e-6 * x0 / np.max(np.abs(x0[:2]))
    duration = min(4.0, 3.0 / max(abs(lam.real), 0.3))
    ds = simulate_whipple(bike, duration, speed, lean0=x0[0], steer0=x0[1], lean_rate0=x0[2],
                          steer_rate0=x0[3], rtol=1e-12, atol=1e-15, output_dt=0.01)
    t, roll = ds["time"], ds["lean"]
    if mode == "weave":
        def resid(p):
            s, w, a, b = p
            return (np.exp(s * t) * (a * np.cos(w * t) + b * np.sin(w * t)) - roll) * 1e6

        fit = least_squares(resid, [lam.real, lam.imag, x0[0], 0.0], xtol=1e-15, ftol=1e-15)
        assert fit.x[1] == pytest.approx(lam.imag, rel=1e-4)
    else:
        def resid(p):
            s, a = p
            return (a * np.exp(s * t) - roll) * 1e6

        fit = least_squares(resid, [lam.real, x0[0]], xtol=1e-15, ftol=1e-15)
    assert fit.x[0] == pytest.approx(lam.real, rel=1e-4)


def test_exactly_zero_steer_is_no_singularity(bike):
    """Upright, straight, exactly zero steer: finite accelerations, continuous in the steer
    angle, and a run that stays exactly upright."""
    q, u = bike.upright(speed=5.0)
    ud0 = bike.accelerations(q, u)
    assert np.all(np.isfinite(ud0))
    assert np.max(np.abs(ud0)) < 1e-12
    for tiny in (1e-12, -1e-12):
        qs, us = bike.upright(speed=5.0, steer=tiny)
        assert np.max(np.abs(bike.accelerations(qs, us) - ud0)) < 1e-9
    ds = simulate_whipple(bike, 10.0, 5.0)
    assert ds.attrs["status"] == 0
    assert np.all(np.isfinite(ds["lean_acceleration"]))
    assert np.max(np.abs(ds["lean"])) < 1e-14 and np.max(np.abs(ds["steer"])) < 1e-14
    # and a weave run crosses zero steer several times without trouble
    ds = simulate_whipple(bike, 10.0, 5.0, steer_rate0=0.5)
    crossings = np.count_nonzero(np.diff(np.sign(ds["steer"])) != 0)
    assert crossings >= 4 and ds.attrs["status"] == 0


def test_below_the_weave_speed_it_falls_and_above_it_recovers(bike):
    slow = simulate_whipple(bike, 10.0, 2.0, lean0=0.05)
    assert slow.attrs["status"] == 1 and abs(slow["lean"][-1]) == pytest.approx(1.0)
    weaving = simulate_whipple(bike, 10.0, 3.5, lean0=0.05)  # weave unstable
    assert np.max(np.abs(weaving["lean"][-100:])) > 3 * 0.05
    fast = simulate_whipple(bike, 10.0, 5.0, lean0=0.05)
    assert fast.attrs["status"] == 0 and abs(fast["lean"][-1]) < 0.01


def test_bad_inputs_are_refused_by_name(bike):
    from robi.arm.simulate import SimulationError

    with pytest.raises(SimulationError, match="unknown input"):
        simulate_whipple(bike, 1.0, 5.0, torques={"pedal": 1.0})
    with pytest.raises(SimulationError, match="torques.steer"):
        simulate_whipple(bike, 1.0, 5.0, torques={"steer": "import os"})
    with pytest.raises(SimulationError, match="lean0"):
        simulate_whipple(bike, 1.0, 5.0, lean0=2.0)
    with pytest.raises(SimulationError, match="method = 'Euler'"):
        simulate_whipple(bike, 1.0, 5.0, method="Euler")


def test_the_old_words_still_run_for_one_release_with_a_warning(bike):
    new = simulate_whipple(bike, 0.5, 4.0, lean0=0.05, torques={"lean": 0.3, "wheel": 1.0})
    with pytest.warns(FutureWarning, match="'roll0' is now 'lean0'"):
        old = simulate_whipple(bike, 0.5, 4.0, roll0=0.05, torques={"lean": 0.3, "wheel": 1.0})
    np.testing.assert_array_equal(old.lean, new.lean)
    with pytest.warns(FutureWarning) as said:
        old = simulate_whipple(bike, 0.5, 4.0, lean0=0.05, torques={"roll": 0.3, "drive": 1.0})
    assert sorted(str(w.message).split(":")[1].split("(")[0].strip() for w in said) == [
        "'drive' is now 'wheel'", "'roll' is now 'lean'"]
    np.testing.assert_array_equal(old.speed, new.speed)
    assert list(new.coords["actuator"][1]) == ["lean", "steer", "wheel"]
    with pytest.raises(TypeError, match="'yaw0'"):
        simulate_whipple(bike, 0.5, 4.0, yaw0=0.1)


@pytest.mark.parametrize("method", ["Radau", "LSODA"])
def test_scipys_implicit_methods_run_the_same_right_hand_side(bike, method):
    """engine 'scipy': solve_ivp on the compiled right-hand side, its events the model's;
    the same motion as the compiled DOP853 to the tolerances, and the steer limit still ends
    a run that reaches it (the second event: status 2)."""
    kw = {"t_end": 3.0, "speed": 4.0, "lean0": 0.05, "torques": {"steer": "0.2*sin(3*t)"}}
    ref = simulate_whipple(bike, method="DOP853", rtol=1e-11, atol=1e-11, **kw)
    run = simulate_whipple(bike, method=method, rtol=1e-10, atol=1e-10, **kw)
    assert run.attrs["engine"] == "scipy" and ref.attrs["engine"] == "compiled"
    np.testing.assert_allclose(run.lean, ref.lean, atol=1e-6)
    np.testing.assert_allclose(run.x_front, ref.x_front, atol=1e-6)
    limited = simulate_whipple(bike, 3.0, 4.0, torques={"steer": 20.0}, method=method,
                               steer_limit=0.5)
    assert limited.attrs["status"] == 2 and abs(limited.steer[-1]) == pytest.approx(0.5, 1e-6)


@pytest.mark.slow
def test_generated_whipple_kernel_is_current():
    from robi._codegen.whipple import OUTPUT as WHIPPLE_OUTPUT
    from robi._codegen.whipple import generate_source

    assert WHIPPLE_OUTPUT.read_text(encoding="utf-8") == generate_source(), (
        "src/robi/whipple/_kernel.py is stale: run `python -m robi._codegen`")
