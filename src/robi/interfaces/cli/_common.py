"""What the command groups share.

Option types, the bicycle and the controller the options name, output writing, and one-line
refusals (exit status 2).
"""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
import math
from pathlib import Path
from typing import Annotated

import typer

#: the fastest the eigenvalue analyses go (a bicycle's speeds, far from overflow)
MAX_SPEED = 1000.0


MAX_WHEEL_RATE = 10_000.0


def _check_top(option: str, value: float, top: float, what: str, unit: str) -> None:
    """Exit 2 unless an analysis' top value is finite, > 0 and at most ``top``."""
    if not (math.isfinite(value) and 0 < value <= top):
        _fail(ValueError(f"{option} = {value!r}: allowed: {what} > 0 and ≤ {top:g} {unit}"))


def _number(text: str) -> float:
    """Parse a number option; the message names the value (typer's own does not)."""
    try:
        value = float(text)
    except ValueError:
        raise typer.BadParameter(f"{text!r} is not a number; allowed: a number") from None
    return value


def _num(help_text: str, *names: str):
    return typer.Option(*names, help=help_text, parser=_number)


def _fail(exc: Exception) -> None:
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(2)


def _model(bicycle: str, rider_mass: float = 0.0, rider_yeadon: Path | None = None):
    from robi.arm.model import RobiModel

    return RobiModel(_bicycle(bicycle, rider_mass, rider_yeadon))


def _bicycle(bicycle: str, rider_mass: float = 0.0, rider_yeadon: Path | None = None):
    """The bicycle named on the command line, with the rider the options ask for."""
    from robi.bicycle import load

    bike = load(bicycle)
    if rider_mass < 0 or not math.isfinite(rider_mass):
        raise ValueError(f"--rider-mass = {rider_mass!r}: allowed: 0 (no rider) or a mass > 0 kg")
    if rider_yeadon is not None:
        bike = bike.with_rider(yeadon_measurements=str(rider_yeadon),
                               mass=rider_mass if rider_mass > 0 else None)
    elif rider_mass > 0:
        bike = bike.with_rider(mass=rider_mass)
    return bike


YeadonOpt = Annotated[Path | None, typer.Option(
    help="a Yeadon measurement file: the rider is that human, seated (mass: --rider-mass "
    "if given)")]


RiderOpt = Annotated[float, typer.Option(
    help="add a rigid rider of this mass (kg) on the saddle; 0: none", parser=_number)]


LeanStiffnessOpt = Annotated[float | None, typer.Option(
    help="the rider leans: upper body on a hip hinge of this stiffness (N m/rad, ≥ 0); needs "
    "a rider", parser=_number)]


LeanDampingOpt = Annotated[float | None, typer.Option(
    help="the hip hinge's damping (N m s/rad, ≥ 0); also makes the rider lean", parser=_number)]


ArmsOpt = Annotated[float | None, typer.Option(
    help="the leaning rider's arms: a spring of this stiffness (N/m) from each shoulder to its "
    "grip; needs the hip hinge", parser=_number)]


def _with_hinge(bike, stiffness: float | None, damping: float | None,
                arms: float | None = None):
    """The bicycle with its rider's upper body on a hip hinge, as the options ask."""
    if arms is not None:
        if stiffness is None and damping is None and not bike.has_rider_hinge:
            raise ValueError("--rider-arms: the arms tie a leaning rider's upper body to the "
                             "handlebar; give the hinge (--rider-lean-stiffness N_M_PER_RAD)")
        bike = _with_hinge(bike, stiffness, damping)
        hinge = bike.rider.hinge.model_dump(exclude_none=True)
        hinge["arms"] = {**hinge.get("arms", {}), "stiffness": arms}
        return bike.with_rider(**{**bike.rider.model_dump(exclude_none=True), "hinge": hinge})
    if stiffness is None and damping is None:
        return bike
    if bike.rider is None:
        raise ValueError("--rider-lean-stiffness/--rider-lean-damping: the bicycle has no rider "
                         "to lean; add one (--rider-mass KG or --rider-yeadon FILE)")
    hinge = bike.rider.hinge.model_dump(exclude_none=True) if bike.rider.hinge else {}
    hinge.update({k: v for k, v in (("stiffness", stiffness), ("damping", damping))
                  if v is not None})
    return bike.with_rider(**{**bike.rider.model_dump(exclude_none=True), "hinge": hinge})


BicycleOpt = Annotated[
    str, typer.Option("--bicycle", "-b", help="preset name (see 'robi presets') or TOML path")
]
#: where a study's cases run: here, or on a Dask cluster
SchedulerOpt = Annotated[str | None, typer.Option(
    help="'local' for a Dask cluster on this machine, or a Dask scheduler address (tcp://"
    "host:port); default: here, a process per core", show_default=False)]

#: a bicycle for any model: a preset, a TOML file or a measured bicycle of BicycleParameters
#: the riders of a course or optimal study, and the leaning ones' mass and hip (each
#: command its own defaults)
RidersOpt = Annotated[str, typer.Option(help="rigid, passive, active (steer and hip) and "
                                        "hands-free (hip alone), comma-separated")]
StudyRiderMassOpt = Annotated[float, _num("the rider's mass (kg); 0: the bicycle as it is "
                                          "(rigid only)")]
HipStiffnessOpt = Annotated[float, _num("a leaning rider's hip stiffness (N m/rad)")]
HipDampingOpt = Annotated[float, _num("a leaning rider's hip damping (N m s/rad)")]

AnyBicycleOpt = Annotated[str, typer.Option(
    "--bicycle", "-b", help="preset name (see 'robi presets'), TOML path or a measured bicycle "
    "(see 'robi whipple --list')")]


ControllerOpt = Annotated[str, typer.Option(
    "--controller", help="balance it: none, lqr, scheduled or pid (the torque inputs then act "
    "as disturbances)")]


DesignOpt = Annotated[float, typer.Option(help="LQR design speed (m/s); 0: the run's speed",
                                          parser=_number)]


GainOpt = Annotated[float, typer.Option(help="PID gain on lean (N m/rad, N m s/rad, "
                                        "N m/(rad s))", parser=_number)]


ActuatorOpt = Annotated[str, typer.Option(help="PID actuator: lean, steer or wheel (or "
                                          "rider_lean, a leaning rider's hip torque)")]


LqrActuatorsOpt = Annotated[str, typer.Option(
    help="LQR torques, comma-separated: lean, steer, rider_lean (empty: the model's default; "
    "'rider_lean' alone: hands-free, for a leaning rider)")]


LimitsOpt = Annotated[str, typer.Option(help="controller torque limits 'LEAN,STEER,WHEEL' (N m); "
                                        "empty: none")]


HoldOpt = Annotated[str, typer.Option(help="hold this speed (m/s) with the wheel torque; "
                                      "empty: no")]


def _controller(kind, model, speed, design_speed, kp, kd, ki, actuator, limits, hold,
                lqr_actuators: str = ""):
    """The controller the options name for ``model`` (None for 'none')."""
    from robi.control import KINDS, make_controller

    if kind not in KINDS:
        raise ValueError(f"--controller = {kind!r}: allowed: {', '.join(KINDS)}")
    if kind == "none":
        return None
    lim = None
    if limits.strip():
        try:
            lim = tuple(float(x) for x in limits.split(","))
        except ValueError:
            lim = ()
        n = len(model.actuators)
        if len(lim) not in (3, n) or not all(math.isfinite(x) and x > 0 for x in lim):
            raise ValueError(f"--limits = {limits!r}: allowed: three torques > 0 N m, "
                             "'LEAN,STEER,WHEEL'" + (" (or four, ',RIDER_LEAN')" if n == 4
                                                      else ""))
    held = None
    if hold.strip():
        try:
            held = float(hold)
        except ValueError:
            raise ValueError(f"--speed-hold = {hold!r}: allowed: a speed (m/s)") from None
    # the API's bounds: a design speed in (0, 50] m/s (0: the run's), actuators distinct
    if design_speed != 0 and not (math.isfinite(design_speed) and 0 < design_speed <= 50):
        raise ValueError(f"--design-speed = {design_speed!r}: allowed: 0 (the run's speed) or "
                         "a speed > 0 up to 50 m/s")
    chosen = tuple(a.strip() for a in lqr_actuators.split(","))
    if lqr_actuators.strip() and (not all(chosen) or len(set(chosen)) != len(chosen)):
        raise ValueError(f"--lqr-actuators = {lqr_actuators[:80]!r}: allowed: distinct ones of "
                         "lean, steer, rider_lean, comma-separated")
    return make_controller(kind, model, speed, design_speed or None, kp, kd, ki, actuator,
                           lim, held, actuators=tuple(a for a in chosen if a) or None)


def _kinds_text() -> str:
    from robi.models import kinds

    return ", ".join(kinds())


#: the model a command runs (:mod:`robi.models`)
ModelOpt = Annotated[str, typer.Option("--model", "-m", help="the model (robi.models): "
                                       f"{_kinds_text()}")]


def _load_bicycle(name: str, rider_mass: float = 0.0, rider_yeadon: Path | None = None):
    """A preset, a TOML file or a measured bicycle of BicycleParameters, with its rider."""
    from robi.bicycle import list_presets

    if name not in list_presets() and not name.endswith(".toml"):
        from robi.whipple.measured import measured_bicycle, measured_bicycles

        if name in measured_bicycles():
            if rider_mass or rider_yeadon is not None:
                raise ValueError(f"--bicycle = {name!r}: a measured bicycle's rider is part of "
                                 "its rear body; the rider options need a ROBI bicycle "
                                 "(preset or TOML)")
            return measured_bicycle(name)
    return _bicycle(name, rider_mass, rider_yeadon)


def _bar(total: int, desc: str, unit: str):
    """A tqdm progress bar on a terminal (stderr); quiet when the output is piped.

    Without tqdm's monitor thread, which every bar starts, shown or not: a second thread
    stops :func:`robi._parallel.fork_map` from forking (the work then shares one process).
    """
    from tqdm import tqdm

    tqdm.monitor_interval = 0
    return tqdm(total=total, desc=desc, unit=unit, disable=None, leave=False)


def _plotter(no_plot: bool, warm: str):
    """The figure's helper (a process that imports matplotlib meanwhile), unless no figure.

    ``warm`` is the kind of figure it will draw (:func:`robi.viz.plots.warm_up`).
    """
    from robi.interfaces.cli._plotter import take

    return take(not no_plot, warm)


def _write_run(ds, out: Path, png: Path | None, plotter, plot: str, **kwargs) -> list[Path]:
    """Write a run to ``out`` (.nc or .csv) and, unless ``png`` is None, its figure.

    The figure is ``robi.viz.plots.<plot>(ds, png, **kwargs)``, drawn by ``plotter``. Returns the
    paths written; a failure to write exits 2. A figure about to replace one already there is
    said (``-o run.csv`` after ``-o run.nc`` rewrites ``run.png``).
    """
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        if png is not None and png.exists():
            typer.echo(f"note: replacing {png}", err=True)
        if png is not None:
            plotter.start(plot, ds, png, **kwargs)  # drawn meanwhile in the helper
        if out.suffix == ".csv":
            ds.to_csv(out)
        else:
            ds.to_netcdf(out)
        written = [out]
        if png is not None:
            written.append(plotter.result())
    except OSError as exc:
        plotter.close()
        _fail(ValueError(f"cannot write output: {exc}"))
    finally:
        plotter.close()
    return written


def _torque_text(text: str) -> str | float:
    try:
        return float(text)
    except ValueError:
        return text


def _numbers(text: str) -> tuple[float, ...]:
    """Comma-separated numbers (blanks between commas passed over); () if one is not one."""
    try:
        return tuple(float(s) for s in text.split(",") if s.strip())
    except ValueError:
        return ()


def _speeds(name: str, text: str, what: str = "wheel rates > 0 rad/s") -> tuple[float, ...]:
    values = _numbers(text)
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        _fail(ValueError(f"{name} = {text!r}: allowed: comma-separated {what}"))
    return values


def _benchmark_params(bicycle: str):
    """Benchmark parameters of a measured bicycle or of a ROBI bicycle (preset or TOML)."""
    from robi.whipple.convert import benchmark_from_bicycle
    from robi.whipple.measured import measured_bicycles, measured_parameters

    try:
        if bicycle in measured_bicycles():
            return measured_parameters(bicycle)[0]
        return benchmark_from_bicycle(_bicycle(bicycle)).parameters
    except ValueError as exc:
        raise ValueError(f"{exc}; measured bicycles: {', '.join(measured_bicycles())}") from None
