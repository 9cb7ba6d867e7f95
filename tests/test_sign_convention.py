"""One sign convention for every model (Meijaard et al. 2007 axes: x forward, y right, z down):
the same start or the same torque gives the same physical response in ROBI and in the Whipple
bicycle — which side it leans to, which way the front turns, faster or slower."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.models import kinds, model_of
from robi.simulation import simulate

SPEED = 2.0  # m/s: slow enough that both bicycles fall


@pytest.fixture(scope="module", params=["robi", "whipple"])
def model(request):
    return model_of(robi.load("thesis-2006"), request.param)


def _at(run, t: float, name: str) -> float:
    return float(np.interp(t, run.time, run[name]))


def _run(model, **kw):
    return simulate(model, 0.6, SPEED, output_dt=0.01, **kw)


def test_every_registered_model_is_checked():
    assert {"robi", "whipple"} <= set(kinds())


def test_leaning_right_it_falls_right_and_the_front_turns_right(model):
    run = _run(model, lean0=0.05)
    assert _at(run, 0.3, "lean") > 0.06 and _at(run, 0.6, "lean") > _at(run, 0.3, "lean")
    assert _at(run, 0.6, "steer") > 0.01  # the front turns into the fall: to the right


def test_a_front_turned_right_reads_positive_steer(model):
    run = _run(model, steer0=0.05)
    assert run.steer[0] == pytest.approx(0.05)
    assert np.all(run.steer[run.time <= 0.1] > 0.02)


def test_a_positive_lean_torque_leans_it_to_the_right(model):
    free, pushed = _run(model), _run(model, torques={"lean": 5.0})
    assert _at(pushed, 0.3, "lean") - _at(free, 0.3, "lean") > 0.01
    assert pushed.torque[0, 0] == 5.0


def test_a_positive_steer_torque_turns_the_front_to_the_right(model):
    free, turned = _run(model), _run(model, torques={"steer": 1.0})
    assert _at(turned, 0.2, "steer") - _at(free, 0.2, "steer") > 0.01


def test_a_positive_wheel_torque_speeds_it_up(model):
    free, driven = _run(model), _run(model, torques={"wheel": 2.0})
    assert _at(driven, 0.5, "speed") - _at(free, 0.5, "speed") > 0.05
    assert driven.speed[-1] > SPEED


def test_wheel_rates_are_positive_rolling_forward(model):
    run = _run(model)
    assert np.all(run.wheel_rate > 0) and np.all(run.speed > 0)


@pytest.fixture(scope="module", params=["robi", "whipple"])
def leaning(request):
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0})
    return model_of(bike, request.param)


def test_both_models_have_the_leaning_rider(leaning):
    assert leaning.actuators[-1] == "rider_lean" and "rider_lean" in leaning.state


def test_a_rider_leant_right_reads_positive_and_its_weight_leans_the_bicycle_right(leaning):
    run = _run(leaning, start={"rider_lean": 0.1})
    assert run.rider_lean[0] == pytest.approx(0.1)
    assert _at(run, 0.3, "lean") > 0.01  # the upper body's weight to the right pulls it over


def test_a_positive_hip_torque_leans_the_rider_right_and_the_frame_left(leaning):
    free, pushed = _run(leaning), _run(leaning, torques={"rider_lean": 20.0})
    assert _at(pushed, 0.1, "rider_lean") - _at(free, 0.1, "rider_lean") > 0.005
    assert _at(pushed, 0.1, "lean") - _at(free, 0.1, "lean") < -0.001  # the reaction
