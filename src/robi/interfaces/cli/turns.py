"""Steady turns and courses: ``turn`` and ``course``.

The turns over speeds and leans (the steer-torque map) and the hands-free circles.
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
import math
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    AnyBicycleOpt,
    HipDampingOpt,
    HipStiffnessOpt,
    LeanDampingOpt,
    LeanStiffnessOpt,
    ModelOpt,
    RiderOpt,
    RidersOpt,
    SchedulerOpt,
    StudyRiderMassOpt,
    _fail,
    _load_bicycle,
    _num,
    _number,
    _numbers,
    _with_hinge,
)

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


def _values(name: str, text: str, lo: float, hi: float, unit: str, most: int = 500
            ) -> tuple[float, ...]:
    """Comma-separated numbers in [lo, hi], at most ``most`` of them."""
    values = _numbers(text)
    if not (0 < len(values) <= most and all(math.isfinite(v) and lo <= v <= hi
                                            for v in values)):
        _fail(ValueError(f"{name} = {text[:100]!r}: allowed: 1 to {most} comma-separated "
                         f"values from {lo:g} to {hi:g} {unit}"))
    return values


@group.command()
def turn(
    model_kind: ModelOpt = "whipple",
    bicycle: AnyBicycleOpt = "Benchmark",
    rider_mass: RiderOpt = 0.0,
    rider_lean_stiffness: LeanStiffnessOpt = None,
    rider_lean_damping: LeanDampingOpt = None,
    speeds: Annotated[str, typer.Option(help="forward speeds of the rear contact (m/s), "
                                        "comma-separated, increasing")] = "2,4,6,8",
    leans: Annotated[str, typer.Option(help="leans of the rear frame (rad, positive right), "
                                       "comma-separated")] = "0.05,0.1,0.2,0.3",
    rider_lean: Annotated[float | None, typer.Option(
        help="a leaning rider's lean on the frame (rad), held by the hip; default: passive",
        parser=_number)] = None,
    rider_into: Annotated[float | None, typer.Option(
        help="or the rider leaning into each turn by this much (rad; negative: out of it)",
        parser=_number)] = None,
    hands_free: Annotated[bool, typer.Option(
        "--hands-free", help="also follow the hands-free circles (no steer torque) from "
        "straight running, with their folds")] = False,
    lean_max: Annotated[float, _num("the hands-free branch's largest lean (rad)")] = 0.6,
    out: Annotated[Path, typer.Option("--out", "-o", help="NetCDF file of the turns (and the "
                                      "branch); the report beside it (.html)")] = Path(
        "robi-turns.nc"),
) -> None:
    """Steady turns of a rolling model: steer, steer torque, radius and stability.

    Each speed and lean solved from the nonlinear equations (robi.study.turns): the steer
    and steer torque that hold it, the rear contact's radius, the yaw rate, a passive rider's
    lean or the hip torque, the largest real part of the eigenvalues about the turn; the
    speed where the steer torque reverses, for each lean. With --hands-free, the circles that
    need no steer torque, from straight running, and the circles of each lean on them.
    """
    import numpy as np

    from robi.integrate.result import to_netcdf
    from robi.models import model_of
    from robi.study.turns import (
        TurnError,
        branch_dataset,
        hands_free_branch,
        turn_map,
        write_turn_report,
    )

    v = _values("--speeds", speeds, 1e-3, 100.0, "m/s")
    phi = _values("--leans", leans, -1.4, 1.4, "rad")
    try:
        bike = _with_hinge(_load_bicycle(bicycle, rider_mass), rider_lean_stiffness,
                           rider_lean_damping)
        model = model_of(bike, model_kind)
        ds = turn_map(model, v, phi, rider_lean=rider_lean, into_turn=rider_into)
        branch = hands_free_branch(model, lean_max=lean_max) if hands_free else None
    except ValueError as exc:  # TurnError is one: the model cannot turn, a bad value
        _fail(exc)
    rider = bool(np.isfinite(ds.rider_lean).any())
    typer.echo(f"{'v m/s':>6} {'lean':>6} {'steer':>9} {'torque N m':>11} {'radius m':>9} "
               f"{'max Re λ':>9}" + (f" {'rider lean':>10} {'hip N m':>9}" if rider else ""))
    for i, speed in enumerate(ds.speed.values):
        for j, lean in enumerate(ds.lean.values):
            row = ds.isel(speed=i, lean=j)
            typer.echo(f"{speed:6.3g} {lean:6.3g} {float(row.steer):9.5f} "
                       f"{float(row.steer_torque):11.5f} {float(row.radius):9.4g} "
                       f"{float(row.growth_rate):9.4f}" + (
                           f" {float(row.rider_lean):10.5f} {float(row.hip_torque):9.4f}"
                           if rider else ""))
    for lean, vr in zip(ds.lean.values, ds.reversal_speed.values, strict=True):
        said = (f"reverses at {vr:.6g} m/s" if math.isfinite(vr) else
                "does not reverse between these speeds")
        typer.echo(f"lean {lean:g} rad: the steer torque {said}")
    if ds.attrs["failed"]:
        typer.echo(f"{ds.attrs['failed']} of the turns have no solution (NaN in the file)")
    if branch is not None:
        import xarray as xr

        typer.echo(f"hands-free circles leave straight running at {branch.start_speed:.6g} m/s"
                   f"; {branch.lean.size} points, folds at lean "
                   f"{', '.join(f'{branch.lean[k]:.4g}' for k in branch.folds) or 'none'} "
                   f"rad; {branch.stopped}")
        for lean in phi:
            try:
                circles = branch.turns_at(model, lean)
            except TurnError:
                circles = []
            said = ", ".join(f"{c.speed:.5g} m/s (steer {c.steer:.4g} rad, radius "
                             f"{c.radius:.4g} m)" for c in circles) or "none on this branch"
            typer.echo(f"hands-free at lean {lean:g} rad: {said}")
        ds = xr.merge([ds, branch_dataset(branch)], combine_attrs="drop_conflicts")
    out.parent.mkdir(parents=True, exist_ok=True)
    to_netcdf(ds, out)
    report = write_turn_report(ds, out.with_suffix(".html"))
    typer.echo(f"wrote {out} and {report}")


def _course(name: str):
    from robi.course import Course, list_presets, preset

    if name in list_presets():
        return preset(name)
    path = Path(name)
    if path.suffix != ".toml" or not path.is_file():
        raise ValueError(f"--course = {name[:100]!r}: allowed: {', '.join(list_presets())} "
                         "or a course file (.toml)")
    return Course.from_toml(path.read_text(encoding="utf-8"), source=str(path))


@group.command()
def course(
    course_name: Annotated[str, typer.Option("--course", "-c", help="a preset (lane-change, "
                                             "slalom, circle, figure-eight) or a course file "
                                             "(.toml)")] = "lane-change",
    model_kind: ModelOpt = "whipple",
    bicycle: AnyBicycleOpt = "Benchmark",
    speeds: Annotated[str, typer.Option(help="speeds held (m/s), comma-separated")] = "3,5,7",
    riders: RidersOpt = "rigid",
    rider_mass: StudyRiderMassOpt = 0.0,
    rider_lean_stiffness: HipStiffnessOpt = 400.0,
    rider_lean_damping: HipDampingOpt = 20.0,
    scheduler: SchedulerOpt = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder (course.html, "
                                      "course.nc)")] = Path("course"),
) -> None:
    """Ride a course under the path-following controller on the nonlinear model.

    For each rider and speed: whether it finished, the lateral and heading errors (RMS,
    largest) and the peak torques (robi.study.courses); writes course.html and course.nc.
    """
    from robi.study.courses import run_course_study, write_course_report

    v = _values("--speeds", speeds, 0.5, 30.0, "m/s", most=200)
    chosen = tuple(r.strip() for r in riders.split(",") if r.strip())
    try:
        track = _course(course_name)
        bike = _load_bicycle(bicycle)
        typer.echo(f"{track.name}: {track.description}")
        ds = run_course_study(bike, track, v, riders=chosen, model=model_kind,
                              rider_mass=rider_mass, stiffness=rider_lean_stiffness,
                              damping=rider_lean_damping, scheduler=scheduler)
        report = write_course_report(ds, out)
    except ValueError as exc:  # CourseError is one
        _fail(exc)
    typer.echo(f"{'rider':>10} {'v m/s':>6} {'finished':>8} {'lat rms m':>9} {'lat max m':>9} "
               f"{'steer N m':>9} {'hip N m':>8}")
    for rider in ds.rider.values:
        for speed in ds.speed.values:
            c = ds.sel(rider=rider, speed=speed)
            typer.echo(f"{rider:>10} {speed:6.3g} {'yes' if c.finished else 'no':>8} "
                       f"{float(c.lateral_rms):9.4f} {float(c.lateral_max):9.4f} "
                       f"{float(c.peak_steer_torque):9.3f} {float(c.peak_hip_torque):8.3f}")
    typer.echo(f"wrote {report} and {out / 'course.nc'}")
