"""Linear analyses and descriptions.

``model``, ``presets``, ``schema``, ``stability``, ``compare`` and ``whipple``.
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
import json
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    MAX_SPEED,
    MAX_WHEEL_RATE,
    BicycleOpt,
    RiderOpt,
    _benchmark_params,
    _bicycle,
    _check_top,
    _fail,
    _model,
    _num,
    _number,
)

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


@group.command()
def model(bicycle: BicycleOpt = "thesis-2006") -> None:
    """Print the DH table, link masses, COMs, inertias, and D and c at upright."""
    try:
        typer.echo(_model(bicycle).describe())
    except ValueError as exc:
        _fail(exc)


@group.command()
def presets() -> None:
    """List the bicycles that ship with ROBI."""
    from robi.bicycle import list_presets, load

    for name in list_presets():
        typer.echo(f"{name:<16} {load(name).description}")


@group.command()
def schema() -> None:
    """Print the JSON Schema of a bicycle description."""
    from robi.bicycle import bicycle_json_schema

    typer.echo(json.dumps(bicycle_json_schema(), indent=2, ensure_ascii=False))


def _eigen_csv(path: Path, axes: dict, eigenvalues: dict) -> None:
    """A CSV of eigenvalue tables: the axis columns, then re/im of each case's eigenvalues."""
    import numpy as np

    header, cols = list(axes), list(axes.values())
    for tag, ev in eigenvalues.items():
        for j in range(ev.shape[1]):
            header += [f"{tag}_re{j} [1/s]", f"{tag}_im{j} [1/s]"]
            cols += [ev[:, j].real, ev[:, j].imag]
    from robi._files import write_atomic

    path.parent.mkdir(parents=True, exist_ok=True)
    table = np.column_stack(cols)
    write_atomic(path, lambda f: np.savetxt(f, table, delimiter=",", header=",".join(header),
                                            comments="", fmt="%.10g", encoding="utf-8"))


@group.command()
def stability(
    bicycle: BicycleOpt = "thesis-2006",
    rider_mass: Annotated[float, typer.Option(
        help="also with a rider of this mass (kg); 0: without only", parser=_number)] = 50.5,
    omega_max: Annotated[float, _num("highest wheel rate (rad/s)")] = 120.0,
    points: Annotated[int, typer.Option(help="number of wheel rates", min=2, max=100_000)] = 300,
    out: Annotated[Path, typer.Option("--out", "-o", help="output stem (.png, .csv)")] = Path(
        "robi-stability"),
) -> None:
    """Eigenvalues of ROBI linearised about upright against wheel rate, rider off and on."""
    import numpy as np

    from robi.arm.linearise import lean_steer_eigenvalues
    from robi.viz.plots import plot_eigenvalues

    _check_top("--omega-max", omega_max, MAX_WHEEL_RATE, "a wheel rate", "rad/s")
    try:
        cases = {"no rider": _model(bicycle)}
        if rider_mass > 0:
            cases[f"rider {rider_mass:g} kg"] = _model(bicycle, rider_mass)
    except ValueError as exc:
        _fail(exc)
    omega = np.linspace(omega_max / points, omega_max, points)
    results = {k: lean_steer_eigenvalues(m, omega) for k, m in cases.items()}
    radius = cases["no rider"].wheel_radius
    _eigen_csv(out.with_suffix(".csv"),
               {"wheel_rate [rad/s]": omega, "speed [m/s]": omega * radius},
               {k.replace(" ", "_"): ev for k, ev in results.items()})
    png = plot_eigenvalues(omega, results, out.with_suffix(".png"),
                           title=f"ROBI {cases['no rider'].bicycle.name}: linearised about upright")
    for k, ev in results.items():
        b = ev.real.max(axis=1)
        typer.echo(f"{k}: largest real part {b.min():.4f}–{b.max():.4f} 1/s over "
                   f"{omega[0]:.3g}–{omega[-1]:.3g} rad/s (never stable: {bool((b > 0).all())})")
    typer.echo(f"wrote {out.with_suffix('.csv')}, {png}")


@group.command()
def compare(
    bicycle: BicycleOpt = "robi-components",
    rider_mass: RiderOpt = 0.0,
    v_max: Annotated[float, _num("highest forward speed (m/s)")] = 10.0,
    points: Annotated[int, typer.Option(help="number of speeds", min=2, max=100_000)] = 400,
    out: Annotated[Path, typer.Option("--out", "-o", help="output stem (.png, .csv)")] = Path(
        "robi-compare"),
) -> None:
    """Eigenvalues against speed of every model of one bicycle, and where each is self-stable."""
    import numpy as np

    from robi.study.compare import compare as run_compare
    from robi.study.compare import comparison_lines
    from robi.viz.plots import plot_comparison

    _check_top("--v-max", v_max, MAX_SPEED, "a speed", "m/s")
    try:
        bike = _bicycle(bicycle, rider_mass)
        ds = run_compare(bike, np.linspace(v_max / points, v_max, points))
    except ValueError as exc:
        _fail(exc)
    _eigen_csv(out.with_suffix(".csv"), {"speed [m/s]": ds.speed.values},
               {name: ds[f"{name}_real"].values + 1j * ds[f"{name}_imag"].values
                for name in ds.attrs["models"].split(",")})
    png = plot_comparison(ds, out.with_suffix(".png"))
    for line in comparison_lines(ds):
        typer.echo(line)
    typer.echo(ds.attrs["explanation"])
    typer.echo(f"wrote {out.with_suffix('.csv')}, {png}")


@group.command()
def whipple(
    bicycle: Annotated[str, typer.Option("--bicycle", "-b", help="a measured bicycle (see "
                                         "--list) or a ROBI bicycle (preset or TOML)")] = (
        "Benchmark"),
    v_max: Annotated[float, _num("highest forward speed (m/s)")] = 10.0,
    points: Annotated[int, typer.Option(help="number of speeds", min=2, max=100_000)] = 500,
    list_: Annotated[bool, typer.Option("--list", help="list the measured bicycles")] = False,
    out: Annotated[Path, typer.Option("--out", "-o", help="output stem (.png, .csv)")] = Path(
        "robi-whipple"),
) -> None:
    """The linear Whipple bicycle: weave and capsize speeds, eigenvalues against speed."""
    import numpy as np

    from robi.viz.plots import plot_eigenvalues
    from robi.whipple import LinearWhipple
    from robi.whipple.measured import measured_bicycles
    from robi.whipple.model import WhippleModel

    if list_:
        typer.echo("\n".join(measured_bicycles()))
        return
    _check_top("--v-max", v_max, MAX_SPEED, "a speed", "m/s")
    try:
        params = _benchmark_params(bicycle)
    except ValueError as exc:
        _fail(exc)
    bike = LinearWhipple(params)
    v = np.linspace(0.0, v_max, points)
    ev = bike.eigenvalues(v)
    _eigen_csv(out.with_suffix(".csv"), {"speed [m/s]": v}, {WhippleModel.kind: ev})
    png = plot_eigenvalues(v, {bicycle: ev}, out.with_suffix(".png"),
                           title=f"Whipple bicycle {bicycle}", xlabel="forward speed v / (m/s)")
    typer.echo(f"{bicycle}: weave speed {bike.weave_speed:.6f} m/s, capsize speed "
               f"{bike.capsize_speed:.6f} m/s")
    typer.echo(f"wrote {out.with_suffix('.csv')}, {png}")
