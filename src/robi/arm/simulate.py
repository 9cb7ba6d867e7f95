"""Simulate a ROBI bicycle: initial conditions and torque inputs in, a :class:`~robi.Run` out.

:func:`simulate` mirrors :func:`scipy.integrate.solve_ivp`: method names, ``rtol``/``atol``, a
terminal event (the fall), ``status`` and ``message``. A thin wrapper of
:func:`robi.simulation.simulate`, which runs every model: the start is the thesis' front-wheel
rate ω0 (rad/s, the speed :func:`robi.simulation.speed_of` it), RK23, RK45 and DOP853 run in
the compiled integrator, Radau and LSODA in SciPy on the compiled right-hand side, and
``engine="reference"`` integrates the textbook Lagrange–Euler equations with SciPy instead
(:meth:`robi.arm.model.RobiModel.reference_accelerations`; slow, for checks and benchmarks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from robi import simulation
from robi.arm.model import RobiModel
from robi.control.controller import Controller
from robi.integrate.checks import SimulationError, check_method, finite
from robi.integrate.result import Run
from robi.simulation import ENGINES

__all__ = ["ENGINES", "METHODS", "simulate"]

METHODS = ("RK45", "RK23", "DOP853", "Radau", "LSODA")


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
    start = _rider_start(model, rider_lean0, rider_lean_rate0)
    run = simulation.simulate(
        model, t_end, simulation.speed_of(model, omega0), lean0, steer0, lean_rate0,
        steer_rate0, torques=torques, controller=controller, method=method, rtol=rtol,
        atol=atol, fall_angle=fall_angle, t_eval=t_eval, output_dt=output_dt,
        max_step=max_step, max_steps=max_steps, progress=progress, start=start, engine=engine)
    run.attrs["omega0"] = omega0
    return run


def _rider_start(model: RobiModel, lean: float, rate: float) -> dict[str, float]:
    """Give the leaning rider's start (rad, rad/s) by state name; refused without a hinge."""
    if model.n == 3:
        if lean != 0.0 or rate != 0.0:
            raise SimulationError("rider_lean0, rider_lean_rate0: allowed: 0 (the rider has no "
                                  "hip hinge: give the bicycle's rider a hinge to lean it)")
        return {}
    return {"rider_lean": lean, "rider_lean_rate": rate}
