"""A third model plugs in through the model interface alone: a point-mass inverted-pendulum
bicycle (Åström, Klein & Lennartsson 2005, with a steer of its own inertia) is registered with
the integrator and with robi.models, and runs through simulate, controller design, a
closed-loop run and the web API, without any code of the package naming it."""

from __future__ import annotations

import math
import time
from typing import ClassVar, NamedTuple

import numpy as np
import pytest
from fastapi.testclient import TestClient

import robi
from robi import models
from robi._jit import jit
from robi.control import closed_loop_eigenvalues, lqr
from robi.inputs import ACTUATORS, compile_inputs, eval_program
from robi.integrate import rk
from robi.integrate.checks import MESSAGES, finite
from robi.integrate.result import Run
from robi.interfaces.web.app import create_app
from robi.protocol import BicycleModel
from robi.simulation import simulate

G, H, B, MASS, I_STEER, C_STEER, I_WHEEL, R = 9.81, 1.0, 1.0, 80.0, 0.2, 2.0, 12.0, 0.35


pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

class PendulumDynamics(NamedTuple):
    """[g, h, b, m, I_steer, c_steer, I_wheel, R] (SI)."""

    p: np.ndarray


@jit(inline=True)
def pendulum_rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """lean'' = (g/h) sin lean − v² cos(lean) steer / (h b) + τ_lean / (m h²);
    steer'' = (τ_steer − c ψ̇) / I_s; wheel'' = τ_wheel / I_w; v = R·θ̇."""
    for i in range(3):
        tau[i] = eval_program(ops, args, starts[i], starts[i + 1], pool, t, y, 3, stack)
    g, h, b, m, i_s, c_s, i_w, r = dynamics.p
    v = r * y[5]
    for i in range(3):
        out[row, i] = y[3 + i]
    out[row, 3] = (g / h) * math.sin(y[0]) - v * v * math.cos(y[0]) * y[1] / (h * b) + tau[0] / (
        m * h * h)
    out[row, 4] = (tau[1] - c_s * y[4]) / i_s
    out[row, 5] = tau[2] / i_w


@jit
def pendulum_workspace(dynamics):
    return np.zeros(1)


rk.register_dynamics(PendulumDynamics, pendulum_rhs, pendulum_workspace)


class PendulumBicycle:
    """The model interface, written by a model's author from its documentation alone."""

    kind: ClassVar[str] = "pendulum"
    title: ClassVar[str] = "point-mass inverted pendulum bicycle"
    state: ClassVar[tuple[str, ...]] = ("lean", "steer", "wheel_angle", "lean_rate",
                                        "steer_rate", "wheel_rate")
    state_units: ClassVar[tuple[str, ...]] = ("rad",) * 3 + ("rad/s",) * 3
    actuators: ClassVar[tuple[str, ...]] = ACTUATORS
    messages: ClassVar[dict] = MESSAGES
    lqr_defaults: ClassVar[dict] = {"actuators": ("steer",), "Q": (100.0, 1.0, 10.0, 1.0),
                                    "R": 0.1, "integral": 0.0}
    pid_defaults: ClassVar[dict] = {"kp": 50.0, "kd": 10.0, "actuator": "steer"}
    default_fall_angle: ClassVar[float] = 1.0

    def __init__(self, bicycle: robi.Bicycle | None = None) -> None:
        self.bicycle = bicycle
        self.dynamics = PendulumDynamics(np.array([G, H, B, MASS, I_STEER, C_STEER, I_WHEEL, R]))
        self.sensors = (np.array([0, 1, 3, 4, 5], dtype=np.int64), R)

    def initial_state(self, speed, lean=0.0, steer=0.0, lean_rate=0.0, steer_rate=0.0):
        return np.array([lean, steer, 0.0, lean_rate, steer_rate, speed / R])

    def events(self, fall_angle):
        fall = finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True)
        return np.array([min(fall, 1.5)]), rk.LEAN_EVENT  # a pendulum on the ground stops

    def input_view(self, Y):
        return np.ascontiguousarray(Y)

    def linearise(self, speed):
        A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [G / H, -speed**2 / (H * B), 0, 0],
                      [0, 0, 0, -C_STEER / I_STEER]], float)
        Bm = np.zeros((4, 3))
        Bm[2, 0], Bm[3, 1] = 1 / (MASS * H * H), 1 / I_STEER
        return A, Bm

    def outputs(self, T, Y, program, run, torques=None):
        if torques is None:
            torques = np.zeros((T.size, 3))
            rk.torques_batch(T, Y, program.arrays, torques)
        unit = {"long_name": "", "units": "rad"}
        rate = {"long_name": "", "units": "rad/s"}
        variables = {name: (("time",), Y[:, k].copy(), unit if k < 3 else rate)
                     for k, name in enumerate(self.state)}
        variables["speed"] = (("time",), R * Y[:, 5], {"long_name": "speed", "units": "m/s"})
        variables["torque"] = (("time", "actuator"), np.asarray(torques, float),
                               {"long_name": "torque", "units": "N m"})
        coords = {"time": (("time",), T, {"units": "s"}),
                  "actuator": (("actuator",), np.array(["lean", "steer", "wheel"]), {})}
        return Run(variables, coords, {"title": self.title, **run})

    def with_bicycle(self, bicycle):
        return PendulumBicycle(bicycle)


@pytest.fixture()
def toy():
    models.register_model("pendulum", PendulumBicycle, title="inverted pendulum",
                          capabilities={"rolls"})
    yield models.model_of(robi.load("thesis-2006"), "pendulum")
    models.unregister_model("pendulum")


def test_the_registry_lists_it_everywhere_a_model_is_listed(toy, tmp_path):
    """Registered from this file, it is in the web API's model list (the GUI's), with the
    registry's defaults (start as a speed in m/s, the figure every model has, no 3D scene)."""
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        listed = {m["kind"]: m for m in c.get("/api/models").json()}
    assert set(listed) == set(models.kinds()) and {"robi", "whipple"} < set(listed)
    assert listed["pendulum"]["title"] == "inverted pendulum"
    assert listed["pendulum"]["start"] == {"name": "speed", "units": "m/s",
                                           "label": "forward speed v", "default": 5.0}
    assert listed["pendulum"]["figure"] == "any" and listed["pendulum"]["scene"] is False
    assert listed["robi"]["start"]["units"] == "rad/s"
    models.unregister_model("pendulum")
    try:
        assert "pendulum" not in models.kinds()
        with pytest.raises(ValueError, match="model = 'pendulum': allowed: robi, whipple"):
            models.model_of(robi.load("thesis-2006"), "pendulum")
    finally:
        models.register_model("pendulum", PendulumBicycle)


def test_it_implements_the_model_interface(toy):
    assert isinstance(toy, BicycleModel) and "pendulum" in models.kinds()


def test_its_linearisation_is_its_compiled_right_hand_side_linearised(toy):
    """The interface's linearise agrees with central differences of the registered kernel."""
    speed, eps = 3.0, 1e-6
    y0 = toy.initial_state(speed)
    work, tau, stack, out = rk.workspace(toy.dynamics), np.zeros(3), np.zeros(64), np.zeros((1, 6))
    prog = compile_inputs(None)

    def f(y):
        rk.rhs_into(0.0, y, out, 0, toy.dynamics, *prog.arrays, work, tau, stack)
        return out[0].copy()

    idx = [0, 1, 3, 4]
    J = np.column_stack([(f(y0 + eps * e) - f(y0 - eps * e)) / (2 * eps) for e in np.eye(6)])
    A, _ = toy.linearise(speed)
    np.testing.assert_allclose(J[np.ix_(idx, idx)], A, atol=1e-6)


def test_it_simulates_and_falls_without_control(toy):
    run = simulate(toy, 5.0, 3.0, lean0=0.05, torques={"steer": "0.1*sin(t)"})
    assert run.attrs["status"] == 1 and run.attrs["model"] == "pendulum"
    assert abs(run.lean[-1]) == pytest.approx(1.0)
    assert run.torque[10, 1] == pytest.approx(0.1 * math.sin(run.time[10]))


def test_a_controller_designed_on_it_holds_it_up(toy):
    ctrl = lqr(toy, 3.0)
    assert closed_loop_eigenvalues(toy, ctrl, 3.0).real.max() < 0
    assert np.linalg.eigvals(toy.linearise(3.0)[0]).real.max() > 0
    run = simulate(toy, 6.0, 3.0, lean0=0.1, controller=ctrl)
    assert run.attrs["status"] == 0 and abs(run.lean[-1]) < 1e-3
    assert np.abs(run.control_torque[:, 1]).max() > 0  # by steering


def test_it_sweeps_from_the_library_and_the_command_line(toy, tmp_path):
    """A sweep over its start runs it through the batch kernel: each summary is that of the
    same run through simulate (same steps), and robi sweep --model offers it."""
    import xarray as xr
    from typer.testing import CliRunner

    from robi.interfaces.cli.app import app
    from robi.study.sweep import sweep

    ds = sweep(robi.load("thesis-2006"), {"speed": [2.0, 6.0], "lean0": [0.0, 0.05]},
               t_end=3.0, model="pendulum")
    assert ds.attrs["model"] == "pendulum" and ds.status.dims == ("speed", "lean0")
    for v in (2.0, 6.0):
        for lean0 in (0.0, 0.05):
            one = simulate(toy, 3.0, v, lean0=lean0, method="DOP853", rtol=1e-9, atol=1e-9)
            got = ds.sel(speed=v, lean0=lean0)
            assert float(got.status) == one.attrs["status"]
            assert float(got.nfev) == one.attrs["nfev"]
            assert float(got.final_wheel_rate) == pytest.approx(v / R)  # no wheel torque
    assert float(ds.status.sel(lean0=0.05, speed=2.0)) == 1  # uncontrolled, it falls
    assert float(ds.status.sel(lean0=0.0, speed=2.0)) == 0  # upright, it stays so
    runner = CliRunner(env={"COLUMNS": "200", "NO_COLOR": "1"})
    out = tmp_path / "sweep.nc"
    done = runner.invoke(app, ["sweep", "--model", "pendulum", "--grid", "speed=2,6",
                               "--grid", "lean0=0.05", "--t-end", "3", "-o", str(out)])
    assert done.exit_code == 0, done.output
    with xr.open_dataset(out) as back:
        np.testing.assert_array_equal(back.nfev, ds.nfev.sel(lean0=[0.05]))
    refused = runner.invoke(app, ["sweep", "--model", "unicycle", "--grid", "lean0=0"])
    assert refused.exit_code == 2 and "pendulum" in refused.output


def test_it_runs_through_the_web_api(toy, tmp_path):
    with TestClient(create_app(tmp_path), base_url="http://127.0.0.1") as c:
        bicycle = c.get("/api/presets/thesis-2006").json()
        body = {"model": "pendulum", "bicycle": bicycle,
                "initial": {"speed": 3.0, "lean0": 0.1}, "controller": {"kind": "lqr"},
                "solver": {"t_end": 3.0}}
        run_id = c.post("/api/runs", json=body).json()["id"]
        end = time.monotonic() + 120
        while (row := c.get(f"/api/runs/{run_id}", params={"wait": 0.5}).json())[
                "status"] in ("queued", "running"):
            assert time.monotonic() < end
        assert row["status"] == "done", row["message"]
        data = c.get(f"/api/runs/{run_id}/data").json()
        assert data["attrs"]["model"] == "pendulum" and abs(data["variables"]["lean"][
            "values"][-1]) < 0.05
        for fmt in ("csv", "png"):
            assert c.get(f"/api/runs/{run_id}/download/{fmt}").status_code == 200
        assert c.get(f"/api/runs/{run_id}/scene").status_code == 200
        design = c.post("/api/control/design", json={"bicycle": bicycle, "model": "pendulum",
                                                     "speed": 3.0}).json()
        assert design["stable"] is True
        bad = c.post("/api/runs", json={**body, "model": "unicycle"})
        assert bad.status_code == 422 and "pendulum" in bad.text


def test_the_gui_lists_it_and_runs_it_with_its_start_field(toy, tmp_path):
    """The page's model list and start field come from the registry: the toy is offered by its
    title, its start is a speed (m/s, its default filled in), ROBI's a wheel rate (rad/s), and
    a run of it started from the page is the toy's, at the speed typed."""
    from _helpers import browser_page, live_server

    with live_server(create_app(tmp_path)) as url, browser_page(url) as page:
        options = page.eval_on_selector_all("#model option", "os => os.map(o => [o.value, "
                                            "o.textContent])")
        assert ["pendulum", "inverted pendulum"] in options
        assert [o[0] for o in options] == list(models.kinds())
        page.select_option("#model", "robi")
        assert page.inner_text("#start-label") == "front-wheel rate ω0 / (rad/s)"
        assert page.get_attribute("#start-value", "data-run") == "initial.omega0"
        page.select_option("#model", "pendulum")
        assert page.inner_text("#start-label") == "forward speed v / (m/s)"
        assert page.input_value("input[data-run='initial.speed']") == "5"
        page.fill("input[data-run='initial.speed']", "3")
        page.fill("input[data-run='solver.t_end']", "1")
        page.click("#run")
        end = time.monotonic() + 120  # the toy's kernel is compiled on its first run
        while (rows := page.evaluate("fetch('/api/runs').then(r => r.json())")) == [] or rows[
                0]["status"] in ("queued", "running"):
            assert time.monotonic() < end
            time.sleep(0.2)
        row = page.evaluate(f"fetch('/api/runs/{rows[0]['id']}').then(r => r.json())")
        assert row["model"] == "pendulum" and row["status"] == "done", row
        assert row["request"]["initial"]["speed"] == 3.0
        data = page.evaluate(f"fetch('/api/runs/{row['id']}/data').then(r => r.json())")
        assert data["variables"]["speed"]["values"][0] == pytest.approx(3.0)
        assert page.errors == []
