"""The one place that names every model: the registry.

Each model kind ("robi", "whipple", …) has one :class:`ModelEntry`: its factory from a bicycle
description, a short title, the start's speed field and its units, what it can do
(:data:`CAPABILITIES`), the layout of its standard figure, its 3D scene and the scene bodies a
leaning rider's arms join. The command line, the web app (``GET /api/models``), the GUI's
model list, the figures, the 3D view and the studies ask it; none keeps a table of its own. A
new model is one :func:`register_model` call (see :mod:`robi.protocol` for what the model
implements).

An entry's factory and scene may be named ``"module:attribute"``, imported when first used
(as a package's entry points are): the registry itself imports no model, so the command
line's choices and ``/api/models`` need no compiled code.

>>> import robi
>>> model_of(robi.load("thesis-2006"), "whipple").kind
'whipple'
>>> entry("robi").start.name, entry("whipple").start.units
('omega0', 'm/s')
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from robi.bicycle import Bicycle
    from robi.protocol import BicycleModel

__all__ = ["CAPABILITIES", "FIGURE_LAYOUTS", "ModelEntry", "StartSpeed", "entries", "entry",
           "kinds", "model_of", "register_model", "resolve", "unregister_model"]

#: what a model can do, in the words an entry's ``capabilities`` use
CAPABILITIES = MappingProxyType({
    "rolls": "rolls on the ground: its wheels' contacts move, the speed can change, the contact "
             "paths are outputs",
    "rider_lean": "a rider whose upper body leans on a hip hinge (a fourth actuator, "
                  "rider_lean), with arms to the handlebar",
    "turns": "steady turns (the nonlinear equations solved for a steady motion)",
    "optimal": "optimal manoeuvres by direct collocation (robi.optimal: its equations as "
               "CasADi expressions)",
    "reference": "a second, independent right-hand side for checks (engine 'reference')",
})

#: the layouts of a run's standard figure (:mod:`robi.viz.plots`): a model picks one
FIGURE_LAYOUTS = MappingProxyType({
    "chain": "lean, steer, wheel rate, their rates and the energies (kinetic, potential, total)",
    "rolling": "lean, steer, speed, total energy and the wheels' contact paths from above",
    "any": "lean, steer, speed, their rates and the torques (what every model outputs)",
})


@dataclass(frozen=True)
class StartSpeed:
    """How a model's start speed is given: the field, its unit and its default.

    Attributes
    ----------
    name : str
        The field: ``"speed"`` (m/s, forward) or ``"omega0"`` (the wheel rate, rad/s, as the
        thesis gives ROBI's start).
    units : str
        ``"m/s"`` or ``"rad/s"``; a wheel rate is turned into a speed (m/s) by the model's
        own wheel (:func:`robi.simulation.speed_of`).
    label : str
        What the field is, for people.
    default : float
        The start of a run that names none.
    """

    name: str
    units: str
    label: str
    default: float

    def __post_init__(self) -> None:
        """Refuse a unit other than m/s and rad/s, and a default that is not finite."""
        if self.units not in ("m/s", "rad/s"):
            raise ValueError(f"start.units = {self.units!r}: allowed: m/s, rad/s")
        if not math.isfinite(self.default):
            raise ValueError(f"start.default = {self.default!r}: allowed: a finite number")


#: the start of a model that says nothing of its own
SPEED = StartSpeed("speed", "m/s", "forward speed v", 5.0)


@dataclass(frozen=True)
class ModelEntry:
    """Everything the rest of ROBI needs to know of one model kind.

    Attributes
    ----------
    kind : str
        Its name (a lower-case identifier of at most 32 letters).
    title : str
        A short name for lists and legends ("ROBI (thesis)").
    factory : callable or str
        ``factory(bicycle)`` builds the model (:class:`robi.protocol.BicycleModel`), or
        ``"module:attribute"`` naming it.
    start : StartSpeed
        The start's speed field.
    capabilities : frozenset of str
        What it can do, of :data:`CAPABILITIES`.
    figure : str
        Its standard figure's layout, of :data:`FIGURE_LAYOUTS`.
    scene : callable or str or None
        ``scene(bicycle, run, sample_indices) -> (parts, motions)`` for the 3D view
        (:func:`robi.viz.scene.run_scene`), or ``"module:attribute"``; None: the bicycle is
        drawn standing still.
    arm_bodies : (int, int) or None
        The scene's bodies that carry a leaning rider's shoulders (its upper body) and grips
        (the front frame); None: its arms are not drawn.
    cost : float
        What a run costs, relative to others (ROBI's is 1): a study starts the dearest chains
        of runs first, so its processes finish together.
    run_defaults : mapping
        Its simulate command's defaults where they differ from :func:`robi.simulation.simulate`'s
        (``method``, ``rtol``, ``atol``).
    description : str
        A paragraph on what it models.
    steer_limit : float or None
        Its default steer limit (rad): a run ends when |steer| reaches it (the model's
        ``steer_limit`` attribute, which a run may set); None: it has none.
    """

    kind: str
    title: str
    factory: Callable[[Bicycle], BicycleModel] | str
    start: StartSpeed = SPEED
    capabilities: frozenset[str] = frozenset()
    figure: str = "any"
    scene: Callable | str | None = None
    arm_bodies: tuple[int, int] | None = None
    cost: float = 1.0
    run_defaults: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    steer_limit: float | None = None

    def __post_init__(self) -> None:
        """Check every field against what is allowed."""
        if not (isinstance(self.kind, str) and self.kind.isidentifier() and self.kind.islower()
                and len(self.kind) <= 32):
            raise ValueError(f"kind = {self.kind!r}: allowed: a lower-case identifier of ≤ 32 "
                             "letters")
        unknown = set(self.capabilities) - set(CAPABILITIES)
        if unknown:
            raise ValueError(f"capabilities = {sorted(unknown)}: allowed: "
                             f"{', '.join(CAPABILITIES)}")
        if self.figure not in FIGURE_LAYOUTS:
            raise ValueError(f"figure = {self.figure!r}: allowed: {', '.join(FIGURE_LAYOUTS)}")
        if not (isinstance(self.cost, int | float) and math.isfinite(self.cost)
                and self.cost > 0):
            raise ValueError(f"cost = {self.cost!r}: allowed: a number > 0")
        if self.steer_limit is not None and not (
                isinstance(self.steer_limit, int | float) and 0 < self.steer_limit <= math.pi):
            raise ValueError(f"steer_limit = {self.steer_limit!r}: allowed: None or an angle in "
                             "(0, π] rad")
        bad = set(self.run_defaults) - {"method", "rtol", "atol"}
        if bad:
            raise ValueError(f"run_defaults = {sorted(bad)}: allowed: method, rtol, atol")
        object.__setattr__(self, "capabilities", frozenset(self.capabilities))
        object.__setattr__(self, "run_defaults", MappingProxyType(dict(self.run_defaults)))

    def can(self, capability: str) -> bool:
        """Say whether the model can do ``capability`` (of :data:`CAPABILITIES`)."""
        if capability not in CAPABILITIES:
            raise ValueError(f"capability = {capability!r}: allowed: {', '.join(CAPABILITIES)}")
        return capability in self.capabilities

    def build(self, bicycle: Bicycle) -> BicycleModel:
        """Build this model of ``bicycle`` (the factory imported on first use)."""
        return resolve(self.factory)(bicycle)

    def describe(self) -> dict[str, Any]:
        """Give the entry as JSON-ready data (what ``GET /api/models`` answers)."""
        return {"kind": self.kind, "title": self.title, "description": self.description,
                "start": {"name": self.start.name, "units": self.start.units,
                          "label": self.start.label, "default": self.start.default},
                "capabilities": sorted(self.capabilities), "figure": self.figure,
                "scene": self.scene is not None, "run_defaults": dict(self.run_defaults),
                "steer_limit": self.steer_limit}


def resolve(ref: Callable | str) -> Callable:
    """Give the callable ``ref`` names: itself, or ``"module:attribute"`` (dots after ':')."""
    if not isinstance(ref, str):
        return ref
    module, _, name = ref.partition(":")
    target: Any = importlib.import_module(module)
    for part in name.split("."):
        target = getattr(target, part)
    return target


_REGISTRY: dict[str, ModelEntry] = {}


def register_model(kind: str | ModelEntry, factory: Callable | str | None = None,
                   **fields: Any) -> ModelEntry:
    """Register a model, as an entry or by its fields; a kind registered again is replaced.

    ``register_model(ModelEntry(...))`` or ``register_model(kind, factory, **fields)`` (the
    fields of :class:`ModelEntry`; the title defaults to the kind). Returns the entry.
    """
    if isinstance(kind, ModelEntry):
        made = kind
    else:
        if factory is None:
            raise ValueError(f"factory for {kind!r}: allowed: a callable or 'module:attribute'")
        made = ModelEntry(kind=kind, title=fields.pop("title", kind), factory=factory, **fields)
    _REGISTRY[made.kind] = made
    return made


def unregister_model(kind: str) -> None:
    """Remove the model ``kind`` (a plug-in's tests undo their registration)."""
    entry(kind)
    del _REGISTRY[kind]


def kinds() -> tuple[str, ...]:
    """Name the registered models."""
    return tuple(_REGISTRY)


def entries() -> tuple[ModelEntry, ...]:
    """Give every registered model's entry, in registration order."""
    return tuple(_REGISTRY.values())


def entry(kind: str) -> ModelEntry:
    """Give the entry of the model ``kind``; a ValueError names the registered ones."""
    try:
        return _REGISTRY[kind]
    except (KeyError, TypeError):
        raise ValueError(f"model = {kind!r}: allowed: {', '.join(_REGISTRY)}") from None


def model_of(bicycle: Bicycle, kind: str = "robi") -> BicycleModel:
    """Build the model ``kind`` of a bicycle description.

    Parameters
    ----------
    bicycle : Bicycle
        The description (SI units).
    kind : str
        A registered model (:func:`kinds`).

    Returns
    -------
    BicycleModel
        The model.
    """
    return entry(kind).build(bicycle)


register_model(ModelEntry(
    kind="robi", title="ROBI (thesis)", factory="robi.arm.model:RobiModel",
    start=StartSpeed("omega0", "rad/s", "front-wheel rate ω0", 40.0),
    capabilities=frozenset({"rider_lean", "reference"}), figure="chain",
    scene="robi.viz.scene:robi_scene", arm_bodies=(3, 1),
    run_defaults={"method": "RK45", "rtol": 1e-6, "atol": 1e-9},
    description="The 2006 thesis' bicycle as a 3-link robot arm: lean, steer and front-wheel "
                "spin on Denavit–Hartenberg frames, Lagrange–Euler equations, no ground "
                "contact (the speed is the front wheel's rate times its radius)."))
register_model(ModelEntry(
    kind="whipple", title="Whipple (rolling)", factory="robi.whipple.model:WhippleModel."
    "from_bicycle", start=SPEED,
    capabilities=frozenset({"rolls", "rider_lean", "turns", "optimal"}),
    figure="rolling", scene="robi.viz.scene:whipple_scene", arm_bodies=(4, 2), cost=4.0,
    run_defaults={"method": "DOP853", "rtol": 1e-9, "atol": 1e-9}, steer_limit=1.4,
    description="The nonlinear Whipple–Carvallo bicycle (Meijaard et al. 2007 parameters, "
                "Moore's coordinates): four rigid bodies, knife-edge wheels rolling without "
                "slip on flat ground."))
