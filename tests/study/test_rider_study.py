"""The rider-effect study: its runs agree with single runs, a locked hinge is the rigid rider."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import robi
from robi.arm.model import RobiModel
from robi.study.rider import RiderStudyOptions, run_rider_study, write_rider_report

OPT = RiderStudyOptions(omegas=(20.0, 60.0, 100.0), stiffness=(100.0, 1e7), damping=(0.0, 30.0),
                        rider_masses=(70.0,), rider_heights=(1.1, 1.3), t_end=10.0)


@pytest.fixture(scope="module")
def res() -> xr.Dataset:
    return run_rider_study(robi.load("thesis-2006"), OPT)


@pytest.mark.slow
def test_the_study_grid_and_its_units(res):
    assert dict(res.sizes) == {"rider_mass": 1, "rider_height": 2, "stiffness": 2, "damping": 2,
                               "omega0": 3}
    assert res.time_to_fall_passive.attrs["units"] == "s"
    assert res.onset_rigid.attrs["units"] == "rad/s"
    assert res.stiffness.attrs["units"] == "N m/rad"


def test_each_summary_is_that_of_a_single_run(res):
    """One cell of the grid against robi.simulate of the same leaning rider."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0)
    centre = bike.rider_body().placement.position
    bike = bike.with_rider(mass=70.0, position=(float(centre[0]), float(centre[1]), 1.3),
                           hinge={"stiffness": 100.0, "damping": 30.0})
    run = robi.simulate(RobiModel(bike), t_end=10.0, omega0=60.0, method="DOP853",
                        rtol=1e-10, atol=1e-10, output_dt=0.005)
    expected = run.attrs["t_event"] if run.attrs["status"] == 1 else math.nan
    got = float(res.time_to_fall_passive.sel(rider_height=1.3, stiffness=100.0, damping=30.0,
                                             omega0=60.0).squeeze())
    assert got == pytest.approx(expected, rel=1e-9)


def test_a_locked_hinge_is_the_rigid_rider(res):
    """k = 1e7 N m/rad: the same falls (to 1e-3 s) and the same onset as the rigid rider."""
    locked = res.time_to_fall_passive.sel(stiffness=1e7)
    rigid = res.time_to_fall_rigid
    np.testing.assert_allclose(locked.values, np.broadcast_to(
        rigid.values[:, :, None, :], locked.shape), atol=1e-3, equal_nan=True)
    np.testing.assert_array_equal(res.onset_passive.sel(stiffness=1e7).values,
                                  np.broadcast_to(res.onset_rigid.values[..., None],
                                                  (1, 2, 2)))
    # and a soft hinge does change the runs
    soft = res.time_to_fall_passive.sel(stiffness=100.0, damping=0.0).values
    assert np.nanmax(np.abs(soft - rigid.values)) > 0.01


@pytest.mark.slow
def test_the_report_and_data_file(res, tmp_path):
    path = write_rider_report(res, tmp_path)
    page = path.read_text(encoding="utf-8")
    assert "<h2>Findings</h2>" in page and "onset" in page.lower()
    for raw in ("**", "``", ":func:", ":mod:"):
        assert raw not in page, raw
    assert page.count("data:image/png;base64,") == 4
    assert "self-stable" in page
    back = xr.open_dataset(tmp_path / "rider-study.nc", engine="h5netcdf")
    assert back.time_to_fall_passive.attrs["units"] == "s"
    np.testing.assert_array_equal(back.onset_rigid.values, res.onset_rigid.values)


def test_what_cannot_be_studied_is_said():
    with pytest.raises(ValueError, match=r"stiffness = -1\.0: allowed"):
        run_rider_study(robi.load("thesis-2006"), RiderStudyOptions(stiffness=(-1.0,)))
    with pytest.raises(ValueError, match="omegas: allowed: at least one value"):
        run_rider_study(robi.load("thesis-2006"), RiderStudyOptions(omegas=()))
    with pytest.raises(ValueError, match="model = 'unicycle': allowed: robi, whipple"):
        run_rider_study(robi.load("thesis-2006"), RiderStudyOptions(model="unicycle"))


def test_the_whipple_half_is_the_linear_whipple_bicycles(res):
    """The rigid rider's range is the converted bicycle's weave and capsize speeds; a locked
    hinge (k = 1e7, damped) gives it back; each cell is that bicycle's own stable range."""
    from robi.whipple import LinearWhipple
    from robi.whipple.convert import benchmark_from_bicycle

    bike = robi.load("thesis-2006").with_rider(mass=70.0)
    centre = bike.rider_body().placement.position
    bike = bike.with_rider(mass=70.0, position=(float(centre[0]), float(centre[1]), 1.1))
    rigid = LinearWhipple(benchmark_from_bicycle(bike).parameters)
    lo = float(res.whipple_stable_low_rigid.sel(rider_height=1.1).squeeze())
    hi = float(res.whipple_stable_high_rigid.sel(rider_height=1.1).squeeze())
    assert (lo, hi) == pytest.approx((rigid.weave_speed, rigid.capsize_speed), rel=1e-12)
    assert 0.0 < lo < hi
    locked = res.whipple_stable_low_passive.sel(rider_height=1.1, stiffness=1e7, damping=30.0)
    assert float(locked.squeeze()) == pytest.approx(lo, abs=1e-4)
    conv = benchmark_from_bicycle(bike.with_rider(**{**bike.rider.model_dump(exclude_none=True),
                                                     "hinge": {"stiffness": 100.0,
                                                               "damping": 30.0}}))
    want = LinearWhipple(conv.parameters, conv.rider).stable_speed_range
    got = [float(res[f"whipple_stable_{end}_passive"].sel(
        rider_height=1.1, stiffness=100.0, damping=30.0).squeeze()) for end in ("low", "high")]
    np.testing.assert_allclose(got, want, rtol=1e-12, equal_nan=True)
    assert res.whipple_stable_low_passive.attrs["units"] == "m/s"
