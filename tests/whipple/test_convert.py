"""One bicycle, two models: ROBI bicycles as benchmark parameters and back; the comparison."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.bicycle.geometry import dh_frames_at_rest
from robi.simulation import simulate
from robi.study.compare import compare
from robi.whipple import LinearWhipple, benchmark_parameters
from robi.whipple.convert import benchmark_from_bicycle, bicycle_from_benchmark


def _symmetric_thesis(bicycle):
    data = bicycle.model_dump(mode="python", exclude_none=True)
    data["rear_part"]["com"] = (0.0, *data["rear_part"]["com"][1:])
    data["rear_part"]["Ixy"] = data["rear_part"]["Izx"] = 0.0
    return robi.Bicycle.from_dict(data)


def test_component_bicycle_splits_its_rear_wheel():
    bike = robi.load("robi-components").with_rider()
    conv = benchmark_from_bicycle(bike)
    p = conv.parameters
    assert conv.rear_wheel == "components"
    assert p.mR + p.mB == pytest.approx(bike.links[0].mass, rel=1e-12)
    assert (p.mH, p.mF) == pytest.approx((bike.links[1].mass, bike.links[2].mass), rel=1e-12)
    wheel = [q for q in bike.parts() if q.name in ("rear wheel", "rear wheel centre")]
    assert p.mR == pytest.approx(sum(q.properties.mass for q in wheel), rel=1e-12)
    origin, axes = dh_frames_at_rest(bike.geometry)[1]
    com = origin + axes @ np.array(bike.links[1].com)
    assert (p.xH, p.zH) == pytest.approx((com[0], -com[2]), abs=1e-12)  # z down
    assert p.c == pytest.approx(bike.geometry.trail) and p.lam == bike.geometry.steer_axis_tilt


def test_round_trip_of_a_symmetric_table2_bicycle(bicycle):
    sym = _symmetric_thesis(bicycle)
    conv = benchmark_from_bicycle(sym)
    assert conv.rear_wheel == "front wheel copy"
    assert conv.dropped["com_y"] < 1e-12 and conv.dropped["products"] < 1e-12
    back = bicycle_from_benchmark(conv.parameters)
    for a, b in zip(sym.links, back.links, strict=True):
        np.testing.assert_allclose([a.mass, *a.com, a.Ixx, a.Iyy, a.Izz, a.Ixy, a.Iyz, a.Izx],
                                   [b.mass, *b.com, b.Ixx, b.Iyy, b.Izz, b.Ixy, b.Iyz, b.Izx],
                                   atol=1e-12)


def test_round_trip_from_benchmark_parameters():
    """Parameters -> ROBI bicycle (its rear wheel given apart) -> the same parameters, for the
    benchmark's own unequal wheels (rR = 0.3, rF = 0.35 m) and for equal ones."""
    data = benchmark_parameters().model_dump()
    data.update(rR=data["rF"], mR=data["mF"], IRxx=data["IFxx"], IRyy=data["IFyy"])
    for p in (benchmark_parameters(), type(benchmark_parameters())(**data)):
        bike = bicycle_from_benchmark(p)
        assert bike.geometry.wheel_radius == p.rF and bike.rear_wheel.radius == p.rR
        conv = benchmark_from_bicycle(bike)
        assert conv.rear_wheel == "given"
        for k, v in p.model_dump().items():
            assert getattr(conv.parameters, k) == pytest.approx(v, rel=1e-12, abs=1e-14), k
        assert LinearWhipple(conv.parameters).weave_speed == pytest.approx(
            LinearWhipple(p).weave_speed, rel=1e-10)
        # and through the bicycle file
        again = benchmark_from_bicycle(robi.Bicycle.from_toml(bike.to_toml())).parameters
        assert again.rR == p.rR and again.IRyy == pytest.approx(p.IRyy, rel=1e-12)


def test_a_rear_wheel_is_checked_against_the_rear_part_that_holds_it():
    bike = bicycle_from_benchmark(benchmark_parameters())
    data = bike.model_dump(mode="json", exclude_none=True)
    heavy = {**data, "rear_wheel": {**data["rear_wheel"], "mass": 500.0}}
    with pytest.raises(ValueError, match=r"rear_wheel.mass = 500 kg: allowed: less than"):
        robi.Bicycle.from_dict(heavy)
    spun = {**data, "rear_wheel": {**data["rear_wheel"], "axial_inertia": 90.0}}
    with pytest.raises(ValueError, match="would not be a physical body"):
        robi.Bicycle.from_dict(spun)
    components = robi.load("robi-components").model_dump(mode="json", exclude_none=True)
    with pytest.raises(ValueError, match="rear_wheel: allowed only beside the three links"):
        robi.Bicycle.from_dict({**components, "rear_wheel": data["rear_wheel"]})
    # ROBI's arm carries the rear wheel in link 1 as it is: the same links either way
    bare = robi.Bicycle.from_dict({k: v for k, v in data.items() if k != "rear_wheel"})
    assert bare.links == bike.links


def test_whipple_self_stable_where_robi_is_not():
    bike = robi.load("robi-components")
    ds = compare(bike, np.linspace(0.5, 10.0, 96))
    lo, hi = ds.attrs["whipple_stable_from"], ds.attrs["whipple_stable_to"]
    assert 0 < lo < hi
    inside = (ds.speed > lo) & (ds.speed < hi)
    assert bool(inside.any())
    assert bool((ds.whipple_real.max("mode")[inside] < 0).all())
    assert bool((ds.robi_real.max("mode") > 0).all())  # ROBI never self-stabilises
    assert ds.attrs["robi_self_stable"] == "none" and ds.attrs["whipple_stable_modes"] == (
        "weave,capsize")
    assert "Kelvin–Tait–Chetaev" in ds.attrs["explanation"]


def test_a_whipple_runs_file_names_the_bicycle_it_ran_even_after_it_changes():
    # the text is made once per description: a model given another one writes the other's
    bike = robi.load("robi-components").without_rider()
    model = robi.model_of(bike, "whipple")
    first = simulate(model, 0.05, 3.0)
    assert robi.Bicycle.from_toml(first.attrs["bicycle_toml"]) == bike
    other = bike.with_rider(mass=60.0)
    model.bicycle = other
    second = simulate(model, 0.05, 3.0)
    assert robi.Bicycle.from_toml(second.attrs["bicycle_toml"]) == other
    assert first.attrs["bicycle_toml"] != second.attrs["bicycle_toml"]
