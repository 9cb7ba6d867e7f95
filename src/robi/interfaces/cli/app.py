"""The ``robi`` command line. Bad input exits with status 2 and a one-paragraph message."""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each (40-60 ms of every start-up).
import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer

# Plain click help, not rich's panels: rich and markdown-it cost ~0.2 s of every start-up
app = typer.Typer(
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    no_args_is_help=True,
    help="ROBI: bicycle dynamics as a 3-link Lagrange–Euler robot arm. SI units, radians.",
)


def _show_version(value: bool) -> None:
    if value:
        from robi._version import __version__

        typer.echo(f"robi {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(version: Annotated[bool, typer.Option(
        "--version", help="print the version and exit", callback=_show_version,
        is_eager=True)] = False) -> None:
    """ROBI: bicycle dynamics as a 3-link Lagrange–Euler robot arm. SI units, radians."""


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
    chosen = tuple(a.strip() for a in lqr_actuators.split(",") if a.strip()) or None
    return make_controller(kind, model, speed, design_speed or None, kp, kd, ki, actuator,
                           lim, held, actuators=chosen)


def _kinds_text() -> str:
    from robi.models import kinds

    return ", ".join(kinds())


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


@app.command()
def simulate(
    model_kind: Annotated[str, typer.Option("--model", "-m", help="the model (robi.models): "
                                            f"{_kinds_text()}")] = "robi",
    bicycle: Annotated[str, typer.Option("--bicycle", "-b", help="preset name (see 'robi "
                                         "presets'), TOML path or a measured bicycle (see "
                                         "'robi whipple --list')")] = "thesis-2006",
    rider_mass: RiderOpt = 0.0,
    rider_yeadon: YeadonOpt = None,
    t_end: Annotated[float, _num("end time (s)")] = 10.0,
    speed: Annotated[float | None, typer.Option(help="initial forward speed (m/s); default: "
                                                "the model's start", parser=_number)] = None,
    omega0: Annotated[float | None, typer.Option(help="or the initial rate of the wheel the "
                                                 "model senses (rad/s; ROBI: the front wheel, "
                                                 "as the thesis starts it)",
                                                 parser=_number)] = None,
    lean0: Annotated[float, _num("initial lean, positive right (rad)")] = 0.0,
    steer0: Annotated[float, _num("initial steer, positive right (rad)")] = 0.0,
    lean_rate0: Annotated[float, _num("initial lean rate (rad/s)")] = 0.0,
    steer_rate0: Annotated[float, _num("initial steer rate (rad/s)")] = 0.0,
    lean_torque: Annotated[str, typer.Option(help="lean torque input (N m), see below")] = "0",
    steer_torque: Annotated[str, typer.Option(help="steer torque input (N m)")] = "0",
    wheel_torque: Annotated[str, typer.Option(help="wheel torque input (N m; positive speeds "
                                              "up)")] = "0",
    rider_lean_stiffness: LeanStiffnessOpt = None,
    rider_lean_damping: LeanDampingOpt = None,
    rider_arms: ArmsOpt = None,
    rider_lean_torque: Annotated[str, typer.Option(
        help="a leaning rider's hip torque input (N m), upper body to rear frame")] = "0",
    rider_lean0: Annotated[float, _num("a leaning rider's initial lean (rad)")] = 0.0,
    method: Annotated[str | None, typer.Option(
        help="RK45, RK23, DOP853 (compiled), Radau, LSODA or BDF (SciPy); default: the "
        "model's")] = None,
    rtol: Annotated[float | None, typer.Option(help="relative tolerance; default: the "
                                               "model's", parser=_number)] = None,
    atol: Annotated[float | None, typer.Option(help="absolute tolerance; default: the "
                                               "model's", parser=_number)] = None,
    fall_angle: Annotated[float | None, typer.Option(
        help="stop when |lean| reaches this (rad); default: the model's", parser=_number)] = None,
    output_dt: Annotated[float, _num("output sample interval (s)")] = 0.01,
    engine: Annotated[str, typer.Option(help="auto, compiled, scipy or reference")] = "auto",
    out: Annotated[Path, typer.Option("--out", "-o", help="output .nc or .csv file")] = Path(
        "robi-run.nc"
    ),
    png: Annotated[Path | None, typer.Option(help="figure (default: beside --out)")] = None,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="write no figure")] = False,
    controller: ControllerOpt = "none",
    design_speed: DesignOpt = 0.0,
    kp: GainOpt = 0.0,
    kd: GainOpt = 0.0,
    ki: GainOpt = 0.0,
    actuator: ActuatorOpt = "lean",
    limits: LimitsOpt = "",
    speed_hold: HoldOpt = "",
    lqr_actuators: LqrActuatorsOpt = "",
) -> None:
    """Simulate one run of any model; write NetCDF (.nc) or CSV (.csv) and its figure (PNG).

    The start is a speed (--speed, m/s) or a wheel rate (--omega0, rad/s), by default the
    model's own (ROBI: ω0 = 40 rad/s; the others: 5 m/s); the solver's defaults are the
    model's too. A torque input is a number, 'const:V', 'step:time=T,value=V[,initial=V0]',
    'ramp:start=T,slope=S[,end=T1]', 'sine:amplitude=A,frequency=HZ[,phase=RAD,offset=V]',
    'pulse:amplitude=A,period=P,width=W[,start=T]', 'table:T0=V0;T1=V1;...' or an expression of
    t, lean, steer, wheel, lean_rate, steer_rate, wheel_rate, e.g. '-30*lean - 5*lean_rate'
    (and rider_lean, rider_lean_rate for a leaning rider).
    """
    _simulate(model_kind, bicycle, rider_mass, rider_yeadon, rider_lean_stiffness,
              rider_lean_damping, rider_arms, t_end, speed, omega0,
              (lean0, steer0, lean_rate0, steer_rate0, rider_lean0),
              {"lean": lean_torque, "steer": steer_torque, "wheel": wheel_torque,
               "rider_lean": rider_lean_torque},
              {"method": method, "rtol": rtol, "atol": atol}, fall_angle, output_dt, engine,
              out, png, no_plot,
              (controller, design_speed, kp, kd, ki, actuator, limits, speed_hold,
               lqr_actuators))


def _simulate(kind, bicycle, rider_mass, rider_yeadon, stiffness, damping, arms, t_end, speed,
              omega0, start, torque_text, solver, fall_angle, output_dt, engine, out, png,
              no_plot, ctrl_options, title=None, build=None) -> None:
    """Run ``robi simulate`` (and its alias): any registered model, through the registry.

    ``build()``, if given, makes the model instead of the registry's factory (the alias
    ``whipple-run``'s measured parameters).
    """
    from robi.models import entry

    if out.suffix not in (".nc", ".csv"):
        _fail(ValueError(f"--out = {str(out)!r}: allowed: a file name ending in .nc or .csv"))
    try:
        chosen = entry(kind)
    except ValueError as exc:
        _fail(ValueError(f"--{exc}"))
    # first: it imports matplotlib and prepares the figure while this process simulates
    plotter = _plotter(no_plot, chosen.figure)
    from robi.simulation import simulate as run_model
    from robi.simulation import speed_of

    try:
        model = build() if build is not None else chosen.build(_with_hinge(
            _load_bicycle(bicycle, rider_mass, rider_yeadon), stiffness, damping, arms))
        if speed is not None and omega0 is not None:
            raise ValueError(f"--speed = {speed!r} and --omega0 = {omega0!r}: allowed: one of "
                             "them (a speed in m/s, or a wheel rate in rad/s)")
        if speed is None:
            given = omega0 if omega0 is not None else chosen.start.default
            as_rate = omega0 is not None or chosen.start.units == "rad/s"
            speed = speed_of(model, given) if as_rate else given
        leaning = "rider_lean" in model.actuators
        torques = {k: _torque_text(v) for k, v in torque_text.items()
                   if k != "rider_lean" or leaning}
        lean0, steer0, lean_rate0, steer_rate0, rider_lean0 = start
        if not leaning and (torque_text["rider_lean"].strip() not in ("0", "0.0")
                            or rider_lean0):
            raise ValueError("--rider-lean-torque/--rider-lean0: the rider does not lean; give "
                             "it a hip hinge (--rider-lean-stiffness N_M_PER_RAD)")
        ctrl = _controller(ctrl_options[0], model, speed, *ctrl_options[1:8],
                           lqr_actuators=ctrl_options[8])
        settings = {**chosen.run_defaults, **{k: v for k, v in solver.items() if v is not None}}
        ds = run_model(model, t_end, speed, lean0, steer0, lean_rate0, steer_rate0,
                       torques=torques, controller=ctrl, fall_angle=fall_angle,
                       output_dt=output_dt, engine=engine,
                       start={"rider_lean": rider_lean0} if leaning else None, **settings)
        if omega0 is not None:
            ds.attrs["omega0"] = float(omega0)
    except ValueError as exc:
        plotter.close()
        _fail(exc)
    written = _write_run(ds, out, None if no_plot else (png or out.with_suffix(".png")),
                         plotter, "plot_model_run", title=title)
    a = ds.attrs
    fell = f", fell at t = {a['t_event']:.4f} s" if a["status"] == 1 else ""
    time = ds["time"]
    typer.echo(f"{a['message']} ({len(time)} samples to t = {float(time[-1]):.4f} s{fell}; "
               f"final lean {float(ds['lean'][-1]):.4g} rad, speed "
               f"{float(ds['speed'][-1]):.4g} m/s)")
    typer.echo("wrote " + ", ".join(str(p) for p in written))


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


@app.command()
def model(bicycle: BicycleOpt = "thesis-2006") -> None:
    """Print the DH table, link masses, COMs, inertias, and D and c at upright."""
    try:
        typer.echo(_model(bicycle).describe())
    except ValueError as exc:
        _fail(exc)


@app.command()
def presets() -> None:
    """List the bicycles that ship with ROBI."""
    from robi.bicycle import list_presets, load

    for name in list_presets():
        typer.echo(f"{name:<16} {load(name).description}")


@app.command()
def schema() -> None:
    """Print the JSON Schema of a bicycle description."""
    from robi.bicycle import bicycle_json_schema

    typer.echo(json.dumps(bicycle_json_schema(), indent=2, ensure_ascii=False))


@app.command()
def demo(
    bicycle: BicycleOpt = "thesis-2006",
    omega0: Annotated[str, typer.Option(help="comma-separated wheel rates (rad/s)")] = (
        "10,20,40,60"),
    t_end: Annotated[float, _num("end time (s)")] = 15.0,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path("out"),
) -> None:
    """Simulate a bicycle from upright at a few speeds; write NetCDF runs and figures."""
    from robi.arm.simulate import simulate
    from robi.viz.plots import plot_run, plot_runs

    try:
        speeds = [float(s) for s in omega0.split(",") if s.strip()]
    except ValueError:
        _fail(ValueError(f"--omega0 = {omega0!r}: allowed: comma-separated numbers (rad/s)"))
    try:
        model = _model(bicycle)
        runs = [simulate(model, t_end, w, method="DOP853", rtol=1e-9, atol=1e-9) for w in speeds]
    except ValueError as exc:
        _fail(exc)
    out.mkdir(parents=True, exist_ok=True)
    for w, ds in zip(speeds, runs, strict=True):
        stem = out / f"{model.bicycle.name}-omega{w:g}"
        ds.to_netcdf(stem.with_suffix(".nc"))
        plot_run(ds, stem.with_suffix(".png"))
        a = ds.attrs
        fall = f"falls at {a['t_event']:.3f} s" if a["status"] == 1 else "still up"
        e = ds.total_energy
        typer.echo(f"ω0 = {w:6g} rad/s ({model.wheel_radius * w:6.2f} m/s): {fall}; "
                   f"energy drift {abs(e - e[0]).max():.2e} J")
    overview = plot_runs(runs, out / f"{model.bicycle.name}-speeds.png",
                         title=f"{model.bicycle.name}: from upright at several wheel rates")
    from robi.viz.plots import draw_bicycle

    drawing = draw_bicycle(model.bicycle, out / f"{model.bicycle.name}-bicycle.png")
    typer.echo(f"wrote {len(runs)} runs and figures to {out}/ (overview: {overview}; "
               f"drawing: {drawing})")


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


@app.command()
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


@app.command()
def compare(
    bicycle: BicycleOpt = "robi-components",
    rider_mass: RiderOpt = 0.0,
    v_max: Annotated[float, _num("highest forward speed (m/s)")] = 10.0,
    points: Annotated[int, typer.Option(help="number of speeds", min=2, max=100_000)] = 400,
    out: Annotated[Path, typer.Option("--out", "-o", help="output stem (.png, .csv)")] = Path(
        "robi-compare"),
) -> None:
    """Eigenvalues against speed of ROBI and the Whipple bicycle on the same bicycle."""
    import numpy as np

    from robi.study.compare import compare as run_compare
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
    a = ds.attrs
    typer.echo(f"Whipple: self-stable from the weave speed {a['weave_speed']:.4f} m/s to the "
               f"capsize speed {a['capsize_speed']:.4f} m/s (rear wheel: {a['rear_wheel']}; "
               f"dropped off-mid-plane terms up to {a['dropped_com_y_m']:.4f} m and "
               f"{a['dropped_products_kg_m2']:.4f} kg m²).")
    robi_max = ds.robi_real.max("mode")
    typer.echo(f"ROBI: never stable; its largest real part stays between "
               f"{float(robi_max.min()):.4f} and {float(robi_max.max()):.4f} 1/s.")
    typer.echo(a["explanation"])
    typer.echo(f"wrote {out.with_suffix('.csv')}, {png}")


def _speeds(name: str, text: str, what: str = "wheel rates > 0 rad/s") -> tuple[float, ...]:
    try:
        values = tuple(float(s) for s in text.split(",") if s.strip())
    except ValueError:
        values = ()
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        _fail(ValueError(f"{name} = {text!r}: allowed: comma-separated {what}"))
    return values


@app.command()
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


@app.command("rider-study")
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
    scheduler: Annotated[str | None, typer.Option(
        help="'local' for a Dask cluster on this machine, or a Dask scheduler address")] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder")] = Path(
        "rider-study"),
) -> None:
    """The rider-effect study: a rigid rider against one whose upper body leans.

    ROBI's onset of oscillation and times to fall, and the Whipple bicycle's self-stable speed
    range, against the hip's stiffness and damping, the rider's mass and height; writes
    rider-study.html and rider-study.nc.
    """
    from robi.study.rider import RiderStudyOptions, run_rider_study, write_rider_report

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
    for line in _rider_findings(res):
        typer.echo(line)
    typer.echo(f"wrote {report} and {out / 'rider-study.nc'}")


def _values(name: str, text: str) -> tuple[float, ...]:
    """Comma-separated numbers ≥ 0 (a damping may be zero)."""
    try:
        values = tuple(float(s) for s in text.split(",") if s.strip())
    except ValueError:
        values = ()
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        _fail(ValueError(f"{name} = {text!r}: allowed: comma-separated values ≥ 0"))
    return values


def _rider_findings(res) -> list[str]:
    """One line per rider: ROBI's onset of oscillation and the Whipple self-stable range."""
    import numpy as np

    out = []
    for mi, m in enumerate(res.rider_mass.values):
        for hi, _ in enumerate(res.rider_height.values):
            passive = res.onset_passive[mi, hi].values
            finite = passive[np.isfinite(passive)]
            span = f"{finite.min():g}–{finite.max():g}" if finite.size else "none"
            lo = float(res.whipple_stable_low_rigid[mi, hi])
            hi_ = float(res.whipple_stable_high_rigid[mi, hi])
            stable = np.isfinite(res.whipple_stable_low_passive[mi, hi].values)
            out.append(f"rider {m:g} kg: onset of oscillation {float(res.onset_rigid[mi, hi]):g}"
                       f" rad/s rigid, {span} rad/s passive; Whipple self-stable {lo:.3g}–"
                       f"{hi_:.3g} m/s rigid, passive self-stable somewhere for "
                       f"{int(stable.sum())} of {stable.size} hinges")
    return out


@app.command()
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


@app.command("whipple-run")
def whipple_run(
    bicycle: Annotated[str, typer.Option("--bicycle", "-b", help="a measured bicycle (see "
                                         "'robi whipple --list') or a ROBI bicycle")] = (
        "Benchmark"),
    t_end: Annotated[float, _num("end time (s)")] = 10.0,
    speed: Annotated[float, _num("initial forward speed (m/s)")] = 5.0,
    roll0: Annotated[float, _num("initial roll (lean) angle, positive right (rad)")] = 0.05,
    steer0: Annotated[float, _num("initial steer angle, positive right (rad)")] = 0.0,
    roll_rate0: Annotated[float, _num("initial roll rate (rad/s)")] = 0.0,
    steer_rate0: Annotated[float, _num("initial steer rate (rad/s)")] = 0.0,
    roll_torque: Annotated[str, typer.Option(help="roll torque input (N m)")] = "0",
    steer_torque: Annotated[str, typer.Option(help="steer torque input (N m)")] = "0",
    drive_torque: Annotated[str, typer.Option(
        help="rear wheel drive torque input (N m; positive speeds up)")] = "0",
    rider_mass: RiderOpt = 0.0,
    rider_yeadon: YeadonOpt = None,
    rider_lean_stiffness: LeanStiffnessOpt = None,
    rider_lean_damping: LeanDampingOpt = None,
    rider_arms: ArmsOpt = None,
    rider_lean_torque: Annotated[str, typer.Option(
        help="a leaning rider's hip torque on the upper body (N m; positive leans it "
        "right)")] = "0",
    rider_lean0: Annotated[float, _num("a leaning rider's initial lean (rad)")] = 0.0,
    method: Annotated[str, typer.Option(help="RK45, RK23 or DOP853")] = "DOP853",
    rtol: Annotated[float, _num("relative tolerance")] = 1e-9,
    atol: Annotated[float, _num("absolute tolerance")] = 1e-9,
    fall_angle: Annotated[float, _num("stop when |roll| reaches this (rad)")] = 1.0,
    steer_limit: Annotated[float, _num("stop when |steer| reaches this (rad)")] = 1.4,
    output_dt: Annotated[float, _num("output sample interval (s)")] = 0.01,
    out: Annotated[Path, typer.Option("--out", "-o", help="output .nc or .csv file")] = Path(
        "robi-whipple-run.nc"),
    png: Annotated[Path | None, typer.Option(help="figure (default: beside --out)")] = None,
    no_plot: Annotated[bool, typer.Option("--no-plot", help="write no figure")] = False,
    controller: ControllerOpt = "none",
    design_speed: DesignOpt = 0.0,
    kp: GainOpt = 0.0,
    kd: GainOpt = 0.0,
    ki: GainOpt = 0.0,
    actuator: ActuatorOpt = "steer",
    limits: LimitsOpt = "",
    speed_hold: HoldOpt = "",
    lqr_actuators: LqrActuatorsOpt = "",
) -> None:
    """Deprecated: 'robi simulate --model whipple' (this alias goes in the next release).

    The nonlinear Whipple bicycle (rolling wheels); writes .nc or .csv and a PNG. Its options
    are the old words for 'robi simulate''s: --roll0 is --lean0, --roll-rate0 --lean-rate0,
    --roll-torque --lean-torque, --drive-torque --wheel-torque; a measured bicycle whose
    inertia is not a body's (see 'robi whipple --list') runs here only, from its parameters.
    """
    typer.echo("note: 'robi whipple-run' is deprecated and goes in the next release; use "
               "'robi simulate --model whipple' (--lean0, --lean-rate0, --lean-torque, "
               "--wheel-torque)", err=True)

    def build():
        from robi.whipple.model import WhippleModel

        rider = (rider_mass, rider_yeadon, rider_lean_stiffness, rider_lean_damping, rider_arms)
        if rider == (0.0, None, None, None, None):
            return WhippleModel(_benchmark_params(bicycle), steer_limit=steer_limit)
        model = WhippleModel.from_bicycle(_with_hinge(
            _load_bicycle(bicycle, rider_mass, rider_yeadon), rider_lean_stiffness,
            rider_lean_damping, rider_arms))
        return WhippleModel(model.params, bicycle=model.bicycle, steer_limit=steer_limit,
                            rider=model.rider)

    _simulate("whipple", bicycle, rider_mass, rider_yeadon, rider_lean_stiffness,
              rider_lean_damping, rider_arms, t_end, speed, None,
              (roll0, steer0, roll_rate0, steer_rate0, rider_lean0),
              {"lean": roll_torque, "steer": steer_torque, "wheel": drive_torque,
               "rider_lean": rider_lean_torque},
              {"method": method, "rtol": rtol, "atol": atol}, fall_angle, output_dt, "auto",
              out, png, no_plot,
              (controller, design_speed, kp, kd, ki, actuator, limits, speed_hold,
               lqr_actuators), title=f"Whipple bicycle {bicycle}", build=build)


@app.command()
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
            res = run_control_study(bike, opt, progress=bar.update)
        report = write_control_report(res, out, bike, opt)
    except ValueError as exc:
        _fail(exc)
    except OSError as exc:
        _fail(ValueError(f"cannot write output: {exc}"))
    typer.echo(f"wrote {report} and {out / 'control.nc'}")


@app.command("hands-free")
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
            res = run_hands_free_study(bike, opt, progress=bar.update)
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


@app.command()
def serve(
    host: Annotated[str, typer.Option(help="address to bind (loopback by default)")] = (
        "127.0.0.1"),
    port: Annotated[int, typer.Option(help="TCP port", min=1, max=65535)] = 8000,
    data_dir: Annotated[Path, typer.Option(help="where runs are kept (SQLite index + NetCDF)")] = (
        Path("robi-data")),
    workers: Annotated[int, typer.Option(help="simulation threads (0: one per core, ≥ 2)",
                                         min=0, max=64)] = 0,
    allow_host: Annotated[list[str] | None, typer.Option(
        help="also answer requests for this host name (repeat; '*': any). Loopback names, "
        "and --host itself, are always answered")] = None,
) -> None:
    """The web GUI and its JSON API (OpenAPI at /docs), at http://HOST:PORT/.

    Only requests whose Host header names this server are answered (a page elsewhere that
    rebinds its name to 127.0.0.1 is refused).
    """
    try:
        import uvicorn

        from robi.interfaces.web.app import LOOPBACK_HOSTS, STATIC, create_app
    except ImportError as exc:
        _fail(ValueError(f"robi serve needs the web extra ({exc.name} is missing): "
                         "pip install 'robi[web]'"))

    import sqlite3

    hosts = [*LOOPBACK_HOSTS, host, *(allow_host or [])]
    for name in hosts:
        if len(name) > 253 or not name or any(c.isspace() for c in name):
            _fail(ValueError(f"--allow-host = {name[:60]!r}: allowed: a host name, an address "
                             "or '*'"))
    try:
        app_ = create_app(data_dir, workers or None, warm_up=True, allowed_hosts=hosts)
    except (OSError, sqlite3.Error) as exc:
        _fail(ValueError(f"--data-dir = {str(data_dir)!r}: cannot be used: {exc}"))
    problem = app_.state.store.problem
    for line in app_.state.store.repairs:
        typer.echo(f"note: {line}", err=True)
    if problem:
        typer.echo(f"warning: {problem}", err=True)
    if not (STATIC / "index.html").exists():
        typer.echo("note: the front end is not built (make run builds it); serving the API only",
                   err=True)
    typer.echo(f"ROBI at http://{host}:{port}/ (runs in {data_dir})")
    uvicorn.run(app_, host=host, port=port, log_level="warning")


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


@app.command()
def sweep(
    grid: Annotated[list[str], typer.Option(help="a swept parameter, e.g. omega0=10:100:10 or "
                                                 "rider_mass=0,50.5 (repeat the option)")],
    bicycle: BicycleOpt = "thesis-2006",
    t_end: Annotated[float, _num("end time of each run (s)")] = 10.0,
    scheduler: Annotated[str | None, typer.Option(
        help="'local' for a Dask cluster on this machine, or a Dask scheduler address")] = None,
    store: Annotated[Path | None, typer.Option(help="folder for finished chunks (resume)")] = None,
    chunk_size: Annotated[int, typer.Option(help="runs per task", min=1)] = 256,
    series: Annotated[bool, typer.Option("--series", help="also stream full series to --store")
                      ] = False,
    out: Annotated[Path, typer.Option("--out", "-o", help="summary NetCDF file")] = Path(
        "robi-sweep.nc"),
) -> None:
    """Run every combination of a parameter grid; write the summaries as NetCDF.

    One dimension per parameter.
    """
    from robi.integrate.result import to_netcdf
    from robi.study.sweep import sweep as run_sweep

    try:
        bike = _bicycle(bicycle)
        ds = run_sweep(bike, _grid(grid), t_end=t_end, scheduler=scheduler, store=store,
                       chunk_size=chunk_size, keep_series=series, progress=True)
    except (ValueError, OSError) as exc:
        _fail(exc)
    out.parent.mkdir(parents=True, exist_ok=True)
    to_netcdf(ds, out)
    a = ds.attrs
    typer.echo(f"{ds.time_to_fall.size} runs in {a['chunks']} chunks "
               f"({a['chunks_computed']} computed, {a['chunks_reused']} reused); wrote {out}")


bicycle_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                          help="Look at and write bicycle files.")
app.add_typer(bicycle_app, name="bicycle")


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


def _warn(message, category, filename, lineno, file=None, line=None) -> None:
    """Show a library warning as one line (no source path)."""
    print(f"warning: {message}", file=sys.stderr)


def main() -> None:
    """Entry point of the ``robi`` script."""
    import warnings

    warnings.showwarning = _warn
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover
        sys.exit(130)
    except OSError as exc:  # an output path that cannot be written is bad input too
        print(f"error: cannot write {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
