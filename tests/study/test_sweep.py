"""Sweeps: the batch kernel agrees with single runs; grids make one dimension per parameter."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import robi
from robi.models import model_of
from robi.simulation import simulate
from robi.study.sweep import SUMMARY, run_batch, sweep

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

def test_batch_agrees_with_single_runs(model):
    omegas = np.array([10.0, 30.0, 60.0, 100.0])
    Y0 = np.zeros((omegas.size, 6))
    Y0[:, 5] = omegas
    Y0[:, 0] = [0.0, 0.01, -0.02, 0.0]
    out = run_batch(model, Y0, 12.0)
    cols = list(SUMMARY)
    for row, y0 in zip(out, Y0, strict=True):
        ds = robi.simulate(model, 12.0, y0[5], lean0=y0[0], method="DOP853", rtol=1e-9,
                           atol=1e-9)
        assert row[cols.index("status")] == ds.attrs["status"]
        assert row[cols.index("nfev")] == ds.attrs["nfev"]  # the very same steps
        if ds.attrs["status"] == 1:
            assert row[cols.index("time_to_fall")] == pytest.approx(ds.attrs["t_event"],
                                                                    rel=1e-12)
        lr = ds.lean_rate
        s = np.sign(lr[np.abs(lr) > 1e-12])
        assert row[cols.index("sign_changes")] == np.sum(s[1:] != s[:-1])
        assert row[cols.index("final_wheel_rate")] == pytest.approx(float(ds.wheel_rate[-1]))


def test_grid_has_one_dimension_per_parameter(bicycle):
    ds = sweep(bicycle, {"omega0": [20.0, 60.0], "rider_mass": [0.0, 50.5],
                         "geometry.steer_axis_tilt": [0.30, 0.35, 0.40]}, t_end=15.0)
    assert ds.time_to_fall.dims == ("omega0", "rider_mass", "geometry.steer_axis_tilt")
    assert ds.time_to_fall.shape == (2, 2, 3)
    # with the rider it falls sooner at 60 rad/s (thesis: the rider destabilises)
    fall = ds.time_to_fall.sel(omega0=60.0, **{"geometry.steer_axis_tilt": 0.35})
    assert float(fall.sel(rider_mass=50.5)) < float(fall.sel(rider_mass=0.0))
    one = robi.simulate(robi.RobiModel(bicycle), 15.0, 60.0, method="DOP853", rtol=1e-9,
                        atol=1e-9)
    got = float(ds.time_to_fall.sel(omega0=60.0, rider_mass=0.0,
                                    **{"geometry.steer_axis_tilt": 0.35}))
    data = bicycle.model_dump(mode="python", exclude_none=True)
    data["geometry"]["steer_axis_tilt"] = 0.35
    other = robi.simulate(robi.RobiModel(robi.Bicycle.from_dict(data)), 15.0, 60.0,
                          method="DOP853", rtol=1e-9, atol=1e-9)
    assert got == pytest.approx(other.attrs["t_event"], rel=1e-12)
    assert one.attrs["t_event"] != pytest.approx(got, rel=1e-6)  # the tilt really changed


def test_the_whipple_bicycle_sweeps_through_the_model_interface(bicycle):
    """Its sweep is its simulate, run for run: start from its own initial state (pitch
    solved), the same steps, the same fall or steer limit; speed in m/s, its wheel rate
    sensed forward."""
    whipple = model_of(bicycle, "whipple")
    grid = {"speed": [2.0, 4.5], "lean0": [0.0, 0.08], "steer_rate0": [0.0, 0.3]}
    ds = sweep(bicycle, grid, t_end=4.0, model="whipple")
    assert ds.attrs["model"] == "whipple" and ds.speed.attrs["units"] == "m/s"
    for v, lean0, steer_rate0 in itertools.product(*grid.values()):
        one = simulate(whipple, 4.0, v, lean0=lean0, steer_rate0=steer_rate0,
                            method="DOP853", rtol=1e-9, atol=1e-9)
        got = ds.sel(speed=v, lean0=lean0, steer_rate0=steer_rate0)
        assert float(got.status) == one.attrs["status"]
        assert float(got.nfev) == one.attrs["nfev"]
        assert float(got.final_wheel_rate) == pytest.approx(float(one.wheel_rate[-1]),
                                                            rel=1e-9)
        assert float(got.max_abs_lean) == pytest.approx(float(np.abs(one.lean).max()),
                                                        rel=1e-12)
        if one.attrs["status"] == 1:
            assert float(got.time_to_fall) == pytest.approx(one.attrs["t_event"], rel=1e-12)
    # below its weave speed the lean grows and the steer runs to its limit (event 2)
    assert float(ds.status.sel(speed=2.0, lean0=0.08, steer_rate0=0.0)) == 2
    assert "steer" in whipple.messages[2]


def test_omega0_and_speed_start_robi_the_same(bicycle, model):
    by_rate = sweep(bicycle, {"omega0": [10.0]}, t_end=4.0)
    by_speed = sweep(bicycle, {"speed": [10.0 * model.sensors[1]]}, t_end=4.0)
    assert by_rate.time_to_fall.item() == pytest.approx(1.65, abs=0.01)  # as the doctest
    assert by_speed.time_to_fall.item() == pytest.approx(by_rate.time_to_fall.item(),
                                                         rel=1e-9)
    assert by_rate.omega0.attrs["units"] == "rad/s" and by_speed.speed.attrs["units"] == "m/s"


@pytest.mark.parametrize(
    ("grid", "model", "message"),
    [({"wheel_angle0": [0.1]}, "whipple", "no wheel_angle state; allowed: speed, omega0"),
     ({"rider_lean0": [0.1]}, "robi", "rider.hinge"),
     ({"speed": [1.0], "omega0": [3.0]}, "robi", "one of them"),
     ({"lean0": [0.1]}, "unicycle", "model = 'unicycle': allowed: robi, whipple")],
)
def test_starts_a_model_cannot_take_are_refused(bicycle, grid, model, message):
    with pytest.raises(ValueError, match=message):
        sweep(bicycle, grid, model=model)


@pytest.mark.parametrize(
    ("grid", "message"),
    [({}, "at least one parameter"), ({"omega0": []}, "non-empty"),
     ({"colour": [1.0]}, "'colour' is not a field"),
     ({"omega0": [float("nan")]}, "finite numbers")],
)
def test_bad_grids_are_refused(bicycle, grid, message):
    with pytest.raises(ValueError, match=message):
        sweep(bicycle, grid)


def test_store_keeps_finished_chunks_and_resumes(bicycle, tmp_path):
    grid = {"omega0": [10.0, 30.0, 50.0, 70.0, 90.0], "lean0": [0.0, 0.01]}
    first = sweep(bicycle, grid, t_end=8.0, store=tmp_path, chunk_size=3)
    assert (first.attrs["chunks"], first.attrs["chunks_computed"]) == (4, 4)
    (tmp_path / "chunk-000002.npy").unlink()  # as if interrupted before this chunk finished
    again = sweep(bicycle, grid, t_end=8.0, store=tmp_path, chunk_size=3)
    assert (again.attrs["chunks_computed"], again.attrs["chunks_reused"]) == (1, 3)
    for name in ("time_to_fall", "sign_changes", "nfev"):
        np.testing.assert_array_equal(again[name], first[name])
    with pytest.raises(ValueError, match="holds a different sweep"):
        sweep(bicycle, {"omega0": [10.0]}, t_end=8.0, store=tmp_path)


def test_series_stream_to_disk(bicycle, tmp_path):
    from robi.study.sweep import open_series

    ds = sweep(bicycle, {"omega0": [20.0, 60.0, 100.0]}, t_end=5.0, store=tmp_path,
               chunk_size=2, keep_series=True)
    series = open_series(tmp_path)
    assert series.lean.shape == (3, 501)
    one = robi.simulate(robi.RobiModel(bicycle), 5.0, 60.0, method="DOP853", rtol=1e-9,
                        atol=1e-9, output_dt=0.01)
    row = int(np.argmax(series.initial_state.values[:, 5] == 60.0))
    np.testing.assert_allclose(series.lean.values[row, : len(one.time) - 1],
                               one.lean[:-1], atol=1e-12)
    assert np.isnan(series.lean.values[0, -1])  # 20 rad/s fell before 5 s: NaN after
    assert ds.attrs["chunks"] == 2


def test_sweep_through_a_real_scheduler_and_two_workers(bicycle, tmp_path):
    """`dask scheduler` and two `dask worker` processes on loopback."""
    import json
    import os
    import shutil
    import subprocess
    import sys
    import time

    exe = shutil.which("dask") or os.path.join(os.path.dirname(sys.executable), "dask")
    info = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([exe, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(info)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(600):
            if info.exists() and info.stat().st_size > 0:
                break
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                [exe, "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--host", "127.0.0.1", "--no-dashboard"], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        grid = {"omega0": [10.0, 40.0, 70.0, 100.0], "rider_mass": [0.0, 50.5]}
        remote = sweep(bicycle, grid, t_end=8.0, scheduler=address, chunk_size=1)
        local = sweep(bicycle, grid, t_end=8.0)
        for name in ("time_to_fall", "sign_changes", "nfev", "final_wheel_rate"):
            np.testing.assert_array_equal(remote[name], local[name])
        assert remote.attrs["chunks_computed"] == 8
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
