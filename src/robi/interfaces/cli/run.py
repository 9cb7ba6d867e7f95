"""Runs: ``simulate`` (any registered model), ``whipple-run`` (its alias) and ``demo``."""

# No ``from __future__ import annotations`` here: typer reads every option's annotation, and
# string annotations cost it an eval and a compile each.
from pathlib import Path
from typing import Annotated

import typer

from robi.interfaces.cli._common import (
    ActuatorOpt,
    AnyBicycleOpt,
    ArmsOpt,
    BicycleOpt,
    ControllerOpt,
    DesignOpt,
    GainOpt,
    HoldOpt,
    LeanDampingOpt,
    LeanStiffnessOpt,
    LimitsOpt,
    LqrActuatorsOpt,
    ModelOpt,
    RiderOpt,
    YeadonOpt,
    _benchmark_params,
    _controller,
    _fail,
    _load_bicycle,
    _model,
    _num,
    _number,
    _plotter,
    _torque_text,
    _with_hinge,
    _write_run,
)

#: this group's commands, merged into :data:`robi.interfaces.cli.app.app`
group = typer.Typer(rich_markup_mode=None)


@group.command()
def simulate(
    model_kind: ModelOpt = "robi",
    bicycle: AnyBicycleOpt = "thesis-2006",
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
        verdict = None
        if ctrl is not None:  # what the sampled loop does near upright (the API also finds
            from robi.study.control import as_run  # its region of attraction)

            verdict = as_run(model, ctrl, speed, attraction=False)["verdict"]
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
    if verdict is not None:
        typer.echo(f"controller: {verdict}")
    typer.echo("wrote " + ", ".join(str(p) for p in written))


@group.command()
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


@group.command("whipple-run")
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
