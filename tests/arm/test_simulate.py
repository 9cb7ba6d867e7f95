"""Simulation: conservation laws, the thesis' regimes, solver agreement, outputs and files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import simpson

import robi
from robi.arm.simulate import SimulationError


def _sign_changes(x: np.ndarray) -> int:
    s = np.sign(x[np.abs(x) > 1e-12])
    return int(np.sum(s[1:] != s[:-1]))


def test_energy_is_conserved_without_torques(model):
    ds = robi.simulate(model, 10.0, 100.0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert ds.attrs["status"] == 0 and float(ds.time[-1]) == 10.0
    E = ds.total_energy
    assert np.max(np.abs(E - E[0])) / abs(E[0]) <= 1e-9
    # and it is not trivially constant: energy flows between K and P, six orders above the drift
    assert np.ptp(ds.potential_energy_total) > 0.1


def test_energy_is_conserved_through_a_fall(model):
    ds = robi.simulate(model, 10.0, 100.0, lean0=0.02, method="DOP853", rtol=1e-12, atol=1e-12)
    assert ds.attrs["status"] == 1
    E = ds.total_energy
    assert np.ptp(ds.potential_energy_total) > 150.0  # it fell: PE became KE
    assert np.max(np.abs(E - E[0])) / abs(E[0]) <= 1e-9


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_work_energy_theorem_with_torques(model, method):
    torques = {"lean": robi.Sine(amplitude=0.5, frequency=0.7, phase=0.2),
               "steer": "-0.4*steer - 0.05*steer_rate + 0.1*cos(3*t)",
               "wheel": robi.Ramp(start=0.5, slope=0.2, end=2.5)}
    ds = robi.simulate(model, 3.0, 60.0, lean0=0.005, torques=torques, method=method,
                       rtol=1e-11, atol=1e-11, output_dt=5e-4)
    assert ds.attrs["status"] == 0
    power = (ds.torque * np.column_stack([ds.lean_rate, ds.steer_rate, ds.wheel_rate])
             ).sum(axis=1)
    work = simpson(power, x=ds.time)
    dE = float(ds.total_energy[-1] - ds.total_energy[0])
    assert abs(work) > 1.0  # the torques do real work
    assert dE == pytest.approx(work, rel=1e-6)


@pytest.mark.parametrize(
    ("omega0", "fall_time", "sign_changes", "omega_end"),
    [(10, 1.58, 0, 6.4), (20, 1.86, 0, 15.9), (30, 2.88, 2, 26.0), (40, 4.09, 4, 35.9),
     (60, 6.43, 12, 55.8), (100, 10.78, 42, 95.8)],
)
def test_falls_as_in_the_spec_reproduction(model, omega0, fall_time, sign_changes, omega_end):
    """robi-model.md §9: time to |χ| = 1.2 rad, lean-rate sign changes, final ω."""
    ds = robi.simulate(model, 20.0, omega0, method="DOP853", rtol=1e-10, atol=1e-10,
                       fall_angle=1.2, output_dt=0.002)
    assert ds.attrs["status"] == 1
    assert ds.attrs["t_event"] == pytest.approx(fall_time, abs=0.006)
    assert abs(float(ds.lean[-1])) == pytest.approx(1.2, abs=1e-9)
    assert _sign_changes(ds.lean_rate) == sign_changes
    assert float(ds.wheel_rate[-1]) == pytest.approx(omega_end, abs=0.06)


@pytest.mark.parametrize("omega0", [10, 20])
def test_slow_runs_fall_without_oscillating(model, omega0):
    ds = robi.simulate(model, 20.0, omega0)
    assert ds.attrs["status"] == 1
    assert _sign_changes(ds.lean_rate[1:]) == 0


@pytest.mark.parametrize("omega0", [40, 60])
def test_fast_runs_oscillate_before_falling(model, omega0):
    ds = robi.simulate(model, 20.0, omega0)
    assert ds.attrs["status"] == 1
    assert _sign_changes(ds.lean_rate) >= 3


@pytest.mark.slow
def test_all_methods_and_engines_agree(model):
    kw = dict(t_end=2.0, omega0=40.0, lean0=0.02, steer_rate0=0.1, rtol=1e-10, atol=1e-10,
              torques={"steer": "0.05*sin(t)"})
    ref = robi.simulate(model, method="DOP853", **kw)
    for method in ["RK45", "RK23", "Radau", "LSODA"]:
        ds = robi.simulate(model, method=method, **kw)
        np.testing.assert_allclose(ds.lean, ref.lean, atol=5e-7, err_msg=method)
    for engine in ["scipy", "reference"]:
        ds = robi.simulate(model, method="DOP853", engine=engine, **kw)
        np.testing.assert_allclose(ds.lean, ref.lean, atol=1e-8, err_msg=engine)
        np.testing.assert_allclose(ds.steer_rate, ref.steer_rate, atol=1e-8, err_msg=engine)


def test_compiled_integrator_takes_scipys_steps(model):
    """Same tableau, error norm and controller: the same number of function evaluations."""
    from scipy.integrate import solve_ivp

    ds = robi.simulate(model, 1.5, 40.0, lean0=0.01, method="RK45", rtol=1e-8, atol=1e-8)

    def f(t, y):
        return np.concatenate([y[3:], model.forward_dynamics(y[:3], y[3:], np.zeros(3))])

    sol = solve_ivp(f, (0, 1.5), [0.01, 0, 0, 0, 0, 40.0], method="RK45", rtol=1e-8, atol=1e-8)
    assert ds.attrs["nfev"] == sol.nfev
    np.testing.assert_allclose(ds.lean[-1], sol.y[0, -1], rtol=1e-10)


def test_dataset_holds_every_output_with_units(model):
    ds = robi.simulate(model, 1.0, 40.0, torques={"lean": 0.5})
    for name in ["lean", "steer", "wheel_rate", "lean_rate", "steer_rate", "speed", "torque",
                 "inertial", "gravity", "coriolis", "kinetic_energy", "potential_energy",
                 "kinetic_energy_total", "potential_energy_total", "total_energy"]:
        assert name in ds, name
        assert ds.units(name) and ds.variables[name][2]["long_name"]
    assert ds.units("time") == "s"
    np.testing.assert_allclose(ds.speed, 0.355 * ds.wheel_rate)
    np.testing.assert_array_equal(ds.torque[:, list(ds.joint).index("lean")], 0.5)
    for key in ["bicycle_toml", "method", "rtol", "atol", "robi_version", "status", "message"]:
        assert key in ds.attrs
    assert robi.Bicycle.from_toml(ds.attrs["bicycle_toml"]) == model.bicycle


def test_terms_add_up_to_the_torque(model):
    ds = robi.simulate(model, 2.0, 50.0, torques={"steer": "0.3*sin(2*t)", "wheel": 0.1})
    total = ds.inertial + ds.gravity + ds.coriolis
    np.testing.assert_allclose(total, ds.torque, atol=1e-10)
    k = 57
    chain = model.to_chain  # the textbook chain runs in the thesis' DH signs
    q = chain([ds.lean[k], ds.steer[k], ds.wheel_angle[k]])
    qd = chain([ds.lean_rate[k], ds.steer_rate[k], ds.wheel_rate[k]])
    qdd = chain([ds.lean_acceleration[k], ds.steer_acceleration[k], ds.wheel_acceleration[k]])
    ref = model.reference
    np.testing.assert_allclose(chain(ds.inertial[k]), ref.mass_matrix(q) @ qdd, atol=1e-9)
    np.testing.assert_allclose(chain(ds.gravity[k]), ref.gravity_torque(q), atol=1e-10)
    np.testing.assert_allclose(chain(ds.coriolis[k]), ref.bias(q, qd), atol=1e-10)


def test_fall_event_ends_the_run_at_the_fall_angle(model):
    ds = robi.simulate(model, 10.0, 10.0, fall_angle=math.radians(45))
    assert ds.attrs["status"] == 1 and "fell" in ds.attrs["message"]
    assert abs(float(ds.lean[-1])) == pytest.approx(math.radians(45), abs=1e-9)
    assert float(ds.time[-1]) == pytest.approx(ds.attrs["t_event"])
    assert np.all(np.abs(ds.lean[:-1]) < math.radians(45))


def test_initial_conditions_are_the_first_sample(model):
    ds = robi.simulate(model, 0.5, 25.0, lean0=0.1, steer0=-0.2, lean_rate0=0.3, steer_rate0=0.4)
    first = ds.to_dataset().isel(time=0)
    assert (float(first.lean), float(first.steer), float(first.lean_rate),
            float(first.steer_rate), float(first.wheel_rate)) == (0.1, -0.2, 0.3, 0.4, 25.0)


def test_netcdf_and_csv_round_trip(model, tmp_path):
    ds = robi.simulate(model, 1.0, 40.0, torques={"steer": "step:time=0.5,value=0.2"})
    robi.to_netcdf(ds, tmp_path / "run.nc")
    back = xr.open_dataset(tmp_path / "run.nc", engine="h5netcdf")
    xr.testing.assert_allclose(back.load(), ds.to_dataset())
    assert back.lean.attrs["units"] == "rad"
    robi.to_csv(ds, tmp_path / "run.csv")
    header = (tmp_path / "run.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]" and "torque_steer [N m]" in header
    table = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, header.index("steer [rad]")], ds.steer, rtol=1e-11)


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_a_nan_torque_fails_the_run_instead_of_hanging(model, method):
    ds = robi.simulate(model, 1.0, 40.0, torques={"lean": "sqrt(-1 - t)"}, method=method)
    assert ds.attrs["status"] == -1
    assert ds.attrs["message"] == ("A torque became not a number at t = 0 s (lean = nan N m), "
                                   "so the integration stopped there.")


def test_a_failed_run_says_why_and_when(model):
    from robi.control import make_controller
    from robi.simulation import simulate

    ds = robi.simulate(model, 1.0, 40.0, torques={"steer": "1/0"})
    assert ds.attrs["message"].startswith("A torque became infinite at t = 0 s (steer = inf")
    ds = robi.simulate(model, 5.0, 40.0, max_steps=20)
    t = float(ds.time[-1])
    assert 0 < t < 5 and ds.attrs["message"] == (
        f"The step limit of 20 steps was reached at t = {t:.6g} s (raise max_steps, or loosen "
        "rtol and atol).")
    ctrl = make_controller("lqr", model, 5.0)
    ds = simulate(model, 2.0, 5.0, torques={"lean": "1/0"}, controller=ctrl)
    assert ds.attrs["status"] == -1
    assert ds.attrs["message"].startswith("A torque became infinite at t = 0 s (lean = inf")


def test_t_eval_is_respected(model):
    ds = robi.simulate(model, 1.0, 40.0, t_eval=[0.0, 0.25, 0.5, 1.0])
    np.testing.assert_array_equal(ds.time, [0.0, 0.25, 0.5, 1.0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"t_end": -1.0}, "t_end = -1.0"), ({"t_end": float("nan")}, "t_end = nan"),
     ({"omega0": "fast"}, "omega0 = 'fast': must be a number"),
     ({"method": "Euler"}, "method = 'Euler': allowed: RK45"),
     ({"rtol": 0.0}, "rtol = 0.0"), ({"fall_angle": 4.0}, "fall_angle = 4.0"),
     ({"engine": "gpu"}, "engine = 'gpu'"),
     ({"torques": {"lean": "import os"}}, "torques.lean: expression"),
     ({"output_dt": 1e-9}, "at most"),
     ({"t_eval": [0.5, 0.2]}, "strictly increasing"),
     ({"method": "Radau", "engine": "compiled"}, "use engine='scipy'"),
     ({"max_step": "big"}, "max_step = 'big'"), ({"max_step": -1.0}, "max_step = -1.0"),
     ({"max_steps": 0}, "max_steps = 0")],
)
def test_bad_requests_are_refused_by_name(model, kwargs, message):
    args = {"t_end": 1.0, "omega0": 10.0, **kwargs}
    with pytest.raises(SimulationError, match=message.replace("(", "\\(")):
        robi.simulate(model, **args)


@pytest.mark.parametrize("method", ["RK23", "RK45", "DOP853"])
def test_dense_output_and_fall_time_equal_scipys(model, method):
    """Same steps as solve_ivp, so the samples at t_eval (its continuous extension) and the
    located fall time agree to round-off."""
    from scipy.integrate import solve_ivp

    times = np.linspace(0.0, 3.0, 301)
    ds = robi.simulate(model, 3.0, 30.0, lean0=0.01, method=method, rtol=1e-8, atol=1e-8,
                       t_eval=times, fall_angle=0.5)

    def f(t, y):
        return np.concatenate([y[3:], model.forward_dynamics(y[:3], y[3:], np.zeros(3))])

    def fall(t, y):
        return abs(y[0]) - 0.5

    fall.terminal = True
    sol = solve_ivp(f, (0, 3.0), [0.01, 0, 0, 0, 0, 30.0], method=method, rtol=1e-8, atol=1e-8,
                    t_eval=times, events=fall)
    assert ds.attrs["status"] == sol.status == 1
    assert ds.attrs["t_event"] == pytest.approx(sol.t_events[0][0], abs=1e-9)
    n = sol.t.size
    np.testing.assert_allclose(ds.time[:n], sol.t)
    np.testing.assert_allclose(ds.lean[:n], sol.y[0], atol=1e-10)
    np.testing.assert_allclose(ds.steer_rate[:n], sol.y[4], atol=1e-9)


def test_too_many_steps_fail_the_run(model):
    ds = robi.simulate(model, 10.0, 40.0, max_steps=5)
    assert ds.attrs["status"] == -1


def test_a_run_and_its_dataset_write_the_same_files(model, tmp_path):
    arrays = robi.simulate(model, 1.0, 40.0, torques={"lean": 0.2})
    ds = arrays.to_dataset()
    xr.testing.assert_identical(ds, robi.simulate(model, 1.0, 40.0,
                                                  torques={"lean": 0.2}).to_dataset())
    robi.to_netcdf(arrays, tmp_path / "a.nc")
    robi.to_netcdf(ds, tmp_path / "b.nc")
    a = xr.open_dataset(tmp_path / "a.nc", engine="h5netcdf").load()
    b = xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf").load()
    xr.testing.assert_identical(a, b)
    back = robi.read_netcdf(tmp_path / "a.nc")  # without xarray
    assert set(back.variables) == set(arrays.variables) and set(back.attrs) == set(a.attrs)
    assert back.attrs["bicycle_toml"] == arrays.attrs["bicycle_toml"]
    np.testing.assert_array_equal(back.coriolis, arrays.coriolis)
    robi.to_csv(arrays, tmp_path / "a.csv")
    robi.to_csv(ds, tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()


def test_progress_reports_and_cancels():
    from robi import RobiModel, load, simulate

    model = RobiModel(load("thesis-2006"))
    whole = simulate(model, 10.0, 60.0, method="DOP853", rtol=1e-10, atol=1e-10)
    seen: list[float] = []
    pieces = simulate(model, 10.0, 60.0, method="DOP853", rtol=1e-10, atol=1e-10,
                      progress=seen.append)
    assert seen == sorted(seen) and 0 < seen[0] < seen[-1] < whole.attrs["t_event"]
    assert np.array_equal(pieces["time"][:-1], whole["time"][:-1])
    assert pieces.attrs["t_event"] == pytest.approx(whole.attrs["t_event"], abs=1e-7)
    assert np.max(np.abs(pieces["lean"][:-1] - whole["lean"][:-1])) < 1e-7
    cancelled = simulate(model, 10.0, 60.0, progress=lambda t: t < 2.0)
    assert cancelled.attrs["status"] == -2 and cancelled.attrs["message"] == "Cancelled."
    assert cancelled["time"][-1] == pytest.approx(2.0)
