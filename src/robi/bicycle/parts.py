"""The bicycle builder: Table 1's parts, placed from the geometry, make the three links.

The thesis builds its bicycle from parts (its Table 1; spec §1–2): all rods are hollow cylinders of
constant wall thickness, the wheels annuli of synthetic rubber with a solid wheel centre carrying
the spokes' mass, the pedal set a disk, the seat rubber, everything else mild steel. Masses come
from density × volume. The thesis gives the parts' names but not how they are laid out or their
dimensions; ROBI's reading, stated here and in the README:

rear part (link 1)
    wheel, wheel centre (rear axle); carrier: two rails above the rear wheel; carrier supports:
    two struts from the axle ends to the carrier's rear end; connectors: chain stays (axle to
    bottom bracket) and seat stays (axle to seat cluster), two each; seat: a block (the saddle);
    seat support: the seat post (seat cluster to saddle); middle bar: the top tube (seat cluster
    to the steer axis); slant bars: the seat tube (bottom bracket to seat cluster) and the down
    tube (steer axis to bottom bracket); pedal disk: at the bottom bracket, on the right.
front part (link 2)
    handle bar (across, at the top of the steer rod); handle holds: two grips running back from
    its ends; steer rod: along the steer axis from the fork crown to the handle bar; wheel hold
    centre: the fork crown, across; wheel holds: the two fork blades, crown to axle ends.
front wheel (link 3)
    wheel, wheel centre.

Every part is placed in the design frame (x forward, y left, z up, origin at the rear contact;
m) from a :class:`FrameGeometry`, and each link's parts are summed there and expressed in the
link's DH frame at rest (:func:`robi.bicycle.geometry.dh_frames_at_rest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydantic import BaseModel, Field

from robi.bicycle.bodies import (
    MATERIALS,
    Annulus,
    Body,
    Cuboid,
    Disk,
    HollowCylinder,
    MassProperties,
    Material,
    Placement,
    Shape,
    SolidCylinder,
    combine,
)
from robi.bicycle.geometry import STRICT, Geometry, Length, dh_frames_at_rest, to_frame
from robi.bicycle.rider import UPPER_SEGMENTS, RiderHinge, lower_body

__all__ = ["BuildError", "Components", "FrameGeometry", "PlacedPart", "Rider", "build_parts",
           "link_mass_properties", "rider_blocks", "rider_body", "rider_mass_properties",
           "rider_split",
           "yeadon_human"]

X, Y, Z = np.eye(3)


class BuildError(ValueError):
    """Parts that do not fit the geometry; the message names the field, value and rule."""


class Tube(BaseModel):
    """A rod: hollow cylinder of constant wall thickness (m)."""

    model_config = STRICT
    outer_diameter: Length
    wall: Length
    material: str = "mild_steel"

    def shape(self, length: float, field: str) -> HollowCylinder:
        if self.wall > self.outer_diameter / 2:
            raise BuildError(f"{field}.wall = {self.wall!r}: must be ≤ outer_diameter/2 = "
                             f"{self.outer_diameter / 2!r} m")
        if not length > 1e-6:
            raise BuildError(f"{field}: its ends coincide or cross (length {length:.4g} m); "
                             "the geometry leaves no room for it")
        return HollowCylinder(length, self.outer_diameter / 2, self.wall)


class TubeWithLength(Tube):
    """A rod whose length the geometry does not fix (m)."""

    length: Length


class Wheel(BaseModel):
    """The tyre and rim as one annulus: outer radius = the wheel radius (m)."""

    model_config = STRICT
    radial_thickness: Length
    width: Length
    material: str = "synthetic_rubber"


class WheelCentre(BaseModel):
    """Hub and spokes as one solid cylinder on the axle (m)."""

    model_config = STRICT
    radius: Length
    width: Length
    material: str = "mild_steel"


class Carrier(BaseModel):
    """Two rails above the rear wheel (m): their length, spacing, height and centre."""

    model_config = STRICT
    rail: Tube
    length: Length
    width: Length = Field(description="spacing of the two rails (m)")
    height: Length = Field(description="height of the rails above the ground (m)")
    centre: float = Field(0.0, description="rail centre ahead of the rear axle (m)")


class Seat(BaseModel):
    """The saddle as a block (m)."""

    model_config = STRICT
    length: Length
    width: Length
    thickness: Length
    material: str = "synthetic_rubber"


class PedalDisk(BaseModel):
    """The pedal set as a disk at the bottom bracket (m)."""

    model_config = STRICT
    radius: Length
    thickness: Length
    offset: float = Field(0.06, description="to the right of the mid-plane (m)")
    material: str = "mild_steel"


class Components(BaseModel):
    """The dimensions and material of every part of the thesis' Table 1."""

    model_config = STRICT
    # rear part
    rear_wheel: Wheel
    rear_wheel_centre: WheelCentre
    carrier: Carrier
    carrier_supports: Tube
    connectors: Tube
    seat: Seat
    seat_support: Tube
    middle_bar: Tube
    slant_bars: Tube
    pedal_disk: PedalDisk
    # front part
    handle_bar: Tube
    handle_holds: TubeWithLength
    steer_rod: Tube
    wheel_hold_centre: Tube
    wheel_holds: Tube
    # front wheel
    front_wheel: Wheel
    front_wheel_centre: WheelCentre


class FrameGeometry(BaseModel):
    """Where the frame's parts go (m, design frame: heights above the ground)."""

    model_config = STRICT
    bottom_bracket_height: Length
    chainstay_length: Length = Field(description="rear axle to bottom bracket (m)")
    seat_height: Length = Field(description="top of the saddle above the ground (m)")
    seat_setback: float = Field(description="saddle centre behind the bottom bracket (m)")
    seat_tube_length: Length = Field(description="bottom bracket to seat cluster (m)")
    head_tube_length: Length = Field(
        description="along the steer axis, from the top-tube joint down to the down-tube joint "
                    "(m)")
    fork_crown_height: Length = Field(description="fork crown on the steer axis (m)")
    handlebar_height: Length = Field(description="handle bar on the steer axis (m)")
    handlebar_width: Length
    hub_width: Length = Field(description="axle length between the dropouts / fork blades (m)")


RiderLength = Annotated[float, Field(le=5.0, description="m")]
Offset = Annotated[float, Field(ge=-10.0, le=10.0, description="m")]

class Rider(BaseModel):
    """A rigid rider fixed to the rear part.

    The thesis' cuboid of human density (spec §6), or a Yeadon human from a measurement file.

    Cuboid: the size is ``size`` (fore-aft, lateral, height; m) if given, else the block with
    these ``proportions`` whose volume is mass/density; the mass is 50.5 kg unless given. The
    centre is ``position`` (design frame, m) if given, else seated on the saddle of a component
    bicycle, else the spec's test rider position (0.30 m ahead of the rear contact, 1.15 m up).

    Yeadon (PyPI ``yeadon``): ``yeadon_measurements`` is the path of a Yeadon measurement file;
    ``yeadon_configuration`` a Yeadon joint-angle file (default: seated, hips and knees bent
    90°, arms down). The mass is the file's unless ``mass`` is given (the densities are then
    scaled). ``position`` is then the hip-joint centre (Yeadon's origin), by default
    ``hip_height`` above the saddle top (component bicycles) or 0.91 m up, 0.30 m ahead of the
    rear contact.
    """

    model_config = STRICT
    mass: float | None = Field(None, gt=0.0, le=500.0,
                               description="rider mass (kg); the cuboid's default is 50.5")
    density: float = Field(1000.0, ge=500.0, le=2000.0,
                           description="rider density (kg/m³), a human body's 1000")
    proportions: tuple[float, float, float] = Field(
        (0.30, 0.35, 0.48), description="fore-aft : lateral : height")
    size: tuple[RiderLength, RiderLength, RiderLength] | None = Field(
        None, description="(m; each at most 5)")
    position: tuple[Offset, Offset, Offset] | None = Field(
        None, description="centre (m; each within ±10)")
    yeadon_measurements: str | None = Field(None, description="Yeadon measurement file")
    yeadon_configuration: str | None = Field(None, description="Yeadon joint-angle file")
    hip_height: float = Field(0.10, ge=0.0, description="hip joint above the saddle top (m)")
    hinge: RiderHinge | None = Field(
        None, description="the upper body leans on a hip hinge (robi.bicycle.rider)")

    @property
    def cuboid_mass(self) -> float:
        """The cuboid rider's mass (kg)."""
        return 50.5 if self.mass is None else self.mass

    def dimensions(self) -> tuple[float, float, float]:
        """Return the block's edges (m)."""
        if self.size is not None:
            if min(self.size) <= 0:
                raise BuildError(f"rider.size = {self.size!r}: every edge must be > 0 m")
            return self.size
        if min(self.proportions) <= 0:
            raise BuildError(f"rider.proportions = {self.proportions!r}: must all be > 0")
        p = np.array(self.proportions, float)
        k = (self.cuboid_mass / self.density / p.prod()) ** (1 / 3)
        return tuple(float(v) for v in k * p)


SPEC_RIDER_POSITION = (0.30, 0.0, 1.15)


@dataclass(frozen=True)
class PlacedPart:
    """One placed part of a link (for tables and drawings)."""

    name: str
    link: int  # 0 rear part, 1 front part, 2 front wheel
    body: Body
    start: np.ndarray | None = None  # rods: end points (design frame, m)
    end: np.ndarray | None = None

    @property
    def properties(self) -> MassProperties:
        """Mass properties in the design frame."""
        return self.body.mass_properties()


def _material(name: str, field: str, materials: dict[str, Material]) -> Material:
    if name not in materials:
        raise BuildError(f"{field}.material = {name!r}: allowed: {', '.join(sorted(materials))}")
    return materials[name]


class _Builder:
    def __init__(self, materials: dict[str, Material]) -> None:
        self.parts: list[PlacedPart] = []
        self.materials = materials

    def rod(self, name: str, link: int, tube: Tube, start, end, field: str) -> None:
        s, e = np.asarray(start, float), np.asarray(end, float)
        shape = tube.shape(float(np.linalg.norm(e - s)), field)
        mat = _material(tube.material, field, self.materials)
        self.parts.append(PlacedPart(name, link, Body(shape, mat, Placement.between(s, e), name),
                                     s, e))

    def solid(self, name: str, link: int, shape: Shape, material: str, placement: Placement,
              field: str) -> None:
        mat = _material(material, field, self.materials)
        self.parts.append(PlacedPart(name, link, Body(shape, mat, placement, name)))


def _wheel(b: _Builder, link: int, prefix: str, wheel: Wheel, centre: WheelCentre,
           axle: np.ndarray, R: float) -> None:
    inner = R - wheel.radial_thickness
    if inner <= 0:
        raise BuildError(f"{prefix}_wheel.radial_thickness = {wheel.radial_thickness!r}: must be "
                         f"< the wheel radius {R!r} m")
    if centre.radius >= inner:
        raise BuildError(f"{prefix}_wheel_centre.radius = {centre.radius!r}: must be < the tyre's "
                         f"inner radius {inner:.4g} m")
    b.solid(f"{prefix} wheel", link, Annulus(R, inner, wheel.width), wheel.material,
            Placement.along(axle, Y), f"{prefix}_wheel")
    b.solid(f"{prefix} wheel centre", link, SolidCylinder(centre.width, centre.radius),
            centre.material, Placement.along(axle, Y), f"{prefix}_wheel_centre")


def build_parts(geometry: Geometry, frame: FrameGeometry, parts: Components,
                materials: dict[str, Material] | None = None) -> list[PlacedPart]:
    """Place every part at rest (q = 0) in the design frame, checking that it fits."""
    mats = {**MATERIALS, **(materials or {})}
    b = _Builder(mats)
    R, w = geometry.wheel_radius, geometry.wheelbase
    rear_axle, front_axle = np.array([0.0, 0, R]), np.array([w, 0.0, R])
    hw = frame.hub_width / 2
    # --- key points of the frame
    bb = _bottom_bracket(geometry, frame)
    saddle_top = _saddle_top(geometry, frame)
    saddle_bottom = saddle_top - parts.seat.thickness * Z
    seat_line = saddle_bottom - bb
    if frame.seat_tube_length >= np.linalg.norm(seat_line):
        raise BuildError(f"frame.seat_tube_length = {frame.seat_tube_length!r}: must be shorter "
                         f"than bottom bracket to saddle, {np.linalg.norm(seat_line):.4g} m")
    cluster = bb + frame.seat_tube_length * seat_line / np.linalg.norm(seat_line)
    head_top = geometry.steer_axis_point(cluster[2])
    head_bottom = head_top - frame.head_tube_length * geometry.steer_axis
    crown = geometry.steer_axis_point(frame.fork_crown_height)
    bar = geometry.steer_axis_point(frame.handlebar_height)
    if np.linalg.norm(crown - front_axle) <= R or crown[2] <= R:
        raise BuildError(f"frame.fork_crown_height = {frame.fork_crown_height!r}: the crown must "
                         "clear the front tyre (lie above it, more than R from the axle)")
    if head_bottom[2] <= crown[2]:
        raise BuildError(f"frame.head_tube_length = {frame.head_tube_length!r}: the down tube "
                         f"would meet the steer axis below the fork crown (at "
                         f"{head_bottom[2]:.4g} m ≤ {crown[2]:.4g} m)")
    if bar[2] <= head_top[2]:
        raise BuildError(f"frame.handlebar_height = {frame.handlebar_height!r}: must be above the "
                         f"top tube's joint on the steer axis, {head_top[2]:.4g} m")
    if parts.carrier.height - parts.carrier.rail.outer_diameter / 2 <= 2 * R:
        raise BuildError(f"carrier.height = {parts.carrier.height!r}: the carrier must clear the "
                         f"rear wheel (top at {2 * R:.4g} m)")
    c = parts
    # --- rear part
    _wheel(b, 0, "rear", c.rear_wheel, c.rear_wheel_centre, rear_axle, R)
    half = c.carrier.length / 2
    for side, label in ((1, "left"), (-1, "right")):
        y = side * c.carrier.width / 2 * Y
        h = c.carrier.height * Z
        rail_start = (c.carrier.centre - half) * X + y + h
        b.rod(f"carrier rail {label}", 0, c.carrier.rail, rail_start,
              (c.carrier.centre + half) * X + y + h, "carrier.rail")
        b.rod(f"carrier support {label}", 0, c.carrier_supports, rear_axle + side * hw * Y,
              rail_start, "carrier_supports")
        b.rod(f"chain stay {label}", 0, c.connectors, rear_axle + side * hw * Y,
              bb + side * hw / 2 * Y, "connectors")
        b.rod(f"seat stay {label}", 0, c.connectors, rear_axle + side * hw * Y,
              cluster + side * hw / 2 * Y, "connectors")
    seat = c.seat
    b.solid("seat", 0, Cuboid(seat.length, seat.width, seat.thickness), seat.material,
            Placement(saddle_top - seat.thickness / 2 * Z), "seat")
    b.rod("seat support", 0, c.seat_support, cluster, saddle_bottom, "seat_support")
    b.rod("middle bar", 0, c.middle_bar, cluster, head_top, "middle_bar")
    b.rod("slant bar (seat tube)", 0, c.slant_bars, bb, cluster, "slant_bars")
    b.rod("slant bar (down tube)", 0, c.slant_bars, head_bottom, bb, "slant_bars")
    pd = c.pedal_disk
    b.solid("pedal disk", 0, Disk(pd.radius, pd.thickness), pd.material,
            Placement.along(bb - pd.offset * Y, Y), "pedal_disk")
    # --- front part
    bw = frame.handlebar_width / 2
    b.rod("handle bar", 1, c.handle_bar, bar - bw * Y, bar + bw * Y, "handle_bar")
    for side, label in ((1, "left"), (-1, "right")):
        end = bar + side * bw * Y
        b.rod(f"handle hold {label}", 1, c.handle_holds, end, end - c.handle_holds.length * X,
              "handle_holds")
        b.rod(f"wheel hold {label}", 1, c.wheel_holds, crown + side * hw * Y,
              front_axle + side * hw * Y, "wheel_holds")
    b.rod("steer rod", 1, c.steer_rod, crown, bar, "steer_rod")
    b.rod("wheel hold centre", 1, c.wheel_hold_centre, crown - hw * Y, crown + hw * Y,
          "wheel_hold_centre")
    # --- front wheel
    _wheel(b, 2, "front", c.front_wheel, c.front_wheel_centre, front_axle, R)
    return b.parts


def _bottom_bracket(geometry: Geometry, frame: FrameGeometry) -> np.ndarray:
    """Place the bottom bracket: a chain stay from the rear axle at its height (design frame, m)."""
    drop = geometry.wheel_radius - frame.bottom_bracket_height
    if frame.chainstay_length <= abs(drop):
        raise BuildError(f"frame.chainstay_length = {frame.chainstay_length!r}: must exceed the "
                         f"bottom bracket's drop below the axle, {abs(drop):.4g} m")
    return np.array([math.sqrt(frame.chainstay_length**2 - drop**2), 0.0,
                     frame.bottom_bracket_height])


def _saddle_top(geometry: Geometry, frame: FrameGeometry) -> np.ndarray:
    """Return the top centre of the saddle (design frame, m)."""
    bb = _bottom_bracket(geometry, frame)
    return np.array([bb[0] - frame.seat_setback, 0.0, frame.seat_height])


def rider_body(rider: Rider, geometry: Geometry, frame: FrameGeometry | None,
               parts: Components | None) -> Body | None:
    """Return the cuboid rider's block placed in the design frame (None for a Yeadon rider)."""
    if rider.yeadon_measurements is not None:
        return None
    lx, ly, lz = rider.dimensions()
    if rider.position is not None:
        centre = np.array(rider.position, float)
    elif frame is not None and parts is not None:
        centre = _saddle_top(geometry, frame) + lz / 2 * Z
    else:
        centre = np.array(SPEC_RIDER_POSITION)
    density = rider.cuboid_mass / (lx * ly * lz)
    return Body(Cuboid(lx, ly, lz), Material("rider", density), Placement(centre), "rider")


#: Yeadon's global frame (x left, y backward, z up the spine) in the design frame's axes
YEADON_TO_DESIGN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
SEATED = {"PJ1extension": -math.pi / 2, "PK1extension": -math.pi / 2,
          "J1J2flexion": math.pi / 2, "K1K2flexion": math.pi / 2}


def rider_mass_properties(rider: Rider, geometry: Geometry, frame: FrameGeometry | None,
                          parts: Components | None) -> MassProperties:
    """Return the rider's mass, COM and inertia about the COM in the design frame."""
    if rider.yeadon_measurements is None:
        return rider_body(rider, geometry, frame, parts).mass_properties()
    human = yeadon_human(rider)
    hip = _yeadon_hip(rider, geometry, frame, parts)
    R = YEADON_TO_DESIGN
    com = np.asarray(human.center_of_mass, float).ravel()
    return MassProperties(float(human.mass), R @ com + hip,
                          R @ np.asarray(human.inertia, float) @ R.T)


def rider_blocks(rider: Rider, geometry: Geometry, frame: FrameGeometry | None,
                 parts: Components | None) -> tuple[Body, Body]:
    """Cut the cuboid rider at the hip plane: (lower block, upper block), design frame.

    The upper block has ``rider.hinge.upper_mass_fraction`` of the height (and of the mass:
    one density). Raises BuildError for a rider that is not a hinged cuboid.
    """
    block = rider_body(rider, geometry, frame, parts)
    if block is None or rider.hinge is None:
        raise BuildError("rider.hinge: only a hinged cuboid rider is cut into blocks")
    lx, ly, lz = block.shape.lx, block.shape.ly, block.shape.lz
    f = rider.hinge.upper_mass_fraction
    centre = block.placement.position
    cut = centre[2] - lz / 2 + (1 - f) * lz  # the hip plane

    def part(height: float, z: float) -> Body:
        return Body(Cuboid(lx, ly, height), block.material,
                    Placement(np.array([centre[0], centre[1], z])), "rider")

    return part((1 - f) * lz, cut - (1 - f) * lz / 2), part(f * lz, cut + f * lz / 2)


def rider_split(rider: Rider, geometry: Geometry, frame: FrameGeometry | None,
                parts: Components | None) -> tuple[MassProperties, MassProperties, np.ndarray]:
    """Split a hinged rider: (lower body, upper body, hinge point), all in the design frame.

    See :mod:`robi.bicycle.rider` for how; raises BuildError (naming the field) for a rider
    without a hinge or an upper body that is not part of the rider.
    """
    hinge = rider.hinge
    if hinge is None:
        raise BuildError("rider.hinge: this rider has none (it is rigid)")
    whole = rider_mass_properties(rider, geometry, frame, parts)
    if hinge.upper_body is not None:
        if hinge.hinge_point is None:
            raise BuildError("rider.hinge.hinge_point: needed with rider.hinge.upper_body "
                             "(a point of the hip axis, design frame, m)")
        upper = hinge.upper_body.mass_properties()
        point = np.array(hinge.hinge_point, float)
    elif rider.yeadon_measurements is not None:
        human = yeadon_human(rider)
        mass, com, inertia = human.combine_inertia(UPPER_SEGMENTS)
        R, hip = YEADON_TO_DESIGN, _yeadon_hip(rider, geometry, frame, parts)
        upper = MassProperties(float(mass), R @ np.asarray(com, float).ravel() + hip,
                               R @ np.asarray(inertia, float) @ R.T)
        point = hip
    else:
        _, top = rider_blocks(rider, geometry, frame, parts)
        upper = top.mass_properties()
        # the hinge on the hip plane (the upper block's bottom), at the block's centre line
        centre, height = top.placement.position, top.shape.lz
        point = np.array([centre[0], centre[1], centre[2] - height / 2])
    if hinge.hinge_point is not None:
        point = np.array(hinge.hinge_point, float)
    try:
        lower = lower_body(whole, upper, "rider.hinge.upper_body")
    except ValueError as exc:
        raise BuildError(str(exc)) from None
    return lower, upper, point


def _yeadon_hip(rider: Rider, geometry: Geometry, frame: FrameGeometry | None,
                parts: Components | None) -> np.ndarray:
    """Return the Yeadon rider's hip-joint centre (its origin) in the design frame (m)."""
    if rider.position is not None:
        return np.array(rider.position, float)
    if frame is not None and parts is not None:
        return _saddle_top(geometry, frame) + rider.hip_height * Z
    return np.array([0.30, 0.0, 0.91])


def yeadon_human(rider: Rider):
    """Build a ``yeadon.Human`` from the rider's files (its printed notes kept off the terminal)."""
    import contextlib
    import io
    import warnings
    from pathlib import Path

    try:
        import yeadon
    except ImportError:  # pragma: no cover - yeadon is a dependency
        raise BuildError("rider.yeadon_measurements: needs the yeadon package") from None
    for name in ("yeadon_measurements", "yeadon_configuration"):
        path = getattr(rider, name)
        if path is not None and not Path(path).is_file():
            raise BuildError(f"rider.{name} = {path!r}: no such file")
    cfg = rider.yeadon_configuration or {**dict.fromkeys(yeadon.Human.CFGnames, 0.0), **SEATED}
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            human = yeadon.Human(rider.yeadon_measurements, CFG=cfg)
            if rider.mass is not None:
                human.scale_human_by_mass(rider.mass)
    except Exception as exc:  # yeadon raises bare Exceptions for bad files
        raise BuildError(f"rider.yeadon_measurements = {rider.yeadon_measurements!r}: "
                         f"yeadon refused it: {exc}") from None
    return human


def link_mass_properties(geometry: Geometry, parts: list[PlacedPart]) -> list[MassProperties]:
    """Each link's summed parts, in its own DH frame at rest."""
    out = []
    for link, (origin, axes) in enumerate(dh_frames_at_rest(geometry)):
        mine = [p.properties for p in parts if p.link == link]
        if not mine:
            raise BuildError(f"link {link + 1} has no parts")
        total = combine(mine)
        out.append(MassProperties(total.mass, to_frame(origin, axes, total.com),
                                  axes.T @ total.inertia @ axes))
    return out
