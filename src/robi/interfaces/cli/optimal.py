"""Optimal manoeuvres: ``optimal``.

Each rider's least-effort lane change or course ride, by direct collocation (robi.optimal).
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    AnyBicycleOpt,
    HipDampingOpt,
    HipStiffnessOpt,
    RidersOpt,
    SchedulerOpt,
    StudyRiderMassOpt,
    _fail,
    _load_bicycle,
    _num,
)
from robi.interfaces.cli.turns import _course, _values

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


@group.command()
def optimal(
    course_name: Annotated[str | None, typer.Option(
        "--course", "-c", help="a preset (lane-change, slalom, circle, figure-eight) or a "
        "course file (.toml), ridden within its corridor; default: the lane change of "
        "--offset in --duration")] = None,
    bicycle: AnyBicycleOpt = "Benchmark",
    speeds: Annotated[str, typer.Option(help="start speeds (m/s), comma-separated")] = "5",
    offset: Annotated[float, _num("the lane change's lateral offset (m, positive right)")
                      ] = 3.0,
    duration: Annotated[float, _num("the lane change's duration (s)")] = 4.0,
    riders: RidersOpt = "rigid",
    rider_mass: StudyRiderMassOpt = 0.0,
    rider_lean_stiffness: HipStiffnessOpt = 200.0,
    rider_lean_damping: HipDampingOpt = 20.0,
    nodes: Annotated[int | None, typer.Option(
        help="collocation nodes, 11 to 2001 (default: 101 for the lane change, one every "
        "0.2 s on a course)")] = None,
    scheduler: SchedulerOpt = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder (optimal.html, "
                                      "optimal.nc)")] = Path("optimal"),
) -> None:
    """Least-effort manoeuvres of the nonlinear Whipple bicycle, by direct collocation.

    For each rider and speed, the torques that do it with the least ∫ Σ T² dt (IPOPT through
    CasADi, Hermite-Simpson collocation on the compiled kernel's equations), replayed open
    loop through the simulator: the effort, the peak torques, whether it was solved; writes
    optimal.html and optimal.nc.
    """
    from robi.optimal.study import optimal_study, write_optimal_report

    v = _values("--speeds", speeds, 0.5, 30.0, "m/s", most=50)
    chosen = tuple(r.strip() for r in riders.split(",") if r.strip())
    try:
        track = _course(course_name) if course_name is not None else None
        bike = _load_bicycle(bicycle)
        ds = optimal_study(bike, v, course=track, riders=chosen, rider_mass=rider_mass,
                           stiffness=rider_lean_stiffness, damping=rider_lean_damping,
                           offset=offset, duration=duration, nodes=nodes,
                           scheduler=scheduler)
        report = write_optimal_report(ds, out)
    except (ValueError, ImportError) as exc:  # OptimalError is one; CasADi missing, the other
        _fail(exc)
    typer.echo(f"optimal {ds.attrs['manoeuvre']}")
    typer.echo(f"{'rider':>10} {'v m/s':>6} {'solved':>6} {'J N² m² s':>12} {'steer N m':>9} "
               f"{'hip N m':>8} {'replay':>9} {'iters':>5} {'s':>6}")
    for rider in ds.rider.values:
        for speed in ds.speed.values:
            c = ds.sel(rider=rider, speed=speed)
            typer.echo(f"{rider:>10} {speed:6.3g} {'yes' if c.feasible else 'no':>6} "
                       f"{float(c.cost):12.6g} {float(c.peak_steer_torque):9.4g} "
                       f"{float(c.peak_hip_torque):8.4g} {float(c.replay_error):9.2e} "
                       f"{int(c.iterations):5d} {float(c.solve_time):6.2f}")
    typer.echo(f"wrote {report} and {out / 'optimal.nc'}")
