"""Courses: the geometry of their pieces against closed forms and independent integrations,
the nearest point of a path, the presets' shapes, and files that are refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import fresnel

from robi.course import (
    Course,
    CourseError,
    clothoid,
    integrate_curvature,
    list_presets,
    preset,
)


def test_a_clothoid_is_the_fresnel_integrals():
    """From a straight into a turn: x = ∫cos(a s²/2), y = ∫sin(a s²/2), the Fresnel integrals
    (scipy.special.fresnel) in closed form, to round-off; turning left, mirrored."""
    length, k1 = 30.0, 0.2
    a = k1 / length
    s = np.linspace(0.0, length, 301)
    x, y, heading = clothoid(0.0, 0.0, 0.0, 0.0, k1, length, s)
    S, C = fresnel(s * math.sqrt(a / math.pi))
    np.testing.assert_allclose(x, C / math.sqrt(a / math.pi), atol=1e-12)
    np.testing.assert_allclose(y, S / math.sqrt(a / math.pi), atol=1e-12)
    np.testing.assert_allclose(heading, 0.5 * a * s * s, atol=1e-15)
    xl, yl, _ = clothoid(0.0, 0.0, 0.0, 0.0, -k1, length, s)
    np.testing.assert_allclose(xl, x, atol=1e-12)
    np.testing.assert_allclose(yl, -y, atol=1e-12)


def test_a_clothoid_between_curvatures_is_its_curvature_integrated():
    """From any start, curvature 0.1 → −0.05 1/m: the same as Simpson's rule on the curvature
    (an independent integration, its error O(ds⁴))."""
    length = 40.0
    s = np.linspace(0.0, length, 4001)
    x, y, h = clothoid(3.0, -2.0, 0.7, 0.1, -0.05, length, s)
    xi, yi, hi = integrate_curvature(s, 0.1 + (-0.15) * s / length, 3.0, -2.0, 0.7)
    np.testing.assert_allclose(h, hi, atol=1e-12)
    np.testing.assert_allclose(x, xi, atol=1e-9)
    np.testing.assert_allclose(y, yi, atol=1e-9)


def test_the_presets_have_their_shapes():
    assert set(list_presets()) == {"lane-change", "slalom", "circle", "figure-eight"}
    lane = preset("lane-change").path()
    assert (lane.x[-1], lane.y[-1], lane.heading[-1]) == pytest.approx((60.0, 3.5, 0.0),
                                                                       abs=1e-9)
    circle = preset("circle").path()
    assert (circle.x[-1], circle.y[-1]) == pytest.approx((10.0, 0.0), abs=1e-9)
    assert circle.heading[-1] == pytest.approx(2 * math.pi)
    assert circle.length == pytest.approx(10.0 + 16 * math.pi)
    np.testing.assert_allclose(circle.curvature[circle.s > 10.01], 1 / 8.0)
    eight = preset("figure-eight").path()
    assert (eight.x[-1], eight.y[-1], eight.heading[-1]) == pytest.approx((10.0, 0.0, 0.0),
                                                                          abs=1e-9)
    slalom = preset("slalom")
    path = slalom.path()
    assert path.heading[0] == pytest.approx(0.0, abs=1e-12)
    assert path.heading[-1] == pytest.approx(0.0, abs=1e-12)
    for cone in slalom.cones:  # each cone on the side it is to be passed on, 1 m off
        _, lateral, _ = path.nearest(cone.x, cone.y)
        assert abs(lateral[0]) == pytest.approx(1.0, abs=0.05)
        # a cone passed on the bicycle's right lies to the right of the path (lateral > 0)
        assert (lateral[0] > 0) == (cone.pass_on == "right")


def test_the_nearest_point_of_a_circle():
    """On the 8 m circle (centre 8 m to the right of the start of the arc): a point d inside
    is d to the right, one outside d to the left; its arclength is the angle's."""
    path = preset("circle").path(step=0.01)
    theta = np.array([0.3, 2.0, 4.0])
    for d in (0.5, -0.7):
        x = 10.0 + (8.0 - d) * np.sin(theta)
        y = 8.0 - (8.0 - d) * np.cos(theta)
        s, lateral, heading = path.nearest(x, y)
        np.testing.assert_allclose(lateral, d, atol=1e-5)
        np.testing.assert_allclose(s, 10.0 + 8.0 * theta, atol=1e-3)  # a 1 cm polyline
        np.testing.assert_allclose(heading, theta, atol=1e-4)


def test_a_course_file_round_trips_and_bad_ones_are_refused_by_name():
    for name in list_presets():
        course = preset(name)
        assert Course.from_toml(course.to_toml()) == course
    text = """name = "mine"
half_width = 1.5
[[segments]]
kind = "straight"
length = 10.0
[[segments]]
kind = "arc"
radius = 12.0
angle = 1.5707963267948966
"""
    mine = Course.from_toml(text)
    path = mine.path()
    assert path.length == pytest.approx(10.0 + 6 * math.pi)
    assert (path.x[-1], path.y[-1]) == pytest.approx((22.0, 12.0), abs=1e-9)
    for bad, said in [
        (text.replace("angle = 1.5707963267948966", "angle = 0.0"), "angle = 0.0: allowed"),
        (text.replace("radius = 12.0", "radius = 0.5"), "radius"),
        (text.replace('kind = "arc"', 'kind = "spiral"'), "spiral"),
        (text + "colour = 3\n", "colour"),
        ('waypoints = [[0.0, 0.0], [0.01, 0.0]]\n', "at least 0.1 m apart"),
        ('name = "x"\n', "exactly one of them"),
        ("a" + ".a" * 100 + " = 1\n", "allowed"),
        ("[[segments]\n", "not valid TOML"),
    ]:
        with pytest.raises(CourseError, match=said):
            Course.from_toml(bad, source="mine.toml")
    with pytest.raises(CourseError, match="course = 'oval': allowed: lane-change"):
        preset("oval")
    with pytest.raises(CourseError, match="segments: 30000 m long"):
        Course.from_dict({"segments": [{"kind": "straight", "length": 15000.0}] * 2})
