"""The leaning rider's description: the split at the hip, recombined, checked, saved."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robi
from robi.bicycle import Bicycle, BicycleError
from robi.bicycle.bodies import MassProperties, combine
from robi.bicycle.rider import HAT_FRACTION, physical_inertia_problem

YEADON_FILE = str(Path(__file__).parents[1] / "data" / "yeadon-synthetic.txt")


def _split(bicycle: Bicycle):
    return bicycle._rider_split


def _same_body(a: MassProperties, b: MassProperties) -> None:
    assert a.mass == pytest.approx(b.mass, rel=1e-12)
    np.testing.assert_allclose(a.com, b.com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.inertia, b.inertia, rtol=0, atol=1e-12 * np.abs(b.inertia).max())


@pytest.mark.parametrize("preset", ["thesis-2006", "robi-components"])
def test_the_cuboid_rider_splits_at_the_hip_and_recombines_to_the_rigid_rider(preset):
    rigid = robi.load(preset).with_rider(mass=72.0)
    hinged = robi.load(preset).with_rider(mass=72.0, hinge={"stiffness": 300.0})
    lower, upper, hinge = _split(hinged)
    assert upper.mass == pytest.approx(HAT_FRACTION * 72.0, rel=1e-12)
    assert lower.mass == pytest.approx((1 - HAT_FRACTION) * 72.0, rel=1e-12)
    _same_body(combine([lower, upper]), rigid.rider_mass_properties())
    # the hinge on the cut: the upper block's bottom, the lower block's top
    lx, ly, lz = rigid.rider.dimensions()
    assert upper.com[2] - hinge[2] == pytest.approx(HAT_FRACTION * lz / 2, rel=1e-12)
    assert hinge[2] - lower.com[2] == pytest.approx((1 - HAT_FRACTION) * lz / 2, rel=1e-12)
    # the rigid model's links are the hinge locked: rear + lower + upper (moved back) = links[0]
    assert hinged.links == rigid.links
    rear, up = hinged.leaning_rider_links()
    origin, axes = hinged.rider_hinge_frame()
    upper_back = up.mass_properties().transformed(axes, origin)  # hinge frame -> design frame
    _same_body(upper_back, upper)


def test_the_hinge_frame_is_base_frame_zero_turned_to_the_hip():
    b = robi.load("thesis-2006").with_rider(hinge={})
    origin, axes = b.rider_hinge_frame()
    # z forward (the roll axis), x up, y to the right (design frame: x forward, y left, z up)
    np.testing.assert_array_equal(axes[:, 2], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(axes[:, 0], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(axes[:, 1], [0.0, -1.0, 0.0])
    X = b.rider_hinge_placement()
    np.testing.assert_allclose(X[:3, :3] @ X[:3, :3].T, np.eye(3), atol=1e-15)
    from robi.bicycle.geometry import dh_frames_at_rest

    o1, a1 = dh_frames_at_rest(b.geometry)[0]
    np.testing.assert_allclose(o1 + a1 @ X[:3, 3], origin, atol=1e-14)
    np.testing.assert_allclose(a1 @ X[:3, :3], axes, atol=1e-15)


def test_an_upper_body_given_directly_is_used_and_checked():
    base = robi.load("thesis-2006")
    whole = base.with_rider(mass=70.0).rider_mass_properties()
    upper = {"mass": 40.0, "com": tuple(whole.com + [0.0, 0.0, 0.1]),
             "inertia": ((0.5, 0.0, 0.0), (0.0, 0.45, 0.0), (0.0, 0.0, 0.2))}
    b = base.with_rider(mass=70.0, hinge={"upper_body": upper,
                                          "hinge_point": tuple(whole.com)})
    lower, up, hinge = _split(b)
    assert up.mass == 40.0 and lower.mass == pytest.approx(30.0)
    _same_body(combine([lower, up]), whole)
    np.testing.assert_array_equal(hinge, whole.com)
    # each refused when the bicycle is validated (not later, when a model is built)
    with pytest.raises(BicycleError, match=r"rider\.hinge\.hinge_point: needed"):
        base.with_rider(mass=70.0, hinge={"upper_body": upper})
    heavy = {**upper, "mass": 80.0}
    with pytest.raises(BicycleError, match=r"rider\.hinge\.upper_body\.mass = 80 kg: allowed: "
                                           r"less than the rider's 70 kg"):
        base.with_rider(mass=70.0, hinge={"upper_body": heavy, "hinge_point": (0, 0, 1)})
    # an upper body far from the rider leaves a lower body that is no body at all
    far = {**upper, "com": (3.0, 0.0, 1.0), "inertia": ((9.0, 0, 0), (0, 9.0, 0), (0, 0, 9.0))}
    with pytest.raises(BicycleError, match="would not be a physical body"):
        base.with_rider(mass=70.0, hinge={"upper_body": far, "hinge_point": (0, 0, 1)})


def test_hinge_fields_are_bounded_and_named():
    base = robi.load("thesis-2006")
    with pytest.raises(BicycleError, match=r"rider\.hinge\.stiffness"):
        base.with_rider(hinge={"stiffness": -1.0})
    with pytest.raises(BicycleError, match=r"rider\.hinge\.upper_mass_fraction"):
        base.with_rider(hinge={"upper_mass_fraction": 1.0})
    with pytest.raises(BicycleError, match="rider.hinge: this bicycle's rider has none"):
        base.with_rider(mass=60.0).rider_hinge_frame()


def test_a_yeadon_rider_leans_above_the_hips():
    yeadon = pytest.importorskip("yeadon")
    import contextlib
    import io

    built = robi.load("robi-components")
    rigid = built.with_rider(yeadon_measurements=YEADON_FILE)
    hinged = built.with_rider(yeadon_measurements=YEADON_FILE, hinge={"damping": 20.0})
    lower, upper, hinge = _split(hinged)
    with contextlib.redirect_stdout(io.StringIO()):
        human = yeadon.Human(YEADON_FILE)
    legs = sum(getattr(human, s).mass for s in ("J1", "J2", "K1", "K2"))
    assert lower.mass == pytest.approx(legs, rel=1e-12)
    assert upper.mass == pytest.approx(human.mass - legs, rel=1e-12)
    _same_body(combine([lower, upper]), rigid.rider_mass_properties())
    assert upper.com[2] > hinge[2]  # the trunk above the hip
    assert physical_inertia_problem(lower.inertia) is None


def test_a_hinged_rider_survives_its_file(tmp_path):
    b = robi.load("robi-components").with_rider(mass=65.0, hinge={"stiffness": 250.0,
                                                                   "damping": 12.5})
    path = tmp_path / "bike.toml"
    robi.bicycle.save(b, path)
    back = robi.load(str(path))
    assert back.rider.hinge == b.rider.hinge
    assert back.leaning_rider_links() == b.leaning_rider_links()
    schema = robi.bicycle.bicycle_json_schema()
    assert "RiderHinge" in str(schema)
