"""Courses: paths on the ground for a bicycle to ride (files, presets, their geometry).

:class:`Course` (a start and straight, arc and clothoid segments, or waypoints; a corridor and
a slalom's cones), read from TOML (:meth:`Course.from_toml`) or a preset (:func:`preset`:
lane-change, slalom, circle, figure-eight); :meth:`Course.path` samples its centre line
(:class:`CoursePath`: arclength, position, heading, curvature; the nearest point to a bicycle).
"""

from robi.course.file import (
    PRESETS,
    Arc,
    Clothoid,
    Cone,
    Course,
    CourseError,
    Straight,
    list_presets,
    preset,
)
from robi.course.path import CoursePath, clothoid, integrate_curvature

__all__ = ["PRESETS", "Arc", "Clothoid", "Cone", "Course", "CourseError", "CoursePath",
           "Straight", "clothoid", "integrate_curvature", "list_presets", "preset"]
