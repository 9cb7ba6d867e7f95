"""Impossible riders and controllers are refused at validation, in the same words everywhere.

Issue 33, finding 1: an upper body with no hinge point, heavier than the rider, with an inertia
no body has, a lower body left that is not a body, or arms whose shoulder is the grip or on the
mid-plane reached the model: ``POST /api/bicycle/properties`` answered 500, ``from-toml`` 200,
and a run failed late. Each case here failed before the fix; the property test generates riders
and controllers and asserts refused at validation or a physical run, never a late failure.
"""

from __future__ import annotations

import copy
import http.client
import math
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import pytest
import tomli_w
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robi.bicycle import BicycleError, load
from robi.bicycle.description import Bicycle
from robi.interfaces.web.app import create_app
from robi.models import model_of
from robi.simulation import simulate

BASE = "http://127.0.0.1"
RIDER = load("robi-components").with_rider(mass=70.0).model_dump(mode="json", exclude_none=True)
INERTIA = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 5.0]]
POINT = [0.3, 0.0, 1.0]


def _hinged(**hinge) -> dict:
    bike = copy.deepcopy(RIDER)
    bike["rider"]["hinge"] = {"stiffness": 100.0, **hinge}
    return bike


def _upper(mass=30.0, inertia=INERTIA, **extra) -> dict:
    return _hinged(upper_body={"mass": mass, "com": [0.3, 0.0, 1.3], "inertia": inertia},
                   **extra)


IMPOSSIBLE = {
    "no hinge point": (_upper(), "hinge_point: needed"),
    "heavier than the rider": (_upper(100.0, hinge_point=POINT), "less than the rider's 70 kg"),
    "as heavy as the rider": (_upper(70.0, hinge_point=POINT), "less than the rider's 70 kg"),
    "triangle inequality": (_upper(inertia=[[1, 0, 0], [0, 1, 0], [0, 0, 3]], hinge_point=POINT),
                            "exceeds the sum of the other two"),
    "negative moment": (_upper(inertia=[[-1, 0, 0], [0, 1, 0], [0, 0, 1]], hinge_point=POINT),
                        "not positive"),
    "zero inertia": (_upper(inertia=[[0, 0, 0], [0, 0, 0], [0, 0, 0]], hinge_point=POINT),
                     "not positive"),
    "asymmetric": (_upper(inertia=[[2, 1, 0], [0, 2, 0], [0, 0, 2]], hinge_point=POINT),
                   "not symmetric"),
    "indefinite": (_upper(inertia=[[2, 3, 0], [3, 2, 0], [0, 0, 2]], hinge_point=POINT),
                   "not positive"),
    "lower body not a body": (_upper(60.0, [[40, 0, 0], [0, 40, 0], [0, 0, 40]],
                                     hinge_point=POINT), "would not be a physical body"),
    "shoulder at the grip": (_hinged(arms={"shoulder": [0.4, -0.2, 1.4],
                                           "grip": [0.4, -0.2, 1.4]}), "less than 0.05 m apart"),
    "shoulder on the mid-plane": (_hinged(arms={"shoulder": [0.4, 0.0, 1.4],
                                                "grip": [0.6, -0.2, 1.0]}), "off the mid-plane"),
}


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(tempfile.mkdtemp(prefix="robi-riders-")), base_url=BASE,
                    raise_server_exceptions=False) as c:
        yield c


@pytest.mark.parametrize("case", list(IMPOSSIBLE))
def test_an_impossible_rider_is_refused_by_every_door_in_the_same_words(client, case, tmp_path):
    bike, words = IMPOSSIBLE[case]
    with pytest.raises(BicycleError, match="rider") as library:
        Bicycle.from_dict(bike)
    assert words in str(library.value)
    for route, body in (("/api/bicycle/properties", {"bicycle": bike}),
                        ("/api/bicycle/drawing", {"bicycle": bike}),
                        ("/api/bicycle/from-toml", {"toml": tomli_w.dumps(bike)}),
                        ("/api/runs", {"bicycle": bike, "solver": {"t_end": 0.5}}),
                        ("/api/stability", {"bicycle": bike})):
        r = client.post(route, json=body)
        assert r.status_code == 422 and words in r.text, (route, r.status_code, r.text[:300])
    path = tmp_path / "bike.toml"
    path.write_text(tomli_w.dumps(bike))
    cli = subprocess.run([sys.executable, "-m", "robi", "simulate", "-b", str(path),
                          "--t-end", "0.2", "-o", str(tmp_path / "run.nc")],
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 2 and words in cli.stderr and "Traceback" not in cli.stderr, \
        cli.stderr[-600:]


def test_a_route_that_fails_answers_500_and_the_connection_lives_on():
    """Starlette re-raised the error to the server, which dropped the kept-alive connection."""
    import uvicorn

    app = create_app(tempfile.mkdtemp(prefix="robi-contain-"))

    def fails() -> dict:
        raise RuntimeError("a defect")

    app.add_api_route("/api/fails", fails, methods=["GET"])
    app.router.routes.insert(0, app.router.routes.pop())  # ahead of the front end's mount
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="critical"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    end = time.monotonic() + 30
    while not server.started and time.monotonic() < end:
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        for _ in range(5):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            conn.request("GET", "/api/fails")
            first = conn.getresponse()
            assert first.status == 500 and b"goes on" in first.read()
            conn.request("GET", "/api/presets")  # the same connection
            second = conn.getresponse()
            assert second.status == 200 and second.read()
            conn.close()
    finally:
        server.should_exit = True
        thread.join(10)


_coord = st.floats(-1.5, 1.5, allow_nan=False)
_moment = st.floats(-3.0, 12.0, allow_nan=False)
_point = st.tuples(st.floats(-0.5, 1.0), st.floats(-0.4, 0.4), st.floats(0.0, 2.0))


@st.composite
def _riders(draw) -> dict:
    hinge: dict = {"stiffness": draw(st.floats(0.0, 2000.0)),
                   "damping": draw(st.floats(0.0, 100.0))}
    if draw(st.booleans()):
        d = [draw(_moment) for _ in range(3)]
        off = [draw(st.floats(-2.0, 2.0)) for _ in range(3)]
        skew = draw(st.sampled_from([0.0, 0.0, 0.5]))
        inertia = [[d[0], off[0], off[1]], [off[0] + skew, d[1], off[2]],
                   [off[1], off[2], d[2]]]
        hinge["upper_body"] = {"mass": draw(st.floats(0.5, 120.0)),
                               "com": [draw(_coord) for _ in range(3)], "inertia": inertia}
        if draw(st.integers(0, 5)):
            hinge["hinge_point"] = list(draw(_point))
    if draw(st.booleans()):
        arms: dict = {"stiffness": draw(st.floats(0.0, 5000.0))}
        if "upper_body" in hinge or draw(st.booleans()):
            arms["shoulder"] = list(draw(_point))
        if draw(st.booleans()):
            arms["grip"] = list(draw(_point))
        hinge["arms"] = arms
    bike = copy.deepcopy(RIDER)
    bike["rider"]["hinge"] = hinge
    return bike


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(bike=_riders(), kind=st.sampled_from(["robi", "whipple"]))
def test_a_generated_rider_is_refused_at_validation_or_runs_to_a_physical_result(bike, kind):
    try:
        bicycle = Bicycle.from_dict(bike)
    except BicycleError as exc:
        assert "rider" in str(exc)  # refused at validation, naming the rider's field
        return
    model = model_of(bicycle, kind)  # never a late failure: it builds, and it runs
    run = simulate(model, t_end=0.3, speed=5.0, lean0=0.01, fall_angle=math.pi / 2)
    for name in ("lean", "steer", "rider_lean"):
        assert np.all(np.isfinite(np.asarray(getattr(run, name))))
    assert run.time[-1] > 0.0


THESIS = load("thesis-2006").model_dump(mode="json", exclude_none=True)
LEANING = _hinged()
_actuators = st.lists(st.sampled_from(["lean", "steer", "rider_lean"]), min_size=1, max_size=3)


@st.composite
def _controllers(draw) -> dict:
    spec: dict = {"kind": draw(st.sampled_from(["lqr", "scheduled", "pid"]))}
    if draw(st.booleans()):
        spec["design_speed"] = draw(st.one_of(st.floats(-5.0, 60.0), st.just(math.nan)))
    if draw(st.booleans()):
        spec["actuators"] = draw(_actuators)
    if draw(st.booleans()):
        spec["actuator"] = draw(st.sampled_from(["lean", "steer", "wheel", "rider_lean"]))
        spec["kp"], spec["kd"] = draw(st.floats(-50, 50)), draw(st.floats(-10, 10))
    if draw(st.booleans()):
        spec["limits"] = draw(st.lists(st.floats(-1.0, 50.0), min_size=3, max_size=4))
    if draw(st.booleans()):
        spec["period"] = draw(st.sampled_from([0.001, 0.002, 0.01]))
    return spec


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(bike=st.sampled_from([THESIS, LEANING]), kind=st.sampled_from(["robi", "whipple"]),
       spec=_controllers(), speed=st.floats(1.0, 10.0))
def test_a_generated_controller_is_refused_at_validation_or_runs(bike, kind, spec, speed):
    """Duplicate actuators, a rider's lean where nobody leans, a design speed out of (0, 50]."""
    from pydantic import ValidationError

    from robi.interfaces.web.jobs import build_controller
    from robi.interfaces.web.schemas import RunRequest

    try:
        req = RunRequest.model_validate({"bicycle": bike, "model": kind, "controller": spec,
                                         "initial": {"speed": speed, "lean0": 0.01},
                                         "solver": {"t_end": 0.3}})
    except ValidationError as exc:
        assert exc.errors()[0]["loc"][:1] in (("controller",), ())
        return
    model = model_of(req.bicycle, kind)
    controller = build_controller(req.controller, model, speed)
    run = simulate(model, t_end=0.3, speed=speed, lean0=0.01, controller=controller)
    assert np.all(np.isfinite(np.asarray(run.lean))) and run.time[-1] > 0.0
