"""Optimal manoeuvres by direct collocation: the CasADi equations are the compiled kernel's,
the optimal torques replayed open loop through the simulator reproduce the collocation (the
error falling at fourth order as the mesh is refined), no offset costs nothing, and a stiff hip
hinge gives back the rigid rider's optimum."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("casadi")

from robi.inputs import STACK_SIZE, compile_inputs  # noqa: E402
from robi.integrate import rk  # noqa: E402
from robi.models import model_of  # noqa: E402
from robi.optimal import OptimalError, course_manoeuvre, lane_change  # noqa: E402
from robi.optimal.equations import equations_of  # noqa: E402
from robi.whipple.linear import UpperBodyParameters, benchmark_parameters  # noqa: E402
from robi.whipple.measured import measured_bicycle  # noqa: E402
from robi.whipple.model import WhippleModel  # noqa: E402

#: the reference problem's leaning rider (issue 31): the benchmark's rear body keeps its totals
RIDER = {"mU": 51.0, "xU": 0.35, "zU": -1.1, "IUxx": 2.0, "IUyy": 2.2, "IUzz": 0.8,
         "IUxz": 0.3, "zh": -0.8, "k": 200.0, "c": 20.0}


@pytest.fixture(scope="module")
def benchmark():
    return model_of(measured_bicycle("Benchmark"), "whipple")


def leaning(**change) -> WhippleModel:
    return WhippleModel(benchmark_parameters(), rider=UpperBodyParameters(**(RIDER | change)))


@pytest.mark.parametrize("rider", [False, True])
def test_the_equations_are_the_compiled_kernels(benchmark, rider):
    """At random states and torques, CasADi's rates equal the compiled right-hand side."""
    model = leaning() if rider else benchmark
    eq = equations_of(model)
    rng = np.random.default_rng(3)
    work, stack = rk.workspace(model.dynamics), np.zeros(STACK_SIZE)
    for _ in range(5):
        y = np.array(model.initial_state(rng.uniform(1, 8), *rng.uniform(-0.4, 0.4, 4)))
        y[model.state.index("yaw")] = rng.uniform(-3, 3)
        if rider:
            y[model.state.index("rider_lean")] = rng.uniform(-0.3, 0.3)
            y[model.state.index("rider_lean_rate")] = rng.uniform(-1, 1)
        tau = rng.uniform(-5, 5, len(model.actuators))
        prog = compile_inputs(dict(zip(model.actuators, map(float, tau), strict=True)),
                              names=model.actuators)
        out = np.empty((1, y.size))
        rk.rhs_into(0.0, y, out, 0, model.dynamics, *prog.arrays, work,
                    np.zeros(prog.starts.size - 1), stack)
        pitch = _pitch(eq, y, model.dynamics.nominal_pitch)
        np.testing.assert_allclose(np.array(eq.rates(y, pitch, tau)).ravel(), out[0],
                                   rtol=1e-11, atol=1e-11)


def _pitch(eq, y, pitch):
    for _ in range(50):
        h = float(eq.pitch(y, pitch))
        dh = (float(eq.pitch(y, pitch + 1e-7)) - float(eq.pitch(y, pitch - 1e-7))) / 2e-7
        pitch -= h / dh
    return pitch


def test_the_reference_lane_change_replays_and_converges(benchmark):
    """The benchmark bicycle, 3 m to the right in 4 s from 5 m/s, steer torque only: the
    optimal torques replayed through simulate (DOP853, 1e-11) reproduce the nodes; doubling
    the nodes divides that error by more than ten (fourth order) and changes the cost less."""
    coarse = lane_change(benchmark, nodes=41)
    fine = lane_change(benchmark, nodes=81)
    for solved in (coarse, fine):
        assert solved.success and solved.violation < 1e-9
        assert np.all(solved.torques[:, [0, 2]] == 0.0)  # the steer alone
    _, e_coarse = coarse.replay()
    run, e_fine = fine.replay()
    assert e_fine < 1e-4 and e_coarse / e_fine > 10
    assert abs(fine.cost - coarse.cost) < 1e-3 * fine.cost
    assert float(np.asarray(run.y_rear)[-1]) == pytest.approx(3.0, abs=1e-4)
    assert abs(float(np.asarray(run.lean)[-1])) < 1e-4
    assert fine.cost == pytest.approx(0.864976, rel=1e-4)  # J, N² m² s (160 nodes: 0.864960)


def test_no_offset_costs_nothing(benchmark):
    still = lane_change(benchmark, offset=0.0, nodes=21)
    assert still.success and still.cost < 1e-12
    assert np.abs(still.torques).max() < 1e-6
    assert np.abs(still.state[:, benchmark.state.index("lean")]).max() < 1e-8


def test_a_stiff_hinge_is_the_rigid_riders_optimum(benchmark):
    """The leaning rider's upper body belongs to the benchmark's rear body: locked (a hinge of
    1e6 N m/rad) the optimum is the benchmark bicycle's."""
    rigid = lane_change(benchmark, nodes=41)
    locked = lane_change(leaning(k=1e6, c=2e3), nodes=41)
    assert locked.success and locked.cost == pytest.approx(rigid.cost, rel=2e-3)
    assert np.abs(locked.state[:, 7]).max() < 1e-4  # the rider's lean stays ~0


def test_the_three_riders_of_the_reference_problem():
    """Steer; steer and hip; the hip alone (hands-free): each solves, each replays; the hip
    helps the steer (less effort) and alone it needs far more."""
    model = leaning()
    costs = {}
    for actuators in (("steer",), ("steer", "rider_lean"), ("rider_lean",)):
        solved = lane_change(model, actuators=actuators, nodes=41)
        assert solved.success, solved.status
        _, error = solved.replay()
        assert error < 5e-3
        costs[actuators] = solved.cost
    assert costs[("steer", "rider_lean")] < costs[("steer",)] < costs[("rider_lean",)]


def test_what_cannot_be_posed_is_said(benchmark):
    with pytest.raises(OptimalError, match="actuators = \\['rider_lean'\\]: allowed"):
        lane_change(benchmark, actuators=("rider_lean",))
    with pytest.raises(OptimalError, match="nodes = 5: allowed"):
        lane_change(benchmark, nodes=5)
    with pytest.raises(OptimalError, match="model = .robi.: allowed: whipple"):
        lane_change(model_of(measured_bicycle("Benchmark"), "robi"))


def test_a_course_ridden_optimally_beats_the_controller_within_the_corridor(benchmark):
    """The lane-change course at 5 m/s, steer and drive torque: the optimum keeps the rear
    contact within the corridor at every node, replays, and costs less than the path-following
    controller's torques on the same course (which are one feasible way); a wider corridor
    costs less still."""
    from robi.course import preset
    from robi.study.courses import ride

    course = preset("lane-change")
    best = course_manoeuvre(benchmark, course, 5.0, actuators=("steer", "wheel"))
    assert best.success and best.violation < 1e-7
    assert np.abs(best.problem["lateral"]).max() <= course.half_width + 1e-6
    _, error = best.replay()
    assert error < 1e-3
    controlled = ride(benchmark, course, 5.0, limits=[50.0])
    torque, t = np.asarray(controlled.torque), np.asarray(controlled.time)
    effort = float(np.trapezoid(torque[:, 1] ** 2 + torque[:, 2] ** 2, t))
    assert best.cost < effort
    wide = course.model_copy(update={"half_width": 1.5})
    assert course_manoeuvre(benchmark, wide, 5.0, actuators=("steer", "wheel"),
                            guess=best).cost < best.cost


def test_the_study_over_riders_is_each_riders_optimum_and_the_command_writes_it(tmp_path):
    """The study's cells are the optima solved one by one; ``robi optimal`` writes the table
    and the file; a leaning rider without a mass is refused in words."""
    import xarray as xr
    from typer.testing import CliRunner

    import robi
    from robi.interfaces.cli.app import app
    from robi.optimal.study import optimal_study

    bike = robi.load("thesis-2006")
    ds = optimal_study(bike, [5.0], riders=("rigid", "active"), rider_mass=70.0, nodes=41)
    one = lane_change(model_of(bike.without_rider().with_rider(mass=70.0).with_rider(
        mass=70.0, hinge={"stiffness": 200.0, "damping": 20.0}), "whipple"),
        actuators=("steer", "rider_lean"), nodes=41)
    assert float(ds.cost.sel(rider="active", speed=5.0)) == pytest.approx(one.cost, rel=1e-9)
    assert ds.cost.attrs["units"] == "N^2 m^2 s" and ds.feasible.values.tolist() == [[1.0],
                                                                                     [1.0]]
    assert float(ds.peak_hip_torque.sel(rider="rigid", speed=5.0)) == 0.0
    runner = CliRunner()
    done = runner.invoke(app, ["optimal", "--speeds", "5", "-o", str(tmp_path / "o")])
    assert done.exit_code == 0, done.output
    assert "lane change 3 m in 4 s" in done.output
    with xr.open_dataset(tmp_path / "o" / "optimal.nc") as saved:
        assert float(saved.cost.sel(rider="rigid", speed=5.0)) == pytest.approx(0.864964,
                                                                                 rel=1e-5)
    assert "least effort" in (tmp_path / "o" / "optimal.html").read_text(encoding="utf-8")
    refused = runner.invoke(app, ["optimal", "--riders", "passive"])
    assert refused.exit_code == 2 and "a leaning rider needs a mass" in refused.output


def test_progress_is_said_each_iteration_and_can_stop_the_solve(benchmark):
    seen = []
    solved = lane_change(benchmark, nodes=21, progress=lambda *a: seen.append(a))
    assert [s[0] for s in seen] == list(range(solved.iterations + 1))
    assert seen[-1][1] == pytest.approx(solved.cost) and seen[-1][2] < 1e-9
    stopped = lane_change(benchmark, nodes=21, progress=lambda i, f, v: i < 2)
    assert not stopped.success and stopped.status == "User_Requested_Stop"


def test_the_slalom_is_ridden_past_each_cone_on_its_side(benchmark):
    """The slalom's corridor (0.9 m either side of a path weaving 1 m either side of the
    cones) leaves 0.1 m by each cone; the optimum keeps 0.3 m clear of each, on its side."""
    from robi.course import preset

    course = preset("slalom")
    best = course_manoeuvre(benchmark, course, 5.0, actuators=("steer", "wheel"))
    assert best.success
    x, y = best.state[:, 0], best.state[:, 1]
    for cone in course.cones:
        passing = np.interp(cone.x, x, y) - cone.y  # the path runs along x here
        assert (passing > 0.25) if cone.pass_on == "left" else (passing < -0.25), cone


def test_torque_limits_and_a_free_duration(benchmark):
    """A steer torque bounded below the free optimum's peak is held to it, at a higher cost;
    with the duration free, the optimum's duration is where fixed durations either side cost
    more (effort plus the time's weight), and a dearer time makes it quicker."""
    free = lane_change(benchmark, nodes=41)
    bounded = lane_change(benchmark, nodes=41, limits={"steer": 0.8})
    assert bounded.success and np.abs(bounded.torques[:, 1]).max() <= 0.8 + 1e-7
    assert bounded.cost > free.cost
    w = 0.1
    best = lane_change(benchmark, nodes=41, time_weight=w)
    T = float(best.time[-1])
    assert best.success and 4.5 < T < 7.5
    for other in (T - 0.3, T + 0.3):
        fixed = lane_change(benchmark, nodes=41, duration=other)
        assert fixed.cost + w * other > best.cost
    assert float(lane_change(benchmark, nodes=41, time_weight=1.0).time[-1]) < T


def test_a_missing_solver_is_named_in_words(monkeypatch):
    import sys

    from robi.optimal.equations import casadi

    monkeypatch.setitem(sys.modules, "casadi", None)  # as if it were not installed
    with pytest.raises(ImportError, match="optimal manoeuvres need CasADi, which is not "
                                          "installed: pip install 'robi\\[optimal\\]'"):
        casadi()


@pytest.mark.slow
def test_the_study_on_a_dask_cluster_is_the_study_here():
    pytest.importorskip("distributed")
    import robi
    from robi.optimal.study import optimal_study

    bike = robi.load("thesis-2006")
    kw = {"riders": ("rigid", "hands-free"), "rider_mass": 70.0, "nodes": 21}
    here = optimal_study(bike, [5.0], **kw)
    there = optimal_study(bike, [5.0], scheduler="local", **kw)
    for name in ("cost", "peak_steer_torque", "peak_hip_torque", "feasible"):
        np.testing.assert_allclose(there[name], here[name], rtol=1e-8)


@pytest.mark.slow
def test_the_figure_of_eight_is_ridden_where_it_crosses_itself(benchmark):
    """Where the course crosses itself each node's nearest point is followed along it (the
    nearest point overall is on the other branch there: the first guess jumped and IPOPT
    did not converge in 500 iterations)."""
    from robi.course import preset

    course = preset("figure-eight")
    best = course_manoeuvre(benchmark, course, 5.0, actuators=("steer", "wheel"))
    assert best.success, best.status
    assert np.abs(best.problem["lateral"]).max() <= course.half_width + 1e-6
