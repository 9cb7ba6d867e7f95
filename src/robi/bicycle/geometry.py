"""The geometry that fixes the ROBI frames: wheel radius, wheelbase, steer-axis tilt, fork offset.

Two coordinate systems are used in descriptions:

* the **design frame** users think in: origin at the rear contact point, x forward, y to the
  left, z up (m). Parts of the bicycle builder are placed in it.
* the **DH frames** of the model at rest (q = 0), spec §4.2: frame 1 at the steer-axis ground
  point (x1 left, y1 back-down, z1 up the steer axis), frames 2 and 3 at the front-wheel centre
  (x2 = y1, y2 = z1, z2 = x1 = the axle).

:func:`dh_frames_at_rest` gives each DH frame's origin and axes in the design frame; a test holds
them equal to the model's own DH transforms at q = 0.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["Geometry", "dh_frames_at_rest", "to_frame"]

# every text of a description is bounded (file paths, material names); a name more tightly
STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True,
                    str_max_length=4096)
#: a bicycle's lengths: positive, and at most 100 m (beyond that the arithmetic of inertias
#: overflows long before the numbers mean a bicycle)
Length = Annotated[float, Field(gt=0.0, le=100.0, description="metres")]


class Geometry(BaseModel):
    """The geometry that the dynamics and the drawing need (m, rad)."""

    model_config = STRICT

    wheel_radius: Length = Field(description="outer wheel radius R (m)")
    wheelbase: Length = Field(
        description="distance between the wheel contact points (m). A bicycle built from "
        "components places its parts from it; one given by its links keeps each link's mass, "
        "centre of mass and inertia in the link's own frame, on the steer axis, so they move "
        "with it (the rear part's too)"
    )
    steer_axis_tilt: float = Field(
        gt=-math.pi / 2,
        lt=math.pi / 2,
        description="steer-axis tilt α from the vertical (rad), in (−π/2, π/2); "
        "the head angle is π/2 − α. A bicycle given by its links keeps each link's mass in "
        "its own frame: a change turns them with the steer axis",
    )
    fork_offset: float = Field(
        0.0, ge=-0.5, le=0.5,
        description="fork offset e (m): the front axle ahead of the steer axis, perpendicular to "
        "it; the spec (and the thesis) have e = 0",
    )

    @model_validator(mode="before")
    @classmethod
    def _from_head_angle_or_trail(cls, data):
        """Accept ``head_angle`` (rad) for the tilt and ``trail`` (m) for the fork offset."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if "head_angle" in data:
            if "steer_axis_tilt" in data:
                raise ValueError("head_angle and steer_axis_tilt: give one of them")
            head = data.pop("head_angle")
            if isinstance(head, bool) or not isinstance(head, int | float) or not (
                    0 < head < math.pi):
                raise ValueError(f"head_angle = {head!r}: allowed: a number in (0, π) rad")
            data["steer_axis_tilt"] = math.pi / 2 - head
        if "trail" in data:
            if "fork_offset" in data:
                raise ValueError("trail and fork_offset: give one of them")
            trail, tilt, R = data.pop("trail"), data.get("steer_axis_tilt"), data.get(
                "wheel_radius")
            if not all(isinstance(v, int | float) and not isinstance(v, bool)
                       for v in (trail, tilt, R)):
                raise ValueError(f"trail = {trail!r}: allowed: a number (m), with wheel_radius "
                                 "and the tilt given as numbers")
            data["fork_offset"] = R * math.sin(tilt) - trail * math.cos(tilt)
        return data

    @property
    def trail(self) -> float:
        """Trail c = (R·sin α − e)/cos α (m)."""
        a = self.steer_axis_tilt
        return (self.wheel_radius * math.sin(a) - self.fork_offset) / math.cos(a)

    @property
    def head_angle(self) -> float:
        """Head angle π/2 − α (rad)."""
        return math.pi / 2 - self.steer_axis_tilt

    def steer_axis_point(self, height: float) -> np.ndarray:
        """Give the point (design frame, m) of the steer axis at ``height`` (m) above ground."""
        a = self.steer_axis_tilt
        ground = np.array([self.wheelbase + self.trail, 0.0, 0.0])
        return ground + height / math.cos(a) * self.steer_axis

    @property
    def steer_axis(self) -> np.ndarray:
        """Unit vector up the steer axis, design frame."""
        a = self.steer_axis_tilt
        return np.array([-math.sin(a), 0.0, math.cos(a)])


def dh_frames_at_rest(geometry: Geometry) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(origin, axes)] of DH frames 1, 2, 3 at q = 0 in the design frame; axes as columns."""
    x1 = np.array([0.0, 1.0, 0.0])
    z1 = geometry.steer_axis
    y1 = np.cross(z1, x1)  # (−cos α, 0, −sin α): back and down
    o1 = geometry.steer_axis_point(0.0)
    R = geometry.wheel_radius
    o2 = np.array([geometry.wheelbase, 0.0, R])
    frame1 = np.column_stack([x1, y1, z1])
    frame2 = np.column_stack([y1, z1, x1])
    return [(o1, frame1), (o2, frame2), (o2.copy(), frame2.copy())]


def to_frame(origin: np.ndarray, axes: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Coordinates in a frame (origin, axes as columns) of a design-frame point (m)."""
    return axes.T @ (np.asarray(point, float) - origin)
