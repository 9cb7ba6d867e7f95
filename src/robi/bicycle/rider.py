"""A rider that leans: the upper body on a hip hinge, with a spring, a damper and an actuator.

The rider (:class:`robi.bicycle.parts.Rider`) splits into a *lower body*, fixed to the rear
frame, and an *upper body* (trunk, head and arms) that turns relative to the rear frame about a
hinge at the hip whose axis is parallel to the rear frame's roll axis (forward along the ground
line at rest). The hinge has a torsional stiffness k (N m/rad) and damping c (N m s/rad), either
may be zero (a passive rider), and the rider's lean torque is an input (an active rider).

How the upper body is found, in this order:

1. ``upper_body`` given: its mass (kg), centre of mass (m) and inertia tensor about it (kg m²),
   in the design frame (x forward, y left, z up), and ``hinge_point``; the lower body is the
   rider less this, and must be a physical body;
2. a Yeadon rider: the segments above the hips (pelvis, thorax, chest–head, both arms:
   Yeadon's P, T, C, A1, A2, B1, B2) lean, the legs stay; the hinge is at the hip-joint centre;
3. the cuboid rider: split by a horizontal plane so that the upper block has
   ``upper_mass_fraction`` of the mass (head, arms and trunk: 0.678 of body mass, Winter 2009,
   table 4.1); the hinge is on that plane, at the block's fore-aft and lateral centre.

A locked hinge gives back the rigid rider exactly (the two parts recombine to it).

**Arms** (``arms``, optional): two spring–dampers from the shoulders (on the upper body) to
the handlebar grips (on the front frame), each pulling along its own line with a stiffness
(N/m) and damping (N s/m) and no force at rest; they couple the upper body's lean to the
steer. The right shoulder and grip are given in the design frame (the left ones are their
mirror images, y → −y), by default the top corner of the cuboid's upper block and the
handlebar's end of a component bicycle.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import BaseModel, Field, model_validator

from robi.bicycle.bodies import MassProperties, subtract
from robi.bicycle.geometry import STRICT

__all__ = ["HAT_FRACTION", "HIP_RANGE", "UPPER_SEGMENTS", "RiderArms", "RiderHinge", "UpperBody",
           "lower_body", "physical_inertia_problem"]

#: head, arms and trunk as a fraction of body mass (Winter, *Biomechanics and Motor Control of
#: Human Movement*, 4th ed., 2009, table 4.1)
HAT_FRACTION = 0.678
#: the upper body's sideways lean on the hip, either way, at which a run ends (rad): a human
#: trunk's lateral flexion, 35° (American Academy of Orthopaedic Surgeons, *Joint Motion:
#: Method of Measuring and Recording*, 1965)
HIP_RANGE = math.radians(35.0)
#: Yeadon's segments that lean with the upper body
UPPER_SEGMENTS = ("P", "T", "C", "A1", "A2", "B1", "B2")

Coordinate = Annotated[float, Field(ge=-10.0, le=10.0, description="m")]
Moment = Annotated[float, Field(ge=-1e4, le=1e4, description="kg m²")]


class UpperBody(BaseModel):
    """The upper body given directly, in the design frame (x forward, y left, z up).

    Attributes
    ----------
    mass : float
        kg, > 0 and less than the rider's.
    com : (float, float, float)
        Centre of mass (m).
    inertia : 3×3 nested tuple
        Inertia tensor about the centre of mass, design axes (kg m²): symmetric, positive
        definite, each principal moment at most the sum of the other two.
    """

    model_config = STRICT
    mass: float = Field(gt=0.0, le=500.0, description="upper-body mass (kg)")
    com: tuple[Coordinate, Coordinate, Coordinate] = Field(
        description="upper-body centre of mass, design frame (m)")
    inertia: tuple[tuple[Moment, Moment, Moment], tuple[Moment, Moment, Moment],
                   tuple[Moment, Moment, Moment]] = Field(
        description="inertia tensor about its centre of mass, design axes (kg m²)")

    @model_validator(mode="after")
    def _a_body(self) -> UpperBody:
        problem = physical_inertia_problem(np.array(self.inertia, float))
        if problem is not None:
            raise ValueError(f"inertia: {problem}; allowed: a body's inertia about its centre "
                             "of mass (symmetric, principal moments positive, each at most the "
                             "sum of the other two)")
        return self

    def mass_properties(self) -> MassProperties:
        """Return it as :class:`~robi.bicycle.bodies.MassProperties` (design frame)."""
        return MassProperties(self.mass, np.array(self.com, float),
                              np.array(self.inertia, float))


class RiderArms(BaseModel):
    """The rider's arms: a spring–damper from each shoulder to its handlebar grip.

    Attributes
    ----------
    stiffness : float
        Along each arm (N/m), 0 to 1e7 (a relaxed arm: a few thousand).
    damping : float
        Along each arm (N s/m), ≥ 0.
    shoulder : (float, float, float), optional
        The right shoulder, design frame (m; y left, so its y is negative); default the top
        right corner of the cuboid rider's upper block, at its fore-aft centre.
    grip : (float, float, float), optional
        The right grip, design frame (m); default the right end of a component bicycle's
        handlebar.
    """

    model_config = STRICT
    stiffness: float = Field(2000.0, ge=0.0, le=1e7, description="each arm's stiffness (N/m)")
    damping: float = Field(50.0, ge=0.0, le=1e5, description="each arm's damping (N s/m)")
    shoulder: tuple[Coordinate, Coordinate, Coordinate] | None = Field(
        None, description="the right shoulder, design frame (m)")
    grip: tuple[Coordinate, Coordinate, Coordinate] | None = Field(
        None, description="the right handlebar grip, design frame (m)")


class RiderHinge(BaseModel):
    """The rider's hip hinge: the upper body leans on it (see the module docstring).

    Attributes
    ----------
    stiffness : float
        Torsional stiffness k (N m/rad), 0 to 1e10: the rider's passive resistance to leaning
        (a few hundred N m/rad for a relaxed rider; 1e8 and more is the hinge locked, to within
        1e-6 of the rigid rider).
    damping : float
        Torsional damping c (N m s/rad), ≥ 0.
    upper_mass_fraction : float
        The cuboid rider's upper block as a fraction of its mass (default 0.678, Winter's head,
        arms and trunk).
    upper_body : UpperBody, optional
        The upper body given directly (design frame); needs ``hinge_point``.
    hinge_point : (float, float, float), optional
        A point of the hinge axis, design frame (m); default from the rider (module docstring).
    arms : RiderArms, optional
        Spring–dampers from the shoulders to the grips (module docstring).
    range_of_motion : float
        The upper body's lean on the hip, either way (rad, in (0, π]), at which a run ends
        (as the fall angle ends it): default a human trunk's 35° (:data:`HIP_RANGE`).
    """

    model_config = STRICT
    stiffness: float = Field(0.0, ge=0.0, le=1e10, description="hinge stiffness k (N m/rad)")
    damping: float = Field(0.0, ge=0.0, le=1e6, description="hinge damping c (N m s/rad)")
    upper_mass_fraction: float = Field(
        HAT_FRACTION, gt=0.0, lt=1.0,
        description="cuboid rider: upper block's share of the mass (Winter's HAT 0.678)")
    upper_body: UpperBody | None = Field(None, description="the upper body given directly")
    hinge_point: tuple[Coordinate, Coordinate, Coordinate] | None = Field(
        None, description="a point of the hinge axis, design frame (m)")
    arms: RiderArms | None = Field(
        None, description="spring–dampers from the shoulders to the handlebar grips")
    range_of_motion: float = Field(
        HIP_RANGE, gt=0.0, le=math.pi,
        description="the upper body's lean on the hip, either way, at which a run ends (rad; "
        "a human trunk's 35°)")


def physical_inertia_problem(inertia: np.ndarray, tol: float = 1e-9) -> str | None:
    """Say why an inertia tensor about a centre of mass is not a body's (None if it is one).

    Symmetric, principal moments > 0 and each at most the sum of the other two (to ``tol``
    relative to the largest).

    >>> physical_inertia_problem(np.diag([1.0, 1.0, 3.0]))
    'a principal moment exceeds the sum of the other two (1, 1, 3 kg m²)'
    """
    inertia = np.asarray(inertia, float)
    scale = max(float(np.abs(inertia).max()), 1e-300)
    if not np.allclose(inertia, inertia.T, atol=tol * scale):
        return "the inertia tensor is not symmetric"
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    shown = ", ".join(f"{v:.4g}" for v in moments)
    if moments[0] <= tol * scale:
        return f"a principal moment is not positive ({shown} kg m²)"
    if moments[2] > moments[0] + moments[1] + tol * scale:
        return f"a principal moment exceeds the sum of the other two ({shown} kg m²)"
    return None


def lower_body(whole: MassProperties, upper: MassProperties, field: str) -> MassProperties:
    """Return the rider less its upper body (design frame), checked to be a physical body.

    ``field`` names the upper body in messages. Raises ValueError.

    >>> from robi.bicycle.bodies import Body, Cuboid, Material, Placement
    >>> whole = Body(Cuboid(0.3, 0.3, 1.0), Material("rider", 1000.0)).mass_properties()
    >>> top = Body(Cuboid(0.3, 0.3, 0.5), Material("rider", 1000.0),
    ...            Placement(np.array([0.0, 0.0, 0.25]))).mass_properties()
    >>> round(float(lower_body(whole, top, "upper_body").com[2]), 6)
    -0.25
    """
    if not whole.mass - upper.mass > 1e-9 * whole.mass:
        raise ValueError(f"{field}.mass = {upper.mass:g} kg: allowed: less than the rider's "
                         f"{whole.mass:g} kg (the lower body keeps the rest)")
    lower = subtract(whole, upper)
    problem = physical_inertia_problem(lower.inertia, tol=1e-9)
    if problem is not None:
        raise ValueError(f"{field}: the rest of the rider (the lower body, {lower.mass:.4g} kg) "
                         f"would not be a physical body: {problem}; allowed: an upper body that "
                         "is part of the rider")
    return lower
