"""Simulate a ROBI bicycle: initial conditions and torque inputs in, a :class:`~robi.Run` out.

:func:`simulate` mirrors :func:`scipy.integrate.solve_ivp`: method names, ``rtol``/``atol``, a
terminal event (the fall), ``status`` and ``message``. RK23, RK45 and DOP853 run in the compiled
integrator every model shares (:func:`robi.simulation.simulate`); Radau and LSODA use SciPy with
the compiled right-hand side. ``engine="reference"`` integrates the textbook Lagrange–Euler
equations with SciPy instead (slow; for checks and benchmarks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from robi import simulation
from robi.arm.model import RobiModel
from robi.control.controller import Controller
from robi.inputs import STACK_SIZE, InputProgram
from robi.integrate import rk
from robi.integrate.checks import (
    MESSAGES,
    SimulationError,
    check_max_step,
    check_max_steps,
    check_method,
    check_start,
    check_tolerances,
    finite,
    output_times,
    torque_program,
)
from robi.integrate.result import Run

__all__ = ["ENGINES", "METHODS", "simulate"]

METHODS = ("RK45", "RK23", "DOP853", "Radau", "LSODA")
ENGINES = ("auto", "compiled", "scipy", "reference")


def simulate(
    model: RobiModel,
    t_end: float,
    omega0: float,
    lean0: float = 0.0,
    steer0: float = 0.0,
    lean_rate0: float = 0.0,
    steer_rate0: float = 0.0,
    torques: Mapping[str, object] | Sequence[object] | None = None,
    method: str = "RK45",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    fall_angle: float = math.pi / 2,
    t_eval: Sequence[float] | np.ndarray | None = None,
    output_dt: float = 0.01,
    max_step: float = math.inf,
    engine: str = "auto",
    max_steps: int = 10_000_000,
    progress=None,
    controller: Controller | None = None,
    rider_lean0: float = 0.0,
    rider_lean_rate0: float = 0.0,
) -> Run:
    """Integrate the ROBI bicycle from an initial state.

    Parameters
    ----------
    model
        The bicycle model.
    t_end
        End time (s), > 0.
    omega0
        Initial front-wheel angular velocity θ̇(0) (rad/s); linear speed is R·θ̇.
    lean0, steer0
        Initial lean χ and steer ψ (rad).
    lean_rate0, steer_rate0
        Their rates (rad/s).
    torques
        Inputs on the joints — None (all zero), a mapping ``{"lean": ..., "steer": ..., "wheel":
        ...}`` or a 3-sequence; each a number (N m), a :mod:`robi.inputs` input, or text for
        :func:`robi.inputs.parse_input`.
    method
        "RK45", "RK23" (the thesis' ode45/ode23), "DOP853", "Radau" or "LSODA".
    rtol, atol
        Tolerances as in :func:`scipy.integrate.solve_ivp`.
    fall_angle
        Terminal event when |lean| reaches it (rad), in (0, π]; default π/2.
    t_eval
        Output times (s); default every ``output_dt`` s from 0 to ``t_end``.
    max_step
        Largest step (s).
    engine
        "auto" (compiled for RK methods, SciPy otherwise), "compiled", "scipy" or "reference" (SciPy
        on the textbook L-E equations).
    progress
        A callable given the time reached (s) about 20 times during a compiled run; returning False
        cancels it (status −2). The run is then integrated in 20 pieces, each restarting the
        step-size control (results agree to the tolerances).
    controller
        A :class:`robi.control.Controller` sampled along the run; ``torques`` then add to its
        torques (disturbances). See :func:`robi.simulation.simulate_controlled`.
    rider_lean0, rider_lean_rate0
        A leaning rider's start (rad, rad/s; upper body to rear frame, positive to the right);
        its torque input is ``torques["rider_lean"]``.

    Returns
    -------
        A :class:`~robi.Run` over ``time`` (s) with every output of spec §3; see the README.

    >>> from robi import load, RobiModel
    >>> run = simulate(RobiModel(load("thesis-2006")), t_end=1.0, omega0=40.0)
    >>> float(run.speed[0])
    14.2
    """
    if not isinstance(model, RobiModel):
        raise SimulationError(f"model = {type(model).__name__}: must be a RobiModel")
    omega0 = finite("omega0", omega0, -1e5, 1e5, unit=" rad/s")
    check_method(method, METHODS)
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}: allowed: {', '.join(ENGINES)}")
    if engine == "auto":
        engine = "compiled" if method in rk.COMPILED_METHODS else "scipy"
    if engine == "compiled" and method not in rk.COMPILED_METHODS:
        raise SimulationError(
            f"method = {method!r}: the compiled engine runs "
            f"{', '.join(rk.COMPILED_METHODS)}; use engine='scipy'"
        )
    start = _rider_start(model, rider_lean0, rider_lean_rate0)
    if engine == "compiled" or controller is not None:
        run = simulation.simulate(
            model, t_end, omega0 * model.wheel_radius, lean0, steer0, lean_rate0, steer_rate0,
            torques=torques, controller=controller, method=method, rtol=rtol, atol=atol,
            fall_angle=fall_angle, t_eval=t_eval, output_dt=output_dt, max_step=max_step,
            max_steps=max_steps, progress=progress, start=start)
        run.attrs.update(engine=engine, omega0=omega0)
        return run
    t_end = finite("t_end", t_end, 0.0, 1e6, lo_open=True, unit=" s")
    init, rates = check_start(lean0, steer0, lean_rate0, steer_rate0)
    rtol, atol = check_tolerances(rtol, atol)
    max_step, max_steps = check_max_step(max_step), check_max_steps(max_steps)
    limits, _ = model.events(fall_angle)
    times = output_times(t_end, t_eval, output_dt)
    prog = torque_program(torques, actuators=model.actuators)
    y0 = model.initial_state(omega0 * model.wheel_radius, init[0], init[1], rates[0], rates[1])
    for name, value in start.items():
        y0[model.state.index(name)] = value
    T, Y, status, t_event, stats = _solve_scipy(model, y0, t_end, times, method, rtol, atol,
                                                max_step, float(limits[0]), prog,
                                                reference=(engine == "reference"))
    run = {
        "model": model.kind, "method": method, "engine": engine, "rtol": rtol, "atol": atol,
        "fall_angle": float(limits[0]), "t_end": t_end, "status": int(status),
        "message": MESSAGES[int(status)], "t_event": float(t_event), **stats,
        "speed0": omega0 * model.wheel_radius, "lean0": init[0], "steer0": init[1],
        "lean_rate0": rates[0], "steer_rate0": rates[1], "omega0": omega0,
        **{f"{name}0": value for name, value in start.items()},
    }
    return model.outputs(T, Y, prog, run)


def _rider_start(model: RobiModel, lean: float, rate: float) -> dict[str, float]:
    """Give the leaning rider's start (rad, rad/s) by state name; refused without a hinge."""
    if model.n == 3:
        if lean != 0.0 or rate != 0.0:
            raise SimulationError("rider_lean0, rider_lean_rate0: allowed: 0 (the rider has no "
                                  "hip hinge: give the bicycle's rider a hinge to lean it)")
        return {}
    return {"rider_lean": finite("rider_lean0", lean, -math.pi, math.pi, unit=" rad"),
            "rider_lean_rate": finite("rider_lean_rate0", rate, -1e3, 1e3, unit=" rad/s")}


def _solve_scipy(model: RobiModel, y0, t_end, times, method, rtol, atol, max_step, fall_angle,
                 prog: InputProgram, reference: bool):
    from scipy.integrate import solve_ivp  # only here: importing it costs a quarter second

    n = model.n
    if reference:
        chain, to_chain = model.reference, model.to_chain

        def fun(t, y):  # the inputs read the model's state; the chain runs in its own signs
            tau = prog.evaluate(t, y[:n], y[n:]) + model.joint_springs(y[:n], y[n:])
            qdd = chain.forward_dynamics(to_chain(y[:n]), to_chain(y[n:]), to_chain(tau))
            return np.concatenate([y[n:], to_chain(qdd)])
    else:
        dynamics = model.dynamics
        work = rk.workspace(dynamics)
        tau, stack, arrays = np.zeros(n), np.zeros(STACK_SIZE), prog.arrays

        def fun(t, y):
            f = np.empty((1, 2 * n))
            rk.rhs_into(t, y, f, 0, dynamics, *arrays, work, tau, stack)
            return f[0]

    def fall(t, y):
        return abs(y[0]) - fall_angle

    fall.terminal = True
    fall.direction = 1
    sol = solve_ivp(fun, (0.0, t_end), y0, method=method, t_eval=times, rtol=rtol, atol=atol,
                    max_step=max_step, events=fall, dense_output=False)
    T, Y = sol.t, sol.y.T
    t_event = np.nan
    if sol.status == 1 and len(sol.t_events[0]):
        t_event = float(sol.t_events[0][0])
        if T.size == 0 or T[-1] < t_event:
            T = np.append(T, t_event)
            Y = np.vstack([Y, sol.y_events[0][0]])
    stats = {"nfev": int(sol.nfev), "n_steps": -1, "n_rejected": -1}
    return np.ascontiguousarray(T), np.ascontiguousarray(Y), sol.status, t_event, stats
