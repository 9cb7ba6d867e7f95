"""Riding a course on the nonlinear Whipple bicycle under the path-following controller: every
preset inside its corridor, a course file that changes the track, the run's errors in its
file, a straight ridden without a wobble, a leaning rider steering by the hip."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.course import Course, CourseError, preset
from robi.models import model_of
from robi.study.courses import design_path_controller, ride
from robi.whipple.measured import measured_bicycle


@pytest.fixture(scope="module")
def benchmark():
    return model_of(measured_bicycle("Benchmark"), "whipple")


@pytest.mark.parametrize("name", ["lane-change", "slalom", "circle", "figure-eight"])
def test_every_preset_is_ridden_inside_its_corridor(benchmark, name):
    course = preset(name)
    run = ride(benchmark, course, 5.0)
    assert run.attrs["finished"] == 1 and run.attrs["status"] == 0, run.attrs["message"]
    assert run.attrs["lateral_max"] < course.half_width
    assert float(np.abs(np.asarray(run.speed) - 5.0).max()) < 0.3  # the wheel holds it
    # the errors are the track's: recomputed from the rear contact's positions
    path = course.path()
    _, lateral, _ = path.nearest(np.asarray(run.x_rear), np.asarray(run.y_rear))
    if name not in ("circle", "figure-eight"):  # (these pass the same place twice)
        np.testing.assert_allclose(np.asarray(run.lateral_error), lateral, atol=1e-9)


def test_the_course_file_sets_the_track(benchmark):
    """No path is built in: a circle of 12 m instead of 8 m is ridden at 12 m (the arc's
    centre 12 m to the right of its start)."""
    text = preset("circle").to_toml().replace("radius = 8.0", "radius = 12.0")
    wide = Course.from_toml(text)
    run = ride(benchmark, wide, 5.0)
    assert run.attrs["finished"] == 1
    x, y = np.asarray(run.x_rear), np.asarray(run.y_rear)
    on_arc = np.asarray(run.course_s) > 20.0
    radius = np.hypot(x[on_arc] - 10.0, y[on_arc] - 12.0)
    assert np.abs(radius - 12.0).max() < 0.3


def test_a_straight_is_ridden_upright_and_the_run_is_a_file(benchmark, tmp_path):
    straight = Course(segments=({"kind": "straight", "length": 30.0},))
    run = ride(benchmark, straight, 5.0)
    assert run.attrs["lateral_max"] < 1e-6 and float(np.abs(run.lean).max()) < 1e-6
    from robi.integrate.result import read_netcdf

    run.to_netcdf(tmp_path / "run.nc")
    back = read_netcdf(tmp_path / "run.nc")
    assert back.units("lateral_error") == "m" and back.units("heading_error") == "rad"
    np.testing.assert_array_equal(back.course_s, run.course_s)
    assert back.attrs["course"] == "course" and back.attrs["finished"] == 1


def test_a_leaning_rider_steers_by_the_hip_alone():
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    model = model_of(bike, "whipple")
    hip = design_path_controller(model, 5.0, actuators=("rider_lean",))
    run = ride(model, preset("lane-change"), 5.0, controller=hip)
    assert run.attrs["finished"] == 1 and run.attrs["lateral_max"] < 0.75
    assert run.attrs["peak_hip_torque"] > 1.0 and "peak_steer_torque" not in run.attrs
    steer = list(run.coords["actuator"][1]).index("steer")
    assert float(np.abs(np.asarray(run.torque)[:, steer]).max()) == 0.0  # no hand on the bar


def test_what_cannot_ride_is_said(benchmark):
    with pytest.raises(CourseError, match="cannot ride a course"):
        design_path_controller(model_of(robi.load("thesis-2006"), "robi"), 5.0)
    with pytest.raises(CourseError, match="actuators = \\['rider_lean'\\]: allowed"):
        design_path_controller(benchmark, 5.0, actuators=("rider_lean",))
    with pytest.raises(CourseError, match="speed = 0.1: allowed"):
        design_path_controller(benchmark, 0.1)
    with pytest.raises(CourseError, match="period"):
        ride(benchmark, preset("circle"), 5.0, period=1.0)


def test_the_course_command(tmp_path):
    import xarray as xr
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app

    runner = CliRunner()
    done = runner.invoke(app, ["course", "-c", "lane-change", "--speeds", "4,6", "-o",
                               str(tmp_path / "c")])
    assert done.exit_code == 0, done.output
    with xr.open_dataset(tmp_path / "c" / "course.nc") as ds:
        assert ds.finished.values.tolist() == [[1.0, 1.0]]
        assert ds.lateral_max.attrs["units"] == "m" and float(ds.lateral_max.max()) < 0.75
    assert "lateral error" in (tmp_path / "c" / "course.html").read_text(encoding="utf-8")
    refused = runner.invoke(app, ["course", "--riders", "passive"])
    assert refused.exit_code == 2 and "a leaning rider needs a mass" in refused.output
    mine = tmp_path / "mine.toml"
    mine.write_text('name = "mine"\n[[segments]]\nkind = "arc"\nradius = 0.5\nangle = 1.0\n')
    bad = runner.invoke(app, ["course", "-c", str(mine)])
    assert bad.exit_code == 2 and "segments.0.arc.radius" in bad.output


def test_the_course_study_over_riders_here_and_on_dask():
    """Rigid, passive, active and hands-free riders on one course: a locked-in passive rider
    steered as the rigid one rides (nearly) the same track; the study on a local Dask cluster
    is the study computed here; the hip alone stays within a person's 150 N m."""
    from robi.study.courses import run_course_study

    bike = robi.load("thesis-2006")
    kw = {"riders": ("rigid", "passive", "hands-free"), "rider_mass": 70.0,
          "stiffness": 400.0, "damping": 20.0}
    here = run_course_study(bike, preset("lane-change"), [5.0], **kw)
    assert here.lateral_max.dims == ("rider", "speed")
    at = here.isel(speed=0)
    assert float(at.finished.sel(rider="rigid")) == 1.0
    assert float(at.peak_hip_torque.sel(rider="hands-free")) <= 150.0 + 1e-9
    assert float(at.peak_hip_torque.sel(rider="rigid")) == 0.0
    assert abs(float(at.lateral_max.sel(rider="passive") - at.lateral_max.sel(
        rider="rigid"))) < 0.01
    there = run_course_study(bike, preset("lane-change"), [5.0], scheduler="local", **kw)
    # to round-off: Dask's workers run BLAS on one thread (OMP_NUM_THREADS=1), which may sum
    # the controller design's products in another order than this process
    for name in ("lateral_max", "lateral_rms", "peak_steer_torque", "finished"):
        np.testing.assert_allclose(there[name], here[name], rtol=1e-11, atol=1e-14)


def test_the_compiled_loop_rides_as_a_plain_python_loop_with_solve_ivp():
    """The compiled course loop (nearest point, preview, torques, RK45) against an independent
    loop: the path's own ``nearest``, ``PathController.torques`` and SciPy's ``solve_ivp`` on
    the model's right-hand side, period by period, for a leaning rider steering and leaning
    through the slalom."""
    import math

    from scipy.integrate import solve_ivp

    from robi.inputs import STACK_SIZE, compile_inputs
    from robi.integrate import rk

    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    model = model_of(bike, "whipple")
    ctrl = design_path_controller(model, 5.0, actuators=("steer", "rider_lean"))
    course = preset("slalom")
    run = ride(model, course, 5.0, controller=ctrl, t_max=4.0, rtol=1e-10, atol=1e-10)
    path = course.path()
    names = list(model.actuators)
    at = [model.state.index(n) for n in ctrl.states[:-2]]
    ix, iy, iyaw = (model.state.index(g) for g in ("x_rear", "y_rear", "yaw"))
    index, scale = model.sensors
    dyn = model.dynamics
    work, stack = rk.workspace(dyn), np.zeros(STACK_SIZE)
    y = np.array(model.initial_state(5.0, 0.0, 0.0, 0.0, 0.0), float)
    y[ix], y[iy], y[iyaw] = path.x[0], path.y[0], path.heading[0]
    progress, lateral = 0.0, []
    for _ in range(400):
        s, lat, heading = path.nearest(y[ix], y[iy], near=progress, window=2.0)
        progress = float(s[0])
        lateral.append(float(lat[0]))
        kappa = float(np.mean(np.interp(s[0] + np.linspace(0, 3.75, 9), path.s,
                                        path.curvature)))
        z = np.append(y[at], [math.remainder(y[iyaw] - heading[0], 2 * math.pi), lat[0]])
        u = ctrl.torques(z, kappa)
        torques = dict(zip(ctrl.actuators, u, strict=True))
        torques["wheel"] = 50.0 * (5.0 - y[int(index[4])] * scale)
        prog = compile_inputs({k: float(v) for k, v in torques.items()}, names=names)
        tau = np.zeros(prog.starts.size - 1)

        def f(t, q, prog=prog, tau=tau):
            out = np.empty((1, q.size))
            rk.rhs_into(t, q, out, 0, dyn, *prog.arrays, work, tau, stack)
            return out[0]

        y = solve_ivp(f, (0, 0.01), y, rtol=1e-11, atol=1e-11).y[:, -1]
    np.testing.assert_allclose(np.asarray(run.lateral_error)[:400], lateral, atol=1e-7)
    assert max(abs(v) for v in lateral) > 0.05  # it weaves: the comparison is not of zeros


def test_a_tight_fast_circle_is_held_at_the_nonlinear_steady_turn(benchmark):
    """At 8 m/s on the 8 m circle (a lean of ~39°) the linear steady turn is far off: its
    feedforward left the bicycle 0.88 m outside the circle all the way round. The nonlinear
    steady turns (robi.study.turns) hold it on the circle, at their lean and steer."""
    from robi.study.turns import steady_turn

    run = ride(benchmark, preset("circle"), 8.0)
    s, lateral = np.asarray(run.course_s), np.asarray(run.lateral_error)
    on = (s > 30.0) & (s < 55.0)  # the circle, after its entry
    assert abs(float(np.mean(lateral[on]))) < 0.02 and run.attrs["lateral_max"] < 0.45
    # (right of the path is inside this right-hand circle)
    turn = steady_turn(benchmark, 8.0, radius=8.0 - float(np.mean(lateral[on])))
    assert float(np.mean(np.asarray(run.lean)[on])) == pytest.approx(turn.lean, abs=2e-3)
    assert float(np.mean(np.asarray(run.steer)[on])) == pytest.approx(turn.steer, abs=2e-3)
    linear = ride(benchmark, preset("circle"), 8.0,
                  controller=design_path_controller(benchmark, 8.0, curvature_max=None))
    s = np.asarray(linear.course_s)
    on = (s > 30.0) & (s < 55.0)
    assert float(np.mean(np.asarray(linear.lateral_error)[on])) > 0.5  # what it was


def test_the_hands_free_feedforward_needs_no_steer_torque():
    """Steered by the hip alone, each steady turn of the feedforward is one the bicycle holds
    with no torque on the bar: the rider's lean found for it leaves none."""
    from robi.study.turns import steady_turn

    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    model = model_of(bike, "whipple")
    ctrl = design_path_controller(model, 5.0, actuators=("rider_lean",))
    k, Z, U = ctrl.feedforward
    r = ctrl.states.index("rider_lean")
    assert k.max() >= 0.3 and np.all(np.diff(k) > 0)
    for j in np.flatnonzero(k > 0)[::4]:
        turn = steady_turn(model, 5.0, radius=1.0 / k[j], rider_lean=Z[j, r])
        assert abs(turn.steer_torque) < 1e-8 and turn.hip_torque == pytest.approx(U[j, 0])


@pytest.fixture(scope="module")
def hands_free():
    bike = robi.load("thesis-2006").without_rider().with_rider(mass=70.0).with_rider(
        mass=70.0, hinge={"stiffness": 400.0, "damping": 20.0})
    model = model_of(bike, "whipple")
    return model, design_path_controller(model, 4.0, actuators=("rider_lean",))


@pytest.mark.parametrize("name", ["lane-change", "slalom", "circle", "figure-eight"])
def test_the_hip_alone_rides_every_preset_inside_its_corridor(hands_free, name):
    """Hands-free at 4 m/s, within a person's 150 N m at the hip: the rider leans, the frame
    leans away first and the bicycle then steers itself, so the feedforward looks 1.5 s
    ahead (at 0.75 s the slalom left its corridor: 1.26 m)."""
    model, ctrl = hands_free
    course = preset(name)
    run = ride(model, course, 4.0, controller=ctrl, limits=[150.0])
    assert run.attrs["finished"] == 1 and run.attrs["lateral_max"] < course.half_width
    assert run.attrs["peak_hip_torque"] < 150.0
