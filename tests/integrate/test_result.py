"""The one result type: plain arrays with units, costly outputs computed on first read, files
that xarray reads back."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pytest

import robi
from robi.integrate.result import Run


def _run(later=None) -> Run:
    t = np.linspace(0.0, 1.0, 5)
    return Run({"lean": (("time",), 0.1 * t, {"long_name": "lean", "units": "rad"})},
               {"time": (("time",), t, {"units": "s"})}, {"status": 0}, later=later)


def test_outputs_by_name_and_attribute_with_units():
    run = _run()
    np.testing.assert_array_equal(run["lean"], run.lean)
    assert run.units("lean") == "rad" and run.units("time") == "s" and run.sizes == {"time": 5}
    with pytest.raises(KeyError, match="no such output"):
        run["steer"]
    with pytest.raises(AttributeError):
        run.steer  # noqa: B018


def test_costly_outputs_are_computed_once_and_only_when_read():
    calls = []

    def later():
        calls.append(1)
        return {"energy": (("time",), np.ones(5), {"long_name": "energy", "units": "J"})}

    run = _run(later)
    run.lean  # noqa: B018
    assert calls == []
    assert run.units("energy") == "J" and "energy" in run
    run.energy  # noqa: B018
    assert calls == [1]


def test_a_failing_later_output_is_tried_again_not_lost():
    state = {"fail": True}

    def later():
        if state["fail"]:
            raise RuntimeError("disk hiccup")
        return {"energy": (("time",), np.ones(5), {"units": "J"})}

    run = _run(later)
    with pytest.raises(RuntimeError):
        run.variables  # noqa: B018
    state["fail"] = False
    assert "energy" in run.variables


def test_every_simulate_returns_a_run_whatever_the_options(model):
    from robi.control import lqr
    from robi.models import model_of
    from robi.simulation import simulate

    whipple = model_of(model.bicycle, "whipple")
    runs = [robi.simulate(model, 0.2, 40.0), robi.simulate(model, 0.2, 40.0, method="Radau"),
            robi.simulate(model, 0.2, 40.0, controller=lqr(model, 14.2)),
            simulate(whipple, 0.2, 4.0), simulate(whipple, 0.2, 4.0, controller=lqr(whipple, 4))]
    assert all(type(r) is Run for r in runs)


def test_runs_written_from_many_threads_at_once_read_back_whole(tmp_path):
    """netCDF-C is not thread-safe: the web server's pool writing two runs at once crashed the
    process (a segfault) until the writes took turns."""
    from concurrent.futures import ThreadPoolExecutor

    import xarray as xr

    from robi.integrate.result import read_netcdf

    def run(k: int) -> Run:
        t = np.linspace(0.0, 1.0, 2001)
        return Run({"lean": (("time",), np.sin(k * t), {"units": "rad"}),
                    "torque": (("time", "joint"), np.outer(t, [k, -k, 0.5]), {"units": "N m"})},
                   {"time": (("time",), t, {"units": "s"}),
                    "joint": (("joint",), np.array(["lean", "steer", "wheel"]), {})},
                   {"k": k, "message": f"run {k}", "t_event": float("nan"), "fell": k % 2 == 0})

    def write(k: int) -> None:
        run(k).to_netcdf(tmp_path / f"{k}.nc")

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(write, range(40)))
    for k in range(40):
        back, want = read_netcdf(tmp_path / f"{k}.nc"), run(k)
        assert np.array_equal(back["torque"], want["torque"])
        assert list(back["joint"]) == ["lean", "steer", "wheel"]
        assert back.attrs["message"] == f"run {k}" and back.attrs["k"] == k
        assert back.attrs["fell"] == (k % 2 == 0)  # a boolean kept as 0/1
    ds = xr.open_dataset(tmp_path / "3.nc", engine="h5netcdf")
    assert ds["lean"].attrs["units"] == "rad" and ds.attrs["message"] == "run 3"


@pytest.mark.slow
def test_a_saved_dataset_reads_back_as_it_was_without_dask_distributed(tmp_path):
    """save_dataset writes the studies' Datasets with netCDF-C: xarray reads back the same
    Dataset (a coordinate on a dimension it does not index, text labels, NaN, int8, every
    attribute), checksummed; and dask.distributed is not imported for it (xarray's own writer
    asks dask for its scheduler, which imports distributed when installed: 0.55 s)."""
    code = r"""
import sys
import numpy as np
import xarray as xr
from robi.integrate.result import save_dataset
ds = xr.Dataset(
    {"time_to_fall": (("rider", "omega0"), np.array([[1.5, np.nan], [2.0, 3.25]]),
                      {"units": "s", "long_name": "time to fall"}),
     "oscillatory": (("rider", "omega0"), np.array([[0, 1], [1, 1]], np.int8), {}),
     "label": ((), "text")},
    coords={"rider": ["off", "on"], "omega0": ("omega0", [10.0, 20.0], {"units": "rad/s"}),
            "speed": ("omega0", [3.55, 7.1], {"units": "m/s"})},
    attrs={"bicycle_name": "thesis-2006", "onset": np.nan, "bisections": 7, "fork": True})
save_dataset(ds, sys.argv[1])
assert "distributed" not in sys.modules, "dask.distributed imported"
with xr.open_dataset(sys.argv[1]) as back:
    back = back.load()
want = ds.assign_attrs(fork=np.int8(1))  # NetCDF has no boolean type
xr.testing.assert_identical(back.drop_encoding() if hasattr(back, "drop_encoding") else back,
                            want)
assert back.speed.attrs["units"] == "m/s" and "speed" in back.coords
print("ok")
"""
    path = tmp_path / "study.nc"
    proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-3000:]
    with h5py.File(path) as f:  # every numeric array checksummed, as a run's are
        assert f["time_to_fall"].fletcher32 and f["oscillatory"].fletcher32
