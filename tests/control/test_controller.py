"""Controllers on ROBI and the Whipple bicycle: LQR, PID, gain scheduling, speed hold, limits,
sensors and disturbances — each test can fail (the uncontrolled bicycle falls)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robi import load
from robi.control import Controller, closed_loop_eigenvalues, gain_scheduled, lqr, pid
from robi.models import model_of
from robi.simulation import simulate_controlled

TEN_DEG = math.radians(10.0)
HALF_DEG = math.radians(0.5)


@pytest.fixture(scope="module")
def bike():
    return load("robi-components")


@pytest.mark.parametrize("model, rider", [("robi", False), ("robi", True), ("whipple", False),
                                          ("whipple", True)])
def test_lqr_closed_loop_eigenvalues_are_stable_at_the_design_speed(bike, model, rider):
    plant = model_of(bike.with_rider(mass=50.5) if rider else bike, model)
    speed = 2.5
    A, _ = plant.linearise(speed)
    assert np.linalg.eigvals(A).real.max() > 0  # unstable without control
    ev = closed_loop_eigenvalues(plant, lqr(plant, speed), speed)
    assert ev.real.max() < -0.1


def _recovers(ds) -> bool:
    t, lean = np.asarray(ds["time"]), np.asarray(ds["lean"])
    return ds.attrs["status"] == 0 and np.max(np.abs(lean[t >= 5.0])) <= HALF_DEG


@pytest.mark.parametrize("model, speeds", [("robi", (2.0, 5.0, 8.0)),
                                           ("whipple", (1.5, 2.5, 3.0))])
@pytest.mark.slow
def test_from_ten_degrees_it_returns_within_half_a_degree_in_five_seconds(bike, model, speeds):
    plant = model_of(bike, model)
    for v in speeds:
        controlled = simulate_controlled(plant, lqr(plant, v), 6.0, v, lean0=TEN_DEG)
        assert _recovers(controlled), (model, v)
        off = simulate_controlled(plant, None, 6.0, v, lean0=TEN_DEG)
        assert off.attrs["status"] in (1, 2), (model, v)  # the same start falls


def test_saturation_and_rate_limits_hold_at_every_sample(bike):
    plant = model_of(bike, "whipple")
    ctrl = lqr(plant, 2.5).with_limits(limits=(1e9, 8.0, 1e9), rate_limits=(1e9, 200.0, 1e9))
    ds = simulate_controlled(plant, ctrl, 6.0, 2.5, lean0=TEN_DEG, output_dt=ctrl.period)
    u = np.asarray(ds["control_torque"])[:, 1]
    assert np.max(np.abs(u)) <= 8.0 + 1e-12
    assert np.max(np.abs(u)) == pytest.approx(8.0)  # it did saturate
    assert np.max(np.abs(np.diff(u))) <= 200.0 * ctrl.period + 1e-9
    assert _recovers(ds)
    unlimited = simulate_controlled(plant, lqr(plant, 2.5), 1.0, 2.5, lean0=TEN_DEG)
    assert np.max(np.abs(np.asarray(unlimited["control_torque"])[:, 1])) > 8.0


def test_pid_steer_into_the_fall_and_lean_torque_pd(bike):
    whipple = model_of(bike, "whipple")
    # steer into the fall: positive lean (right) → steer right, i.e. positive steer torque
    ctrl = pid(kp=40.0, kd=20.0, actuator="steer")
    ds = simulate_controlled(whipple, ctrl, 6.0, 2.5, lean0=TEN_DEG)
    assert _recovers(ds)
    wrong = simulate_controlled(whipple, pid(kp=-40.0, kd=-20.0), 6.0, 2.5, lean0=TEN_DEG)
    assert wrong.attrs["status"] in (1, 2)
    robi = model_of(bike, "robi")
    ds = simulate_controlled(robi, pid(kp=-2000.0, kd=-300.0, ki=-3000.0, actuator="lean"),
                             6.0, 5.0, lean0=TEN_DEG)
    assert _recovers(ds)


def test_gain_schedule_covers_a_speed_range(bike):
    plant = model_of(bike, "whipple")
    ctrl = gain_scheduled(plant, [1.0, 2.0, 3.0, 4.0, 6.0])
    assert ctrl.gain_at(2.5) == pytest.approx(0.5 * (ctrl.gains[1] + ctrl.gains[2]))
    for v in (1.2, 2.7, 5.0):
        assert closed_loop_eigenvalues(plant, ctrl, v).real.max() < 0, v
        assert _recovers(simulate_controlled(plant, ctrl, 6.0, v, lean0=TEN_DEG)), v


def test_speed_hold(bike):
    plant = model_of(bike, "whipple")
    ctrl = lqr(plant, 4.0).with_speed_hold(5.0, kp=20.0, ki=10.0)
    ds = simulate_controlled(plant, ctrl, 10.0, 4.0, lean0=0.02)
    assert ds["speed"][-1] == pytest.approx(5.0, rel=0.01)
    assert np.max(np.asarray(ds["control_torque"])[:, 2]) > 1.0  # the drive pushed forward
    robi = model_of(bike, "robi")
    hold = lqr(robi, 5.0).with_speed_hold(5.0, kp=5.0, ki=5.0)
    brake = {"wheel": -0.3}
    held = simulate_controlled(robi, hold, 10.0, 5.0, disturbances=brake)
    free = simulate_controlled(robi, lqr(robi, 5.0), 10.0, 5.0, disturbances=brake)
    assert held["speed"][-1] == pytest.approx(5.0, rel=0.01)
    assert free["speed"][-1] < 4.5  # the brake slows it without the hold


def test_a_lateral_push_and_a_steer_kick_are_recovered(bike):
    for model, v, dist in (("robi", 5.0, {"lean": "pulse:amplitude=150,period=100,width=0.2,"
                                                   "start=1"}),
                           ("whipple", 2.5, {"lean": "pulse:amplitude=80,period=100,width=0.1,"
                                                     "start=1",
                                             "steer": "pulse:amplitude=5,period=100,width=0.1,"
                                                      "start=3"})):
        plant = model_of(bike, model)
        ds = simulate_controlled(plant, lqr(plant, v), 9.0, v, disturbances=dist)
        lean = np.abs(np.asarray(ds["lean"]))
        t = np.asarray(ds["time"])
        assert lean[(t > 1) & (t < 3)].max() > math.radians(1.0)  # the push did push
        assert ds.attrs["status"] == 0 and lean[t >= 8.0].max() < HALF_DEG, model
        assert np.max(np.abs(np.asarray(ds["disturbance_torque"])[:, 0])) == pytest.approx(
            dist["lean"] and float(dist["lean"].split("=")[1].split(",")[0]))


def test_sensor_noise_is_seeded_and_delay_is_tolerated(bike):
    plant = model_of(bike, "whipple")
    base = lqr(plant, 2.5)
    a = simulate_controlled(plant, base.with_sensors((1e-3, 1e-3, 1e-2, 1e-2, 0.0), delay=5,
                                                     seed=1), 6.0, 2.5, lean0=TEN_DEG)
    b = simulate_controlled(plant, base.with_sensors((1e-3, 1e-3, 1e-2, 1e-2, 0.0), delay=5,
                                                     seed=1), 6.0, 2.5, lean0=TEN_DEG)
    c = simulate_controlled(plant, base.with_sensors((1e-3, 1e-3, 1e-2, 1e-2, 0.0), delay=5,
                                                     seed=2), 6.0, 2.5, lean0=TEN_DEG)
    assert np.array_equal(a["lean"], b["lean"]) and not np.array_equal(a["lean"], c["lean"])
    assert _recovers(a)
    late = simulate_controlled(plant, base.with_sensors(delay=150), 6.0, 2.5, lean0=TEN_DEG)
    assert not _recovers(late)  # 0.3 s of delay is too much: the delay is real


def test_a_step_in_the_rider_position(bike):
    rider = bike.with_rider(mass=50.5)
    plant = model_of(rider, "robi")
    ctrl = lqr(plant, 5.0)
    still = simulate_controlled(plant, ctrl, 6.0, 5.0)
    moved = simulate_controlled(plant, ctrl, 6.0, 5.0, rider_shift=(1.0, (0.0, 0.05, 0.0)))
    t = np.asarray(moved["time"])
    dev = np.abs(np.asarray(moved["lean"]) - np.asarray(still["lean"]))
    assert dev[t < 1.0].max() < 1e-12 and dev[(t > 1) & (t < 3)].max() > 1e-4
    assert moved.attrs["status"] == 0 and abs(moved["lean"][-1]) < HALF_DEG  # the integral
    with pytest.raises(Exception, match="no rider"):
        simulate_controlled(model_of(bike, "robi"), ctrl, 1.0, 5.0, rider_shift=(0.5, (0, 0.1, 0)))


def test_bad_controllers_are_refused_by_name():
    with pytest.raises(ValueError, match="gains"):
        Controller(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="limits"):
        Controller(np.zeros((3, 5)), limits=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="period"):
        Controller(np.zeros((3, 5)), period=2.0)
    with pytest.raises(ValueError, match="actuator"):
        pid(1.0, actuator="pedal")


@pytest.mark.slow
def test_control_study_and_report(tmp_path, bike):
    import xarray as xr

    from robi.study.control import ControlOptions, run_control_study, write_control_report

    opt = ControlOptions(speeds=(2.0, 5.0), models=("robi", "whipple"),
                         controllers=("lqr", "pid"), bisections=2)
    ticks = []
    ds = run_control_study(bike, opt, progress=ticks.append)
    assert sum(ticks) == 2 * 2 * 2  # one a (model, rider, controller) case, the pushes in them
    assert ds.region_of_attraction.dims == ("model", "rider", "controller", "speed")
    # LQR stabilises ROBI at every speed, rider off and on; the open loop is unstable
    assert float(ds.closed_loop_real.sel(model="robi", controller="lqr").max()) < 0
    assert float(ds.open_loop_real.sel(model="robi").max()) > 0
    roa = ds.region_of_attraction.sel(model="robi", controller="lqr")
    assert float(roa.min()) >= math.radians(10.0)  # at least the tested 10°
    assert np.all(ds.peak_torque.sel(actuator="wheel") == 0)  # no speed hold asked
    assert np.all(ds.energy > 0)
    path = write_control_report(ds, tmp_path, bike, opt)
    text = path.read_text(encoding="utf-8")
    assert "Region of attraction" in text and text.count("data:image/png;base64") == 4
    with xr.open_dataset(tmp_path / "control.nc") as back:
        assert back.region_of_attraction.attrs["units"] == "rad"
        np.testing.assert_array_equal(back.push_lean, ds.push_lean)  # the push figure's data


@pytest.mark.slow
def test_control_report_figures_keep_their_legends_inside(bike, monkeypatch):
    """The report's panels leave fixed room for their legends (no constrained layout): every
    legend, with the longest labels, lies inside its figure and clear of the other panels;
    the Whipple bicycle's torque panel draws only the steer torque it has. The push's runs
    are the study's (in its Dataset, so in control.nc), with the study's integrator: equal to
    the same push run apart."""
    import robi.study.control as control
    from _helpers import legends_inside
    from robi.study.control import ControlOptions, _per_model, _push_figure, run_control_study

    opt = ControlOptions(speeds=(3.0,), bisections=1, method="RK23")
    methods = []

    def recorded(*args, **kwargs):
        methods.append(kwargs.get("method", "the default"))
        return simulate_controlled(*args, **kwargs)

    monkeypatch.setattr(control, "simulate_controlled", recorded)
    ds = run_control_study(bike, opt, workers=1)
    assert methods == ["RK23"] * len(methods) and len(methods) > 6
    assert ds.push_lean.dims == ("model", "controller", "push_time")
    assert ds.push_lean.attrs["units"] == "rad" and ds.push_torque.attrs["units"] == "N m"
    plant = model_of(bike.without_rider(), "whipple")
    apart = simulate_controlled(plant, control.controller_for("pid", plant, opt), 6.0, 3.0,
                                method="RK23", disturbances={
                                    "lean": "pulse:amplitude=100,period=100,width=0.1,start=1"})
    np.testing.assert_array_equal(ds.push_lean.sel(model="whipple", controller="pid"),
                                  apart["lean"])
    assert float(np.max(np.abs(apart["lean"]))) > math.radians(1.0)  # it was pushed
    np.testing.assert_array_equal(ds.push_torque.sel(model="whipple", controller="pid"),
                                  np.asarray(apart["control_torque"]))
    figs = [_push_figure(ds, opt), _per_model(
        ds, "largest Re λ / (1/s)", lambda m, r, c: ds.closed_loop_real.sel(
            model=m, rider=r, controller=c).max("mode"), open_loop=True)]
    for fig in figs:
        legends_inside(fig)
    whipple_torques = figs[0].axes[3]
    assert [t.get_text() for t in whipple_torques.get_legend().get_texts()] == [
        "lqr: steer torque", "scheduled: steer torque", "pid: steer torque"]


def test_control_cli(tmp_path):
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app

    runner = CliRunner()
    r = runner.invoke(app, ["control", "--speeds", "3", "--models", "whipple", "--controllers",
                            "lqr", "--bisections", "1", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "control.html").exists()
    r = runner.invoke(app, ["control", "--speeds", "-1"])
    assert r.exit_code == 2 and "speeds > 0 m/s" in r.output
    r = runner.invoke(app, ["control", "--controllers", "magic", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "allowed: lqr, scheduled, pid" in r.output


def test_controllers_plug_into_both_simulations(bike):
    from robi import RobiModel, simulate
    from robi.whipple.model import WhippleModel
    from robi.whipple.simulate import simulate_whipple

    model = RobiModel(bike)
    ctrl = lqr(model_of(bike, "robi"), 5.0)
    ds = simulate(model, 6.0, 5.0 / model.wheel_radius, lean0=TEN_DEG, controller=ctrl,
                  torques={"steer": 0.0})
    assert _recovers(ds)
    whipple = WhippleModel()  # the benchmark bicycle, from its parameters
    ds = simulate_whipple(whipple, 6.0, 3.0, lean0=TEN_DEG, controller=lqr(whipple, 3.0),
                          torques={"lean": "pulse:amplitude=20,period=100,width=0.1,start=1"})
    assert _recovers(ds)
    assert simulate_whipple(whipple, 6.0, 3.0, lean0=TEN_DEG).attrs[
        "status"] in (1, 2)


def test_progress_and_cancel_of_a_controlled_run(bike):
    plant = model_of(bike, "whipple")
    seen: list[float] = []

    def progress(t: float) -> bool:
        seen.append(t)
        return len(seen) < 3  # cancel at the third report

    ds = simulate_controlled(plant, lqr(plant, 2.5).with_sensors(delay=1), 100.0, 2.5,
                             lean0=0.1, progress=progress)
    assert ds.attrs["status"] == -2 and ds.attrs["message"] == "Cancelled.", ds.attrs
    assert len(seen) == 3 and seen == sorted(seen), seen
    assert seen[-1] <= ds["time"][-1] < 100.0, (ds["time"][-1], seen)


def test_region_search_finds_the_bisections_grid_point_from_any_guess(monkeypatch):
    """With recovery monotone in the initial lean (here an oracle: recovered up to a grid
    point), galloping from any guess with any first step ends where the bisection does."""
    import robi.study.control as control

    opt = control.ControlOptions(bisections=5)
    top, width = 32, (opt.lean_max - 1e-3) / 32
    for answer in [None, *range(top + 1)]:
        runs = []

        def recovers(plant, ctrl, v, lean0, o, decide=True, forecast=None, answer=answer,
                     runs=runs):
            runs.append(lean0)
            return answer is not None and lean0 <= 1e-3 + answer * width + 1e-12

        monkeypatch.setattr(control, "_recovers", recovers)
        monkeypatch.setattr(control, "lean_forecast", lambda *a: None)  # no plant here
        want = control.region_of_attraction(None, None, 1.0, opt)
        assert want[1] == answer
        assert want[0] == (0.0 if answer is None else opt.lean_max if answer == top
                           else 1e-3 + answer * width)
        assert len(runs) <= opt.bisections + 2 and len(set(runs)) == len(runs)
        for guess in (-3, 0, 1, 7, 16, 31, 32, 40):
            for step in (1, 2, 4, 9):
                runs.clear()
                assert control.region_of_attraction(None, None, 1.0, opt, guess, step) == want
                assert len(set(runs)) == len(runs)  # no initial lean run twice
    assert control._next_guess([], 3.0) == (None, 1)
    assert control._next_guess([(2.0, 10)], 3.0) == (10, 1)
    assert control._next_guess([(1.0, 10), (2.0, 20)], 4.0) == (40, 4)  # in speed, not in steps


@pytest.mark.parametrize("model, rider", [("whipple", False), ("whipple", True),
                                          ("robi", True)])
def test_fixed_step_rk4_converges_to_dop853_at_fourth_order(bike, model, rider):
    """RK4 (one fixed step a control period) against DOP853 at rtol 1e-13 on a controlled
    recovery from 17°: close at the default step, and 16× closer at half of it (order 4)."""
    plant = model_of(bike.with_rider(mass=50.5) if rider else bike.without_rider(), model)
    ctrl = lqr(plant, 4.0)
    kw = {"lean0": 0.3, "output_dt": 0.02}
    ref = np.asarray(simulate_controlled(plant, ctrl, 6.0, 4.0, method="DOP853", rtol=1e-13,
                                         atol=1e-13, **kw)["lean"])
    errors = []
    for max_step in (math.inf, ctrl.period / 2):
        run = simulate_controlled(plant, ctrl, 6.0, 4.0, method="RK4", max_step=max_step, **kw)
        assert run.attrs["status"] == 0 and run.attrs["method"] == "RK4"
        errors.append(float(np.max(np.abs(np.asarray(run["lean"]) - ref))))
    assert errors[0] < 1e-8
    assert 12 < errors[0] / errors[1] < 20


def test_fixed_step_rk4_finds_the_fall_where_dop853_does(bike):
    """The uncontrolled Whipple bicycle at 1 m/s falls: RK4's fall time, from its Hermite
    extension, is DOP853's to within a microsecond, at the fall angle."""
    plant = model_of(bike, "whipple")
    runs = [simulate_controlled(plant, None, 6.0, 1.0, lean0=TEN_DEG, method=m,
                                output_dt=0.01, **tol)
            for m, tol in (("DOP853", {"rtol": 1e-13, "atol": 1e-13}), ("RK4", {}))]
    assert [r.attrs["status"] for r in runs] == [1, 1]
    assert runs[1].attrs["t_event"] == pytest.approx(runs[0].attrs["t_event"], abs=1e-6)
    assert abs(float(runs[1]["lean"][-1])) == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(Exception, match="max_step = 0"):
        simulate_controlled(plant, None, 1.0, 1.0, method="RK4", max_step=0)


@pytest.mark.slow
def test_the_control_study_finds_rk45s_regions_with_rk4(bike):
    """The study's integrator (RK4) against RK45 on a small grid: the same regions of
    attraction to the grid point, energies to 1e-6."""
    from robi.study.control import ControlOptions, run_control_study

    got = {m: run_control_study(bike, ControlOptions(
        speeds=(2.0, 5.0), models=("whipple",), controllers=("lqr", "pid"), bisections=5,
        method=m)) for m in ("RK45", "RK4")}
    assert ControlOptions().method == "RK4"
    assert np.array_equal(got["RK4"].region_of_attraction, got["RK45"].region_of_attraction)
    inside = got["RK4"].region_of_attraction.sel(speed=5.0)  # the bisection's answers:
    assert np.all((inside > math.radians(20)) & (inside < 0.9))  # neither end of its grid
    np.testing.assert_allclose(got["RK4"].energy, got["RK45"].energy, rtol=1e-6)


def test_the_lean_forecast_is_the_linearised_loops_lean(bike):
    """lean_forecast's rows against e^{A t} at each time, taken apart with scipy's expm, in the
    controller's state order (a leaning rider's too); none for a loop that is not
    asymptotically stable, nor for a controller with noise, delay or a reference."""
    import scipy.linalg

    from robi.control.design import FORECAST_STEP, _columns, closed_loop_matrix, lean_forecast
    from robi.study.control import ControlOptions, controller_for

    for b, model, kind in ((bike.without_rider(), "whipple", "lqr"),
                           (bike.without_rider(), "whipple", "pid"),
                           (bike.with_rider(mass=50.5), "robi", "lqr")):
        plant = model_of(b, model)
        ctrl = controller_for(kind, plant, ControlOptions())
        A = closed_loop_matrix(plant, ctrl, 4.0)
        rows = lean_forecast(plant, ctrl, 4.0, 6.0)
        assert rows.shape == (602, ctrl.gains.shape[2])
        m = plant.linearise(4.0)[0].shape[0]
        for j in (0, 1, 7, 250, 601):
            want = scipy.linalg.expm(A * j * FORECAST_STEP)[0]
            np.testing.assert_allclose(rows[j, _columns(m // 2)], want[:m], atol=1e-12)
            if A.shape[0] > m:
                assert rows[j, 4] == pytest.approx(want[m], abs=1e-12)
    whipple = model_of(bike.without_rider(), "whipple")
    slow = lqr(whipple, 3.0)
    assert closed_loop_eigenvalues(whipple, slow, 1.0).real.max() > 0  # unstable at 1 m/s
    assert lean_forecast(whipple, slow, 1.0, 6.0) is None
    robi_pid = controller_for("pid", model_of(bike.without_rider(), "robi"), ControlOptions())
    assert lean_forecast(model_of(bike.without_rider(), "robi"), robi_pid, 6.0, 6.0) is None
    assert lean_forecast(whipple, slow.with_sensors([1e-3] * 5), 4.0, 6.0) is None
    assert lean_forecast(whipple, slow.with_sensors(delay=2), 4.0, 6.0) is None


def test_a_lean_band_stops_a_run_once_decided(bike):
    """simulate_controlled's lean band: a run that leaves it stops at the first sample outside
    it (status 101), and the samples before it are those of the full run; a run that
    recovers stops once the forecast keeps it (status 100), from where the full run stays
    within half the band; bad bands are refused by name."""
    from robi.integrate.sampled import OUTSIDE, SETTLED
    from robi.simulation import SimulationError
    from robi.study.control import ControlOptions, controller_for

    plant = model_of(bike.without_rider(), "robi")
    ctrl = controller_for("pid", plant, ControlOptions())  # it rocks at about the band
    full = simulate_controlled(plant, ctrl, 6.0, 6.0, lean0=0.2, method="RK4",
                               output_dt=ctrl.period)
    t, lean = np.asarray(full["time"]), np.abs(np.asarray(full["lean"]))
    start = t[np.argmax((t >= 3.0) & (lean < HALF_DEG / 4))]  # the band begins inside it
    first = int(np.argmax((t >= start - 1e-9) & (lean > HALF_DEG)))
    assert t[first] > start + 0.1  # and it leaves it later
    out = simulate_controlled(plant, ctrl, 6.0, 6.0, lean0=0.2, method="RK4",
                              output_dt=ctrl.period, lean_band=(start, HALF_DEG))
    assert out.attrs["status"] == OUTSIDE and out.attrs["t_event"] == pytest.approx(t[first])
    assert "Left the lean band" in out.attrs["message"]
    np.testing.assert_array_equal(np.asarray(out["lean"]), np.asarray(full["lean"])[:first + 1])

    whipple = model_of(bike.without_rider(), "whipple")
    good = lqr(whipple, 3.0)
    short = simulate_controlled(whipple, good, 6.0, 5.0, lean0=0.2, method="RK4",
                                lean_band=(5.0, HALF_DEG))
    assert short.attrs["status"] == SETTLED and short.attrs["t_event"] < 5.0
    assert "Settled" in short.attrs["message"]
    full = simulate_controlled(whipple, good, 6.0, 5.0, lean0=0.2, method="RK4",
                               output_dt=good.period)
    after = np.asarray(full["time"]) >= short.attrs["t_event"]
    assert np.max(np.abs(np.asarray(full["lean"])[after])) <= HALF_DEG / 2
    for band, field in (((1.0,), "lean_band"), ((7.0, HALF_DEG), "t_from"),
                        ((1.0, -1.0), "tolerance"), ((1.0, HALF_DEG, np.zeros((3, 5))),
                                                     "forecast")):
        with pytest.raises(SimulationError, match=field):
            simulate_controlled(whipple, good, 6.0, 5.0, lean0=0.2, method="RK4",
                                lean_band=band)


@pytest.mark.parametrize("model, rider, kind", [("whipple", False, "lqr"), ("whipple", True, "pid"),
                                                ("robi", True, "lqr"), ("robi", False, "lqr")])
@pytest.mark.slow
def test_from_any_state_the_forecast_keeps_the_bicycle_stays_in_the_band(bike, model, rider,
                                                                         kind):
    """The decision against the nonlinear sampled loop: from states near upright (every
    controller state within the band: random, and each corner of that box) whose forecast
    keeps |lean| within half the band, 10 s of the run never take it beyond the band."""
    import itertools

    from robi.control.design import lean_forecast
    from robi.study.control import ControlOptions, controller_for

    plant = model_of(bike.with_rider(mass=50.5) if rider else bike.without_rider(), model)
    ctrl = controller_for(kind, plant, ControlOptions())
    rng = np.random.default_rng(7)
    for v in (2.0, 5.0):
        rows = lean_forecast(plant, ctrl, v, 10.0)
        if rows is None:
            assert closed_loop_eigenvalues(plant, ctrl, v).real.max() >= 0
            continue
        starts = [np.array(c) * HALF_DEG for c in itertools.product((-1.0, 1.0), repeat=4)]
        starts += list(rng.uniform(-HALF_DEG, HALF_DEG, (24, 4)))
        tried = 0
        for x in starts:
            if np.max(np.abs(rows[:, :4] @ x)) > HALF_DEG / 2:
                continue  # not one the forecast keeps
            tried += 1
            run = simulate_controlled(plant, ctrl, 10.0, v, *x, method="RK4", output_dt=0.01)
            assert run.attrs["status"] == 0
            assert float(np.max(np.abs(run["lean"]))) <= HALF_DEG, (v, x)
        assert tried >= 3, (v, tried)


@pytest.mark.slow
def test_decided_runs_give_the_regions_full_runs_give(bike, monkeypatch):
    """The default control study's region search with runs stopped once decided (the lean
    band) against full 6 s runs checked at every sample: the same regions of attraction to
    the grid point for every model, rider, controller and speed; the effort runs untouched."""
    import functools

    import robi.study.control as control

    opt = control.ControlOptions()
    search = control.region_of_attraction
    got = {}
    for decide in (False, True):
        monkeypatch.setattr(control, "region_of_attraction",
                            functools.partial(search, decide=decide))
        got[decide] = control.run_control_study(bike, opt)
    assert np.array_equal(got[True].region_of_attraction, got[False].region_of_attraction)
    np.testing.assert_array_equal(got[True].energy, got[False].energy)


@pytest.mark.parametrize("model, name", [("whipple", "lqr"), ("robi", "scheduled"),
                                         ("whipple", "pid")])
def test_the_effort_to_recover_is_the_full_runs_until_it_settles(bike, model, name):
    """An effort run stops once settled as a region run does (its forecast given): its peak
    torques are the full run's, its energy the full run's integral to that time, within one
    5 ms sample's share; and it stops well before the end (here 0.8-3.3 s of 6 s)."""
    import robi.study.control as control
    from robi.control.design import lean_forecast

    opt = control.ControlOptions()
    plant = model_of(bike.without_rider(), model)
    ctrl = control.controller_for(name, plant, opt)
    t_end = opt.recover_time + 1.0
    for v in (3.0, 6.0):
        forecast = lean_forecast(plant, ctrl, v, t_end)
        assert forecast is not None
        peak, energy = control._effort(plant, ctrl, v, opt, forecast)
        stopped = simulate_controlled(plant, ctrl, t_end, v, lean0=opt.start_lean,
                                      output_dt=0.005, method="RK4",
                                      lean_band=(t_end, opt.tolerance, forecast))
        assert stopped.attrs["status"] == 100 and stopped["time"][-1] < 0.7 * t_end
        full = simulate_controlled(plant, ctrl, t_end, v, lean0=opt.start_lean,
                                   output_dt=0.005, method="RK4")
        t = np.asarray(full["time"])
        u = np.asarray(full["control_torque"])
        rates = np.column_stack([full["lean_rate"], full["steer_rate"], full["wheel_rate"]])
        power = np.abs(u * rates).sum(axis=1)
        upto = t <= stopped["time"][-1] + 1e-9
        settled = np.trapezoid(power[upto], t[upto])
        np.testing.assert_array_equal(peak, np.abs(u).max(axis=0))
        assert abs(energy - settled) <= 0.005 * power[upto][-1] + 1e-12 * energy, (v, energy)
        assert energy < np.trapezoid(power, t), v  # the rest is not counted
        # without a forecast: the whole run
        assert control._effort(plant, ctrl, v, opt)[1] == pytest.approx(
            np.trapezoid(power, t), rel=1e-12)


@pytest.mark.slow
def test_the_control_command_runs_its_cases_on_a_dask_cluster(tmp_path, bike):
    """robi control --scheduler local: the cases run on a Dask cluster's worker processes and
    the study written is the one computed here."""
    import xarray as xr
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app
    from robi.study.control import ControlOptions, run_control_study

    args = ["control", "--speeds", "3", "--models", "whipple,robi", "--controllers", "pid",
            "--bisections", "1", "--scheduler", "local", "-o", str(tmp_path)]
    done = CliRunner().invoke(app, args)
    assert done.exit_code == 0, done.output
    here = run_control_study(bike, ControlOptions(speeds=(3.0,), models=("whipple", "robi"),
                                                  controllers=("pid",), bisections=1))
    with xr.open_dataset(tmp_path / "control.nc") as there:
        for name in ("region_of_attraction", "peak_torque", "energy", "closed_loop_real",
                     "push_lean"):
            np.testing.assert_array_equal(there[name], here[name])
    refused = CliRunner().invoke(app, [*args[:-2], "--scheduler", "tcp:" + "/" * 600])
    assert refused.exit_code == 2 and "allowed: 'local' or a Dask scheduler" in refused.output


@pytest.mark.parametrize("kind", ["robi", "whipple"])
def test_the_sampled_loops_eigenvalues_say_what_the_nonlinear_run_does(kind):
    """"Stable" was the continuous loop's claim, for a controller whose sampled loop falls
    (issue 32, item 3): the sampled loop's eigenvalues (zero-order hold, the period, the delay)
    tell recovering runs from falling ones."""
    import robi
    from robi.control import closed_loop_eigenvalues, make_controller, sampled_loop_eigenvalues
    from robi.simulation import simulate

    model = robi.model_of(robi.load("robi-components").with_rider(mass=70.0), kind)
    tiny = make_controller("lqr", model, 5.0, period=1e-4)  # the continuous loop's limit
    z = sampled_loop_eigenvalues(model, tiny, 5.0)
    ev = closed_loop_eigenvalues(model, tiny, 5.0)
    assert np.log(z[0]).real / 1e-4 == pytest.approx(ev.real.max(), rel=1e-3)
    for period, delay in ((0.002, 0), (0.05, 0), (0.1, 0), (0.002, 20)):
        ctrl = make_controller("lqr", model, 5.0, period=period, delay=delay)
        assert np.all(closed_loop_eigenvalues(model, ctrl, 5.0).real < 0)  # always "stable"
        top = abs(sampled_loop_eigenvalues(model, ctrl, 5.0)[0])
        run = simulate(model, 8.0, 5.0, lean0=1e-4, controller=ctrl, fall_angle=1.0)
        recovered = run.attrs["status"] == 0 and abs(float(run.lean[-1])) < 1e-8
        assert recovered == (top < 1), (period, delay, top, run.attrs["message"])
