"""One bicycle, two models: a ROBI bicycle as Meijaard's benchmark parameters, and back.

ROBI's rear part holds the rear wheel (and any rider); the Whipple model wants the rear wheel R
apart from the rear body B. For a component bicycle the wheel's own parts are split off; for a
links-only bicycle (Table 2) the rear wheel is taken equal to the front wheel (the thesis: "front
and rear wheels are identical") and subtracted. The benchmark bicycle is laterally symmetric:
what a ROBI bicycle has off the mid-plane (Table 2's x̄ = −0.005 m, its Ixy and Izx, a pedal disk
on one side) is dropped, and reported in :attr:`Conversion.dropped`.

Frames: ROBI's design frame (x forward, y left, z up) and Meijaard's (x forward, y right, z
down) share their origin, the rear contact point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robi.bicycle import Bicycle, LinkInertia
from robi.bicycle.bodies import MassProperties, combine, subtract
from robi.bicycle.geometry import Geometry, dh_frames_at_rest, to_frame
from robi.whipple.linear import ArmParameters, BenchmarkParameters, UpperBodyParameters

__all__ = ["Conversion", "benchmark_from_bicycle", "bicycle_from_benchmark", "subtract"]

#: design axes (x fwd, y left, z up) -> benchmark axes (x fwd, y right, z down)
TO_BENCHMARK = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class Conversion:
    """Benchmark parameters of a ROBI bicycle, and what the conversion had to drop."""

    parameters: BenchmarkParameters
    #: largest dropped off-mid-plane quantity: COM y (m) and inertia products (kg m²)
    dropped: dict[str, float]
    #: how the rear wheel was obtained: "components" or "front wheel copy"
    rear_wheel: str
    #: a leaning rider's upper body and hip hinge (part of the rear body B), or None
    rider: UpperBodyParameters | None = None


def _design_links(bicycle: Bicycle) -> list[MassProperties]:
    out = []
    for (origin, axes), link in zip(dh_frames_at_rest(bicycle.geometry), bicycle.links,
                                    strict=True):
        p = link.mass_properties()
        out.append(MassProperties(p.mass, origin + axes @ p.com, axes @ p.inertia @ axes.T))
    return out


def benchmark_from_bicycle(bicycle: Bicycle) -> Conversion:
    """Return the benchmark parameters of a ROBI bicycle (rider included in the rear body).

    A rider with a hip hinge is in B as a whole (the hinge locked), and its upper body is also
    given on its own (:attr:`Conversion.rider`, benchmark axes) for the leaning-rider models.

    >>> from robi import load
    >>> conv = benchmark_from_bicycle(load("robi-components"))
    >>> p = conv.parameters
    >>> round(p.mR + p.mB, 4), round(load("robi-components").links[0].mass, 4)
    (22.8222, 22.8222)
    """
    geo = bicycle.geometry
    R = geo.wheel_radius
    rear, front, wheel = _design_links(bicycle)
    parts = bicycle.parts()
    rR = bicycle.rear_wheel_radius
    if parts:
        rear_wheel = combine([p.properties for p in parts
                              if p.name in ("rear wheel", "rear wheel centre")])
        how = "components"
        body = subtract(rear, rear_wheel)
    elif bicycle.rear_wheel is not None:  # a measured bicycle: its own rear wheel
        rear_wheel, how = bicycle.rear_wheel.mass_properties(), "given"
        body = bicycle.rear_body()
    else:
        shift = np.array([-geo.wheelbase, 0.0, 0.0])
        rear_wheel = MassProperties(wheel.mass, wheel.com + shift, wheel.inertia)
        how = "front wheel copy"
        body = subtract(rear, rear_wheel)
    dropped = {"com_y": 0.0, "products": 0.0}
    for p in (body, front, wheel, rear_wheel):
        dropped["com_y"] = max(dropped["com_y"], abs(float(p.com[1])))
        dropped["products"] = max(dropped["products"], abs(float(p.inertia[0, 1])),
                                  abs(float(p.inertia[1, 2])))

    def world(p: MassProperties) -> tuple[np.ndarray, np.ndarray]:
        return TO_BENCHMARK @ p.com, TO_BENCHMARK @ p.inertia @ TO_BENCHMARK

    (cB, IB), (cH, IH) = world(body), world(front)
    _, IR = world(rear_wheel)
    _, IF = world(wheel)
    params = BenchmarkParameters(
        w=geo.wheelbase, c=geo.trail, lam=geo.steer_axis_tilt, g=bicycle.gravity,
        rR=rR, mR=rear_wheel.mass, IRxx=float(IR[0, 0]), IRyy=float(IR[1, 1]),
        xB=float(cB[0]), zB=float(cB[2]), mB=body.mass, IBxx=float(IB[0, 0]),
        IByy=float(IB[1, 1]), IBzz=float(IB[2, 2]), IBxz=float(IB[0, 2]),
        xH=float(cH[0]), zH=float(cH[2]), mH=front.mass, IHxx=float(IH[0, 0]),
        IHyy=float(IH[1, 1]), IHzz=float(IH[2, 2]), IHxz=float(IH[0, 2]),
        rF=R, mF=wheel.mass, IFxx=float(IF[0, 0]), IFyy=float(IF[1, 1]),
    )
    rider = None
    if bicycle.has_rider_hinge:  # the upper body, already in B, on its hinge
        _, upper = bicycle.rider_halves()
        hinge_point, _ = bicycle.rider_hinge_frame()
        dropped["com_y"] = max(dropped["com_y"], abs(float(upper.com[1])))
        dropped["products"] = max(dropped["products"], abs(float(upper.inertia[0, 1])),
                                  abs(float(upper.inertia[1, 2])))
        cU, IU = world(upper)
        hinge = bicycle.rider.hinge
        arms = None
        if bicycle.has_rider_arms:  # the right shoulder and grip, in the benchmark's axes
            s, g = (TO_BENCHMARK @ p for p in bicycle.rider_arm_points())
            arms = ArmParameters(k=hinge.arms.stiffness, c=hinge.arms.damping, xS=float(s[0]),
                                 yS=float(s[1]), zS=float(s[2]), xG=float(g[0]),
                                 yG=float(g[1]), zG=float(g[2]))
        rider = UpperBodyParameters(
            mU=upper.mass, xU=float(cU[0]), zU=float(cU[2]), IUxx=float(IU[0, 0]),
            IUyy=float(IU[1, 1]), IUzz=float(IU[2, 2]), IUxz=float(IU[0, 2]),
            zh=-float(hinge_point[2]), k=hinge.stiffness, c=hinge.damping, arms=arms)
    return Conversion(params, dropped, how, rider)


def _mp(mass: float, x: float, z: float, Ixx: float, Iyy: float, Izz: float, Ixz: float
        ) -> MassProperties:
    """Benchmark-frame body -> design-frame mass properties."""
    inertia = np.array([[Ixx, 0.0, Ixz], [0.0, Iyy, 0.0], [Ixz, 0.0, Izz]])
    return MassProperties(mass, TO_BENCHMARK @ np.array([x, 0.0, z]),
                          TO_BENCHMARK @ inertia @ TO_BENCHMARK)


def bicycle_from_benchmark(p: BenchmarkParameters, name: str = "from-benchmark") -> Bicycle:
    """Build a links-only ROBI bicycle of the benchmark bicycle's bodies.

    The rear wheel goes into the rear part and is also given apart (``rear_wheel``, with its
    own radius rR), so that :func:`benchmark_from_bicycle` gives back ``p``; the front wheel's
    radius rF is the bicycle's ``geometry.wheel_radius``.
    """
    geo = Geometry.model_validate({"wheel_radius": p.rF, "wheelbase": p.w,
                                   "steer_axis_tilt": p.lam, "trail": p.c})
    rear_wheel = _mp(p.mR, 0.0, -p.rR, p.IRxx, p.IRyy, p.IRxx, 0.0)
    body = _mp(p.mB, p.xB, p.zB, p.IBxx, p.IByy, p.IBzz, p.IBxz)
    front = _mp(p.mH, p.xH, p.zH, p.IHxx, p.IHyy, p.IHzz, p.IHxz)
    wheel = _mp(p.mF, p.w, -p.rF, p.IFxx, p.IFyy, p.IFxx, 0.0)
    links = []
    for (origin, axes), props in zip(dh_frames_at_rest(geo), (combine([body, rear_wheel]),
                                                             front, wheel), strict=True):
        local = MassProperties(props.mass, to_frame(origin, axes, props.com),
                               axes.T @ props.inertia @ axes)
        links.append(LinkInertia.from_mass_properties(local).model_dump())
    return Bicycle.from_dict({
        "name": name, "description": "converted from benchmark (Meijaard 2007) parameters",
        "gravity": p.g, "geometry": geo.model_dump(), "rear_part": links[0],
        "rear_wheel": {"radius": p.rR, "mass": p.mR, "diametral_inertia": p.IRxx,
                       "axial_inertia": p.IRyy},
        "front_part": links[1], "front_wheel": links[2]}, source=name)
