"""Rigid bodies from shapes and materials: closed-form mass, centre of mass and inertia.

Every shape is described in its own frame with its centre of mass at the origin and its axis of
symmetry along local z. A :class:`Placement` puts it in a body frame (position m, rotation
matrix); :func:`combine` sums placed bodies by the parallel-axis theorem. SI units: m, kg, kg/m³,
kg m². Inertia tensors are the usual ones (positive diagonal, negated products).

>>> props = Body(HollowCylinder(length=1.0, outer_radius=0.02, wall=0.002),
...              MATERIALS["mild_steel"]).mass_properties()
>>> round(props.mass, 4)
1.8743
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "MATERIALS",
    "Annulus",
    "Body",
    "Cuboid",
    "Disk",
    "HollowCylinder",
    "MassProperties",
    "Material",
    "Placement",
    "PointMass",
    "ShapeError",
    "SolidCylinder",
    "combine",
    "rotation_z_to",
    "subtract",
]


class ShapeError(ValueError):
    """A shape with impossible dimensions; the message names the dimension and the rule."""


@dataclass(frozen=True)
class Material:
    """A material: a name and a density (kg/m³)."""

    name: str
    density: float

    def __post_init__(self) -> None:
        """Check the density; a ShapeError says what is refused."""
        if not (math.isfinite(self.density) and self.density > 0):
            raise ShapeError(f"density = {self.density!r}: must be a finite number > 0 kg/m³")


#: Built-in materials (kg/m³). The thesis names mild steel, synthetic rubber and a human rider;
#: their densities are not in it (spec §1, assumption 5): these are typical values.
MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material("mild_steel", 7850.0),
        Material("synthetic_rubber", 1200.0),  # SBR ≈ 940, neoprene ≈ 1230 (spec §1)
        Material("human_body", 1000.0),
        Material("aluminium", 2700.0),
        Material("titanium", 4500.0),
        Material("carbon_fibre_composite", 1600.0),
        Material("chromoly_steel", 7850.0),
        Material("wood", 700.0),
    )
}


@dataclass(frozen=True)
class MassProperties:
    """Mass (kg), centre of mass (m) and inertia tensor about that centre (kg m²), in one frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def transformed(self, rotation: np.ndarray, position: np.ndarray) -> MassProperties:
        """Express the body in a frame where this one has the given rotation and origin."""
        R = np.asarray(rotation, float)
        return MassProperties(self.mass, R @ self.com + np.asarray(position, float),
                              R @ self.inertia @ R.T)

    def inertia_about(self, point: np.ndarray) -> np.ndarray:
        """Inertia tensor about ``point`` (parallel-axis theorem), same axes (kg m²)."""
        d = self.com - np.asarray(point, float)
        return self.inertia + self.mass * (d @ d * np.eye(3) - np.outer(d, d))


def combine(parts: list[MassProperties]) -> MassProperties:
    """Return the mass properties of rigidly joined parts given in one frame."""
    mass = sum(p.mass for p in parts)
    if mass <= 0:
        raise ShapeError("combine: total mass must be > 0 kg")
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = sum(p.inertia_about(com) for p in parts)
    return MassProperties(mass, com, inertia)


def subtract(whole: MassProperties, part: MassProperties) -> MassProperties:
    """Return the rest of a rigid body once ``part`` is taken out of it (same frame).

    Raises ShapeError unless the part is lighter than the whole.
    """
    mass = whole.mass - part.mass
    if mass <= 0:
        raise ShapeError(f"subtract: the part ({part.mass:.4g} kg) is not lighter than the whole "
                         f"({whole.mass:.4g} kg)")
    com = (whole.mass * whole.com - part.mass * part.com) / mass
    # about the rest's centre: the whole's inertia there, less the part's there
    return MassProperties(mass, com, whole.inertia_about(com) - part.inertia_about(com))


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value > 0):
        raise ShapeError(f"{name} = {value!r}: must be a finite number > 0 m")
    return float(value)


class Shape:
    """A homogeneous solid; subclasses give volume and unit-density inertia about the COM."""

    def volume(self) -> float:  # pragma: no cover - interface
        """Return the volume (m³)."""
        raise NotImplementedError

    def unit_inertia(self) -> np.ndarray:
        """Inertia per unit mass about the centre of mass, local axes (m²)."""
        raise NotImplementedError  # pragma: no cover - interface


@dataclass(frozen=True)
class HollowCylinder(Shape):
    """A tube of constant wall thickness (m), axis along local z, centred on its mid-length."""

    length: float
    outer_radius: float
    wall: float

    def __post_init__(self) -> None:
        """Check the dimensions; a ShapeError names the one refused."""
        _positive("length", self.length)
        _positive("outer_radius", self.outer_radius)
        _positive("wall", self.wall)
        if self.wall > self.outer_radius:
            raise ShapeError(
                f"wall = {self.wall!r}: must be ≤ outer_radius = {self.outer_radius!r} m")

    @property
    def inner_radius(self) -> float:
        """Bore radius (m)."""
        return self.outer_radius - self.wall

    def volume(self) -> float:
        """Return the volume (m³)."""
        return math.pi * (self.outer_radius**2 - self.inner_radius**2) * self.length

    def unit_inertia(self) -> np.ndarray:
        """Return the inertia per unit mass about the centre, local axes (m²)."""
        r2 = self.outer_radius**2 + self.inner_radius**2
        axial = r2 / 2
        transverse = (3 * r2 + self.length**2) / 12
        return np.diag([transverse, transverse, axial])


@dataclass(frozen=True)
class Annulus(HollowCylinder):
    """A thick ring (tyre, rim): a hollow cylinder given by outer and inner radius and width."""

    def __init__(self, outer_radius: float, inner_radius: float, width: float) -> None:
        _positive("inner_radius", inner_radius)
        if inner_radius >= outer_radius:
            raise ShapeError(f"inner_radius = {inner_radius!r}: must be < outer_radius = "
                             f"{outer_radius!r} m")
        super().__init__(width, outer_radius, outer_radius - inner_radius)


@dataclass(frozen=True)
class SolidCylinder(Shape):
    """A solid cylinder (m), axis along local z."""

    length: float
    radius: float

    def __post_init__(self) -> None:
        """Check the dimensions; a ShapeError names the one refused."""
        _positive("length", self.length)
        _positive("radius", self.radius)

    def volume(self) -> float:
        """Return the volume (m³)."""
        return math.pi * self.radius**2 * self.length

    def unit_inertia(self) -> np.ndarray:
        """Return the inertia per unit mass about the centre, local axes (m²)."""
        transverse = (3 * self.radius**2 + self.length**2) / 12
        return np.diag([transverse, transverse, self.radius**2 / 2])


@dataclass(frozen=True)
class Disk(SolidCylinder):
    """A flat disk (pedal set): a solid cylinder given by radius and thickness (m)."""

    def __init__(self, radius: float, thickness: float) -> None:
        super().__init__(thickness, radius)


@dataclass(frozen=True)
class Cuboid(Shape):
    """A rectangular block with edges lx, ly, lz (m) along the local axes."""

    lx: float
    ly: float
    lz: float

    def __post_init__(self) -> None:
        """Check the dimensions; a ShapeError names the one refused."""
        for k in ("lx", "ly", "lz"):
            _positive(k, getattr(self, k))

    def volume(self) -> float:
        """Return the volume (m³)."""
        return self.lx * self.ly * self.lz

    def unit_inertia(self) -> np.ndarray:
        """Return the inertia per unit mass about the centre, local axes (m²)."""
        x, y, z = self.lx**2, self.ly**2, self.lz**2
        return np.diag([y + z, x + z, x + y]) / 12


@dataclass(frozen=True)
class PointMass(Shape):
    """A point mass (its mass is given, not a density): zero volume and inertia."""

    mass: float

    def __post_init__(self) -> None:
        """Check the dimensions; a ShapeError names the one refused."""
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ShapeError(f"mass = {self.mass!r}: must be a finite number > 0 kg")

    def volume(self) -> float:
        """Return the volume (m³)."""
        return 0.0

    def unit_inertia(self) -> np.ndarray:
        """Return the inertia per unit mass about the centre, local axes (m²)."""
        return np.zeros((3, 3))


def rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """Return a rotation matrix that turns local z onto ``axis`` (any length > 0)."""
    a = np.asarray(axis, float)
    n = np.linalg.norm(a)
    if not n > 0:
        raise ShapeError("axis: must be a non-zero vector")
    z = a / n
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Placement:
    """Where a shape sits in a body frame: its COM ``position`` (m) and ``rotation`` (3×3)."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    @classmethod
    def between(cls, start: np.ndarray, end: np.ndarray) -> Placement:
        """Place a shape so that its local z runs from ``start`` to ``end`` (mid-point centre)."""
        s, e = np.asarray(start, float), np.asarray(end, float)
        return cls((s + e) / 2, rotation_z_to(e - s))

    @classmethod
    def along(cls, centre: np.ndarray, axis: np.ndarray) -> Placement:
        """Return a shape centred at ``centre`` with its local z along ``axis``."""
        return cls(np.asarray(centre, float), rotation_z_to(axis))


@dataclass(frozen=True)
class Body:
    """A shape of one material, placed in a body frame."""

    shape: Shape
    material: Material | None = None
    placement: Placement = field(default_factory=Placement)
    name: str = ""

    def mass(self) -> float:
        """Return the mass (kg)."""
        if isinstance(self.shape, PointMass):
            return self.shape.mass
        if self.material is None:
            raise ShapeError(f"{self.name or 'body'}: a material is needed for its mass")
        return self.material.density * self.shape.volume()

    def mass_properties(self) -> MassProperties:
        """Mass, COM and inertia about the COM in the body frame."""
        m = self.mass()
        local = MassProperties(m, np.zeros(3), m * self.shape.unit_inertia())
        return local.transformed(self.placement.rotation, self.placement.position)
