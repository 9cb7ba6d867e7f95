"""The bicycle builder: Table 1 parts make the three links; the rider; bad dimensions."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.bicycle import Bicycle, BicycleError
from robi.bicycle.geometry import dh_frames_at_rest
from robi.bicycle.parts import Rider


@pytest.fixture(scope="module")
def built() -> Bicycle:
    return robi.load("robi-components")


def test_preset_matches_table2(built, bicycle):
    for link, ref in zip(built.links, bicycle.links, strict=True):
        assert link.mass == pytest.approx(ref.mass, rel=0.02)
        assert np.linalg.norm(np.subtract(link.com, ref.com)) < 0.03


def test_remaining_inertia_differences_are_as_documented(built, bicycle):
    """README: the built links' moments are within 8 % of Table 2's."""
    for link, ref in zip(built.links, bicycle.links, strict=True):
        for k in ("Ixx", "Iyy", "Izz"):
            assert getattr(link, k) == pytest.approx(getattr(ref, k), rel=0.08), k


def test_links_are_the_sum_of_their_parts(built):
    parts = built.parts()
    frames = dh_frames_at_rest(built.geometry)
    for k, link in enumerate(built.links):
        mine = [p.properties for p in parts if p.link == k]
        mass = sum(p.mass for p in mine)
        com = sum(p.mass * p.com for p in mine) / mass
        origin, axes = frames[k]
        assert link.mass == pytest.approx(mass, rel=1e-12)
        np.testing.assert_allclose(origin + axes @ np.array(link.com), com, atol=1e-12)
    total = sum(p.properties.mass for p in parts)
    assert total == pytest.approx(sum(link.mass for link in built.links), rel=1e-12)


def test_dh_frames_at_rest_are_the_models_frames(built):
    model = robi.RobiModel(built)
    T = model.reference.transforms(np.zeros(3))
    to_design = np.array([[0, 0, 1.0], [0, -1.0, 0], [1.0, 0, 0]])  # base (up, right, fwd)
    for (origin, axes), A in zip(dh_frames_at_rest(built.geometry), T[1:], strict=True):
        np.testing.assert_allclose(to_design @ A[:3, 3], origin, atol=1e-12)
        np.testing.assert_allclose(to_design @ A[:3, :3], axes, atol=1e-12)


def test_parts_follow_the_thesis_materials(built):
    for part in built.parts():
        rubber = part.name.endswith("wheel") or part.name == "seat"
        assert part.body.material.name == ("synthetic_rubber" if rubber else "mild_steel"), part


def test_a_rider_adds_exactly_its_mass_to_the_rear_part(built, bicycle):
    for bike in (built, bicycle):
        ridden = bike.with_rider(mass=63.0)
        assert ridden.links[0].mass == pytest.approx(bike.links[0].mass + 63.0, rel=1e-12)
        assert ridden.links[1] == bike.links[1] and ridden.links[2] == bike.links[2]
        assert ridden.without_rider().links == bike.links


def test_the_spec_test_rider_on_table2(bicycle):
    """robi-model.md §6: 0.30 × 0.35 × 0.48 m, 1.15 m up, 0.30 m ahead of the rear contact.

    The spec's combined numbers hold for its 1.12 m wheelbase (the one of its §4.3 check; the
    wheelbase moves the rear contact, not the links in frame 1)."""
    data = bicycle.model_dump(mode="python", exclude_none=True)
    data["geometry"]["wheelbase"] = 1.12
    ridden = Bicycle.from_dict(data).with_rider(Rider(mass=50.5, size=(0.30, 0.35, 0.48),
                                                      position=(0.30, 0.0, 1.15)))
    rear = ridden.links[0]
    assert rear.mass == pytest.approx(73.40, abs=0.01)
    np.testing.assert_allclose(rear.com, [-0.0016, 0.558, 1.235], atol=6e-4)
    for key, value in {"Ixx": 143.4, "Iyy": 118.9, "Izz": 25.6, "Iyz": 49.2}.items():
        assert getattr(rear, key) == pytest.approx(value, abs=0.06), key


def test_rider_sits_on_the_saddle(built):
    ridden = built.with_rider()
    body = ridden.rider_body()
    seat = next(p for p in built.parts() if p.name == "seat")
    top_of_seat = seat.body.placement.position[2] + seat.body.shape.lz / 2
    assert body.placement.position[2] - body.shape.lz / 2 == pytest.approx(top_of_seat)
    assert body.mass() == pytest.approx(50.5)
    lx, ly, lz = body.shape.lx, body.shape.ly, body.shape.lz
    assert lx * ly * lz * 1000.0 == pytest.approx(50.5)  # human density by default


def test_a_ridden_component_bicycle_simulates_and_conserves_energy(built):
    model = robi.RobiModel(built.with_rider())
    ds = robi.simulate(model, 3.0, 60.0, method="DOP853", rtol=1e-11, atol=1e-11)
    E = ds.total_energy
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-9


def test_round_trip_through_toml(built, tmp_path):
    ridden = built.with_rider(mass=55.0)
    robi.save(ridden, tmp_path / "b.toml")
    again = robi.load(str(tmp_path / "b.toml"))
    assert again == ridden and again.links == ridden.links


def test_custom_materials(built):
    data = built.model_dump(mode="python", exclude_none=True)
    data["materials"] = {"unobtainium": 100.0}
    data["components"]["middle_bar"]["material"] = "unobtainium"
    light = Bicycle.from_dict(data)
    bar = next(p for p in light.parts() if p.name == "middle bar")
    assert bar.body.material.density == 100.0
    assert light.links[0].mass < built.links[0].mass


def _edit(built, path, value):
    data = built.model_dump(mode="python", exclude_none=True)
    d = data
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("components", "middle_bar", "wall"), 0.02, "middle_bar.wall = 0.02: must be ≤"),
        (("components", "slant_bars", "outer_diameter"), -0.03, "slant_bars.outer_diameter"),
        (("frame", "fork_crown_height"), 0.5, "the crown must clear the front tyre"),
        (("components", "carrier", "height"), 0.7, "the carrier must clear the rear wheel"),
        (("frame", "chainstay_length"), 0.1, "frame.chainstay_length = 0.1"),
        (("frame", "seat_tube_length"), 0.9, "frame.seat_tube_length = 0.9"),
        (("components", "rear_wheel", "radial_thickness"), 0.4, "must be < the wheel radius"),
        (("components", "front_wheel_centre", "radius"), 0.34, "front_wheel_centre.radius"),
        (("components", "seat", "material"), "cheese", "seat.material = 'cheese': allowed"),
        (("frame", "handlebar_height"), 0.7, "frame.handlebar_height = 0.7"),
    ],
)
def test_bad_dimensions_get_a_clear_error(built, path, value, message):
    with pytest.raises(BicycleError, match=message):
        Bicycle.from_dict(_edit(built, path, value))


def test_links_and_components_together_are_refused(built, bicycle):
    data = built.model_dump(mode="python", exclude_none=True)
    data["rear_part"] = bicycle.rear_part.model_dump()
    with pytest.raises(BicycleError, match="not both"):
        Bicycle.from_dict(data)
    data = bicycle.model_dump(mode="python", exclude_none=True)
    del data["front_wheel"]
    with pytest.raises(BicycleError, match="front_wheel: missing"):
        Bicycle.from_dict(data)


def test_geometry_takes_head_angle_and_trail():
    import math

    from robi.bicycle.geometry import Geometry

    g = Geometry(wheel_radius=0.34, wheelbase=1.0, head_angle=math.radians(72), trail=0.06)
    assert g.steer_axis_tilt == pytest.approx(math.radians(18))
    assert g.trail == pytest.approx(0.06)
    assert g.fork_offset == pytest.approx(0.34 * math.sin(g.steer_axis_tilt)
                                          - 0.06 * math.cos(g.steer_axis_tilt))
    with pytest.raises(ValueError, match="head_angle = 4.0"):
        Geometry(wheel_radius=0.34, wheelbase=1.0, head_angle=4.0)
    with pytest.raises(ValueError, match="give one of them"):
        Geometry(wheel_radius=0.34, wheelbase=1.0, head_angle=1.2, steer_axis_tilt=0.3)


YEADON_FILE = str(__import__("pathlib").Path(__file__).parents[1] / "data" / "yeadon-synthetic.txt")


def test_a_yeadon_rider_is_lumped_into_the_rear_part(built):
    yeadon = pytest.importorskip("yeadon")
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):
        human = yeadon.Human(YEADON_FILE)  # standing: the mass does not depend on the posture
    ridden = built.with_rider(Rider(yeadon_measurements=YEADON_FILE))
    assert ridden.links[0].mass == pytest.approx(built.links[0].mass + human.mass, rel=1e-12)
    props = ridden.rider_mass_properties()
    seat = next(p for p in built.parts() if p.name == "seat")
    saddle_x = seat.body.placement.position[0]
    assert abs(props.com[1]) < 1e-9  # symmetric human on the mid-plane
    assert props.com[0] > saddle_x  # seated: the thighs reach forward of the hips
    assert props.com[2] > 1.0  # above the saddle
    # inertia turned into the design frame: the largest moment is about a horizontal axis
    eig = np.linalg.eigvalsh(props.inertia)
    assert np.all(eig > 0)
    scaled = built.with_rider(Rider(yeadon_measurements=YEADON_FILE, mass=70.0))
    assert scaled.links[0].mass == pytest.approx(built.links[0].mass + 70.0, rel=1e-12)


def test_a_missing_yeadon_file_is_refused(built, tmp_path):
    with pytest.raises(BicycleError, match="rider.yeadon_measurements = .*no such file"):
        built.with_rider(Rider(yeadon_measurements=str(tmp_path / "nobody.txt")))
    bad = tmp_path / "bad.txt"
    bad.write_text("Ls1L: 0.1\nmeasurementconversionfactor: 1\n", encoding="utf-8")
    with pytest.raises(BicycleError, match="yeadon refused it"):
        built.with_rider(Rider(yeadon_measurements=str(bad)))
