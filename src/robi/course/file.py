"""A bicycle course: a path on the ground, from a file (TOML) or a preset.

A course is a start (x, y, heading) and either segments — ``straight`` (a length), ``arc`` (a
radius and the angle turned, positive to the right) and ``clothoid`` (a length over which the
curvature goes linearly from one value to another) — or ``waypoints`` through which a smooth
path is drawn (a cubic spline in the arclength, its curvature from it). A corridor
``half_width`` (m) on either side, and for a slalom its ``cones`` (each a point and the side
the bicycle passes it on), say where a rider may go. Every field has its unit and its bounds;
a file past them is refused naming the field (:class:`CourseError`), and the TOML text is
bounded before it is parsed (:mod:`robi.bicycle.toml_limits`).

>>> course = preset("lane-change")
>>> round(course.path().length, 3) > 40
True
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from robi.bicycle.toml_limits import read_toml
from robi.course.path import CoursePath, clothoid

__all__ = ["PRESETS", "Arc", "Clothoid", "Cone", "Course", "CourseError", "Straight",
           "list_presets", "preset"]

_STRICT = ConfigDict(extra="forbid", frozen=True)
#: the longest course (m) and the most segments, waypoints and cones in one
MAX_LENGTH, MAX_PARTS = 20_000.0, 2_000


class CourseError(ValueError):
    """A course that cannot be: the field, the value and what is allowed."""


class Straight(BaseModel):
    """A straight: its length (m)."""

    model_config = _STRICT
    kind: Literal["straight"] = "straight"
    length: float = Field(gt=0.0, le=MAX_LENGTH, description="length (m)")


class Arc(BaseModel):
    """A circular arc: its radius (m) and the heading turned (rad, positive to the right)."""

    model_config = _STRICT
    kind: Literal["arc"] = "arc"
    radius: float = Field(ge=1.0, le=1e5, description="radius (m)")
    angle: float = Field(ge=-4 * math.pi, le=4 * math.pi,
                         description="heading turned (rad, positive to the right)")

    @model_validator(mode="after")
    def _turns(self) -> Arc:
        if self.angle == 0.0:
            raise ValueError("angle = 0.0: allowed: a turn (rad, nonzero; a straight is "
                             "'straight')")
        if abs(self.angle) * self.radius > MAX_LENGTH:
            raise ValueError(f"radius × angle = {abs(self.angle) * self.radius:g} m: allowed: "
                             f"at most {MAX_LENGTH:g} m")
        return self


class Clothoid(BaseModel):
    """A clothoid: its length (m), the curvature linear from ``curvature_start`` to ``_end``."""

    model_config = _STRICT
    kind: Literal["clothoid"] = "clothoid"
    length: float = Field(gt=0.0, le=MAX_LENGTH, description="length (m)")
    curvature_start: float = Field(0.0, ge=-1.0, le=1.0,
                                   description="curvature at its start (1/m, positive right)")
    curvature_end: float = Field(0.0, ge=-1.0, le=1.0,
                                 description="curvature at its end (1/m, positive right)")


Segment = Annotated[Straight | Arc | Clothoid, Field(discriminator="kind")]


class Cone(BaseModel):
    """A cone (m, ground axes) and the side the bicycle passes it on."""

    model_config = _STRICT
    x: float = Field(ge=-MAX_LENGTH, le=MAX_LENGTH, description="x (m, forward at the start)")
    y: float = Field(ge=-MAX_LENGTH, le=MAX_LENGTH, description="y (m, right)")
    pass_on: Literal["left", "right"] = Field(description="the bicycle passes with the cone "
                                              "on its left or on its right")


class Course(BaseModel):
    """A path on the ground for a bicycle to ride (SI units, radians; x forward, y right).

    Attributes
    ----------
    name, description : str
        What it is called and what it is.
    x0, y0, heading0 : float
        The start (m, m, rad; heading positive turning right).
    segments : list of Straight, Arc, Clothoid
        The path piece by piece; or
    waypoints : list of (float, float)
        points (m) a smooth path passes through, in order.
    half_width : float
        The corridor on either side of the path (m).
    cones : list of Cone
        A slalom's cones and the side each is passed on.
    """

    model_config = _STRICT
    name: str = Field("course", min_length=1, max_length=80)
    description: str = Field("", max_length=2000)
    x0: float = Field(0.0, ge=-MAX_LENGTH, le=MAX_LENGTH, description="start x (m)")
    y0: float = Field(0.0, ge=-MAX_LENGTH, le=MAX_LENGTH, description="start y (m)")
    heading0: float = Field(0.0, ge=-math.pi, le=math.pi, description="start heading (rad)")
    segments: tuple[Segment, ...] = Field((), max_length=MAX_PARTS)
    waypoints: tuple[tuple[float, float], ...] = Field((), max_length=MAX_PARTS)
    half_width: float = Field(1.0, gt=0.0, le=50.0, description="corridor on either side (m)")
    cones: tuple[Cone, ...] = Field((), max_length=MAX_PARTS)

    @model_validator(mode="after")
    def _one_way(self) -> Course:
        if bool(self.segments) == bool(self.waypoints):
            raise ValueError("segments, waypoints: allowed: exactly one of them (segments "
                             "straight/arc/clothoid, or at least two waypoints)")
        if self.waypoints:
            pts = np.asarray(self.waypoints, float)
            if len(pts) < 2 or not np.all(np.isfinite(pts)) or np.abs(pts).max() > MAX_LENGTH:
                raise ValueError(f"waypoints: allowed: 2 to {MAX_PARTS} finite points within "
                                 f"±{MAX_LENGTH:g} m")
            gaps = np.hypot(*np.diff(pts, axis=0).T)
            if np.any(gaps < 0.1):
                k = int(np.argmax(gaps < 0.1))
                raise ValueError(f"waypoints[{k + 1}]: {gaps[k]:.3g} m from the one before; "
                                 "allowed: at least 0.1 m apart")
            if gaps.sum() > MAX_LENGTH:
                raise ValueError(f"waypoints: {gaps.sum():g} m long; allowed: at most "
                                 f"{MAX_LENGTH:g} m")
        length = sum(_length(seg) for seg in self.segments)
        if length > MAX_LENGTH:
            raise ValueError(f"segments: {length:g} m long; allowed: at most {MAX_LENGTH:g} m")
        return self

    # ---------------------------------------------------------------- the path ------------
    def path(self, step: float = 0.05) -> CoursePath:
        """Sample the centre line every ``step`` m (at most; every piece's ends included)."""
        if not (isinstance(step, int | float) and 1e-3 <= step <= 10.0):
            raise CourseError(f"step = {step!r}: allowed: 0.001 to 10 m")
        if self.waypoints:
            return _spline(np.asarray(self.waypoints, float), step)
        s_all, x_all, y_all, h_all, k_all = [], [], [], [], []
        x, y, h, s0 = self.x0, self.y0, self.heading0, 0.0
        for seg in self.segments:
            length = _length(seg)
            k0, k1 = _curvatures(seg)
            s = np.linspace(0.0, length, max(2, math.ceil(length / step) + 1))
            xs, ys, hs = clothoid(x, y, h, k0, k1, length, s)
            keep = slice(1, None) if s_all else slice(None)  # the joint once
            s_all.append(s0 + s[keep])
            x_all.append(xs[keep])
            y_all.append(ys[keep])
            h_all.append(hs[keep])
            k_all.append((k0 + (k1 - k0) * s / length)[keep])
            x, y, h, s0 = xs[-1], ys[-1], hs[-1], s0 + length
        return CoursePath(*(np.concatenate(v) for v in (s_all, x_all, y_all, h_all, k_all)))

    # ---------------------------------------------------------------- files ---------------
    def to_toml(self) -> str:
        """Give the course as TOML text."""
        return tomli_w.dumps(self.model_dump(mode="json", exclude_defaults=False))

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> Course:
        """Read and check a course file; :class:`CourseError` names a bad field."""
        return cls.from_dict(read_toml(text, source, CourseError), source)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> Course:
        """Check a mapping; :class:`CourseError` names each bad field, its value and bounds."""
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            said = "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'course'} = "
                             f"{str(e.get('input'))[:60]!r}: {e['msg']}"
                             for e in exc.errors()[:10])
            raise CourseError(f"{source}: {said}") from None


def _length(seg) -> float:
    return seg.radius * abs(seg.angle) if isinstance(seg, Arc) else seg.length


def _curvatures(seg) -> tuple[float, float]:
    if isinstance(seg, Arc):
        k = math.copysign(1.0 / seg.radius, seg.angle)
        return k, k
    if isinstance(seg, Clothoid):
        return seg.curvature_start, seg.curvature_end
    return 0.0, 0.0


def _spline(points: np.ndarray, step: float) -> CoursePath:
    """Draw a smooth path through points: a cubic spline of x and y in the chord length.

    It leaves the first point along the first chord and reaches the last along the last one;
    sampled densely, its true arclength, heading and curvature are computed from it.
    """
    from scipy.integrate import cumulative_trapezoid
    from scipy.interpolate import CubicSpline

    gaps = np.diff(points, axis=0)
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*gaps.T))])
    first, last = gaps[0] / np.hypot(*gaps[0]), gaps[-1] / np.hypot(*gaps[-1])
    sx = CubicSpline(chord, points[:, 0], bc_type=((1, first[0]), (1, last[0])))
    sy = CubicSpline(chord, points[:, 1], bc_type=((1, first[1]), (1, last[1])))
    u = np.linspace(0.0, chord[-1], max(2, math.ceil(chord[-1] / step) * 4 + 1))
    dx, dy, ddx, ddy = sx(u, 1), sy(u, 1), sx(u, 2), sy(u, 2)
    speed = np.hypot(dx, dy)
    s = cumulative_trapezoid(speed, u, initial=0.0)
    curvature = (dx * ddy - dy * ddx) / speed**3  # positive turning right (y right of x)
    heading = np.unwrap(np.arctan2(dy, dx))
    return CoursePath(s, sx(u), sy(u), heading, curvature)


def _lane_change() -> Course:
    # 15 m straight, a 3.5 m lane change over 25 m (two arcs of 45 m radius), 20 m straight
    offset, run = 3.5, 25.0
    radius = (run * run / 4 + offset * offset / 4) / offset  # two arcs meeting at the middle
    angle = math.asin(run / 2 / radius)
    return Course(name="lane-change", description="single lane change: 15 m straight, "
                  f"{offset} m to the right over {run} m (two arcs of {radius:.2f} m), 20 m "
                  "straight", half_width=0.75,
                  segments=(Straight(length=15.0), Arc(radius=radius, angle=angle),
                            Arc(radius=radius, angle=-angle), Straight(length=20.0)))


def _slalom() -> Course:
    # cones every 8 m on the centre line, passed alternately; the path weaves 1 m either side
    # (a cone on the bicycle's right: the path 1 m to its left, y = −1)
    cones = tuple(Cone(x=10.0 + 8.0 * k, y=0.0, pass_on="left" if k % 2 else "right")
                  for k in range(6))
    points = [(0.0, 0.0), (5.0, 0.0)] + [(c.x, -1.0 if c.pass_on == "right" else 1.0)
                                         for c in cones] + [(60.0, 0.0), (70.0, 0.0)]
    return Course(name="slalom", description="six cones 8 m apart on the centre line, passed "
                  "alternately (the first on the bicycle's right): a path 1 m either side",
                  waypoints=tuple(points), cones=cones, half_width=0.9)


def _circle() -> Course:
    return Course(name="circle", description="10 m straight, then a right-hand circle of "
                  "8 m radius", half_width=1.0,
                  segments=(Straight(length=10.0), Arc(radius=8.0, angle=2 * math.pi)))


def _figure_eight() -> Course:
    return Course(name="figure-eight", description="10 m straight, a right-hand circle of 8 m "
                  "radius, then a left-hand one: a figure of eight", half_width=1.0,
                  segments=(Straight(length=10.0), Arc(radius=8.0, angle=2 * math.pi),
                            Arc(radius=8.0, angle=-2 * math.pi)))


#: the bundled courses, by name
PRESETS = {"lane-change": _lane_change, "slalom": _slalom, "circle": _circle,
           "figure-eight": _figure_eight}


def list_presets() -> tuple[str, ...]:
    """Name the bundled courses."""
    return tuple(PRESETS)


def preset(name: str) -> Course:
    """Give a bundled course: single lane change, slalom, circle, figure-eight."""
    try:
        return PRESETS[name]()
    except (KeyError, TypeError):
        raise CourseError(f"course = {str(name)[:80]!r}: allowed: {', '.join(PRESETS)} or a "
                          "course file (TOML)") from None
