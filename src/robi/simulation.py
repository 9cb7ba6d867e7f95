"""Run any model (:class:`robi.protocol.BicycleModel`), open or closed loop.

Open loop through the compiled integrator, or under a controller through the sampled-data loop,
with torque inputs, a rider shift and progress; every run is a
:class:`~robi.integrate.result.Run`.

The engines: the compiled integrator (RK23, RK45, DOP853), SciPy's
:func:`~scipy.integrate.solve_ivp` on the same compiled right-hand side (Radau, LSODA and BDF
too), or SciPy on a model's independent reference equations where it has them (ROBI's
textbook Lagrange–Euler chain). A start given as a wheel rate is a speed by :func:`speed_of`.
The model-specific entry points (:func:`robi.simulate` for ROBI with its wheel rate ω0,
:func:`robi.whipple.simulate.simulate_whipple`) are thin wrappers of these.

>>> import robi
>>> from robi.models import model_of
>>> whipple = model_of(robi.load("thesis-2006"), "whipple")  # self-stable 3.60–4.63 m/s
>>> run = simulate(whipple, t_end=10.0, speed=4.0, lean0=0.05)
>>> run.attrs["model"], run.units("lean"), bool(abs(run.lean[-1]) < 0.01)
('whipple', 'rad', True)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from robi.control.controller import Controller
from robi.control.design import FORECAST_STEP, check_fits, lean_forecast
from robi.inputs import STACK_SIZE
from robi.integrate import rk, sampled
from robi.integrate.checks import (
    SimulationError,
    check_max_step,
    check_max_steps,
    check_method,
    check_start,
    check_tolerances,
    end_message,
    finite,
    output_times,
    torque_program,
)
from robi.integrate.result import Run
from robi.protocol import BicycleModel

__all__ = ["ENGINES", "METHODS", "simulate", "simulate_controlled", "speed_of"]

#: how a run is integrated (:func:`simulate`'s ``engine``)
ENGINES = ("auto", "compiled", "scipy", "reference")
#: the methods: the compiled integrator's, and SciPy's implicit ones (engine "scipy")
METHODS = (*rk.COMPILED_METHODS, "Radau", "LSODA", "BDF")

Progress = Callable[[float], bool | None]


_CHECKED: set[type] = set()


def _check_model(model: object) -> BicycleModel:
    # a runtime Protocol check walks every member (60 µs): once per class is enough
    if type(model) not in _CHECKED:
        if not isinstance(model, BicycleModel):
            raise SimulationError(f"model = {type(model).__name__}: must implement the model "
                                  "interface (robi.protocol.BicycleModel)")
        _CHECKED.add(type(model))
    return model


def speed_of(model: BicycleModel, wheel_rate: float) -> float:
    """Give the forward speed (m/s) of a wheel rate (rad/s) of the wheel ``model`` senses.

    By the model's own wheel (:attr:`robi.protocol.BicycleModel.sensors`: ROBI's front wheel,
    the Whipple bicycle's rear one); a negative rate is a backward speed.
    """
    rate = finite("wheel_rate", wheel_rate, -1e5, 1e5, unit=" rad/s")
    return rate * abs(float(model.sensors[1]))


def simulate(
    model: BicycleModel,
    t_end: float,
    speed: float,
    lean0: float = 0.0,
    steer0: float = 0.0,
    lean_rate0: float = 0.0,
    steer_rate0: float = 0.0,
    torques: Mapping[str, object] | Sequence[object] | None = None,
    controller: Controller | None = None,
    rider_shift: tuple[float, Sequence[float]] | None = None,
    method: str = "DOP853",
    rtol: float = 1e-8,
    atol: float = 1e-9,
    fall_angle: float | None = None,
    t_eval: Sequence[float] | np.ndarray | None = None,
    output_dt: float = 0.01,
    max_step: float = math.inf,
    max_steps: int = 10_000_000,
    progress: Progress | None = None,
    start: Mapping[str, float] | None = None,
    engine: str = "auto",
) -> Run:
    """Integrate ``model`` from a start.

    Parameters
    ----------
    model : BicycleModel
        Any model (:mod:`robi.models`).
    t_end : float
        End time (s), > 0.
    speed : float
        Initial forward speed (m/s).
    lean0, steer0 : float
        Initial lean and steer (rad, positive to the right).
    lean_rate0, steer_rate0 : float
        Their rates (rad/s).
    torques : mapping or sequence, optional
        Inputs on the actuators (:data:`robi.protocol.ACTUATORS`: ``lean``, ``steer``,
        ``wheel``), each a number (N m), a :mod:`robi.inputs` input or text; with a controller
        they are disturbances added to its torques.
    controller : Controller, optional
        Sampled state feedback (:mod:`robi.control`); see :func:`simulate_controlled`.
    rider_shift : (float, (float, float, float)), optional
        Move the rider by (dx, dy, dz) m in the design frame at time t (s).
    method : str
        "RK23", "RK45" or "DOP853" (compiled); "Radau", "LSODA" or "BDF" (SciPy); with a
        controller also "RK4" (fixed steps, see :func:`simulate_controlled`).
    rtol, atol : float
        Tolerances as in :func:`scipy.integrate.solve_ivp`.
    fall_angle : float, optional
        The run stops when |lean| reaches it (rad); default the model's.
    t_eval, output_dt : optional
        Output times (s), or their spacing (s).
    max_step : float
        Largest step (s).
    max_steps : int
        Most steps.
    progress : callable, optional
        Called with the time reached (s) during the run; returning False cancels it (status
        −2, keeping what it reached).
    start : mapping, optional
        Further start values by state name, in its units (a leaning rider's ``rider_lean``,
        rad, and ``rider_lean_rate``, rad/s).
    engine : {"auto", "compiled", "scipy", "reference"}
        "compiled": the compiled integrator; "scipy": :func:`scipy.integrate.solve_ivp` on the
        model's compiled right-hand side; "reference": solve_ivp on the model's independent
        reference equations (``model.reference_accelerations``, ROBI's textbook chain; slow,
        for checks); "auto": compiled for its methods, SciPy for the others. A controlled run
        is always the compiled sampled loop.

    Returns
    -------
    Run
        Every output of the model over ``time`` (s), with units.
    """
    model = _check_model(model)
    engine = _engine(model, engine, method, controlled=controller is not None
                     or rider_shift is not None)
    fall = model.default_fall_angle if fall_angle is None else fall_angle
    if controller is not None or rider_shift is not None:
        if t_eval is not None:
            raise SimulationError("t_eval: a controlled run is sampled every output_dt")
        return simulate_controlled(
            model, controller, t_end, speed, lean0, steer0, lean_rate0, steer_rate0,
            disturbances=torques, rider_shift=rider_shift, method=method, rtol=rtol, atol=atol,
            fall_angle=fall, output_dt=output_dt, max_step=max_step, max_steps=max_steps,
            progress=progress, further=start)
    t_end = finite("t_end", t_end, 0.0, 1e6, lo_open=True, unit=" s")
    speed = finite("speed", speed, -1e5, 1e5, unit=" m/s")
    begin, rates = check_start(lean0, steer0, lean_rate0, steer_rate0)
    rtol, atol = check_tolerances(rtol, atol)
    max_step, max_steps = check_max_step(max_step), check_max_steps(max_steps)
    check_method(method, rk.COMPILED_METHODS if engine == "compiled" else METHODS)
    limits, indices = model.events(fall)
    program = torque_program(torques, held=False, field_name="torques",
                             actuators=model.actuators)
    times = output_times(t_end, t_eval, output_dt)
    try:
        y0 = model.initial_state(speed, begin[0], begin[1], rates[0], rates[1])
    except ValueError as exc:
        raise SimulationError(f"lean0, steer0 = {lean0!r}, {steer0!r}: {exc}") from None
    extra = _further_start(model, y0, start)
    _check_inside(model, y0, limits, indices)
    if engine == "compiled":
        status, T, Y, t_event, stats = rk.run(
            y0, t_end, times, rtol, atol, max_step, limits, indices, method, model.dynamics,
            program.arrays, max_steps, progress=progress)
    else:
        status, T, Y, t_event, stats = _solve_scipy(
            model, y0, t_end, times, method, rtol, atol, max_step, limits, indices, program,
            reference=engine == "reference")
    message = end_message(model, int(status), float(t_event), limits, t_end)
    if status == -1 and engine == "compiled":
        message = _why_it_stopped(model, T, Y, program.arrays, None, max_steps,
                                  stats["n_steps"] + stats["n_rejected"])
    run = {"model": model.kind, "method": method, "engine": engine, "rtol": rtol, "atol": atol,
           "fall_angle": float(limits[0]), "t_end": t_end, "status": int(status),
           "message": message, "t_event": float(t_event), **stats,
           "speed0": speed, "lean0": begin[0], "steer0": begin[1], "lean_rate0": rates[0],
           "steer_rate0": rates[1], **extra}
    return model.outputs(T, Y, program, run)


def _check_inside(model: BicycleModel, y0: np.ndarray, limits: np.ndarray,
                  indices: np.ndarray) -> None:
    """Refuse a start already beyond a terminal event (the fall, a steer limit)."""
    for limit, index in zip(limits, indices, strict=True):
        value = float(y0[index])
        if abs(value) >= limit:
            name = model.state[index]
            raise SimulationError(f"{name}0 = {value!r}: beyond the run's end at |{name}| = "
                                  f"{float(limit):g} rad; allowed: |{name}0| < {float(limit):g}")


def _engine(model: BicycleModel, engine: str, method: str, controlled: bool) -> str:
    """Give the engine a run uses ("compiled", "scipy" or "reference"), or refuse it."""
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}: allowed: {', '.join(ENGINES)}")
    if controlled:
        if engine not in ("auto", "compiled"):
            raise SimulationError(f"engine = {engine!r}: a controlled run is the compiled "
                                  "sampled loop; allowed: auto, compiled")
        return "compiled"
    if engine == "auto":
        return "compiled" if method in rk.COMPILED_METHODS else "scipy"
    if engine == "compiled" and method in METHODS and method not in rk.COMPILED_METHODS:
        raise SimulationError(f"method = {method!r}: the compiled engine runs "
                              f"{', '.join(rk.COMPILED_METHODS)}; use engine='scipy'")
    if engine == "reference" and not hasattr(model, "reference_accelerations"):
        raise SimulationError(f"engine = 'reference': the {model.kind} model has no reference "
                              "equations of its own; allowed: auto, compiled, scipy")
    return engine


def _solve_scipy(model: BicycleModel, y0: np.ndarray, t_end: float, times: np.ndarray,
                 method: str, rtol: float, atol: float, max_step: float, limits: np.ndarray,
                 indices: np.ndarray, program, reference: bool):
    """Integrate with :func:`scipy.integrate.solve_ivp`; the model's events are terminal.

    On the compiled right-hand side, or (``reference``) on the model's reference equations
    ``model.reference_accelerations(q, q̇, τ)`` (a model whose state is its coordinates then
    their rates). Returns what :func:`robi.integrate.rk.run` does.
    """
    from scipy.integrate import solve_ivp  # only here: importing it costs a quarter second

    tau = np.zeros(len(model.actuators))
    if reference:
        n = len(model.state) // 2

        def fun(t, y):
            return np.concatenate([y[n:], model.reference_accelerations(
                y[:n], y[n:], program.evaluate(t, y[:n], y[n:]))])
    else:
        dynamics = model.dynamics
        work, stack = rk.workspace(dynamics), np.zeros(STACK_SIZE)

        def fun(t, y):
            f = np.empty((1, y.size))
            rk.rhs_into(t, y, f, 0, dynamics, *program.arrays, work, tau, stack)
            return f[0]

    def event(k: int):
        def crossed(t, y):
            return abs(y[indices[k]]) - limits[k]

        crossed.terminal, crossed.direction = True, 1
        return crossed

    sol = solve_ivp(fun, (0.0, t_end), y0, method=method, t_eval=times, rtol=rtol, atol=atol,
                    max_step=max_step, events=[event(k) for k in range(len(limits))])
    T, Y = sol.t, sol.y.T
    t_event, status = np.nan, int(sol.status)
    hit = [k for k in range(len(limits)) if len(sol.t_events[k])]
    if sol.status == 1 and hit:
        k = min(hit, key=lambda j: sol.t_events[j][0])
        t_event = float(sol.t_events[k][0])
        status = 1 + k  # 1: the first event (the fall), 2: the second, … as rk.run says
        if T.size == 0 or T[-1] < t_event:
            T = np.append(T, t_event)
            Y = np.vstack([Y, sol.y_events[k][0]])
    stats = {"nfev": int(sol.nfev), "n_steps": -1, "n_rejected": -1}
    return status, np.ascontiguousarray(T), np.ascontiguousarray(Y), t_event, stats


#: state entries a start may set beyond lean, steer, their rates and the speed
FURTHER_START = ("rider_lean", "rider_lean_rate")


def _further_start(model: BicycleModel, y0: np.ndarray, start) -> dict[str, float]:
    """Set ``start``'s entries (by state name) in y0; the run's metadata for them."""
    if not start:
        return {}
    out = {}
    for name, value in dict(start).items():
        if name not in FURTHER_START or name not in model.state:
            have = [k for k in FURTHER_START if k in model.state]
            raise SimulationError(f"start.{name}: allowed: {', '.join(have) or 'nothing'} "
                                  f"(for this {model.kind} model)")
        unit = " rad/s" if name.endswith("_rate") else " rad"
        limit = 1e3 if name.endswith("_rate") else math.pi
        y0[model.state.index(name)] = out[f"{name}0"] = finite(
            f"start.{name}", value, -limit, limit, unit=unit)
    return out


def _moved_rider(model: BicycleModel, delta: np.ndarray) -> BicycleModel:
    """Move the rider of the model's bicycle by ``delta`` (m, design frame)."""
    bicycle = model.bicycle
    rider = bicycle.rider if bicycle is not None else None
    if rider is None:
        raise SimulationError("rider_shift: the bicycle has no rider to move")
    if rider.position is not None:
        position = np.asarray(rider.position)
    elif rider.yeadon_measurements is None:  # a cuboid: its centre
        position = bicycle.rider_body().placement.position
    else:  # a Yeadon rider's position is its hip joint, which only the file's build knows
        raise SimulationError("rider_shift: give the Yeadon rider a position (its hip "
                              "joint, m) to move it from")
    return model.with_bicycle(bicycle.with_rider(rider.model_copy(update={
        "position": tuple(float(v) for v in position + delta)})))


def _why_it_stopped(model: BicycleModel, T: np.ndarray, Y: np.ndarray, program,
                    torques: np.ndarray | None, max_steps: int, steps: int | None) -> str:
    """Say in words why an integration failed (status −1), and when.

    A torque that became infinite or NaN, the step limit, or a step size that fell below the
    smallest one the time allows (the motion too fast or singular for the tolerances).
    """
    if not len(T):
        return "The integration failed at the start."
    t = float(T[-1])
    if torques is None:
        torques = np.zeros((1, len(model.actuators)))
        rk.torques_batch(T[-1:], model.input_view(Y[-1:]), program, torques)
    bad = [(name, float(v)) for name, v in zip(model.actuators, np.asarray(torques)[-1],
                                                strict=False) if not math.isfinite(v)]
    if bad:
        what = ", ".join(f"{name} = {v}" for name, v in bad)
        kind = "infinite" if all(math.isinf(v) for _, v in bad) else "not a number"
        return (f"A torque became {kind} at t = {t:.6g} s ({what} N m), so the integration "
                "stopped there.")
    if steps is not None and steps >= max_steps:
        return (f"The step limit of {max_steps:,} steps was reached at t = {t:.6g} s "
                "(raise max_steps, or loosen rtol and atol).")
    if steps is None:
        return (f"The integration stopped at t = {t:.6g} s: the step limit of {max_steps:,} "
                "steps was reached or the step size became too small for the tolerances.")
    return (f"The step size became too small at t = {t:.6g} s: the motion is too fast or "
            "singular there for the tolerances (loosen rtol and atol, or look for a torque "
            "that grows without bound).")


def _watched(loop_args: tuple, progress: Progress | None, monitor: np.ndarray):
    """Run the compiled loop; with ``progress``, watch it.

    The loop then runs on a thread (it releases the GIL) while this one reports the time
    reached about every 0.05 s and cancels when told.
    """
    if progress is None:
        return sampled.closed_loop(*loop_args)
    with ThreadPoolExecutor(1, thread_name_prefix="robi-control") as pool:
        future = pool.submit(sampled.closed_loop, *loop_args)
        while True:
            try:
                return future.result(timeout=0.05)
            except TimeoutError:
                if progress(float(monitor[1])) is False:
                    monitor[0] = 1.0  # the loop stops at its next sample
                    return future.result()


#: a lean band: (t_from s, tolerance rad), or with the forecast already made (or None)
LeanBand = tuple[float, float] | tuple[float, float, np.ndarray | None]


def _band(model: BicycleModel, ctrl: Controller, speed: float, t_end: float,
          lean_band: LeanBand | None, unforeseen: bool) -> tuple[float, float, np.ndarray]:
    """Check a lean band: (t_from s, tolerance rad, forecast rows) for the compiled loop."""
    nx = ctrl.gains.shape[2]
    none = np.zeros((0, nx))
    if lean_band is None:
        return math.inf, math.inf, none
    allowed = ("(t_from s, tolerance rad), and optionally the forecast already made: "
               "lean_forecast(model, controller, speed, horizon ≥ t_end) or None")
    if not isinstance(lean_band, tuple | list) or len(lean_band) not in (2, 3):
        raise SimulationError(f"lean_band = {lean_band!r:.200}: allowed: {allowed}")
    t_from = finite("lean_band's t_from", lean_band[0], 0.0, t_end, unit=" s")
    tol = finite("lean_band's tolerance", lean_band[1], 0.0, 1.0, lo_open=True, unit=" rad")
    if len(lean_band) == 3:  # many runs of one loop: made once
        forecast = lean_band[2]
        rows = int(np.ceil(t_end / FORECAST_STEP)) + 2
        if forecast is not None and (not isinstance(forecast, np.ndarray) or forecast.ndim != 2
                                     or forecast.shape[0] < rows or forecast.shape[1] != nx):
            raise SimulationError(f"lean_band's forecast: shape {np.shape(forecast)}; allowed: "
                                  f"at least ({rows}, {nx}), from {allowed.split(': ')[1]}")
    else:
        forecast = None if unforeseen else lean_forecast(model, ctrl, speed, t_end)
    if unforeseen or forecast is None:
        return t_from, tol, none
    return t_from, tol, np.ascontiguousarray(forecast, dtype=float)


def simulate_controlled(
    model: BicycleModel,
    controller: Controller | None,
    t_end: float,
    speed: float,
    lean0: float = 0.0,
    steer0: float = 0.0,
    lean_rate0: float = 0.0,
    steer_rate0: float = 0.0,
    disturbances: Mapping[str, object] | None = None,
    rider_shift: tuple[float, Sequence[float]] | None = None,
    method: str = "DOP853",
    rtol: float = 1e-8,
    atol: float = 1e-9,
    fall_angle: float = 1.0,
    output_dt: float = 0.01,
    max_step: float = math.inf,
    max_steps: int = 10_000_000,
    progress: Progress | None = None,
    further: Mapping[str, float] | None = None,
    lean_band: LeanBand | None = None,
) -> Run:
    """Run ``model`` under ``controller`` from a start.

    Parameters
    ----------
    model : BicycleModel
        Any model.
    controller : Controller or None
        The sampled state feedback (None: no control).
    t_end : float
        End time (s), in (0, 1e4].
    speed : float
        Initial forward speed (m/s).
    lean0, steer0 : float
        Initial lean and steer (rad, positive to the right), within ±1.4.
    lean_rate0, steer_rate0 : float
        Their rates (rad/s).
    disturbances : mapping, optional
        Torque inputs (N m; numbers, :mod:`robi.inputs` inputs or text) added to the
        actuators', e.g. ``{"lean": "pulse:amplitude=50,period=100,width=0.1,start=1"}`` for a
        lateral push.
    rider_shift : (float, (float, float, float)), optional
        Move the rider (which the bicycle must have) by (dx, dy, dz) m in the design frame at
        time t (s).
    method : str
        "RK23", "RK45" or "DOP853" (adaptive steps within each control period), or "RK4":
        the classical Runge–Kutta method in fixed steps, as few equal ones per period as keep
        each within ``max_step`` (by default one a period), with no error control: four
        right-hand sides a step where RK45 takes seven (the torques change every period, so
        its first stage is never the last one's).
    rtol, atol : float
        Tolerances as in :func:`scipy.integrate.solve_ivp` (unused by RK4).
    fall_angle : float
        The run stops when |lean| reaches it (rad).
    output_dt : float
        Output spacing (s).
    max_step : float
        Largest step (s; inf: none but the control period).
    max_steps : int
        Most integration steps.
    progress : callable, optional
        Called about every 0.05 s of wall time with the simulated time reached (s); returning
        False cancels the run (status −2), keeping what it reached.
    further : mapping, optional
        Further start values by state name, as ``start`` in :func:`simulate` (a leaning
        rider's ``rider_lean``, rad, and ``rider_lean_rate``, rad/s).
    lean_band : (float, float) or (float, float, ndarray or None), optional
        (t_from, tolerance): stop as soon as it is decided whether |lean| stays within
        ``tolerance`` (rad) at every control sample from ``t_from`` (s) to ``t_end``: at the
        first sample beyond it (status :data:`robi.integrate.sampled.OUTSIDE`, 101), or at the
        first sample after the start where every controller state is within ``tolerance`` of
        upright and from which the (asymptotically stable) linearised closed loop keeps the
        lean within half of it to ``t_end`` (status :data:`robi.integrate.sampled.SETTLED`,
        100; :func:`robi.control.design.lean_forecast`, the other half left to the nonlinear
        terms and the sampling; not for a controller with sensor noise, delay, a reference or
        an offset, nor with disturbances or a rider shift, which it cannot foresee).
        ``t_event`` is the time it stopped. A third entry, the forecast already made
        (``lean_forecast(model, controller, speed, horizon)``, horizon ≥ ``t_end``, or None),
        saves making it again for each of many runs of one loop: the region-of-attraction
        search's runs.

    Returns
    -------
    Run
        The model's outputs with ``control_torque`` (the controller's part) and ``torque``
        (the total, N m), sampled every ``output_dt`` s.
    """
    model = _check_model(model)
    na = len(model.actuators)
    if controller is not None:
        try:
            check_fits(model, controller)
        except ValueError as exc:
            raise SimulationError(str(exc)) from None
    t_end = finite("t_end", t_end, 0.0, 1e4, lo_open=True, unit=" s")
    speed = finite("speed", speed, -100.0, 100.0, unit=" m/s")
    start, rates = check_start(lean0, steer0, lean_rate0, steer_rate0, angle=1.4, rate=100.0)
    limits, indices = model.events(fall_angle)
    check_method(method, (*rk.COMPILED_METHODS, *rk.FIXED_METHODS))
    max_step = check_max_step(max_step)
    times = output_times(t_end, None, output_dt)
    ctrl = controller if controller is not None else Controller(
        np.zeros((3, 5) if na == 3 else (4, 7)), name="off")
    prog = torque_program(disturbances, held=True, field_name="disturbances",
                          actuators=model.actuators)
    y0 = model.initial_state(speed, start[0], start[1], rates[0], rates[1])
    extra = _further_start(model, y0, further)
    after, t_switch = model, math.inf
    if rider_shift is not None:
        t_switch = float(rider_shift[0])
        after = _moved_rider(model, np.asarray(rider_shift[1], float))
    sense, scale = model.sensors
    cf, gains, schedule = ctrl.packed
    monitor = np.zeros(2)
    band_from, band, forecast = _band(model, ctrl, speed, t_end, lean_band,
                                      bool(disturbances) or rider_shift is not None)
    loop_args = (y0, t_end, max(rtol, 1e-13), atol, max_step, limits, indices,
                 rk.TABLEAUX[method], model.dynamics, after.dynamics, t_switch,
                 (prog.ops, prog.args.copy(), prog.starts, prog.pool), prog.slots, sense, scale,
                 cf, gains, schedule, max_steps, monitor, band_from, band, forecast,
                 FORECAST_STEP)
    status, t_event, T, Y, U, n = _watched(loop_args, progress, monitor)
    T, Y, U = T[:n], Y[:n], U[:n]
    # outputs every output_dt (and the final sample): the controller's torque is held
    keep = np.unique(np.concatenate([np.searchsorted(T, times[times <= T[-1]] - 1e-12),
                                     [n - 1]]))
    keep = keep[keep < n]
    Ts, Ys, Us = T[keep], Y[keep], U[keep]
    dist_args = prog.args.copy()
    dist_args[prog.slots] = 0.0
    dist = np.zeros_like(Us)
    rk.torques_batch(Ts, model.input_view(Ys), (prog.ops, dist_args, prog.starts, prog.pool),
                     dist)
    if status == sampled.SETTLED:
        message = (f"Settled: from t = {t_event:g} s the linearised loop keeps |lean| within "
                   f"{band / 2:g} rad to the end; stopped there.")
    elif status == sampled.OUTSIDE:
        message = (f"Left the lean band: |lean| > {band:g} rad at t = {t_event:g} s (from "
                   f"{band_from:g} s on); stopped there.")
    else:
        message = end_message(model, int(status), float(t_event), limits, t_end)
    if status == -1:
        message = _why_it_stopped(model, Ts, Ys, None, Us + dist, max_steps, None)
    run = {"controller": ctrl.name, "model": model.kind, "status": int(status),
           "message": message, "t_event": float(t_event), "method": method,
           "rtol": rtol, "atol": atol, "t_end": t_end, "speed0": speed, "lean0": start[0],
           "steer0": start[1], "lean_rate0": rates[0], "steer_rate0": rates[1],
           "control_period": ctrl.period, "fall_angle": float(limits[0]), **extra}
    data = model.outputs(Ts, Ys, prog, run, torques=Us + dist)
    dims = data.dims("torque")
    names = ", ".join(model.actuators)
    data.add("control_torque", dims, Us, f"controller torque ({names})", "N m")
    data.add("disturbance_torque", dims, dist, f"disturbance torque ({names})", "N m")
    return data
