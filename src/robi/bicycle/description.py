"""The bicycle description: geometry and the three links' inertial parameters.

A :class:`Bicycle` is plain data (a pydantic model). It round-trips through TOML, has a JSON
Schema (:func:`bicycle_json_schema`), and refuses bad values with a message that names the field,
the value and what is allowed.

Conventions (spec ``robi-model.md`` §4, §6) — SI units and radians throughout:

* each link's numbers are expressed in its own Denavit–Hartenberg frame (frame 1 for the rear part,
  2 for the front part, 3 for the front wheel);
* ``Ixx, Iyy, Izz`` are moments of inertia **about the frame origin** (kg m²), as in the thesis'
  Table 2;
* the products ``Ixy, Iyz, Izx`` are **positive integrals** ∫xy dm about the frame origin (Fu's
  pseudo-inertia convention), not the negated off-diagonal entries of the inertia tensor;
* ``com`` = (x̄, ȳ, z̄) is the centre of mass in the link's frame (m).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import tomli_w
from pydantic import BaseModel, Field, ValidationError, model_validator

from robi._files import write_atomic
from robi.bicycle.bodies import (
    MATERIALS,
    Body,
    MassProperties,
    Material,
    ShapeError,
    combine,
    subtract,
)
from robi.bicycle.geometry import STRICT, Geometry, dh_frames_at_rest, to_frame
from robi.bicycle.parts import (
    BuildError,
    Components,
    FrameGeometry,
    PlacedPart,
    Rider,
    build_parts,
    link_mass_properties,
    rider_blocks,
    rider_body,
    rider_mass_properties,
    rider_split,
)
from robi.bicycle.toml_limits import MAX_CHARS, read_toml

__all__ = [
    "Bicycle",
    "BicycleError",
    "Components",
    "FrameGeometry",
    "Geometry",
    "LinkInertia",
    "Rider",
    "bicycle_json_schema",
    "list_presets",
    "load",
    "save",
]

_STRICT = STRICT

# plausibility bounds: generous for any bicycle on any planet, and far from overflow
#: heaviest link (kg)
MAX_LINK_MASS = 10_000.0
#: largest moment or product of inertia (kg m²)
MAX_INERTIA = 100_000.0
#: strongest gravity (m/s²): Jupiter's is 24.8
MAX_GRAVITY = 100.0
#: material densities allowed (kg/m³): from foams to osmium (22,590)
DENSITY_RANGE = (1.0, 30_000.0)
#: longest bicycle name (characters)
MAX_NAME = 120
Coordinate = Annotated[float, Field(ge=-100.0, le=100.0, description="m")]


class BicycleError(ValueError):
    """A bicycle description that cannot be used; the message names field, value and rule."""


class LinkInertia(BaseModel):
    """Mass, centre of mass and inertia of one rigid link, in the link's DH frame.

    Attributes
    ----------
    mass : float
        Link mass (kg), > 0.
    com : (float, float, float)
        Centre of mass (x̄, ȳ, z̄) in the link's DH frame (m).
    Ixx, Iyy, Izz : float
        Moments of inertia about the DH frame origin (kg m²).
    Ixy, Iyz, Izx : float
        Products of inertia about the frame origin as positive integrals, e.g.
        Ixy = ∫ x y dm (kg m²).

    Notes
    -----
    The inertia about the centre of mass (derived) must be positive definite and satisfy the
    triangle inequality (each principal moment ≤ the sum of the other two).
    """

    model_config = _STRICT

    mass: float = Field(gt=0.0, le=MAX_LINK_MASS, description="link mass (kg)")
    com: tuple[Coordinate, Coordinate, Coordinate] = Field(
        description="centre of mass (x̄, ȳ, z̄) in the link's DH frame (m)"
    )
    Ixx: float = Field(ge=0.0, le=MAX_INERTIA,
                       description="∫(y²+z²)dm about the frame origin (kg m²)")
    Iyy: float = Field(ge=0.0, le=MAX_INERTIA,
                       description="∫(x²+z²)dm about the frame origin (kg m²)")
    Izz: float = Field(ge=0.0, le=MAX_INERTIA,
                       description="∫(x²+y²)dm about the frame origin (kg m²)")
    Ixy: float = Field(0.0, ge=-MAX_INERTIA, le=MAX_INERTIA,
                       description="∫xy dm about the frame origin (kg m²)")
    Iyz: float = Field(0.0, ge=-MAX_INERTIA, le=MAX_INERTIA,
                       description="∫yz dm about the frame origin (kg m²)")
    Izx: float = Field(0.0, ge=-MAX_INERTIA, le=MAX_INERTIA,
                       description="∫zx dm about the frame origin (kg m²)")

    def inertia_about_origin(self) -> np.ndarray:
        """Inertia tensor (3×3, kg m²) about the DH frame origin, in the frame's axes."""
        return np.array(
            [
                [self.Ixx, -self.Ixy, -self.Izx],
                [-self.Ixy, self.Iyy, -self.Iyz],
                [-self.Izx, -self.Iyz, self.Izz],
            ]
        )

    def inertia_about_com(self) -> np.ndarray:
        """Inertia tensor (3×3, kg m²) about the centre of mass, in the DH frame's axes."""
        c = np.asarray(self.com)
        return self.inertia_about_origin() - self.mass * (c @ c * np.eye(3) - np.outer(c, c))

    @model_validator(mode="after")
    def _physically_realisable(self) -> LinkInertia:
        inertia = self.inertia_about_com()
        eig = np.linalg.eigvalsh(inertia)
        scale = max(float(np.max(np.abs(eig))), 1e-300)
        if eig[0] <= 1e-12 * scale:
            raise ValueError(
                f"inertia about the centre of mass has principal moments {_fmt(eig)} kg m²; "
                "allowed: all > 0 (positive definite)"
            )
        a, b, c = eig
        if c > a + b + 1e-9 * scale:
            raise ValueError(
                f"inertia about the centre of mass has principal moments {_fmt(eig)} kg m², "
                f"which violate the triangle inequality ({c:.6g} > {a:.6g} + {b:.6g}); allowed: "
                "each principal moment ≤ the sum of the other two"
            )
        return self

    def mass_properties(self) -> MassProperties:
        """Mass, COM and inertia about the COM, in the link's DH frame."""
        return MassProperties(self.mass, np.array(self.com, float), self.inertia_about_com())

    @classmethod
    def from_mass_properties(cls, props: MassProperties) -> LinkInertia:
        """Table 2's form (moments about the origin, positive-integral products)."""
        inertia_o = props.inertia_about(np.zeros(3))
        return cls(mass=float(props.mass), com=tuple(float(v) for v in props.com),
                   Ixx=float(inertia_o[0, 0]), Iyy=float(inertia_o[1, 1]),
                   Izz=float(inertia_o[2, 2]), Ixy=float(-inertia_o[0, 1]),
                   Iyz=float(-inertia_o[1, 2]), Izx=float(-inertia_o[0, 2]))


class RearWheel(BaseModel):
    """The rear wheel inside a links-only bicycle's rear part, given apart.

    A measured bicycle's rear wheel (its radius may differ from the front wheel's
    ``geometry.wheel_radius``). ROBI's arm carries it in link 1 as it is; the Whipple model
    takes it out of the rear part. Without it the Whipple model takes the rear wheel to be a copy
    of the front wheel (the thesis: "front and rear wheels are identical").
    """

    model_config = STRICT

    radius: float = Field(gt=0.0, le=10.0, description="rear wheel radius rR (m)")
    mass: float = Field(gt=0.0, le=MAX_LINK_MASS, description="rear wheel mass mR (kg)")
    diametral_inertia: float = Field(
        gt=0.0, le=MAX_INERTIA,
        description="inertia about a diameter through its centre, IRxx (kg m²)")
    axial_inertia: float = Field(
        gt=0.0, le=MAX_INERTIA, description="inertia about its axle, IRyy (kg m²)")

    def mass_properties(self) -> MassProperties:
        """Mass, centre (over the rear contact, at its radius) and inertia, design frame."""
        Ixx, Iyy = self.diametral_inertia, self.axial_inertia
        return MassProperties(self.mass, np.array([0.0, 0.0, self.radius]),
                              np.diag([Ixx, Iyy, Ixx]))


def _in_rear_frame(geometry: Geometry, props: MassProperties) -> MassProperties:
    """Design-frame mass properties in DH frame 1 (the rear part's)."""
    origin, axes = dh_frames_at_rest(geometry)[0]
    return MassProperties(props.mass, to_frame(origin, axes, props.com),
                          axes.T @ props.inertia @ axes)


class Bicycle(BaseModel):
    """A ROBI bicycle: geometry, gravity, the three links and an optional rider.

    The links are given directly (as the thesis' Table 2) or built from components; the rider is
    rigid, on the rear part (:attr:`links`). A rider with a hip hinge (``rider.hinge``,
    :mod:`robi.bicycle.rider`) is also split: :meth:`leaning_rider_links` gives the rear part with
    the lower body and the upper body as a fourth link; :attr:`links` is then the hinge locked.
    """

    model_config = _STRICT

    name: str = Field(min_length=1, max_length=MAX_NAME, description="short name")
    description: str = Field("", max_length=4000, description="free text")
    gravity: float = Field(9.81, gt=0.0, le=MAX_GRAVITY,
                           description="gravitational acceleration g (m/s²)")
    geometry: Geometry
    rear_part: LinkInertia | None = Field(None, description="link 1, in DH frame 1")
    front_part: LinkInertia | None = Field(None, description="link 2, in DH frame 2")
    front_wheel: LinkInertia | None = Field(None, description="link 3, in DH frame 3")
    frame: FrameGeometry | None = Field(None, description="where the components go")
    components: Components | None = Field(None, description="Table 1's parts")
    materials: dict[str, float] = Field(
        default_factory=dict, max_length=100,
        description="extra or overriding materials: name -> kg/m³")
    rider: Rider | None = Field(None, description="a rider on the rear part: rigid, or leaning "
                                 "on a hip hinge (rider.hinge)")
    rear_wheel: RearWheel | None = Field(
        None, description="links-only bicycles: the rear wheel inside the rear part, given apart "
        "(its own radius; the Whipple model takes it out, else copies the front wheel)")

    @model_validator(mode="after")
    def _links_or_components(self) -> Bicycle:
        given = [k for k in ("rear_part", "front_part", "front_wheel") if getattr(self, k)]
        built = self.components is not None or self.frame is not None
        if built and given:
            raise ValueError(f"give either the links or frame + components, not both ({given[0]} "
                             "is given beside components)")
        if not built and len(given) < 3:
            missing = sorted({"rear_part", "front_part", "front_wheel"} - set(given))
            raise ValueError(f"{', '.join(missing)}: missing; give all three links, or frame and "
                             "components")
        if built and (self.components is None or self.frame is None):
            raise ValueError("frame and components: give both")
        if not self.name.isprintable():
            raise ValueError(f"name = {self.name[:60]!r}: allowed: printable text (no control "
                             "characters)")
        lo, hi = DENSITY_RANGE
        for name, density in self.materials.items():
            if not 1 <= len(name) <= 64 or not name.isprintable():
                raise ValueError(f"materials: the name {name[:70]!r} is not allowed; allowed: "
                                 "1 to 64 printable characters")
            if not (math.isfinite(density) and lo <= density <= hi):
                raise ValueError(f"materials.{name} = {density!r}: allowed: a density from "
                                 f"{lo:g} to {hi:,.0f} kg/m³")
        try:
            links = self.links  # build now, so errors show at load
        except (BuildError, ShapeError) as exc:
            raise ValueError(str(exc)) from None
        except ArithmeticError:
            raise ValueError("the numbers given are too large to build the bicycle from; "
                             "allowed: a bicycle's sizes (lengths ≤ 100 m)") from None
        for name, link in zip(("rear_part", "front_part", "front_wheel"), links, strict=True):
            values = [link.mass, *link.com, link.Ixx, link.Iyy, link.Izz, link.Ixy, link.Iyz,
                      link.Izx]
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{name}: its mass properties are not finite numbers (sizes or "
                                 "densities too large); allowed: a bicycle's sizes")
        if self.has_rider_hinge:
            try:  # the split and the arms now, so an impossible rider is refused at load
                self._rider_split  # noqa: B018
                if self.has_rider_arms:
                    self.rider_arm_points()
            except (BuildError, ShapeError) as exc:
                raise ValueError(str(exc)) from None
        if self.rear_wheel is not None:
            if built:
                raise ValueError("rear_wheel: allowed only beside the three links (a bicycle "
                                 "built from components has its rear wheel among them)")
            self.rear_body()  # the rear part less the wheel must still be a body
        return self

    @property
    def rear_wheel_radius(self) -> float:
        """The rear wheel's radius (m): :attr:`rear_wheel`'s, else the front wheel's."""
        return self.rear_wheel.radius if self.rear_wheel is not None else \
            self.geometry.wheel_radius

    def rear_body(self) -> MassProperties:
        """Give the rear part less its rear wheel (design frame, rider included): Whipple's B.

        Only for a bicycle with :attr:`rear_wheel`; ValueError if the rest is not a body.
        """
        from robi.bicycle.rider import physical_inertia_problem

        origin, axes = dh_frames_at_rest(self.geometry)[0]
        link = self._bare_links()[0]
        rear = MassProperties(link.mass, origin + axes @ link.com, axes @ link.inertia @ axes.T)
        wheel = self.rear_wheel.mass_properties()
        if wheel.mass >= rear.mass:
            raise ValueError(f"rear_wheel.mass = {wheel.mass:g} kg: allowed: less than the rear "
                             f"part's {rear.mass:g} kg, which holds it")
        rest = subtract(rear, wheel)
        problem = physical_inertia_problem(rest.inertia)
        if problem is not None:
            raise ValueError(f"rear_wheel: the rear part less this wheel would not be a physical "
                             f"body: {problem}; allowed: a wheel that the rear part can hold")
        rider = self.rider_mass_properties()
        return rest if rider is None else combine([rest, rider])

    def material_table(self) -> dict[str, Material]:
        """Built-in materials with this bicycle's own added or overridden."""
        return {**MATERIALS, **{k: Material(k, v) for k, v in self.materials.items()}}

    def parts(self) -> list[PlacedPart]:
        """Place the components at rest in the design frame (empty for a links-only file)."""
        if self.components is None or self.frame is None:
            return []
        return build_parts(self.geometry, self.frame, self.components, self.material_table())

    def rider_body(self) -> Body | None:
        """Return the cuboid rider's block in the design frame (None without one)."""
        if self.rider is None:
            return None
        return rider_body(self.rider, self.geometry, self.frame, self.components)

    def rider_mass_properties(self) -> MassProperties | None:
        """Give the rider's mass, COM and inertia about it, design frame (None without one)."""
        if self.rider is None:
            return None
        return rider_mass_properties(self.rider, self.geometry, self.frame, self.components)

    @cached_property
    def links(self) -> tuple[LinkInertia, LinkInertia, LinkInertia]:
        """The three links in chain order (rear part with the rider, front part, front wheel).

        Each in its own DH frame.
        """
        props = self._bare_links()
        rider = self.rider_mass_properties()
        if rider is not None:
            props[0] = combine([props[0], _in_rear_frame(self.geometry, rider)])
        return tuple(LinkInertia.from_mass_properties(p) for p in props)

    def _bare_links(self) -> list[MassProperties]:
        if self.components is not None and self.frame is not None:
            return link_mass_properties(self.geometry, self.parts())
        return [link.mass_properties() for link in
                (self.rear_part, self.front_part, self.front_wheel)]

    @cached_property
    def _rider_split(self) -> tuple[MassProperties, MassProperties, np.ndarray]:
        return rider_split(self.rider, self.geometry, self.frame, self.components)

    @property
    def has_rider_hinge(self) -> bool:
        """Whether the rider's upper body leans on a hip hinge (a fourth joint)."""
        return self.rider is not None and self.rider.hinge is not None

    def rider_hinge_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(origin, axes as columns) of the hip hinge's frame at rest, design frame.

        Origin on the hinge axis; z along the roll axis (forward), x up, y to the right: the
        axes of ROBI's base frame 0, so a positive rider lean is to the right, as the lean.
        """
        if not self.has_rider_hinge:
            raise BicycleError("rider.hinge: this bicycle's rider has none (it is rigid)")
        axes = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
        return self._rider_split[2].copy(), axes

    def rider_halves(self) -> tuple[MassProperties, MassProperties]:
        """Give (lower body, upper body) of a rider with a hip hinge, design frame."""
        if not self.has_rider_hinge:
            raise BicycleError("rider.hinge: this bicycle's rider has none (it is rigid)")
        return self._rider_split[0], self._rider_split[1]

    def rider_blocks(self) -> tuple[Body, Body] | None:
        """Give the hinged cuboid rider as (lower, upper) blocks, design frame, or None.

        None for a Yeadon rider or an upper body given directly (no blocks to draw).
        """
        if not self.has_rider_hinge or self.rider.yeadon_measurements is not None \
                or self.rider.hinge.upper_body is not None:
            return None
        return rider_blocks(self.rider, self.geometry, self.frame, self.components)

    @property
    def has_rider_arms(self) -> bool:
        """Whether a leaning rider's arms tie its upper body to the handlebar."""
        return self.has_rider_hinge and self.rider.hinge.arms is not None

    def rider_arm_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Give the right (shoulder, grip) of the rider's arms at rest, design frame (m).

        The left ones are their mirror images (y → −y). Defaults: the top right corner of the
        cuboid's upper block (fore-aft centre) and the right end of the handlebar.
        """
        if not self.has_rider_arms:
            raise BicycleError("rider.hinge.arms: this bicycle's rider has none")
        arms = self.rider.hinge.arms
        if arms.shoulder is not None:
            shoulder = np.array(arms.shoulder, float)
        else:
            blocks = self.rider_blocks()
            if blocks is None:
                raise BicycleError("rider.hinge.arms.shoulder: needed for a Yeadon rider or an "
                                   "upper body given directly (the right shoulder, design "
                                   "frame, m)")
            top = blocks[1]
            c, size = top.placement.position, top.shape
            shoulder = np.array([c[0], c[1] - size.ly / 2, c[2] + size.lz / 2])
        if arms.grip is not None:
            grip = np.array(arms.grip, float)
        elif self.frame is not None:
            grip = self.geometry.steer_axis_point(self.frame.handlebar_height) + np.array(
                [0.0, -self.frame.handlebar_width / 2, 0.0])
        else:
            raise BicycleError("rider.hinge.arms.grip: needed for a bicycle without a frame "
                               "(the right handlebar grip, design frame, m)")
        if abs(shoulder[1]) < 1e-3 or abs(grip[1]) < 1e-3:
            raise BicycleError(f"rider.hinge.arms: the right shoulder {shoulder.tolist()} and "
                               f"grip {grip.tolist()} must be off the mid-plane (y ≠ 0; the "
                               "left ones are their mirror images)")
        if np.linalg.norm(shoulder - grip) < 0.05:
            raise BicycleError("rider.hinge.arms: the shoulder and grip are less than 0.05 m "
                               "apart; allowed: an arm")
        return shoulder, grip

    def leaning_rider_links(self) -> tuple[LinkInertia, LinkInertia]:
        """(rear part with the lower body, upper body), for a rider with a hip hinge.

        The rear part in DH frame 1, as :attr:`links`; the upper body in the hinge's frame
        (:meth:`rider_hinge_frame`). With the front part and wheel of :attr:`links` they make
        the bicycle of :attr:`links` when the hinge is locked.
        """
        origin, axes = self.rider_hinge_frame()
        lower, upper, _ = self._rider_split
        rear = combine([self._bare_links()[0], _in_rear_frame(self.geometry, lower)])
        return (LinkInertia.from_mass_properties(rear),
                LinkInertia.from_mass_properties(MassProperties(
                    upper.mass, to_frame(origin, axes, upper.com), axes.T @ upper.inertia @ axes)))

    def rider_hinge_placement(self) -> np.ndarray:
        """Return the hinge's frame in DH frame 1 (the rear part's): a 4×4 rigid transform (m)."""
        o1, axes1 = dh_frames_at_rest(self.geometry)[0]
        origin, axes = self.rider_hinge_frame()
        X = np.eye(4)
        X[:3, :3] = axes1.T @ axes
        X[:3, 3] = to_frame(o1, axes1, origin)
        return X

    def with_rider(self, rider: Rider | None = None, **fields: Any) -> Bicycle:
        """Return a new description with a rider (``Rider(**fields)`` unless one is given).

        >>> load("thesis-2006").with_rider(mass=60.0).links[0].mass
        82.9029
        """
        if rider is None:
            try:
                rider = Rider(**fields)
            except ValidationError as exc:
                raise BicycleError(format_validation_error(exc, self.name, Rider, "rider"))\
                    from None
        data = self.model_dump(mode="python", exclude_none=True)
        data["rider"] = rider.model_dump(mode="python", exclude_none=True)
        return Bicycle.from_dict(data, source=self.name)

    def without_rider(self) -> Bicycle:
        """Return a new description with no rider."""
        data = self.model_dump(mode="python", exclude_none=True)
        data.pop("rider", None)
        return Bicycle.from_dict(data, source=self.name)

    def to_toml(self) -> str:
        """Return this bicycle as TOML text."""
        return tomli_w.dumps(self.model_dump(mode="json", exclude_none=True))

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>") -> Bicycle:
        """Parse and validate TOML text; raise :class:`BicycleError` naming any bad field."""
        return cls.from_dict(read_toml(text, source, BicycleError), source)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> Bicycle:
        """Validate a mapping; raise :class:`BicycleError` naming any bad field."""
        try:
            return cls.model_validate(_lists_to_tuples(data))
        except ValidationError as exc:
            raise BicycleError(format_validation_error(exc, source)) from None


def _lists_to_tuples(data: Any) -> Any:
    # TOML arrays arrive as lists; strict mode wants tuples for fixed-length fields.
    if isinstance(data, dict):
        return {k: _lists_to_tuples(v) for k, v in data.items()}
    if isinstance(data, list):
        return tuple(_lists_to_tuples(v) for v in data)
    return data


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in values) + ")"


def format_validation_error(exc: ValidationError, source: str,
                            model: type[BaseModel] | None = None, prefix: str = "") -> str:
    """Say what is wrong, one line per problem: ``field = value: message (what the field is)``.

    ``model`` is the class validated (default :class:`Bicycle`) and ``prefix`` its place in a
    bicycle description (e.g. ``"rider"``).
    """
    model = Bicycle if model is None else model
    lines = [f"{source}: invalid bicycle description"]
    for err in exc.errors(include_url=False):
        loc = ".".join(str(p) for p in (*([prefix] if prefix else []), *err["loc"]))
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        if not loc:  # a rule across fields: its message names them
            lines.append(f"  {msg}")
            continue
        if err["type"] == "missing":
            lines.append(f"  {loc}: missing; this field is required")
            continue
        about = field_description(model, err["loc"])
        lines.append(f"  {loc} = {err.get('input')!r}: {msg}" + (f" ({about})" if about else ""))
    return "\n".join(lines)


def field_description(model: type[BaseModel], loc: Sequence[str | int]) -> str | None:
    """Give the description (with its unit) of the field at ``loc`` in a pydantic model.

    Parameters
    ----------
    model : type
        The model class the location starts in.
    loc : sequence of str or int
        A validation error's location (field names; tuple indices are passed over).

    Returns
    -------
    str or None
        E.g. "gravitational acceleration g (m/s²)"; None if the location names no field.
    """
    import typing

    cls, description = model, None
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        info = getattr(cls, "model_fields", {}).get(part)
        if info is None:
            return None
        description = info.description
        nested = None
        for candidate in (info.annotation, *typing.get_args(info.annotation)):
            if isinstance(candidate, type) and issubclass(candidate, BaseModel):
                nested = candidate
        cls = nested
    return description


#: what the GUI shows for a field that is in use while left empty
USED_DEFAULTS = {("Rider", "mass"): "50.5"}


def unit_of(description: str) -> str | None:
    """Return the unit a field's description names, or None.

    >>> unit_of("outer wheel radius R (m)"), unit_of("metres"), unit_of("damping (N m s/rad)")
    ('m', 'm', 'N m s/rad')
    >>> unit_of("each arm's stiffness (N/m)"), unit_of("each arm's damping (N s/m)")
    ('N/m', 'N s/m')
    """
    if description.strip() == "metres":
        return "m"
    found = re.findall(r"\((m/s²|kg m²|kg/m³|kg|N m s/rad|N m/rad|N s/m|N/m|rad|m)(?=[;),])",
                       description)
    return found[-1] if found else None


def _is_numeric(prop: dict) -> bool:
    """Whether a schema property holds a number or a tuple/array of numbers."""
    options = prop.get("anyOf", [prop])
    for o in options:
        if o.get("type") in ("number", "integer"):
            return True
        items = o.get("prefixItems") or ([o["items"]] if isinstance(o.get("items"), dict) else [])
        if o.get("type") == "array" and items and all(_is_numeric(i) for i in items):
            return True
    return False


def bicycle_json_schema(cls: type[Bicycle] | None = None) -> dict[str, Any]:
    """Return the JSON Schema of a bicycle description (the GUI's form is generated from it).

    Of :class:`Bicycle`, or of ``cls``, a subclass. Every numeric field carries its ``unit``
    (from its description; "1" for ratios), and a field that is in use while left empty says
    what is used (``x-used-default``).
    """
    schema = (cls or Bicycle).model_json_schema()
    for name, definition in [(None, schema), *schema.get("$defs", {}).items()]:
        for key, prop in definition.get("properties", {}).items():
            if not _is_numeric(prop):
                continue
            unit = unit_of(prop.get("description", "")) or RATIOS.get((name, key))
            if unit is not None:
                prop["unit"] = unit
            if (name, key) in USED_DEFAULTS:
                prop["x-used-default"] = USED_DEFAULTS[(name, key)]
    return schema


#: numeric fields without a physical unit
RATIOS = {("Rider", "proportions"): "1", ("RiderHinge", "upper_mass_fraction"): "1"}


def _preset_dir() -> Path:
    return Path(str(resources.files("robi.bicycle") / "presets"))


def list_presets() -> list[str]:
    """Names of the bicycles that ship with ROBI."""
    return sorted(p.stem for p in _preset_dir().glob("*.toml"))


def load(name_or_path: str | Path) -> Bicycle:
    """Load a preset by name (see :func:`list_presets`) or a bicycle TOML file by path.

    >>> load("thesis-2006").rear_part.mass
    22.9029
    """
    text_name = str(name_or_path)
    preset = _preset_dir() / f"{text_name}.toml"
    if text_name in list_presets():
        path = preset
    else:
        path = Path(text_name)
        if not path.is_file():
            raise BicycleError(
                f"bicycle = {text_name!r}: no such preset or file; presets are "
                + ", ".join(list_presets())
            )
    try:
        size = path.stat().st_size
        if size > MAX_CHARS * 4:  # UTF-8: at most 4 bytes a character
            raise BicycleError(f"bicycle = {text_name!r}: the file has {size} bytes; allowed: "
                               f"at most {MAX_CHARS * 4}")
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BicycleError(f"bicycle = {text_name!r}: cannot read: {exc}") from None
    return Bicycle.from_toml(text, source=str(path.name))


def save(bicycle: Bicycle, path: str | Path) -> None:
    """Write a bicycle to a TOML file, atomically (an existing file is replaced whole or kept)."""
    write_atomic(path, bicycle.to_toml().encode("utf-8"))
