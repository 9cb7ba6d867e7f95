"""The web API: bicycles, runs, persistence, limits and the 422s (FastAPI TestClient)."""

from __future__ import annotations

import copy
import sqlite3
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from robi.interfaces.web.app import create_app


@pytest.fixture(scope="module")
def components() -> dict:
    with TestClient(create_app(_tmp()), base_url="http://127.0.0.1") as c:
        return c.get("/api/presets/robi-components").json()


def _tmp():
    import tempfile

    return tempfile.mkdtemp(prefix="robi-web-")


@pytest.fixture()
def client(tmp_path):
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        yield c


def _wait(c, run_id, timeout=120.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        row = c.get(f"/api/runs/{run_id}", params={"wait": 0.5}).json()
        if row["status"] not in ("queued", "running"):
            return row
    raise AssertionError(f"run {run_id} did not finish")


def test_presets_schema_and_properties(client, components):
    names = [p["name"] for p in client.get("/api/presets").json()]
    assert {"thesis-2006", "robi-components"} <= set(names)
    schema = client.get("/api/schema/bicycle").json()
    assert "geometry" in schema["properties"] and "$defs" in schema
    props = client.post("/api/bicycle/properties", json={"bicycle": components}).json()
    assert len(props["links"]) == 3 and props["rider_mass"] is None
    assert props["total_mass"] == pytest.approx(sum(p["mass"] for p in props["parts"]))
    assert {p["kind"] for p in props["scene"]} >= {"ring", "tube", "box"}
    with_rider = copy.deepcopy(components)
    with_rider["rider"] = {"mass": 60.0}
    props2 = client.post("/api/bicycle/properties", json={"bicycle": with_rider}).json()
    assert props2["links"][0]["mass"] == pytest.approx(props["links"][0]["mass"] + 60.0)
    assert props2["rider_mass"] == pytest.approx(60.0)
    assert client.get("/api/presets/nope").status_code == 404


def test_an_angle_out_of_bounds_is_said_in_degrees_too(client, components):
    """The page shows angles in degrees: a bound's message gives both units."""
    bad = copy.deepcopy(components)
    bad["geometry"]["steer_axis_tilt"] = 1.8
    r = client.post("/api/bicycle/properties", json={"bicycle": bad})
    msg = r.json()["detail"][0]["msg"]
    assert r.status_code == 422 and "1.5708 rad (90°)" in msg and "1.8 rad (103.132°)" in msg
    r = client.post("/api/runs", json={"bicycle": components, "initial": {"lean0": 2.0}})
    assert "(114.592°)" in r.json()["detail"][0]["msg"]
    r = client.post("/api/runs", json={"bicycle": components, "initial": {"speed": 1e9}})
    assert "°" not in r.text  # a speed is no angle


def test_measured_bicycles_are_presets(client):
    """Meijaard's benchmark and the measured bicycles of bicycleparameters; the benchmark's
    weave and capsize speeds are the published 4.292 and 6.024 m/s (Meijaard et al. 2007)."""
    listed = {p["name"]: p for p in client.get("/api/presets").json()}
    assert listed["Benchmark"]["group"] == "measured" and listed["Benchmark"]["available"]
    assert not listed["Browser"]["available"] and "rear frame" in listed["Browser"]["reason"]
    r = client.get("/api/presets/Browser")
    assert r.status_code == 409 and "not a physical body" in r.json()["detail"]
    bench = client.get("/api/presets/Benchmark").json()
    assert bench["rear_wheel"]["radius"] == 0.3 and bench["geometry"]["wheel_radius"] == 0.35
    s = client.post("/api/stability", json={"bicycle": bench, "speed_max": 10.0,
                                             "points": 51}).json()
    whipple = next(m for m in s["models"] if m["kind"] == "whipple")
    assert whipple["stable"] == [{"from": pytest.approx(4.292382, abs=1e-6),
                                  "to": pytest.approx(6.024262, abs=1e-6),
                                  "from_mode": "weave", "to_mode": "capsize"}]


def test_bad_values_are_422_with_the_field(client, components):
    bad = copy.deepcopy(components)
    bad["geometry"]["wheel_radius"] = -0.3
    r = client.post("/api/bicycle/properties", json={"bicycle": bad})
    assert r.status_code == 422
    err = r.json()["detail"][0]
    assert err["loc"] == ["body", "bicycle", "geometry", "wheel_radius"]
    assert "greater than 0" in err["msg"]
    bad = copy.deepcopy(components)
    bad["geometry"]["wheel_radius"] = "abc"
    assert client.post("/api/bicycle/properties", json={"bicycle": bad}).status_code == 422
    r = client.post("/api/runs", json={"bicycle": components, "torques": {"steer": "open('x')"}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "torques", "steer"]
    assert "not allowed" in r.json()["detail"][0]["msg"]
    r = client.post("/api/runs", json={"bicycle": components, "solver": {"t_end": 1e6}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "t_end"
    r = client.post("/api/runs", json={"bicycle": components,
                                       "solver": {"t_end": 100, "output_dt": 1e-4}})
    assert r.status_code == 422 and "output intervals; allowed: at most 100,000" in r.text
    yeadon = copy.deepcopy(components)
    yeadon["rider"] = {"yeadon_measurements": "/etc/passwd"}
    r = client.post("/api/bicycle/properties", json={"bicycle": yeadon})
    assert r.status_code == 422 and "reads no files" in r.text
    assert client.get("/api/runs/notanid").status_code == 422
    assert client.get("/api/runs/0123456789abcdef").status_code == 404


def test_request_size_is_limited(client):
    r = client.post("/api/bicycle/from-toml", content=b"{" + b" " * 2_000_000 + b"}",
                    headers={"content-type": "application/json"})
    assert r.status_code == 413 and "too large" in r.text


def test_toml_round_trip(client, components):
    t = client.post("/api/bicycle/toml", json={"bicycle": components}).json()
    assert t["filename"] == "robi-components.toml" and "[geometry]" in t["toml"]
    back = client.post("/api/bicycle/from-toml", json={"toml": t["toml"]}).json()
    assert back == components
    yeadon = t["toml"] + '\n[rider]\nyeadon_measurements = "/etc/passwd"\n'
    r = client.post("/api/bicycle/from-toml", json={"toml": yeadon})
    assert r.status_code == 422 and "reads no files" in r.text  # never opened
    r = client.post("/api/bicycle/from-toml", json={"toml": "name = 3\n"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "toml"]
    assert "geometry" in r.json()["detail"][0]["msg"]


def test_packed_run_data_is_the_same_run_exactly(client, components):
    """encoding=base64 (what the page asks for): the float64 arrays bit for bit, NaN kept,
    sent uncompressed; the default lists compressed as before."""
    import base64

    from robi.integrate.result import read_netcdf

    row = _wait(client, client.post("/api/runs", json={
        "bicycle": components, "initial": {"omega0": 40.0, "lean0": 0.01},
        "torques": {"steer": "sine:amplitude=0.1,frequency=1"}}).json()["id"])
    url = f"/api/runs/{row['id']}/data"
    gz = {"Accept-Encoding": "gzip"}
    plain = client.get(url, params={"max_points": 80}, headers=gz)
    packed = client.get(url, params={"max_points": 80, "encoding": "base64"}, headers=gz)
    assert plain.headers.get("content-encoding") == "gzip"
    assert "content-encoding" not in packed.headers
    plain, packed = plain.json(), packed.json()

    def unpack(p):
        assert p["dtype"] == "<f8"
        return np.frombuffer(base64.b64decode(p["base64"]), "<f8").reshape(p["shape"])

    assert np.array_equal(unpack(packed["time"]), plain["time"])
    assert packed["variables"].keys() == plain["variables"].keys()
    for name, v in packed["variables"].items():
        values = np.array(plain["variables"][name]["values"], dtype=float)  # null: NaN
        assert np.array_equal(unpack(v["values"]), values, equal_nan=True), name
        assert v["units"] == plain["variables"][name]["units"]
    # exactly the saved run's samples (the file, not a copy printed in decimal)
    saved = read_netcdf(client.app.state.store.path(row["id"]))
    idx = np.searchsorted(saved["time"], unpack(packed["time"]))
    assert np.array_equal(unpack(packed["variables"]["torque"]["values"]), saved["torque"][idx])
    assert client.get(url, params={"encoding": "text"}).status_code == 422


def test_a_long_poll_answers_when_the_run_ends(client, components):
    """The long poll is woken by the run's end (Jobs.when_ended), not by polling its state."""
    calls = []
    jobs = client.app.state.jobs
    # 60,000 samples: still going when its id comes back
    run_id = client.post("/api/runs", json={"bicycle": components, "solver": {
        "t_end": 60.0, "output_dt": 0.001}}).json()["id"]
    assert jobs.when_ended(run_id, lambda: calls.append(run_id))
    row = client.get(f"/api/runs/{run_id}", params={"wait": 2.0}).json()
    while row["status"] in ("queued", "running"):
        row = client.get(f"/api/runs/{run_id}", params={"wait": 2.0}).json()
    assert row["status"] == "done"
    assert calls == [run_id]  # once, after the row said done
    assert jobs.when_ended(run_id, lambda: calls.append("late")) is False  # it has ended
    assert jobs.when_ended("0" * 16, lambda: None) is False


def test_a_runs_results_are_served_as_soon_as_computed_while_its_file_is_saved(
        client, components, monkeypatch):
    """data?wait answers when the results are in memory; the row says done once saved."""
    import threading

    from robi.integrate import result

    saving, release = threading.Event(), threading.Event()
    real = result.write_atomic

    def slow_save(path, data):
        saving.set()
        assert release.wait(30)  # the file is held back until the data have been served
        return real(path, data)

    monkeypatch.setattr(result, "write_atomic", slow_save)
    r = client.post("/api/runs", json={"bicycle": components, "name": "early",
                                       "initial": {"omega0": 40.0}})
    assert r.json()["name"] == "early"  # the page names its plot before the list is read
    run_id = r.json()["id"]
    path = client.app.state.store.path(run_id)
    try:
        d = client.get(f"/api/runs/{run_id}/data", params={"wait": 2.0, "max_points": 50})
        assert d.status_code == 200 and len(d.json()["time"]) == 50
        assert not path.exists()  # served before its file was there (held back)
        row = client.get(f"/api/runs/{run_id}").json()
        assert row["status"] == "running"  # not "done" until the file is on the disk
    finally:
        release.set()
    row = _wait(client, run_id)
    assert row["status"] == "done" and path.exists()
    again = client.get(f"/api/runs/{run_id}/data", params={"max_points": 50}).json()
    assert again["variables"]["lean"] == d.json()["variables"]["lean"]


def test_the_data_long_poll_answers_a_run_that_ends_without_results(client, components,
                                                                    monkeypatch):
    import threading

    from robi.interfaces.web.jobs import Jobs

    jobs, going = client.app.state.jobs, threading.Event()

    def stuck(req, progress):  # a run that goes on until told, then fails
        assert going.wait(30)
        raise ValueError("no results")

    monkeypatch.setattr(Jobs, "_simulate", staticmethod(stuck))
    run_id = client.post("/api/runs", json={"bicycle": components}).json()["id"]
    t = time.monotonic()
    r = client.get(f"/api/runs/{run_id}/data", params={"wait": 0.3})
    assert r.status_code == 409 and "no results yet" in r.text  # still going after 0.3 s
    assert 0.25 < time.monotonic() - t < 5
    threading.Timer(0.2, going.set).start()
    t = time.monotonic()
    r = client.get(f"/api/runs/{run_id}/data", params={"wait": 2.0})
    assert r.status_code == 409 and "no results yet (failed)" in r.text
    assert time.monotonic() - t < 1.5  # woken by the failure, not after the 2 s
    assert jobs.when_computed(run_id, lambda: None) is False  # not active any more
    assert jobs.when_computed("0" * 16, lambda: None) is False


def test_a_run_looks_ended_only_once_its_row_says_how(client, components, monkeypatch):
    """A status read while the row is written says running, never done without a summary."""
    from robi.interfaces.web.store import RunStore

    jobs, seen = client.app.state.jobs, []
    real = RunStore.update

    def update(self, run_id, **fields):
        if fields.get("status") == "done":
            seen.append(jobs.progress(run_id))  # what a long poll would answer meanwhile
        return real(self, run_id, **fields)

    monkeypatch.setattr(RunStore, "update", update)
    run_id = client.post("/api/runs", json={"bicycle": components}).json()["id"]
    row = _wait(client, run_id)
    assert row["status"] == "done" and row["summary"]["samples"] > 100
    assert [s[0] for s in seen] == ["running"]  # before: "done", and the row had no summary


def test_a_run_end_to_end(client, components):
    r = client.post("/api/runs", json={"bicycle": components, "name": "first",
                                       "initial": {"omega0": 40.0, "lean0": 0.01},
                                       "torques": {"steer": "sine:amplitude=0.1,frequency=1"}})
    assert r.status_code == 202
    run_id = r.json()["id"]
    row = _wait(client, run_id)
    assert row["status"] == "done" and row["summary"]["samples"] > 100
    data = client.get(f"/api/runs/{run_id}/data", params={"max_points": 50}).json()
    assert len(data["time"]) <= 50
    v = data["variables"]
    for name in ("lean", "steer", "wheel_rate", "torque", "inertial", "gravity", "coriolis",
                 "kinetic_energy", "potential_energy", "total_energy"):
        assert name in v, name
    assert v["lean"]["units"] == "rad" and data["labels"]["joint"] == ["lean", "steer", "wheel"]
    assert max(abs(row[1]) for row in v["torque"]["values"]) > 0.05  # the steer input
    scene = client.get(f"/api/runs/{run_id}/scene", params={"max_frames": 30}).json()
    assert len(scene["motions"]) == len(scene["time"]) <= 30
    assert np.allclose(np.array(scene["motions"][0][0]).reshape(4, 4)[:3, 3], 0.0, atol=1e-12)
    for fmt, kind in (("nc", "netcdf"), ("csv", "csv"), ("png", "png")):
        d = client.get(f"/api/runs/{run_id}/download/{fmt}")
        assert d.status_code == 200 and kind in d.headers["content-type"], fmt
        assert "first." + fmt in d.headers["content-disposition"]
    assert [x["id"] for x in client.get("/api/runs").json()] == [run_id]
    assert client.delete(f"/api/runs/{run_id}").json()["deleted"]
    assert client.get(f"/api/runs/{run_id}").status_code == 404


def test_a_leaning_rider_runs_end_to_end(client, components):
    """The hinge from JSON, the rider's torque and start; its lean in the data, the upper
    body as a fourth link in 3D; refused (422) where nobody leans."""
    leaning = {**components, "rider": {"mass": 70.0, "hinge": {"stiffness": 300.0,
                                                                "damping": 15.0}}}
    r = client.post("/api/runs", json={"bicycle": leaning, "initial": {"omega0": 40.0,
                                                                       "rider_lean0": 0.1},
                                       "solver": {"t_end": 1.0},
                                       "torques": {"rider_lean": "sine:amplitude=4,frequency=2"}})
    assert r.status_code == 202, r.text
    row = _wait(client, r.json()["id"])
    assert row["status"] == "done", row
    data = client.get(f"/api/runs/{row['id']}/data", params={"max_points": 50}).json()
    v = data["variables"]
    assert v["rider_lean"]["units"] == "rad" and v["rider_lean"]["values"][0] == 0.1
    assert data["labels"]["joint"] == ["lean", "steer", "wheel", "rider_lean"]
    assert "spring_energy" in v
    scene = client.get(f"/api/runs/{row['id']}/scene", params={"max_frames": 10}).json()
    assert {p["link"] for p in scene["parts"] if p["name"].startswith("rider")} == {0, 3}
    assert len(scene["motions"][0]) == 4
    # the upper body turns about the hip's roll axis relative to the rear frame
    last = np.array(scene["motions"][-1])
    assert not np.allclose(last[3], last[0])
    for body in ({"bicycle": components, "torques": {"rider_lean": "1"}},
                 {"bicycle": components, "initial": {"rider_lean0": 0.1}},
                 {"bicycle": components, "controller": {"kind": "lqr",
                                                         "actuators": ["rider_lean"]}}):
        r = client.post("/api/runs", json=body)
        assert r.status_code == 422, r.text
    r = client.post("/api/runs", json={"bicycle": leaning, "torques": {"rider_lean": "2*("}})
    assert r.status_code == 422 and "rider_lean" in r.text


def test_a_leaning_rider_on_the_whipple_bicycle(client, components):
    """The same hinged rider on the rolling bicycle: its lean in the data, its upper body a fifth
    body in 3D, and the eigenvalues of both models with the rider's modes."""
    leaning = {**components, "rider": {"mass": 70.0, "hinge": {"stiffness": 400.0,
                                                                "damping": 20.0}}}
    r = client.post("/api/runs", json={"bicycle": leaning, "model": "whipple",
                                       "initial": {"speed": 5.0, "rider_lean0": 0.05},
                                       "solver": {"t_end": 1.0},
                                       "torques": {"rider_lean": "-2*rider_lean"}})
    assert r.status_code == 202, r.text
    row = _wait(client, r.json()["id"])
    assert row["status"] == "done", row
    data = client.get(f"/api/runs/{row['id']}/data", params={"max_points": 50}).json()
    v = data["variables"]
    assert v["rider_lean"]["values"][0] == pytest.approx(0.05) and "spring_energy" in v
    assert data["labels"]["actuator"] == ["lean", "steer", "wheel", "rider_lean"]
    scene = client.get(f"/api/runs/{row['id']}/scene", params={"max_frames": 10}).json()
    assert len(scene["motions"][0]) == 5
    assert {p["link"] for p in scene["parts"] if p["name"].startswith("rider")} == {0, 4}
    st = client.post("/api/stability", json={"bicycle": leaning, "speed_max": 10.0,
                                             "points": 21})
    assert st.status_code == 200, st.text
    res = st.json()
    of = {m["kind"]: m for m in res["models"]}
    assert len(of["whipple"]["real"][0]) == 6 and len(of["robi"]["real"][0]) == 6
    assert of["whipple"]["modes"].count("rider") == 2 and "weave" in of["whipple"]["modes"]
    (stable,) = of["whipple"]["stable"]
    assert 0.0 < stable["from"] < stable["to"] < 10.0
    # hands-free: an LQR on the rider's hip torque alone balances it at 4 m/s
    r = client.post("/api/runs", json={
        "bicycle": leaning, "model": "whipple", "initial": {"speed": 4.0, "lean0": 0.05},
        "solver": {"t_end": 6.0}, "controller": {"kind": "lqr", "actuators": ["rider_lean"],
                                                 "limits": [1e3, 1e3, 1e3, 150.0]}})
    assert r.status_code == 202, r.text
    row = _wait(client, r.json()["id"])
    assert row["status"] == "done", row
    v = client.get(f"/api/runs/{row['id']}/data", params={"max_points": 100}).json()["variables"]
    assert abs(v["lean"]["values"][-1]) < 0.01
    hip = [u[3] for u in v["control_torque"]["values"]]
    assert 1.0 < max(abs(x) for x in hip) <= 150.0


def test_whipple_run_and_stability(client, components):
    r = client.post("/api/runs", json={"bicycle": components, "model": "whipple",
                                       "initial": {"speed": 4.0, "lean0": 0.05}})
    row = _wait(client, r.json()["id"])
    assert row["status"] == "done", row["message"]
    data = client.get(f"/api/runs/{row['id']}/data").json()
    assert {"x_front", "speed", "pitch"} <= set(data["variables"])
    scene = client.get(f"/api/runs/{row['id']}/scene", params={"max_frames": 5}).json()
    assert len(scene["motions"][0]) == 4  # rear frame, rear wheel, front frame, front wheel
    s = client.post("/api/stability", json={"bicycle": components, "speed_max": 8,
                                            "points": 50}).json()
    of = {m["kind"]: m for m in s["models"]}
    assert len(s["speed"]) == 50 and 3.0 < of["whipple"]["stable"][0]["from"] < of[
        "whipple"]["stable"][0]["to"] < 6.0
    assert max(max(row) for row in of["robi"]["real"]) > 0  # ROBI never self-stabilises
    assert of["robi"]["stable"] == [] and of["robi"]["modes"] is None
    assert "rear wheel: components" in of["whipple"]["notes"]
    cl = client.post("/api/stability", json={"bicycle": components, "speed_max": 8, "points": 9,
                                             "model": "robi", "controller": {"kind": "lqr"}})
    worst = [max(x for x in row if x is not None) for row in cl.json()["closed_loop_real"]]
    assert max(worst[1:]) < 0  # LQR, designed at each speed, holds ROBI at 1–8 m/s
    # a blank design speed means the speed it runs at, as in a run: each point is the design
    # at that speed (the controller view's eigenvalues), a given one is one design for all
    at = client.post("/api/control/design", json={"bicycle": components, "model": "robi",
                                                  "controller": {"kind": "lqr"}, "speed": 6.0})
    row = next(r for v, r in zip(cl.json()["speed"], cl.json()["closed_loop_real"],
                                 strict=True) if v == 6.0)
    expected = sorted(at.json()["closed_loop"]["real"])
    assert sorted(x for x in row if x is not None) == pytest.approx(expected, abs=1e-9)
    one = client.post("/api/stability", json={"bicycle": components, "speed_max": 8,
                                              "points": 9, "model": "robi", "controller": {
                                                  "kind": "lqr", "design_speed": 4.0}}).json()
    assert "4" in one["closed_loop_name"] and one["closed_loop_real"] != cl.json()[
        "closed_loop_real"]


def _long(components) -> dict:
    # held up by a lean torque, so it runs all 120 s, at a tolerance that takes ~10⁶ steps
    return {"bicycle": components, "initial": {"omega0": 5.0, "lean0": 0.05},
            "torques": {"lean": "-4000*lean - 400*lean_rate"},
            "solver": {"t_end": 120, "rtol": 1e-13, "atol": 1e-14, "fall_angle": 3.14,
                       "method": "RK23", "output_dt": 0.01}}


def test_cancel_keeps_what_was_computed(client, components):
    run_id = client.post("/api/runs", json=_long(components)).json()["id"]
    for _ in range(2000):  # cancel once it has computed something
        if client.get(f"/api/runs/{run_id}").json()["progress"] > 0:
            break
        time.sleep(0.005)
    assert client.post(f"/api/runs/{run_id}/cancel").json()["cancelling"] is True
    row = _wait(client, run_id)
    assert row["status"] == "cancelled" and row["message"] == "Cancelled."
    assert 0 < row["summary"]["t_last"] < 120  # what it had reached is kept
    assert client.get(f"/api/runs/{run_id}/download/nc").status_code == 200
    assert client.post(f"/api/runs/{run_id}/cancel").json()["cancelling"] is False


def test_wall_time_limit(client, components, monkeypatch):
    from robi.interfaces.web import schemas

    monkeypatch.setitem(schemas.LIMITS, "run_wall_s", 0.05)
    row = _wait(client, client.post("/api/runs", json=_long(components)).json()["id"])
    assert row["status"] == "cancelled" and "wall-time limit" in row["message"]


def test_runs_survive_a_restart_and_unfinished_ones_are_marked(tmp_path, components):
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        run_id = c.post("/api/runs", json={"bicycle": components, "name": "keep me"}).json()["id"]
        assert _wait(c, run_id)["status"] == "done"
    db = sqlite3.connect(tmp_path / "runs.sqlite")
    db.execute("INSERT INTO runs (id, created, name, model, status, request) VALUES "
               "('00000000000000aa', 0, 'was running', 'robi', 'running', '{}')")
    db.commit()
    db.close()
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        rows = {r["id"]: r for r in c.get("/api/runs").json()}
        assert rows[run_id]["status"] == "done" and rows[run_id]["name"] == "keep me"
        assert rows["00000000000000aa"]["status"] == "interrupted"
        assert len(c.get(f"/api/runs/{run_id}/data").json()["time"]) > 10


def test_links_only_bicycles_and_cuboid_riders_from_json(client):
    """Tuples (COMs, rider size and position) arrive as JSON arrays."""
    thesis = client.get("/api/presets/thesis-2006").json()
    assert isinstance(thesis["rear_part"]["com"], list)
    props = client.post("/api/bicycle/properties", json={"bicycle": thesis}).json()
    assert props["links"][0]["mass"] == pytest.approx(thesis["rear_part"]["mass"])
    assert {p["kind"] for p in props["scene"]} == {"ellipsoid", "ring"}
    thesis["rider"] = {"mass": 50.5, "size": [0.3, 0.35, 0.48], "position": [0.3, 0.0, 1.15]}
    props = client.post("/api/bicycle/properties", json={"bicycle": thesis}).json()
    assert props["rider_mass"] == pytest.approx(50.5)


def test_controller_design_and_a_controlled_run(client, components):
    d = client.post("/api/control/design", json={"bicycle": components, "model": "whipple",
                                                 "speed": 2.5}).json()
    assert d["stable"] and max(d["open_loop"]["real"]) > 0 and len(d["gains"]) == 3
    r = client.post("/api/runs", json={
        "bicycle": components, "model": "whipple", "initial": {"speed": 2.5, "lean0": 0.17},
        "controller": {"kind": "lqr", "limits": [1e9, 20.0, 1e9]},
        "torques": {"lean": "pulse:amplitude=50,period=100,width=0.1,start=5"}})
    row = _wait(client, r.json()["id"])
    assert row["status"] == "done", row["message"]
    data = client.get(f"/api/runs/{row['id']}/data").json()["variables"]
    steer = [u[1] for u in data["control_torque"]["values"]]
    assert max(abs(x) for x in steer) <= 20.0 + 1e-9
    assert abs(data["lean"]["values"][-1]) < 0.01
    assert max(u[0] for u in data["disturbance_torque"]["values"]) == pytest.approx(50.0)
    none = client.post("/api/control/design", json={"bicycle": components,
                                                    "controller": {"kind": "none"}})
    assert none.status_code == 422 and none.json()["detail"][0]["loc"][-1] == "kind"
    bad = client.post("/api/runs", json={"bicycle": components,
                                         "controller": {"kind": "lqr", "limits": [1, -1, 1]}})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][:2] == ["body",
                                                                            "controller"]


def test_api_docs_work_offline_and_the_bundle_is_sent_compressed(client):
    import re

    from robi.interfaces.web.app import STATIC

    if not (STATIC / "index.html").exists():
        pytest.skip("the front end is not built (make test builds it first)")
    page = client.get("/docs")
    assert page.status_code == 200 and "swagger-ui" in page.text.lower()
    urls = re.findall(r"(?:src|href|url)\s*[=:]\s*[\"']([^\"']+)[\"']", page.text)
    assert urls and not [u for u in urls if re.match(r"(https?:)?//", u)]  # before: a CDN
    for url in urls:
        assert client.get(url).status_code == 200, url
    assert client.get("/redoc").status_code == 404  # ReDoc comes only from a CDN: none
    index = client.get("/")
    script = re.search(r"assets/[^\"']+\.js", index.text).group(0)
    r = client.get("/" + script, headers={"accept-encoding": "gzip"})
    assert r.headers["content-encoding"] == "gzip"
    assert "immutable" in r.headers["cache-control"]  # named by its content: kept
    assert index.headers["cache-control"] == "no-cache"  # the page: asked for anew
    largest = max((STATIC / "assets").glob("*.js"), key=lambda f: f.stat().st_size)
    r = client.get(f"/assets/{largest.name}", headers={"accept-encoding": "gzip"})
    assert r.headers["content-encoding"] == "gzip"
    assert r.num_bytes_downloaded < 0.4 * len(r.content)  # before: 5.2 MB sent as it is


def test_the_drawing_is_svg_and_bad_bicycles_are_422(client, components):
    r = client.post("/api/bicycle/drawing", json={"bicycle": components})
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert r.text.lstrip().startswith("<?xml") and "<svg" in r.text
    bad = {**components, "geometry": {**components["geometry"], "wheel_radius": -1}}
    assert client.post("/api/bicycle/drawing", json={"bicycle": bad}).status_code == 422


def test_a_steady_turn_and_the_hands_free_circles(client):
    """POST /api/turn is the library's steady turn with its eigenvalues; the hands-free branch
    leaves straight running at the benchmark's published capsize speed; what has no turn is a
    422 naming the field."""
    from robi.models import model_of
    from robi.study.turns import steady_turn
    from robi.whipple.measured import measured_bicycle

    bench = client.get("/api/presets/Benchmark").json()
    r = client.post("/api/turn", json={"bicycle": bench, "speed": 4.0, "lean": 0.2})
    assert r.status_code == 200, r.text
    got = r.json()
    want = steady_turn(model_of(measured_bicycle("Benchmark"), "whipple"), 4.0, lean=0.2)
    assert got["steer"] == pytest.approx(want.steer, abs=1e-12)
    assert got["steer_torque"] == pytest.approx(want.steer_torque, abs=1e-10)
    assert got["stable"] is True and len(got["eigenvalues"]["real"]) == 4
    assert got["rider_lean"] is None and got["hip_torque"] is None
    left = client.post("/api/turn", json={"bicycle": bench, "speed": 5.0, "lean": None,
                                          "radius": -10.0}).json()
    assert left["radius"] == pytest.approx(-10.0) and left["lean"] < 0
    branch = client.post("/api/turn/hands-free", json={"bicycle": bench}).json()
    assert branch["start_speed"] == pytest.approx(6.024262, abs=1e-6)
    assert len(branch["folds"]) == 1 and "upright" in branch["stopped"]
    for body, loc in (({"model": "robi"}, "model"), ({"radius": 3.0}, None),
                      ({"lean": 2.0}, "lean"), ({"speed": 0.0}, "speed")):
        bad = client.post("/api/turn", json={"bicycle": bench, "speed": 4.0, "lean": 0.2,
                                             **body})
        assert bad.status_code == 422, (body, bad.text)
        if loc:
            assert loc in bad.json()["detail"][0]["loc"], bad.text


def test_a_steer_torque_map_through_the_api(client):
    """POST /api/turn/map is the library's map, by lean then speed, with each lean's reversal
    speed; a leaning rider into the turn changes it; bad grids are 422s naming the field."""
    from robi.models import model_of
    from robi.study.turns import turn_map
    from robi.whipple.measured import measured_bicycle

    bench = client.get("/api/presets/Benchmark").json()
    r = client.post("/api/turn/map", json={"bicycle": bench, "speed_min": 2.0,
                                           "speed_max": 9.0, "speeds": 8,
                                           "leans": [0.1, 0.2]})
    assert r.status_code == 200, r.text
    got = r.json()
    want = turn_map(model_of(measured_bicycle("Benchmark"), "whipple"),
                    np.linspace(2.0, 9.0, 8), [0.1, 0.2])
    np.testing.assert_allclose(got["steer_torque"], want.steer_torque.values.T, rtol=1e-9)
    np.testing.assert_allclose(got["reversal_speed"], want.reversal_speed.values, rtol=1e-9)
    assert got["lean"] == [0.1, 0.2] and len(got["speed"]) == 8 and got["failed"] == 0
    components = client.get("/api/presets/robi-components").json()
    leaning = {**components, "rider": {"mass": 70.0, "hinge": {"stiffness": 400.0,
                                                               "damping": 20.0}}}
    body = {"bicycle": leaning, "speeds": 5, "leans": [0.2]}
    passive = client.post("/api/turn/map", json=body).json()
    into = client.post("/api/turn/map", json={**body, "into_turn": 0.1}).json()
    assert passive["steer_torque"] != into["steer_torque"]
    for bad, loc in (({"speeds": 500}, "speeds"), ({"leans": [2.0]}, None),
                     ({"speed_max": 0.5}, None), ({"into_turn": 0.1}, None),
                     ({"model": "robi"}, "model")):
        answer = client.post("/api/turn/map", json={"bicycle": bench, **bad})
        assert answer.status_code == 422, (bad, answer.text)
        if loc:
            assert loc in answer.json()["detail"][0]["loc"], answer.text


def test_a_course_ridden_through_the_api(client):
    """GET /api/courses lists the presets with their files; POST /api/course rides one on the
    nonlinear model as the library does; a course file is ridden too; what cannot be is a 422
    naming the field."""
    from robi.course import preset
    from robi.models import model_of
    from robi.study.courses import ride
    from robi.whipple.measured import measured_bicycle

    listed = {c["name"]: c for c in client.get("/api/courses").json()}
    assert set(listed) == {"lane-change", "slalom", "circle", "figure-eight"}
    bench = client.get("/api/presets/Benchmark").json()
    got = client.post("/api/course", json={"bicycle": bench, "course": "lane-change",
                                           "speed": 5.0}).json()
    here = ride(model_of(measured_bicycle("Benchmark"), "whipple"), preset("lane-change"), 5.0,
                limits=[50.0])
    assert got["finished"] is True and got["lateral_max"] == pytest.approx(
        here.attrs["lateral_max"], rel=1e-9)
    assert got["peak_torques"]["steer"] == pytest.approx(here.attrs["peak_steer_torque"])
    assert got["x"][0] == 0.0 and len(got["course_x"]) > 100
    assert got["scene"] is None  # no frames asked for
    lane = listed["lane-change"]  # the ground of each preset, to draw before it is ridden
    np.testing.assert_allclose([lane["x"][-1], lane["y"][-1]], [got["course_x"][-1],
                                                                got["course_y"][-1]])
    assert lane["half_width"] == got["half_width"] == 0.75
    assert listed["slalom"]["cones"][0]["pass_on"] == "right"
    # the ride's 3D motion: the rear frame goes where the track says (design axes: y left)
    seen = client.post("/api/course", json={"bicycle": bench, "course": "lane-change",
                                            "speed": 5.0, "max_frames": 50}).json()["scene"]
    assert len(seen["time"]) == 50 and seen["time"][-1] == got["time"][-1]
    rear = np.array(seen["motions"])[:, 0].reshape(50, 4, 4)
    np.testing.assert_allclose(rear[-1, :2, 3], [here.x_rear[-1], -here.y_rear[-1]], atol=1e-6)
    wide = listed["circle"]["toml"].replace("radius = 8.0", "radius = 12.0")
    ridden = client.post("/api/course", json={"bicycle": bench, "course_toml": wide,
                                              "speed": 5.0}).json()
    assert ridden["finished"] is True and max(ridden["y"]) > 20.0  # the 12 m circle's far side
    for body, loc in (({"course": "oval"}, "course"), ({"model": "robi"}, "model"),
                      ({"course_toml": "[[segments]\n"}, "course_toml"),
                      ({"actuators": ["rider_lean"]}, None), ({"speed": 50.0}, "speed"),
                      ({"max_frames": 5000}, "max_frames")):
        bad = client.post("/api/course", json={"bicycle": bench, **body})
        assert bad.status_code == 422, (body, bad.text)
        if loc:
            assert loc in bad.json()["detail"][0]["loc"], bad.text


def _ended(client, job_id: str, seconds: float = 120.0) -> dict:
    """Poll an optimisation until it has ended."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        got = client.get(f"/api/optimal/{job_id}").json()
        if got["status"] not in ("queued", "running"):
            return got
        time.sleep(0.05)
    raise AssertionError(f"optimisation {job_id} still running after {seconds} s")


def test_an_optimal_manoeuvre_is_a_job_with_progress(client):
    """POST /api/optimal queues it (202); polling gives the iterations as they come and the
    result, the library's optimum, with its replay and 3D motion; a job can be cancelled;
    what cannot be is a 422 naming the field; an unknown job a 404."""
    pytest.importorskip("casadi")
    from robi.models import model_of
    from robi.optimal import lane_change
    from robi.whipple.measured import measured_bicycle

    bench = client.get("/api/presets/Benchmark").json()
    queued = client.post("/api/optimal", json={"bicycle": bench, "nodes": 41,
                                               "max_frames": 50})
    assert queued.status_code == 202, queued.text
    done = _ended(client, queued.json()["id"])
    assert done["status"] == "done", done
    want = lane_change(model_of(measured_bicycle("Benchmark"), "whipple"), nodes=41)
    result = done["result"]
    assert result["cost"] == pytest.approx(want.cost, rel=1e-9) and result["success"]
    assert [h[0] for h in done["history"]] == list(range(want.iterations + 1))
    assert result["replay_error"] < 1e-3 and len(result["scene"]["time"]) == 50
    assert list(result["torques"]) == ["steer"] and result["course_x"] == []
    # cancelled at its next iteration: a larger problem, stopped at once
    slow = client.post("/api/optimal", json={"bicycle": bench, "nodes": 201}).json()
    assert client.post(f"/api/optimal/{slow['id']}/cancel").status_code == 200
    assert _ended(client, slow["id"])["status"] == "cancelled"
    for body, loc in (({"model": "robi"}, "model"), ({"manoeuvre": "course",
                                                       "course": "oval"}, "course"),
                      ({"nodes": 5000}, "nodes"), ({"actuators": ["rider_lean"]}, None),
                      ({"manoeuvre": "course", "course": "figure-eight", "speed": 0.5},
                       "speed")):
        bad = client.post("/api/optimal", json={"bicycle": bench, **body})
        assert bad.status_code == 422, (body, bad.text)
        if loc:
            assert loc in bad.json()["detail"][0]["loc"], bad.text
    assert client.get("/api/optimal/0123456789abcdef").status_code == 404


def test_a_controller_that_cannot_be_is_refused_at_validation(client, components):
    """Duplicate actuators, or the rider's lean where nobody leans: 422 naming the field, for
    the design and the run alike (they answered 500 / failed late: issue 33)."""
    for ctrl, loc in (({"kind": "lqr", "actuators": ["steer", "steer"]}, "actuators"),
                      ({"kind": "lqr", "actuators": ["rider_lean"] * 3}, "actuators"),
                      ({"kind": "lqr", "actuators": ["rider_lean"]}, None),
                      ({"kind": "lqr", "limits": [1.0, 2.0, 3.0, 4.0]}, None)):
        for path, body in (("/api/control/design", {"speed": 5.0}), ("/api/runs", {})):
            answer = client.post(path, json={"bicycle": components, "model": "whipple",
                                             "controller": ctrl, **body})
            assert answer.status_code == 422, (path, ctrl, answer.text)
            said = answer.json()["detail"][0]
            assert (loc in said["loc"]) if loc else "only where the rider leans" in said["msg"]


def test_the_steer_limit_is_a_run_field_of_the_models_that_have_one(client, components):
    """The Whipple bicycle's run stopped on a steer limit the GUI did not show (issue 32,
    item 3): the registry says which models have one and its default; a run sets it."""
    import math

    models = {m["kind"]: m for m in client.get("/api/models").json()}
    assert models["whipple"]["steer_limit"] == 1.4 and models["robi"]["steer_limit"] is None
    r = client.post("/api/runs", json={"bicycle": components, "model": "whipple",
                                       "initial": {"speed": 2.0, "lean0": 0.05},
                                       "solver": {"t_end": 5.0, "steer_limit": 0.3}})
    assert r.status_code == 202, r.text
    row = _wait(client, r.json()["id"])
    assert row["message"].startswith("It stopped at t = ")
    assert f"the steer reached {math.degrees(0.3):.4g}° (the steer limit)" in row["message"]
    refused = client.post("/api/runs", json={"bicycle": components, "model": "robi",
                                             "solver": {"steer_limit": 0.3}})
    assert refused.status_code == 422 and "has no steer limit" in refused.text


def test_a_design_says_what_its_run_does_and_bounds_its_analysis(client, components):
    """The design said "stable" from the continuous loop alone (issue 32, item 3); its sampled
    analysis is bounded: a 1000-period delay is not a 12,000-state eigenproblem on the server."""
    fast = client.post("/api/control/design", json={
        "bicycle": components, "model": "whipple", "speed": 5.0,
        "controller": {"kind": "lqr", "period": 0.1}}).json()
    assert fast["stable"] and fast["sampled_stable"] is False
    assert fast["verdict"].startswith("NOT stable as run: sampled every 100 ms")
    ok = client.post("/api/control/design", json={
        "bicycle": components, "model": "whipple", "speed": 5.0,
        "controller": {"kind": "lqr"}}).json()
    assert ok["sampled_stable"] and 0 < ok["attraction"] <= ok["attraction_max"]
    assert ok["verdict"].startswith(("Stable only for starts below", "Stable as run"))
    limited = client.post("/api/control/design", json={
        "bicycle": components, "model": "whipple", "speed": 5.0,
        "controller": {"kind": "lqr", "limits": [50.0, 5.0, 50.0]}}).json()
    # the same eigenvalues, a smaller region: the runs saturate, the linear loop does not
    assert limited["sampled"] == ok["sampled"] and limited["attraction"] < ok["attraction"]
    assert "its torques saturating at their limits" in limited["verdict"]
    long = client.post("/api/control/design", json={
        "bicycle": components, "model": "whipple", "speed": 5.0,
        "controller": {"kind": "lqr", "delay": 1000}})
    assert long.status_code == 200 and long.json()["sampled_stable"] is None
    assert long.json()["verdict"].startswith("Not analysed as run")
