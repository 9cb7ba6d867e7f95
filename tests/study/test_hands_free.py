"""The hands-free study: its regions are what the nonlinear runs do, its verdict follows them."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

import robi
from robi.control import lqr
from robi.models import model_of
from robi.simulation import simulate_controlled
from robi.study.handsfree import (
    HandsFreeOptions,
    hands_free_from,
    run_hands_free_study,
    write_hands_free_report,
)

OPT = HandsFreeOptions(speeds=(2.0, 5.0), models=("whipple", "robi"),
                       schemes=("hands-free", "steer"), bisections=5)


@pytest.fixture(scope="module")
def res() -> xr.Dataset:
    return run_hands_free_study(robi.load("thesis-2006"), OPT, workers=1)


@pytest.mark.slow
def test_the_grid_and_its_units(res):
    assert dict(res.sizes) == {"model": 2, "scheme": 2, "speed": 2, "torque": 2}
    assert res.region_of_attraction.attrs["units"] == "rad"
    assert res.peak_torque.attrs["units"] == "N m"
    assert res.balances_from.attrs["units"] == "m/s"


def test_a_region_is_where_the_nonlinear_bicycle_recovers(res):
    """Whipple, hands-free at 5 m/s: from the region found it recovers (hip saturated at the
    limit), from well beyond it it does not."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    plant = model_of(bike, "whipple")
    ctrl = lqr(plant, 5.0, actuators=("rider_lean",), Q=OPT.Q, R=OPT.R, integral=OPT.integral)
    ctrl = ctrl.with_limits(limits=(math.inf, OPT.steer_limit, math.inf, OPT.hip_limit))
    region = float(res.region_of_attraction.sel(model="whipple", scheme="hands-free",
                                                speed=5.0))
    assert region > OPT.start_lean

    def final(lean0: float) -> float:
        run = simulate_controlled(plant, ctrl, OPT.recover_time + 1.0, 5.0, lean0=lean0,
                                  method=OPT.method, output_dt=0.02)
        t = np.asarray(run.time)
        return math.inf if run.attrs["status"] else float(np.abs(run.lean)[t >= 5.0].max())

    assert final(region) <= OPT.tolerance
    if region < OPT.lean_max:
        assert final(region + 0.1) > OPT.tolerance
    u = res.peak_torque.sel(model="whipple", scheme="hands-free")
    assert float(u.sel(torque="steer", speed=5.0)) == 0.0  # hands free: no steer torque
    assert float(u.sel(torque="rider_lean", speed=5.0)) > 1.0


def test_the_verdict_follows_the_regions(res):
    for model in res.model.values:
        for scheme in res.scheme.values:
            region = res.region_of_attraction.sel(model=model, scheme=scheme).values
            want = hands_free_from(res.speed.values, region, OPT.start_lean)
            got = float(res.balances_from.sel(model=model, scheme=scheme))
            assert got == want or (math.isnan(got) and math.isnan(want))
    # the rolling bicycle balances by the steer at both speeds; ROBI, with no ground under its
    # front wheel, by neither the steer nor the hip
    assert float(res.balances_from.sel(model="whipple", scheme="steer")) == 2.0
    assert math.isnan(float(res.balances_from.sel(model="robi", scheme="hands-free")))


@pytest.mark.slow
def test_the_report(res, tmp_path):
    path = write_hands_free_report(res, tmp_path)
    page = path.read_text(encoding="utf-8")
    assert "<h2>Findings</h2>" in page and "hands-free balance recovers" in page
    for raw in ("**", "``", ":func:", ":mod:"):
        assert raw not in page, raw
    assert page.count("data:image/png;base64,") == 3
    back = xr.open_dataset(tmp_path / "hands-free.nc", engine="h5netcdf")
    np.testing.assert_array_equal(back.region_of_attraction.values,
                                  res.region_of_attraction.values)


def test_what_cannot_be_studied_is_said():
    with pytest.raises(ValueError, match="schemes: 'feet'"):
        HandsFreeOptions(schemes=("feet",))
    with pytest.raises(ValueError, match=r"hip_limit = -1\.0: allowed"):
        HandsFreeOptions(hip_limit=-1.0)
    with pytest.raises(ValueError, match="Q = .*allowed: six weights"):
        HandsFreeOptions(Q=(1.0,))


def test_arms_on_the_bar_let_the_hip_steer():
    """With the arms on the handlebar the hip's torque also steers through them: on
    robi-components at 2 m/s the hip alone then recovers from 3°, and without arms it does not."""
    opt = dict(speeds=(2.0,), models=("whipple",), schemes=("hands-free",), bisections=4)
    bike = robi.load("robi-components")
    with_arms = run_hands_free_study(bike, HandsFreeOptions(arms=3000.0, **opt), workers=1)
    without = run_hands_free_study(bike, HandsFreeOptions(**opt), workers=1)
    r_arms = float(with_arms.region_of_attraction.squeeze())
    r_free = float(without.region_of_attraction.squeeze())
    assert r_arms >= OPT.start_lean > r_free
    assert with_arms.attrs["arms"] == 3000.0
    with pytest.raises(ValueError, match=r"arms = -1\.0: allowed"):
        HandsFreeOptions(arms=-1.0)
    with pytest.raises(ValueError, match=r"rider\.hinge\.arms\.grip: needed"):
        run_hands_free_study(robi.load("thesis-2006"), HandsFreeOptions(arms=3000.0, **opt))


@pytest.mark.slow
def test_on_a_dask_cluster_it_is_the_same_study(res):
    """Each (model, scheme) case sent to a Dask cluster's worker processes comes back as the
    case computed here: the same Dataset, to the bit."""
    there = run_hands_free_study(robi.load("thesis-2006"), OPT, scheduler="local")
    xr.testing.assert_identical(there, res)
