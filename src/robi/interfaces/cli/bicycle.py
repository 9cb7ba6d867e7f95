"""``bicycle show`` and ``bicycle new``: look at and write bicycle files."""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
import math
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    _fail,
)

bicycle_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                          help="Look at and write bicycle files.")




@bicycle_app.command("show")
def bicycle_show(
    file: Annotated[str, typer.Argument(help="preset name or TOML file")],
    png: Annotated[Path | None, typer.Option(help="also draw side and top views (PNG)")] = None,
    rider: Annotated[bool, typer.Option("--rider", help="add the default rider (50.5 kg)")] = False,
) -> None:
    """Print the component table and the three links (mass, COM, inertia in DH frames)."""
    from robi.bicycle import load

    try:
        bike = load(file)
        if rider:
            bike = bike.with_rider()
    except ValueError as exc:
        _fail(exc)
    typer.echo(describe_bicycle(bike))
    if png is not None:
        from robi.viz.plots import draw_bicycle

        try:
            typer.echo(f"wrote {draw_bicycle(bike, png)}")
        except OSError as exc:
            _fail(ValueError(f"cannot write {png}: {exc}"))


def describe_bicycle(bike) -> str:
    """The text `robi bicycle show` prints."""
    geo = bike.geometry
    lines = [f"bicycle {bike.name!r}: {bike.description}", "",
             f"wheel radius {geo.wheel_radius:.4f} m, wheelbase {geo.wheelbase:.4f} m, "
             f"steer-axis tilt {geo.steer_axis_tilt:.4f} rad "
             f"({math.degrees(geo.steer_axis_tilt):.2f}°), "
             f"fork offset {geo.fork_offset:.4f} m, trail {geo.trail:.4f} m"]
    parts = bike.parts()
    if parts:
        lines += ["", f"{'part':<28} {'link':<12} {'material':<18} {'mass/kg':>8}  "
                      f"{'COM (x fwd, y left, z up)/m':>28}"]
        names = ("rear part", "front part", "front wheel")
        for p in parts:
            pr = p.properties
            com = ", ".join(f"{v:7.3f}" for v in pr.com)
            lines.append(f"{p.name:<28} {names[p.link]:<12} {p.body.material.name:<18} "
                         f"{pr.mass:8.4f}  ({com})")
        lines.append(f"{'total':<60} {sum(p.properties.mass for p in parts):8.4f}")
    body, props = bike.rider_body(), bike.rider_mass_properties()
    if body is not None:
        lx, ly, lz = body.shape.lx, body.shape.ly, body.shape.lz
        pos = ", ".join(f"{v:.3f}" for v in body.placement.position)
        lines += ["", f"rider: {body.mass():.2f} kg block {lx:.3f} × {ly:.3f} × {lz:.3f} m, "
                      f"centre ({pos}) m, on the rear part"]
    elif props is not None:
        pos = ", ".join(f"{v:.3f}" for v in props.com)
        lines += ["", f"rider: Yeadon human of {props.mass:.2f} kg from "
                      f"{bike.rider.yeadon_measurements}, COM ({pos}) m, on the rear part"]
    lines += ["", "links (each in its own DH frame, DH axes; 'origin': moments about the frame "
                  "origin, products as ∫xy dm,", "as the bicycle file gives them; 'COM': the "
                  "inertia tensor about the centre of mass, as robi model prints it):"]
    for name, link in zip(("rear_part", "front_part", "front_wheel"), bike.links, strict=True):
        com = ", ".join(f"{v:.4f}" for v in link.com)
        lines.append(f"  {name:<12} mass {link.mass:9.4f} kg  COM ({com}) m")
        lines.append(f"  {'origin':>12} Ixx {link.Ixx:.4f}  Iyy {link.Iyy:.4f}  Izz {link.Izz:.4f}"
                     f"  Ixy {link.Ixy:.4f}  Iyz {link.Iyz:.4f}  Izx {link.Izx:.4f} kg m²")
        c = link.inertia_about_com()
        lines.append(f"  {'COM':>12} Ixx {c[0, 0]:.4f}  Iyy {c[1, 1]:.4f}  Izz {c[2, 2]:.4f}"
                     f"  I12 {c[0, 1]:.4f}  I23 {c[1, 2]:.4f}  I31 {c[2, 0]:.4f} kg m² (tensor "
                     "entries)")
    return "\n".join(lines)


@bicycle_app.command("new")
def bicycle_new(
    name: Annotated[str, typer.Argument(help="name of the new bicycle")],
    start: Annotated[str, typer.Option("--from", help="preset or file to start from")] = (
        "robi-components"),
    out: Annotated[Path | None, typer.Option("--out", "-o", help="default NAME.toml")] = None,
    force: Annotated[bool, typer.Option(help="replace an existing file")] = False,
) -> None:
    """Write an editable bicycle TOML (every component and dimension spelled out)."""
    from robi.bicycle import Bicycle, load, save

    path = out or Path(f"{name}.toml")
    if path.exists() and not force:
        _fail(ValueError(f"--out = {str(path)!r}: exists; allowed: a new file, or --force"))
    try:
        data = load(start).model_dump(mode="python", exclude_none=True)
        data["name"] = name
        data["description"] = f"made with 'robi bicycle new' from {start}"
        bike = Bicycle.from_dict(data, source=name)
        save(bike, path)
    except (ValueError, OSError) as exc:
        _fail(exc)
    typer.echo(f"wrote {path}")
