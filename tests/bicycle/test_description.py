"""The bicycle description: the preset, TOML round trips, the schema and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robi
from robi.bicycle import Bicycle, BicycleError

TABLE2 = {
    "rear_part": (22.9029, (29.7644, 17.7778, 12.0837, -0.0042, 13.9992, -0.0056),
                  (-0.005, 0.6902, 0.8605)),
    "front_part": (2.5480, (0.6936, 0.0348, 0.6722, 0.0379, 0.0, 0.0), (0.0201, 0.4292, 0.0)),
    "front_wheel": (2.5411, (0.1268, 0.1268, 0.2527, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
}


def test_thesis_preset_is_table2_verbatim(bicycle):
    for name, (mass, inertia, com) in TABLE2.items():
        link = getattr(bicycle, name)
        assert link.mass == mass
        assert (link.Ixx, link.Iyy, link.Izz, link.Ixy, link.Iyz, link.Izx) == inertia
        assert link.com == com
    geo = bicycle.geometry
    assert (geo.wheel_radius, geo.wheelbase, bicycle.gravity) == (0.355, 1.02, 9.81)
    assert math.degrees(geo.steer_axis_tilt) == pytest.approx(20.0, abs=1e-12)
    assert sum(link.mass for link in bicycle.links) == pytest.approx(27.992, abs=1e-9)


def test_presets_are_listed():
    assert "thesis-2006" in robi.list_presets()


def test_toml_round_trip(bicycle, tmp_path):
    path = tmp_path / "bike.toml"
    robi.save(bicycle, path)
    again = robi.load(str(path))
    assert again == bicycle
    assert Bicycle.from_toml(bicycle.to_toml()) == bicycle


def test_inertia_about_com_by_parallel_axis(bicycle):
    link = bicycle.rear_part
    c = np.array(link.com)
    back = link.inertia_about_com() + link.mass * (c @ c * np.eye(3) - np.outer(c, c))
    assert back[0, 0] == pytest.approx(link.Ixx)
    assert back[1, 2] == pytest.approx(-link.Iyz)  # products stored as positive integrals


def test_json_schema_names_every_field():
    schema = robi.bicycle_json_schema()
    assert {"geometry", "rear_part", "front_part", "front_wheel", "gravity"} <= set(
        schema["properties"])
    link = schema["$defs"]["LinkInertia"]["properties"]
    assert link["mass"]["exclusiveMinimum"] == 0.0


def _edited(bicycle, section, key, value):
    data = bicycle.model_dump(mode="json")
    if section is None:
        data[key] = value
    elif value is _DELETE:
        del data[section][key]
    else:
        data[section][key] = value
    return data


_DELETE = object()


@pytest.mark.parametrize(
    ("section", "key", "value", "expected"),
    [
        ("front_part", "mass", _DELETE, "front_part.mass: missing"),
        ("rear_part", "mass", -1.0, "rear_part.mass = -1.0"),
        ("front_part", "mass", 0.0, "front_part.mass = 0.0"),
        ("front_wheel", "Izz", 0.5, "triangle inequality"),
        ("front_wheel", "Ixy", 0.2, "positive definite"),
        ("geometry", "steer_axis_tilt", math.pi / 2, "geometry.steer_axis_tilt = 1.57"),
        ("geometry", "steer_axis_tilt", -2.0, "geometry.steer_axis_tilt = -2.0"),
        ("geometry", "wheel_radius", "0.355", "geometry.wheel_radius = '0.355'"),
        ("geometry", "wheelbase", float("nan"), "geometry.wheelbase = nan"),
        ("rear_part", "Ixx", "abc", "rear_part.Ixx = 'abc'"),
        (None, "gravity", -9.81, "gravity = -9.81"),
        (None, "colour", "red", "colour = 'red'"),
    ],
)
def test_bad_descriptions_are_refused_by_name(bicycle, section, key, value, expected):
    with pytest.raises(BicycleError) as err:
        Bicycle.from_dict(_edited(bicycle, section, key, value))
    assert expected in str(err.value)


def test_refusal_says_what_is_allowed(bicycle):
    with pytest.raises(BicycleError) as err:
        Bicycle.from_dict(_edited(bicycle, "front_wheel", "Izz", 0.5))
    msg = str(err.value)
    assert "front_wheel" in msg and "each principal moment ≤ the sum of the other two" in msg


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed", encoding="utf-8")
    with pytest.raises(BicycleError, match="not valid TOML"):
        robi.load(str(bad))
    with pytest.raises(BicycleError, match="no such preset or file; presets are"):
        robi.load(str(tmp_path / "nope.toml"))


def test_save_keeps_the_old_file_when_writing_fails(bicycle, tmp_path, monkeypatch):
    path = tmp_path / "bike.toml"
    robi.save(bicycle, path)
    before = path.read_text(encoding="utf-8")

    def boom(self):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Bicycle, "to_toml", boom)
    with pytest.raises(RuntimeError):
        robi.save(bicycle, path)
    assert path.read_text(encoding="utf-8") == before


def test_absurd_sizes_are_refused_by_name_not_crashed():
    """Found by fuzzing the web API: a 1e154 m chain stay overflowed while the parts were
    placed. Lengths are bounded, and whatever still overflows is refused with a message."""
    from robi import load
    from robi.bicycle import Bicycle, BicycleError

    data = load("robi-components").model_dump(mode="python", exclude_none=True)
    data["frame"]["chainstay_length"] = 1.3407807929942597e154
    with pytest.raises(BicycleError, match="chainstay_length.*100"):
        Bicycle.from_dict(data)
    thesis = load("thesis-2006").model_dump(mode="python", exclude_none=True)
    thesis["rear_part"]["com"] = (1e200, 0.0, 0.0)
    with pytest.raises(BicycleError, match="rear_part"):
        Bicycle.from_dict(thesis)


def test_every_number_of_the_schema_has_its_unit():
    """The GUI shows each field's unit (and angles in degrees) from the schema."""
    from robi.bicycle.description import _is_numeric, bicycle_json_schema

    schema = bicycle_json_schema()
    missing = [f"{name}.{key}" for name, d in [("Bicycle", schema), *schema["$defs"].items()]
               for key, p in d.get("properties", {}).items()
               if _is_numeric(p) and not p.get("unit")]
    assert not missing, missing
    geometry = schema["$defs"]["Geometry"]["properties"]
    assert geometry["steer_axis_tilt"]["unit"] == "rad" and geometry["wheelbase"]["unit"] == "m"
    rider = schema["$defs"]["Rider"]["properties"]
    assert rider["mass"]["unit"] == "kg" and "50.5" in rider["mass"]["x-used-default"]
