"""Steady turns: the nonlinear equations solved through the model interface, against the
published linear benchmark (Meijaard et al. 2007), the nonlinear simulation, and the locked
hinge."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import robi
from robi.models import model_of
from robi.simulation import simulate
from robi.study.turns import TurnError, steady_turn, turn_eigenvalues, turn_linearisation
from robi.whipple.measured import measured_bicycle

# a copy of ../shared/reference/meijaard2007-benchmark.json (the published numbers)
REF = json.loads((Path(__file__).parents[1] / "data" / "meijaard2007-benchmark.json")
                 .read_text(encoding="utf-8"))
G = 9.81  # the benchmark's gravity (m/s²)


@pytest.fixture(scope="module")
def benchmark():
    return model_of(measured_bicycle("Benchmark"), "whipple")


def _linear_steady(v: float, lean: float) -> tuple[float, float]:
    """(steer, steer torque) of the published linear model at rest: K(v) (φ, δ) = (0, T)."""
    K = G * np.array(REF["K0"]) + v * v * np.array(REF["K2"])
    steer = -K[0, 0] / K[0, 1] * lean
    return steer, K[1, 0] * lean + K[1, 1] * steer


@pytest.mark.parametrize("v", [2.0, 4.0, 6.0, 9.0])
def test_at_small_lean_the_turn_is_the_linear_benchmarks_steady_state(benchmark, v):
    """The nonlinear turn's steer and steer torque agree with K(v) x = f to third order in the
    lean (the error falls 1000 times when the lean falls 10 times)."""
    errors = []
    for lean in (1e-2, 1e-3):
        turn = steady_turn(benchmark, v, lean=lean)
        steer, torque = _linear_steady(v, lean)
        errors.append((abs(turn.steer - steer), abs(turn.steer_torque - torque)))
        assert turn.residual < 1e-12 and abs(turn.wheel_acceleration) < 1e-12
    (s1, t1), (s2, t2) = errors
    assert s2 < 2e-3 * s1 + 1e-15 and t2 < 2e-3 * t1 + 1e-15, errors
    assert s2 < 1e-7 and t2 < 1e-5, errors  # rad, N m at 1 mrad of lean


def test_the_steer_torque_reverses_at_the_capsize_speed(benchmark):
    """T/φ = det K(v) / K12 at small lean: it changes sign where det K = 0, the benchmark's
    published capsize speed, to 1e-8 m/s."""
    from scipy.optimize import brentq

    def torque(v: float) -> float:
        return steady_turn(benchmark, v, lean=1e-6).steer_torque

    assert torque(4.0) < 0 < torque(8.0)  # out of the turn below it, into it above
    v = brentq(torque, 5.0, 7.0, xtol=1e-12)
    assert v == pytest.approx(REF["capsize_speed"], abs=1e-8)


def test_a_turn_by_its_radius_is_the_turn_of_its_lean(benchmark):
    by_radius = steady_turn(benchmark, 5.0, radius=-10.0)  # to the left
    assert by_radius.radius == pytest.approx(-10.0, rel=1e-12) and by_radius.lean < 0
    by_lean = steady_turn(benchmark, 5.0, lean=by_radius.lean)
    assert by_lean.steer == pytest.approx(by_radius.steer, abs=1e-10)
    assert by_lean.steer_torque == pytest.approx(by_radius.steer_torque, abs=1e-9)
    # mirror image: the same turn to the right, every sign but the pitch's turned
    right = steady_turn(benchmark, 5.0, lean=-by_radius.lean)
    assert right.steer == pytest.approx(-by_lean.steer, abs=1e-12)
    assert right.radius == pytest.approx(10.0, rel=1e-9) and right.pitch == by_lean.pitch
    # a coordinated turn: the lateral acceleration is nearly g tan(lean) (the mass centre's
    # circle is not the rear contact's)
    assert right.lateral_acceleration == pytest.approx(G * math.tan(right.lean), rel=0.05)


def test_the_simulation_holds_a_stable_turn_and_departs_an_unstable_one_as_predicted(benchmark):
    """Started in its steady turn with its torque held, the nonlinear bicycle stays in it to
    1e-8 over 10 s where the turn's eigenvalues are all negative; where one is positive, a
    small push away from the turn grows at that eigenvalue's rate."""
    stable = steady_turn(benchmark, 5.0, lean=0.2)
    assert turn_eigenvalues(benchmark, stable).real.max() < 0
    run = simulate(benchmark, 10.0, 5.0, lean0=stable.lean, steer0=stable.steer,
                   torques={"steer": stable.steer_torque}, method="DOP853", rtol=1e-13,
                   atol=1e-13)
    assert run.attrs["status"] == 0
    for name, want in (("lean", stable.lean), ("steer", stable.steer),
                       ("yaw_rate", stable.yaw_rate), ("speed", stable.speed)):
        assert float(np.abs(run[name] - want).max()) < 1e-8, name
    unstable = steady_turn(benchmark, 3.0, lean=0.2)
    growth = turn_eigenvalues(benchmark, unstable).real.max()
    assert growth > 1.0  # a real mode (capsize-like at low speed in a turn)
    pushed = simulate(benchmark, 4.0, 3.0, lean0=unstable.lean + 1e-8, steer0=unstable.steer,
                      torques={"steer": unstable.steer_torque}, method="DOP853", rtol=1e-13,
                      atol=1e-13)
    away = np.abs(np.asarray(pushed.lean) - unstable.lean)
    t = np.asarray(pushed.time)
    a, b = np.searchsorted(t, 2.0), np.searchsorted(t, 4.0)
    rate = math.log(away[b] / away[a]) / (t[b] - t[a])
    assert rate == pytest.approx(growth, rel=0.02)


def test_about_a_straight_run_the_turn_linearisation_is_the_linear_model(benchmark):
    for v in (3.0, 5.0, 8.0):
        A, names = turn_linearisation(benchmark, steady_turn(benchmark, v, lean=0.0))
        assert names == ("lean", "steer", "lean_rate", "steer_rate")
        np.testing.assert_allclose(A, benchmark.linearise(v)[0], atol=1e-7)


def test_a_leaning_rider_locked_is_the_rigid_rider_and_leans_held_by_the_hip():
    bike = robi.load("thesis-2006").with_rider(mass=70.0)
    rigid = steady_turn(model_of(bike, "whipple"), 5.0, lean=0.2)
    locked = steady_turn(model_of(bike.with_rider(mass=70.0, hinge={
        "stiffness": 1e7, "damping": 10.0}), "whipple"), 5.0, lean=0.2)
    assert abs(locked.rider_lean) < 1e-7  # the stiff spring holds the upper body on the frame
    assert locked.steer == pytest.approx(rigid.steer, abs=1e-8)
    assert locked.steer_torque == pytest.approx(rigid.steer_torque, abs=1e-7)
    assert math.isnan(rigid.rider_lean) and math.isnan(rigid.hip_torque)
    hinged = model_of(bike.with_rider(mass=70.0, hinge={"stiffness": 400.0, "damping": 20.0}),
                      "whipple")
    passive = steady_turn(hinged, 5.0, lean=0.2)
    assert passive.hip_torque == 0.0 and passive.residual < 1e-12
    leaning = steady_turn(hinged, 5.0, lean=0.2, rider_lean=0.1)  # into the turn
    assert leaning.rider_lean == 0.1 and leaning.residual < 1e-12
    # the hip holds the spring's 400 N m/rad × 0.1 rad, less what the turn's gravity helps
    assert 0 < leaning.hip_torque < 40.0 + 1e-9


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"speed": -1.0, "lean": 0.1}, "speed = -1.0: allowed: 0.001 to 100 m/s"),
    ({"speed": 5.0, "lean": 2.0}, "lean = 2.0: allowed: -1.4 to 1.4 rad"),
    ({"speed": 5.0, "lean": 0.1, "radius": 10.0}, "exactly one of them"),
    ({"speed": 5.0, "radius": 0.1}, "at least 0.5 m"),
    ({"speed": 5.0, "lean": 0.1, "rider_lean": 0.1}, "no leaning rider"),
])
def test_what_has_no_turn_is_said(benchmark, kwargs, message):
    with pytest.raises(TurnError, match=message):
        steady_turn(benchmark, **kwargs)


def test_a_model_that_cannot_turn_says_so():
    with pytest.raises(TurnError, match=r"model = 'robi' \(ROBI \(thesis\)\) cannot turn: "
                       ".*no ground contact.*allowed: whipple"):
        steady_turn(model_of(robi.load("thesis-2006"), "robi"), 5.0, lean=0.1)


def test_the_hands_free_branch_leaves_straight_running_at_the_capsize_speed(benchmark):
    """The benchmark's hands-free circles (steer torque zero) leave upright where det K(v) = 0,
    the published capsize speed; every point is a steady turn whose holding torque, solved
    the other way (the speed given, the torque unknown), is zero; the branch folds back once,
    so a lean below the fold has two circles, one either side of the fold's speed."""
    from robi.study.turns import hands_free_branch

    branch = hands_free_branch(benchmark, lean_max=0.6)
    assert branch.start_speed == pytest.approx(REF["capsize_speed"], abs=1e-9)
    assert branch.lean[0] > 0 and "upright" in branch.stopped
    for k in range(0, len(branch.lean), 20):
        near = SimpleNamespace(steer=branch.steer[k] + 1e-3, steer_torque=0.1)
        turn = steady_turn(benchmark, branch.speed[k], lean=branch.lean[k], guess=near)
        assert abs(turn.steer_torque) < 1e-8 and turn.steer == pytest.approx(
            branch.steer[k], abs=1e-8)
    (fold,) = branch.folds
    fast, slow = branch.turns_at(benchmark, 0.2)
    assert slow.speed < branch.speed[fold] < fast.speed
    assert fast.steer_torque == 0.0 and slow.residual < 1e-12
    assert fast.radius > slow.radius > 0
    # each circle's stability is that of its own linearisation
    k = len(branch.lean) // 3
    from robi.study.turns import hands_free_turn

    circle = hands_free_turn(benchmark, branch.lean[k], SimpleNamespace(
        steer=branch.steer[k], speed=branch.speed[k], rider_lean=math.nan))
    assert branch.growth_rate[k] == pytest.approx(
        turn_eigenvalues(benchmark, circle).real.max(), abs=1e-6)


def test_the_maps_reversal_speeds_are_the_hands_free_circles(benchmark):
    """Two ways to the same speeds: where the map's steady steer torque changes sign along the
    speeds (torque unknown, speed given) is where the hands-free branch has its circle of that
    lean (speed unknown, torque zero)."""
    from robi.study.turns import hands_free_branch, turn_map

    ds = turn_map(benchmark, np.arange(3.0, 8.01, 0.5), [0.1, 0.2])
    assert ds.steer_torque.dims == ("speed", "lean") and ds.attrs["failed"] == 0
    assert ds.steer_torque.attrs["units"] == "N m" and ds.growth_rate.attrs["units"] == "1/s"
    branch = hands_free_branch(benchmark)
    for lean in (0.1, 0.2):
        fast = max(branch.turns_at(benchmark, lean), key=lambda c: c.speed)
        assert float(ds.reversal_speed.sel(lean=lean)) == pytest.approx(fast.speed, abs=1e-9)
    with pytest.raises(TurnError, match="increasing speeds"):
        turn_map(benchmark, [5.0, 4.0], [0.1])


def test_a_map_follows_the_turns_joined_to_the_gentle_fast_ones(benchmark):
    """Slow, a lean has tight turns of large steer besides the gentle ones: a map from 1 m/s
    climbing in small steps landed on those (steer torques of −50 to −170 N m at 1.2–2.5
    m/s, 17° of lean). Followed from the fastest down, each lean's steer grows smoothly as
    the speed falls, and the fastest reversal is the hands-free circle's."""
    from robi.study.turns import hands_free_branch, turn_map

    leans = np.radians([3.0, 6.0, 11.5, 17.0])
    ds = turn_map(benchmark, np.linspace(1.0, 10.0, 91), leans)
    for j in range(leans.size):
        steer = ds.steer.values[:, j]
        solved = np.isfinite(steer)
        assert solved[-60:].all()  # every speed from 4 m/s up
        assert np.all(np.diff(steer[solved]) < 0)  # slower, more steer: one family of turns
        assert np.nanmax(np.abs(ds.steer_torque.values[:, j])) < 10.0
    fast = max(hands_free_branch(benchmark).turns_at(benchmark, leans[3]),
               key=lambda c: c.speed)
    assert float(ds.reversal_speed[3]) == pytest.approx(fast.speed, abs=1e-9)


def test_the_turn_command(tmp_path):
    import xarray as xr
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app

    runner = CliRunner()
    done = runner.invoke(app, ["turn", "--speeds", "4,8", "--leans", "0.2", "--hands-free",
                               "-o", str(tmp_path / "t.nc")])
    assert done.exit_code == 0, done.output
    assert "hands-free circles leave straight running at 6.02426 m/s" in done.output
    with xr.open_dataset(tmp_path / "t.nc") as ds:
        assert ds.steer_torque.sel(speed=4.0, lean=0.2) < 0 < ds.steer_torque.sel(speed=8.0,
                                                                                 lean=0.2)
        assert ds.branch_speed.attrs["units"] == "m/s" and ds.sizes["point"] > 50
        reversal = float(ds.reversal_speed.sel(lean=0.2))
    page = (tmp_path / "t.html").read_text(encoding="utf-8")  # the report beside the file
    assert f"{reversal:.6g} m/s" in page and "leave straight running at 6.02426 m/s" in page
    assert page.count("<img") == 4  # torque, steer, stability, the hands-free circles
    refused = runner.invoke(app, ["turn", "--model", "robi", "-b", "thesis-2006"])
    assert refused.exit_code == 2 and "cannot turn" in refused.output
    bad = runner.invoke(app, ["turn", "--leans", "2"])
    assert bad.exit_code == 2 and "--leans = '2': allowed" in bad.output


def test_the_map_with_the_rider_leaning_into_and_out_of_the_turn():
    """A rider who leans into the turn (hip-held) needs less steer torque to hold it than a
    passive one, who needs less than one leaning out; the same for a left turn, mirrored."""
    from robi.study.turns import turn_map

    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    model = model_of(bike, "whipple")
    speeds, leans = [4.0, 5.0], [-0.2, 0.2]
    into = turn_map(model, speeds, leans, into_turn=0.1)
    passive = turn_map(model, speeds, leans)
    out = turn_map(model, speeds, leans, into_turn=-0.1)
    assert into.attrs["rider"] == "leaning into the turn by 0.1 rad"
    np.testing.assert_allclose(into.rider_lean.sel(lean=0.2), 0.1)
    np.testing.assert_allclose(into.rider_lean.sel(lean=-0.2), -0.1)
    for ds in (into, passive, out):  # mirrored: a left turn's torque is the right turn's
        np.testing.assert_allclose(ds.steer_torque.sel(lean=-0.2),
                                   -ds.steer_torque.sel(lean=0.2), atol=1e-9)
    a, b, c = (abs(ds.steer_torque.sel(lean=0.2)) for ds in (into, passive, out))
    assert bool((a < b).all()) and bool((b < c).all())
    with pytest.raises(TurnError, match="one of them"):
        turn_map(model, speeds, leans, rider_lean=0.1, into_turn=0.1)


def test_a_model_turned_once_is_not_kept_alive():
    """The equations a model's turns are solved with are kept while it lives, not longer: a
    server that solves one turn per request does not keep every request's model."""
    import gc
    import weakref

    from robi.study import turns

    model = model_of(measured_bicycle("Benchmark"), "whipple")
    steady_turn(model, 5.0, lean=0.1)
    assert model in turns._MADE
    gone = weakref.ref(model)
    del model
    gc.collect()
    assert gone() is None
