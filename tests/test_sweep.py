"""Sweeps: the batch kernel agrees with single runs; grids make one dimension per parameter."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.sweep import SUMMARY, run_batch, sweep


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
        lr = ds.lean_rate.values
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


@pytest.mark.parametrize(
    ("grid", "message"),
    [({}, "at least one parameter"), ({"omega0": []}, "non-empty"),
     ({"colour": [1.0]}, "'colour' is not a field"),
     ({"omega0": [float("nan")]}, "finite numbers")],
)
def test_bad_grids_are_refused(bicycle, grid, message):
    with pytest.raises(ValueError, match=message):
        sweep(bicycle, grid)
