"""The bicycles: presets, the description's schema, its properties, drawing and TOML file."""

from __future__ import annotations

import functools
import json
from typing import Annotated

from fastapi import APIRouter, HTTPException, Response
from fastapi import Path as PathParam
from pydantic import ValidationError

from robi.bicycle.description import bicycle_json_schema
from robi.interfaces.web.answers import Properties
from robi.interfaces.web.routes._common import BusyDep, unprocessable
from robi.interfaces.web.schemas import BicycleBody, TomlBody, WebBicycle

__all__ = ["bicycle_summary", "preset_list", "router"]

router = APIRouter(tags=["bicycles"])


@router.get("/api/presets")
async def presets() -> list[dict]:
    """The bundled bicycles."""
    # on the event loop from a list made once: quick even while every thread is busy
    return preset_list()


@router.get("/api/presets/{name}")
def preset(name: Annotated[str, PathParam(max_length=64)]) -> dict:
    """One preset as a bicycle description (JSON of the bicycle file).

    The bundled bicycles, and the measured bicycles of ``bicycleparameters`` (the benchmark
    bicycle first); 409 with the reason for a measured bicycle whose measured inertia is
    not a physical body's.
    """
    from robi.bicycle import list_presets, load
    from robi.whipple.measured import measured_bicycle

    listed = {p["name"]: p for p in preset_list()}
    if name not in listed:
        raise HTTPException(404, f"no preset {name!r}; presets: {', '.join(listed)}")
    entry = listed[name]
    if not entry["available"]:
        raise HTTPException(409, entry["reason"])
    bike = load(name) if name in list_presets() else measured_bicycle(name)
    return bike.model_dump(mode="json", exclude_none=True)


@router.get("/api/schema/bicycle")
def bicycle_schema() -> Response:
    """The JSON Schema of a bicycle description (the editor's form follows it)."""
    return Response(_schema_bytes(), media_type="application/json")


@router.post("/api/bicycle/properties", response_model=Properties)
def properties(body: BicycleBody) -> dict:
    """Link masses, centres of mass and inertias, the parts and the 3D scene of a bicycle.

    Units kg, m, kg m²; 422 names what is wrong with the description.
    """
    return bicycle_summary(body.bicycle)


@router.post("/api/bicycle/drawing", responses={200: {"content": {"image/svg+xml": {}}}})
def drawing(body: BicycleBody, busy: BusyDep) -> Response:
    """Side and top views of the bicycle at rest, as SVG.

    Its parts, the steer axis, each link's centre of mass and ellipse of gyration (m).
    """
    from robi.viz.plots import bicycle_svg

    with busy.slot("a drawing"):
        return Response(bicycle_svg(body.bicycle), media_type="image/svg+xml")


@router.post("/api/bicycle/toml")
def to_toml(body: BicycleBody) -> dict:
    """The bicycle file (TOML) of a description."""
    return {"toml": body.bicycle.to_toml(), "filename": f"{body.bicycle.name}.toml"}


@router.post("/api/bicycle/from-toml")
def from_toml(body: TomlBody) -> dict:
    """A bicycle file (TOML text) read into a description; 422 with the reason."""
    from robi.bicycle import BicycleError

    try:
        bike = WebBicycle.from_toml(body.toml)
    except (BicycleError, ValidationError, ValueError) as exc:
        raise unprocessable(["body", "toml"], str(exc)) from None
    return bike.model_dump(mode="json", exclude_none=True)


def bicycle_summary(bike) -> dict:
    """The links (mass, COM, inertia), parts, 3D scene and arms' ties of a bicycle at rest."""
    from robi.bicycle.geometry import dh_frames_at_rest
    from robi.viz.scene import scene_parts, scene_ties

    frames = dh_frames_at_rest(bike.geometry)
    links = []
    for i, (name, link) in enumerate(zip(("rear_part", "front_part", "front_wheel"), bike.links,
                                         strict=True)):
        props = link.mass_properties()
        origin, axes = frames[i]
        links.append({"name": name, "mass": props.mass, "com": props.com.tolist(),
                      "com_design": (origin + axes @ props.com).tolist(),
                      "inertia": props.inertia.tolist()})
    parts = [{"name": p.name, "link": p.link, "mass": p.properties.mass,
              "material": p.body.material.name if p.body.material else ""}
             for p in bike.parts()]
    rider = bike.rider_mass_properties()
    return {"name": bike.name, "links": links, "parts": parts,
            "total_mass": sum(link["mass"] for link in links),
            "rider_mass": None if rider is None else rider.mass,
            "scene": scene_parts(bike), "ties": scene_ties(bike),
            "trail": bike.geometry.trail, "head_angle": bike.geometry.head_angle,
            "links_only": bike.components is None,
            "units": {"mass": "kg", "com": "m (own DH frame)", "trail": "m",
                      "head_angle": "rad", "com_design": "m (design frame: "
                      "x forward, y left, z up)", "inertia": "kg m² about the COM, DH-frame axes"}}


_PRESETS: list[dict] = []


@functools.cache
def _schema_bytes() -> bytes:
    """The bicycle schema as JSON, made once (pydantic builds it in 90 ms; every page asks)."""
    return json.dumps(bicycle_json_schema(WebBicycle), separators=(",", ":")).encode()


def preset_list() -> list[dict]:
    """The presets' names, descriptions and groups (read once).

    The bundled bicycles, then the measured ones of ``bicycleparameters``; a measured bicycle
    that cannot be a bicycle file is listed unavailable, with the reason.
    """
    if not _PRESETS:
        from robi.bicycle import list_presets, load
        from robi.whipple.measured import measured_bicycle, measured_bicycles

        out = [{"name": n, "description": load(n).description, "group": "bundled",
                "available": True} for n in list_presets()]
        for name in measured_bicycles():
            try:
                out.append({"name": name, "description": measured_bicycle(name).description,
                            "group": "measured", "available": True})
            except ValueError as exc:
                out.append({"name": name, "description": "", "group": "measured",
                            "available": False, "reason": str(exc)})
        _PRESETS.extend(out)
    return _PRESETS
