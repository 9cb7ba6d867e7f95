"""The thesis' study: sweeps, regimes, onset, report and data."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from robi.bicycle.parts import Rider
from robi.study.thesis import StudyOptions, run_study, write_report


@pytest.fixture(scope="module")
def study(bicycle):
    opt = StudyOptions(omegas=(10, 20, 40, 60), omegas_rider=(20, 40, 100), t_end=15.0,
                       rider=Rider(mass=50.5))
    return run_study(bicycle, opt)


def test_regimes_and_onset(study):
    res, _ = study
    off = res.sel(rider="off")
    np.testing.assert_array_equal(off.sel(omega0=[10, 20, 40, 60]).oscillatory, [0, 0, 1, 1])
    assert res.attrs["onset_off_rad_s"] == 40.0
    on = res.sel(rider="on")
    np.testing.assert_array_equal(on.sel(omega0=[20, 40, 100]).oscillatory, [0, 0, 1])
    assert res.attrs["onset_on_rad_s"] == 100.0  # the rider moves the onset up (thesis)
    assert math.isnan(float(on.sel(omega0=10).time_to_fall))  # not run with the rider


def test_per_speed_numbers(study):
    res, runs = study
    off = res.sel(rider="off")
    assert float(off.sel(omega0=60).time_to_fall) == pytest.approx(6.500, abs=0.002)
    assert int(off.sel(omega0=60).sign_changes) == 12
    assert float(off.sel(omega0=40).growth_rate) > 0 and float(off.sel(omega0=60).frequency) > 9
    assert len(runs["off"]) == 4 and len(runs["on"]) == 3
    # the rider makes it fall sooner at the same speed (thesis: "highly unstable")
    assert float(res.sel(rider="on", omega0=40).time_to_fall) < float(off.sel(omega0=40)
                                                                      .time_to_fall)


@pytest.mark.slow
def test_report_and_data(study, tmp_path, bicycle):
    res, runs = study
    report = write_report(res, runs, tmp_path, bicycle=bicycle)
    text = report.read_text(encoding="utf-8")
    assert text.count("data:image/png;base64,") == 5
    assert "The models of this bicycle, linearised" in text and "to 4.6295 m/s" in text
    assert "Onset of the oscillatory regime" in text and "non-oscillatory" in text
    assert "[rear_part]" in text  # the parameters used
    back = xr.open_dataset(tmp_path / "study.nc", engine="h5netcdf")
    xr.testing.assert_allclose(back.load().time_to_fall, res.time_to_fall)


def test_simplified_models_are_scored_against_the_runs(study):
    res, _ = study
    thesis = res.rmse_thesis_model.sel(rider="off", omega0=60)
    assert np.isfinite(thesis) and 0 < float(thesis) < 0.1  # rad
    # four speeds are too few for the five-speed coefficient fit: reported as missing
    assert np.isnan(res.rmse_fitted_model.sel(rider="off")).all()


def test_a_full_study_fits_coefficient_functions(bicycle):
    opt = StudyOptions(omegas=(10, 20, 30, 40, 50, 60, 70), omegas_rider=(40,), t_end=12.0)
    res, _ = run_study(bicycle, opt)
    fitted = res.rmse_fitted_model.sel(rider="off")
    assert np.isfinite(fitted).all() and float(fitted.max()) < 0.1


@pytest.mark.slow
def test_the_comparison_with_whipple_is_computed_with_the_runs_and_kept(study, bicycle,
                                                                        tmp_path):
    """The report's ROBI/Whipple comparison comes with the runs (in their helper process, where
    the compiled code is loaded): the same numbers as compare() computed apart, kept in
    study.nc, and drawn by the report."""
    from robi.study.compare import compare
    from robi.study.thesis import comparison_speeds

    res, runs = study
    apart = compare(bicycle.without_rider(), comparison_speeds(res.omega0.values,
                                                               bicycle.geometry.wheel_radius))
    for model in ("robi", "whipple"):
        for part in ("real", "imag"):
            np.testing.assert_array_equal(res[f"compare_{model}_{part}"].values,
                                          apart[f"{model}_{part}"].values)
    np.testing.assert_array_equal(res.compare_speed.values, apart.speed.values)
    for key in ("whipple_stable_from", "whipple_stable_to", "whipple_stable_modes",
                "robi_self_stable"):
        assert res.attrs[f"compare_{key}"] == apart.attrs[key]
    report = write_report(res, runs, tmp_path, bicycle=bicycle)
    text = report.read_text()
    assert f"from {apart.attrs['whipple_stable_from']:.4f} to" in text
    assert "ROBI (thesis): not self-stable" in text
    with xr.open_dataset(tmp_path / "study.nc") as saved:
        assert saved.compare_robi_real.attrs["units"] == "1/s"
        assert saved.sizes["compare_speed"] == 300
