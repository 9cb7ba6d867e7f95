"""The Whipple bicycle with a leaning rider (issue 15, item 4): a ninth coordinate, the upper body
on a hip hinge.

The references are independent of each other: the nonlinear model comes from a Kane derivation
in sympy (:mod:`robi._codegen.whipple`), the 3×3 linear model from a hand derivation
(:mod:`robi.whipple.linear`'s docstring); the rigid-rider limit is the benchmark model, itself
held to Meijaard et al. (2007); and the conservation laws hold the rest.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

import robi
from robi.bicycle import BicycleError
from robi.integrate.checks import SimulationError
from robi.whipple import LinearWhipple
from robi.whipple.convert import benchmark_from_bicycle
from robi.whipple.linear import UpperBodyParameters, benchmark_parameters, lower_body
from robi.whipple.model import WhippleModel
from robi.whipple.nonlinear import WhippleBicycle
from robi.whipple.simulate import simulate_whipple

#: an upper body inside the benchmark's rear body B (85 kg at x 0.3, z −0.9 m)
UPPER = {"mU": 40.0, "xU": 0.35, "zU": -1.0, "IUxx": 2.5, "IUyy": 3.0, "IUzz": 1.0,
         "IUxz": 0.5, "zh": -0.8}


def _upper(k: float = 0.0, c: float = 0.0, **over) -> UpperBodyParameters:
    return UpperBodyParameters(**{**UPPER, **over, "k": k, "c": c})


def _thesis_rider(k: float, c: float) -> WhippleModel:
    return WhippleModel.from_bicycle(robi.load("thesis-2006").with_rider(
        mass=70.0, hinge={"stiffness": k, "damping": c}))


@pytest.fixture(scope="module")
def benchmark() -> WhippleModel:
    return WhippleModel()


def _slow(ev: np.ndarray, n: int = 4) -> np.ndarray:
    """The n eigenvalues nearest zero, sorted as LinearWhipple sorts them."""
    slow = ev[np.argsort(np.abs(ev))][:n]
    return slow[np.lexsort((slow.imag, slow.real))]


@pytest.mark.parametrize("k, c", [(0.0, 0.0), (300.0, 0.0), (400.0, 25.0)])
def test_the_linear_model_is_the_nonlinear_models_linearisation(k, c):
    """Hand-derived 3×3 M, C1, K0, K2 (+ hinge) against central differences of the Kane model:
    eigenvalues to 1e-8 (measured: about 1e-10)."""
    for bike in (WhippleBicycle(rider=_upper(k, c)), _thesis_rider(k, c)):
        lin = LinearWhipple(bike.params, bike.rider)
        for v in (0.5, 2.0, 4.5, 6.0, 9.0):
            A_num, A_lin = bike.state_matrix(v), lin.state_matrix(v)
            assert A_lin.shape == (6, 6)
            np.testing.assert_allclose(A_lin, A_num, rtol=0, atol=1e-8 * np.abs(A_lin).max())
            ev_num = np.sort_complex(np.linalg.eigvals(A_num))
            ev_lin = np.sort_complex(np.linalg.eigvals(A_lin))
            np.testing.assert_allclose(ev_lin, ev_num, rtol=0, atol=1e-8)


def test_the_third_row_and_column_are_the_derived_ones():
    """Two entries a slip of sign would change, by hand: K0_rr = m_U (z_U − z_h), M_rr = I_Uxx
    + m_U (z_U − z_h)²; and the bicycle's 2×2 block is Meijaard's with U in B."""
    u = _upper()
    M, C1, K0, K2 = LinearWhipple(benchmark_parameters(), u).matrices
    assert K0[2, 2] == pytest.approx(40.0 * (-1.0 + 0.8))
    assert M[2, 2] == pytest.approx(2.5 + 40.0 * 0.2**2)
    rigid = LinearWhipple(benchmark_parameters()).matrices
    for big, small in zip((M, C1, K0, K2), rigid, strict=True):
        np.testing.assert_array_equal(big[:2, :2], small)
        assert big[0, 2] == big[2, 0] or big is C1 or big is K2


@pytest.mark.slow
def test_a_stiff_hinge_gives_back_the_rigid_rider(benchmark):
    """k = 1e10 N m/rad: the four slow eigenvalues are the benchmark's (to 1e-6), linear and
    nonlinear; a 1 s run is the rigid bicycle's to 1e-6 rad."""
    stiff = WhippleModel(rider=_upper(1e10))
    speeds = np.linspace(0.5, 10.0, 20)
    ref = LinearWhipple(benchmark_parameters()).eigenvalues(speeds)
    for row, want in zip(stiff.linear.eigenvalues(speeds), ref, strict=True):
        np.testing.assert_allclose(_slow(row), want, rtol=0, atol=1e-6)
    for v in (2.0, 5.0):
        ev = np.linalg.eigvals(stiff.state_matrix(v, h=1e-8))
        np.testing.assert_allclose(_slow(ev), LinearWhipple(benchmark_parameters())
                                   .eigenvalues(v), rtol=0, atol=1e-5)
    kw = {"t_end": 1.0, "speed": 4.0, "lean0": 0.05, "steer_rate0": 0.3, "rtol": 1e-11,
          "atol": 1e-12}
    a, b = simulate_whipple(stiff, **kw), simulate_whipple(benchmark, **kw)
    for name in ("lean", "steer", "yaw", "x_rear", "y_rear"):
        assert np.abs(np.asarray(a[name]) - np.asarray(b[name])).max() <= 1e-6, name
    assert np.abs(np.asarray(a.rider_lean)).max() <= 1e-6


def test_an_upper_body_of_no_mass_changes_nothing(benchmark):
    """A (nearly) massless upper body, carrying no torque: the bicycle's accelerations are the
    rigid rider's, whatever the upper body does."""
    rng = np.random.default_rng(7)
    tiny = WhippleBicycle(rider=_upper(mU=1e-9, IUxx=1e-12, IUyy=1e-12, IUzz=1e-12, IUxz=0.0))
    for _ in range(6):
        roll, steer = rng.uniform(-0.4, 0.4, 2)
        rates = rng.normal(0.0, 1.0, 3)
        q8, u8 = benchmark.upright(rng.uniform(1.0, 8.0), roll, steer, rates[0], rates[1])
        q = np.append(q8, rng.uniform(-1.0, 1.0))
        u = tiny.dependent_speeds(q, [u8[3], u8[5], u8[6], rates[2]])
        torques = rng.normal(0.0, 5.0, 3)
        ud = tiny.accelerations(q, u, np.append(torques, 0.0))
        ref = benchmark.accelerations(q8, u8, torques)
        np.testing.assert_allclose(ud[:8], ref, rtol=1e-6, atol=1e-6)


def test_energy_with_the_hinge_spring_is_conserved():
    """No damping, no torques: kinetic + gravitational + ½ k q9² drifts ≤ 1e-9 (relative to the
    kinetic energy) over 10 s, the upper body swinging on its spring."""
    model = WhippleModel(rider=_upper(300.0), hip_range=math.pi)  # free to swing past 35°
    run = simulate_whipple(model, t_end=10.0, speed=5.0, lean0=0.05, rider_lean0=0.08,
                           rtol=1e-12, atol=1e-12, output_dt=0.01)
    assert run.attrs["status"] == 0
    E, K = np.asarray(run.total_energy), np.asarray(run.kinetic_energy)
    assert np.asarray(run.spring_energy).max() > 0.5  # the spring takes part (J)
    assert np.abs(np.asarray(run.rider_lean)).max() > 0.05
    assert np.abs(E - E[0]).max() <= 1e-9 * K.max()


def test_work_energy_with_damping_and_torques():
    """dE/dt = τ·(rates) − c u9²: the energy's change equals the work done, integrated."""
    c = 25.0
    model = WhippleModel(rider=_upper(350.0, c))
    torques = {"lean": "0.5*sin(3*t)", "steer": "0.3*cos(2*t)", "wheel": 1.5,
               "rider_lean": "4*sin(5*t)"}
    run = simulate_whipple(model, t_end=3.0, speed=5.0, lean0=0.02, torques=torques,
                           rtol=1e-12, atol=1e-12, output_dt=0.0005)
    assert run.attrs["status"] == 0
    t = np.asarray(run.time)
    rates = np.column_stack([run.lean_rate, run.steer_rate, run.wheel_rate,
                             run.rider_lean_rate])
    power = (np.asarray(run.torque) * rates).sum(1) - c * rates[:, 3] ** 2
    work = cumulative_simpson(power, x=t, initial=0.0)
    E = np.asarray(run.total_energy)
    assert np.abs(work).max() > 1.0  # the inputs did work (J)
    assert np.abs((E - E[0]) - work).max() <= 1e-7 * np.abs(E).max()


def test_a_spring_as_a_torque_input_is_the_hinge_spring():
    """The same hinge two ways: k, c in the parameters, or −k q9 − c u9 as the rider's torque."""
    kw = {"t_end": 3.0, "speed": 4.5, "lean0": 0.03, "rider_lean0": -0.04, "rtol": 1e-11,
          "atol": 1e-12}
    a = simulate_whipple(WhippleModel(rider=_upper(250.0, 15.0)), **kw)
    b = simulate_whipple(WhippleModel(rider=_upper()), torques={
        "rider_lean": "-250*rider_lean - 15*rider_lean_rate"}, **kw)
    for name in ("lean", "steer", "rider_lean", "speed"):
        np.testing.assert_allclose(np.asarray(a[name]), np.asarray(b[name]), rtol=0,
                                   atol=1e-8)


def test_from_a_bicycle_file_the_locked_hinge_is_the_rigid_bicycle():
    """A ROBI bicycle with a hinged rider: B is the whole rear body (the rider locked in it), the
    upper body the bicycle's own split, and B − U its rear frame with the lower body."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 300.0})
    conv = benchmark_from_bicycle(bike)
    rigid = benchmark_from_bicycle(robi.load("thesis-2006").with_rider(mass=70.0))
    assert conv.parameters == rigid.parameters
    _, upper = bike.rider_halves()
    u = conv.rider
    assert (u.mU, u.xU, u.zU) == pytest.approx((upper.mass, upper.com[0], -upper.com[2]))
    assert u.zh == pytest.approx(-bike.rider_hinge_frame()[0][2]) and u.k == 300.0
    mass, _, _, inertia = lower_body(conv.parameters, u)
    assert mass == pytest.approx(conv.parameters.mB - upper.mass)
    assert np.all(np.linalg.eigvalsh(inertia) > 0)


def test_a_leaning_run_has_its_outputs_with_units(tmp_path):
    model = _thesis_rider(400.0, 20.0)
    assert model.actuators[-1] == "rider_lean" and model.state[7] == "rider_lean"
    run = simulate_whipple(model, t_end=1.0, speed=4.0, lean0=0.02, rider_lean0=0.05,
                           torques={"rider_lean": "-2*rider_lean"})
    assert run.rider_lean[0] == pytest.approx(0.05)
    assert list(run.coords["actuator"][1]) == ["lean", "steer", "wheel", "rider_lean"]
    for name, unit in (("rider_lean", "rad"), ("rider_lean_rate", "rad/s"),
                       ("rider_lean_acceleration", "rad/s^2"), ("spring_energy", "J"),
                       ("z_upper_body", "m")):
        assert run.units(name) == unit, name
    assert np.asarray(run.z_upper_body).max() < -1.0  # above the ground (z down)
    run.to_netcdf(tmp_path / "lean.nc")
    A, B = model.linearise(4.0)
    assert A.shape == (6, 6) and B.shape == (6, 4) and not B[:, 2].any()


def test_a_leaning_rider_is_said_where_it_is_missing(benchmark):
    with pytest.raises(SimulationError, match="rider_lean0, rider_lean_rate0: allowed: 0"):
        simulate_whipple(benchmark, t_end=0.1, speed=4.0, rider_lean0=0.1)
    with pytest.raises(SimulationError, match=r"unknown input\(s\) \['rider_lean'\]"):
        simulate_whipple(benchmark, t_end=0.1, speed=4.0, torques={"rider_lean": 1.0})
    with pytest.raises(ValueError, match="9 entries"):
        WhippleBicycle(rider=_upper()).accelerations(np.zeros(8), np.zeros(8))


def test_an_upper_body_heavier_than_the_rear_body_is_refused():
    with pytest.raises(BicycleError, match=r"rider\.mU = 90\.0 kg: allowed: less than the rear "
                                           r"body's mB = 85\.0 kg"):
        WhippleModel(rider=_upper(mU=90.0))
    with pytest.raises(BicycleError, match="would not be a physical body: a principal moment"):
        WhippleModel(rider=_upper(IUxx=9.0))
    assert math.isfinite(WhippleModel(rider=_upper()).linear.matrices[0][2, 2])


def test_the_self_stable_range_with_a_leaning_rider():
    """A stiff hinge gives back the rigid rider's weave and capsize speeds; a free, undamped one
    is an inverted pendulum on the rear frame: stable at no speed."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0)
    rigid = LinearWhipple(benchmark_from_bicycle(bike).parameters)

    def linear(k: float, c: float) -> LinearWhipple:
        conv = benchmark_from_bicycle(bike.with_rider(mass=70.0, hinge={"stiffness": k,
                                                                        "damping": c}))
        return LinearWhipple(conv.parameters, conv.rider)

    stiff = linear(1e10, 20.0)
    assert stiff.stable_speed_range == pytest.approx(
        (rigid.weave_speed, rigid.capsize_speed), abs=1e-6)
    assert all(math.isnan(v) for v in linear(0.0, 0.0).stable_speed_range)
    low, high = linear(100.0, 20.0).stable_speed_range
    for v in (low + 0.01, high - 0.01):
        assert np.linalg.eigvals(linear(100.0, 20.0).state_matrix(v)).real.max() < 0
    for v in (low - 0.01, high + 0.01):
        assert np.linalg.eigvals(linear(100.0, 20.0).state_matrix(v)).real.max() > 0


def test_the_modes_are_named_the_riders_by_its_eigenvector():
    """The rider's own mode is the one that moves the rider's lean most; the others are named
    as the bicycle's: with a stiff hinge, exactly the rigid bicycle's names and values."""
    from robi.whipple.linear import label_modes

    stiff = LinearWhipple(benchmark_parameters(), _upper(1e10))
    rigid = LinearWhipple(benchmark_parameters())
    for v in (2.0, 5.0, 9.0):
        names, ev = stiff.mode_names(v), stiff.eigenvalues(v)
        assert names.count("rider") == 2 and sorted(set(names) - {"rider"}) == [
            "capsize", "castering", "weave"]
        rider = ev[[i for i, n in enumerate(names) if n == "rider"]]
        assert np.abs(rider.imag).min() > 1e3  # the stiff hinge's fast oscillation
        want = label_modes(rigid.eigenvalues(v))[0]
        for name in ("castering", "capsize"):
            assert ev[names.index(name)] == pytest.approx(want[name], abs=1e-6)
    soft = _thesis_rider(400.0, 20.0).linear
    names = soft.mode_names(10.0)
    assert names.count("rider") == 2 and names.count("weave") == 2


@pytest.mark.parametrize("rider", [False, True])
def test_projected_equations_equal_the_lagrange_multiplier_form(rider):
    """The compiled core solves the constraints by blocks and the projected equations
    (Bᵀ M B) u̇_i = Bᵀ (f − M w) by Cholesky; the same kernel's M, f, A and Ȧu solved in
    numpy the other way, as one system with the constraint forces, [[M, Aᵀ], [A, 0]]
    [u̇; λ] = [f; −Ȧu], must give the same speeds and accelerations, at yaws round the
    circle, large roll and steer, and a leaning rider's own lean."""
    from robi.whipple import _kernel as K

    bike = WhippleBicycle(rider=_upper(k=30.0, c=5.0)) if rider else WhippleBicycle()
    n = bike.n
    rng = np.random.default_rng(7)
    worst_u = worst_ud = 0.0
    for _ in range(60):
        q = bike.configuration(rng.uniform(-1.2, 1.2), rng.uniform(-1.3, 1.3),
                               yaw=rng.uniform(-math.pi, math.pi), rider_lean=0.3)
        ui = rng.normal(scale=[2.0, 10.0, 3.0, 1.0][:n - 5])
        torques = rng.normal(size=4)
        u = bike.dependent_speeds(q, ui)
        ud = bike.accelerations(q, u, torques=torques[:n - 5])
        A, M, f, b = np.zeros((5, n)), np.zeros((n, n)), np.zeros(n), np.zeros(5)
        K.constraint_matrix(q, bike.P, A[:, :8])
        K.constraint_rate(q, u, bike.P, b)
        if rider:  # the hinge's spring and damper, which accelerations() adds to T9
            torques[3] -= 30.0 * q[8] + 5.0 * u[8]
        (K.mass_forcing_rider if rider else K.mass_forcing)(q, u, torques, bike.P, M, f)
        ref_u = np.zeros(n)
        ind = [3, 5, 6, 8][:n - 5]
        dep = [0, 1, 2, 4, 7]
        ref_u[ind] = ui
        ref_u[dep] = -np.linalg.solve(A[:, dep], A[:, ind] @ ui)
        kkt = np.block([[M, A.T], [A, np.zeros((5, 5))]])
        ref_ud = np.linalg.solve(kkt, np.concatenate([f, -b]))[:n]
        worst_u = max(worst_u, np.max(np.abs(u - ref_u)) / np.max(np.abs(ref_u)))
        worst_ud = max(worst_ud, np.max(np.abs(ud - ref_ud)) / np.max(np.abs(ref_ud)))
    assert worst_u < 1e-14
    assert worst_ud < 1e-12
