"""Studies: ``study`` (the thesis'), ``rider-study``, ``control``, ``hands-free`` and ``sweep``."""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
import math
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    AnyBicycleOpt,
    BicycleOpt,
    ModelOpt,
    SchedulerOpt,
    _bar,
    _bicycle,
    _fail,
    _load_bicycle,
    _num,
    _number,
    _numbers,
    _speeds,
)

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


@group.command()
def study(
    bicycle: BicycleOpt = "thesis-2006",
    rider_mass: Annotated[float, typer.Option(help="the rider's mass (kg)", parser=_number)] = 50.5,
    t_end: Annotated[float, _num("end time of each run (s)")] = 30.0,
    omegas: Annotated[str, typer.Option(help="wheel rates without the rider (rad/s)")] = (
        "10,20,30,40,50,60,70,80,90,100"),
    omegas_rider: Annotated[str, typer.Option(help="wheel rates with the rider (rad/s)")] = (
        "10,20,30,40,50,60,70,80,90,100,110,120"),
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("study"),
) -> None:
    """The thesis' study; writes report.html and study.nc.

    Velocity sweeps without and with a rider, regimes, onset, linear growth rates, the simplified
    model fitted to each run.
    """
    from robi.bicycle.parts import Rider
    from robi.study.thesis import StudyOptions, run_study, write_report

    if not (math.isfinite(rider_mass) and rider_mass > 0):
        _fail(ValueError(f"--rider-mass = {rider_mass!r}: allowed: a mass > 0 kg"))
    speeds = {name: _speeds(name, text) for name, text in (("--omegas", omegas),
                                                             ("--omegas-rider", omegas_rider))}
    try:
        bike = _bicycle(bicycle)
        opt = StudyOptions(rider=Rider(mass=rider_mass), t_end=t_end, omegas=speeds["--omegas"],
                           omegas_rider=speeds["--omegas-rider"])
        with _bar(len(opt.omegas) + len(opt.omegas_rider), "study", "run") as bar:
            res, runs = run_study(bike, opt, progress=bar.update)
    except ValueError as exc:
        _fail(exc)
    report = write_report(res, runs, out, bicycle=bike)
    a = res.attrs
    typer.echo(f"onset of oscillation: {a['onset_off_rad_s']:g} rad/s without the rider, "
               f"{a['onset_on_rad_s']:g} rad/s with it")
    typer.echo(f"wrote {report} and {out / 'study.nc'}")


@group.command("rider-study")
def rider_study(
    bicycle: BicycleOpt = "thesis-2006",
    omegas: Annotated[str, typer.Option(help="initial wheel rates (rad/s)")] = ",".join(
        str(w) for w in range(10, 121, 5)),
    stiffness: Annotated[str, typer.Option(help="hip stiffnesses k (N m/rad)")] = (
        "50,100,200,400,800,1600"),
    damping: Annotated[str, typer.Option(help="hip dampings c (N m s/rad)")] = "0,20,80",
    rider_masses: Annotated[str, typer.Option(help="rider masses (kg)")] = "50.5,70,90",
    rider_heights: Annotated[str, typer.Option(
        help="rider block-centre heights above ground (m); empty: the rider's own")] = "",
    t_end: Annotated[float, _num("end time of each run (s)")] = 30.0,
    scheduler: SchedulerOpt = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path(
        "rider-study"),
) -> None:
    """The rider-effect study: a rigid rider against one whose upper body leans.

    ROBI's onset of oscillation and times to fall, and the Whipple bicycle's self-stable speed
    range, against the hip's stiffness and damping, the rider's mass and height; writes
    rider-study.html and rider-study.nc.
    """
    from robi.study.rider import (
        RiderStudyOptions,
        run_rider_study,
        summary_lines,
        write_rider_report,
    )

    positive = "comma-separated values > 0"
    opt = RiderStudyOptions(
        omegas=_speeds("--omegas", omegas), stiffness=_speeds("--stiffness", stiffness, positive),
        damping=_values("--damping", damping), rider_masses=_speeds(
            "--rider-masses", rider_masses, "comma-separated masses > 0 kg"),
        rider_heights=_speeds("--rider-heights", rider_heights, "comma-separated heights > 0 m")
        if rider_heights.strip() else (), t_end=t_end)
    try:
        res = run_rider_study(_bicycle(bicycle), opt, scheduler=scheduler, progress=True)
    except ValueError as exc:
        _fail(exc)
    report = write_rider_report(res, out)
    for line in summary_lines(res):
        typer.echo(line)
    typer.echo(f"wrote {report} and {out / 'rider-study.nc'}")


def _values(name: str, text: str) -> tuple[float, ...]:
    """Comma-separated numbers ≥ 0 (a damping may be zero)."""
    values = _numbers(text)
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        _fail(ValueError(f"{name} = {text!r}: allowed: comma-separated values ≥ 0"))
    return values


@group.command()
def control(
    bicycle: BicycleOpt = "robi-components",
    speeds: Annotated[str, typer.Option(help="forward speeds (m/s), comma-separated")] = (
        "1,2,3,4,5,6,8"),
    design_speed: Annotated[float, _num("LQR design speed (m/s)")] = 3.0,
    models: Annotated[str, typer.Option(help="robi, whipple or both (comma-separated)")] = (
        "robi,whipple"),
    controllers: Annotated[str, typer.Option(help="lqr, scheduled, pid (comma-separated)")] = (
        "lqr,scheduled,pid"),
    rider_mass: Annotated[float, _num("rider mass for the rider-on cases (kg)")] = 50.5,
    bisections: Annotated[int, typer.Option(help="bisection steps of the region of attraction",
                                            min=1, max=30)] = 7,
    scheduler: SchedulerOpt = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("control"),
) -> None:
    """Controllers compared; writes control.html and control.nc.

    Closed-loop eigenvalues, region of attraction, torque and energy against speed, rider off and
    on, ROBI and Whipple.
    """
    from robi.study.control import ControlOptions, run_control_study, write_control_report

    try:
        opt = ControlOptions(speeds=_speeds("--speeds", speeds, "speeds > 0 m/s"),
                             design_speed=design_speed,
                             models=tuple(m.strip() for m in models.split(",") if m.strip()),
                             controllers=tuple(c.strip() for c in controllers.split(",")
                                               if c.strip()),
                             rider_mass=rider_mass, bisections=bisections)
        bike = _bicycle(bicycle)
        cases = len(opt.models) * 2 * len(opt.controllers)
        with _bar(cases, "control", "case") as bar:
            res = run_control_study(bike, opt, progress=bar.update, scheduler=scheduler)
        report = write_control_report(res, out, bike, opt)
    except ValueError as exc:
        _fail(exc)
    except OSError as exc:
        _fail(ValueError(f"cannot write output: {exc}"))
    typer.echo(f"wrote {report} and {out / 'control.nc'}")


@group.command("hands-free")
def hands_free(
    bicycle: BicycleOpt = "thesis-2006",
    speeds: Annotated[str, typer.Option(help="forward speeds (m/s), comma-separated, "
                                        "increasing")] = "1,2,3,4,5,6,7,8",
    models: Annotated[str, typer.Option(help="robi, whipple or both (comma-separated)")] = (
        "whipple,robi"),
    schemes: Annotated[str, typer.Option(help="hands-free, steer, 'steer + hip' "
                                         "(comma-separated)")] = "hands-free,steer,steer + hip",
    rider_mass: Annotated[float, _num("the leaning rider's mass (kg)")] = 70.0,
    stiffness: Annotated[float, _num("hip hinge stiffness (N m/rad)")] = 400.0,
    damping: Annotated[float, _num("hip hinge damping (N m s/rad)")] = 20.0,
    arms: Annotated[float, _num("the rider's arms on the handlebar: each arm's stiffness (N/m); "
                                "0: hands off the bar")] = 0.0,
    hip_limit: Annotated[float, _num("hip torque saturation (N m)")] = 150.0,
    steer_limit: Annotated[float, _num("steer torque saturation (N m)")] = 50.0,
    scheduler: SchedulerOpt = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path(
        "hands-free"),
) -> None:
    """Hands-free balance: LQR on the rider's hip torque alone, on the steer, and on both.

    Region of attraction (torques saturated), peak torques and closed-loop growth rate against
    speed, for the Whipple bicycle and ROBI; the report says from which speed hands-free
    balance works. Writes hands-free.html and hands-free.nc.
    """
    from robi.study.handsfree import (
        HandsFreeOptions,
        run_hands_free_study,
        write_hands_free_report,
    )

    try:
        opt = HandsFreeOptions(
            speeds=_speeds("--speeds", speeds, "increasing speeds > 0 m/s"),
            models=tuple(m.strip() for m in models.split(",") if m.strip()),
            schemes=tuple(s.strip() for s in schemes.split(",") if s.strip()),
            rider_mass=rider_mass, stiffness=stiffness, damping=damping, arms=arms,
            hip_limit=hip_limit, steer_limit=steer_limit)
        bike = _bicycle(bicycle)
        with _bar(len(opt.models) * len(opt.schemes), "hands-free", "case") as bar:
            res = run_hands_free_study(bike, opt, progress=bar.update,
                                       scheduler=scheduler)
        report = write_hands_free_report(res, out)
    except ValueError as exc:
        _fail(exc)
    except OSError as exc:
        _fail(ValueError(f"cannot write output: {exc}"))
    for model in res.model.values:
        v0 = float(res.balances_from.sel(model=model, scheme="hands-free")) \
            if "hands-free" in res.scheme.values else float("nan")
        said = f"from {v0:g} m/s" if math.isfinite(v0) else "at no speed tried"
        typer.echo(f"{model}: hands-free balance recovers from "
                   f"{math.degrees(opt.start_lean):.3g}° of lean {said}")
    typer.echo(f"wrote {report} and {out / 'hands-free.nc'}")


def _grid(specs: list[str]) -> dict[str, list[float]]:
    from robi.study.sweep import MAX_RUNS

    grid: dict[str, list[float]] = {}
    for spec in specs:
        name, sep, body = spec.partition("=")
        try:
            if not sep or not name.strip():
                raise ValueError
            if ":" in body:
                start, stop, step = (float(x) for x in body.split(":"))
                if not step > 0 or stop < start:
                    raise ValueError
                n = int(math.floor((stop - start) / step + 1e-9)) + 1
                if n > MAX_RUNS:  # before the list is made: 0:1e9:1 filled the memory
                    _fail(ValueError(f"--grid = {spec[:100]!r}: more than {MAX_RUNS:,} values; "
                                     f"allowed: at most {MAX_RUNS:,} runs in one sweep"))
                values = [start + k * step for k in range(n)]
            else:
                values = [float(x) for x in body.split(",") if x.strip()]
            if not values:
                raise ValueError
        except (ValueError, OverflowError):
            _fail(ValueError(f"--grid = {spec[:100]!r}: allowed: NAME=V1,V2,... or "
                             "NAME=START:STOP:STEP (finite numbers)"))
        grid[name.strip()] = values
    return grid


@group.command()
def sweep(
    grid: Annotated[list[str], typer.Option(help="a swept parameter, e.g. omega0=10:100:10, "
                                                 "speed=2:8:0.5 (m/s), lean0=0,0.05 or "
                                                 "rider_mass=0,50.5 (repeat the option)")],
    model_kind: ModelOpt = "robi",
    bicycle: AnyBicycleOpt = "thesis-2006",
    t_end: Annotated[float, _num("end time of each run (s)")] = 10.0,
    scheduler: SchedulerOpt = None,
    store: Annotated[Path | None, typer.Option(help="folder for finished chunks (resume)")] = None,
    chunk_size: Annotated[int, typer.Option(help="runs per task", min=1)] = 256,
    series: Annotated[bool, typer.Option("--series", help="also stream full series to --store")
                      ] = False,
    out: Annotated[Path, typer.Option("--out", "-o", help="summary NetCDF file")] = Path(
        "robi-sweep.nc"),
) -> None:
    """Run every combination of a parameter grid; write the summaries as NetCDF.

    Any model (--model); one dimension per parameter: the start (speed in m/s or omega0 in
    rad/s, lean0, steer0, their rates, rider_lean0 ...), rider_mass (kg) or a field of the
    bicycle by its dotted path (geometry.steer_axis_tilt).
    """
    from robi.integrate.result import to_netcdf
    from robi.study.sweep import sweep as run_sweep

    try:
        bike = _load_bicycle(bicycle)
        ds = run_sweep(bike, _grid(grid), t_end=t_end, scheduler=scheduler, store=store,
                       chunk_size=chunk_size, keep_series=series, progress=True,
                       model=model_kind)
    except (ValueError, OSError) as exc:
        _fail(exc)
    out.parent.mkdir(parents=True, exist_ok=True)
    to_netcdf(ds, out)
    a = ds.attrs
    typer.echo(f"{ds.time_to_fall.size} runs in {a['chunks']} chunks "
               f"({a['chunks_computed']} computed, {a['chunks_reused']} reused); wrote {out}")
