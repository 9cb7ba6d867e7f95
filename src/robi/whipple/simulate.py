"""Simulate the nonlinear Whipple bicycle: a start and torque inputs in, a :class:`~robi.Run` out.

The run goes through :func:`robi.simulation.simulate`, the compiled integrator that every model
shares, with the Whipple right-hand side of :mod:`robi.whipple.nonlinear`; ``rtol``/``atol``,
``status`` and ``message`` mean what they mean in :func:`robi.simulate`. Inputs and outputs
follow the one sign convention: lean (roll) and steer positive to the right, a positive drive
torque speeds the bicycle up, wheel rates positive rolling forward.

>>> from robi.whipple.model import WhippleModel
>>> run = simulate_whipple(WhippleModel(), t_end=10.0, speed=5.0, roll0=0.05)
>>> bool(abs(run.lean[-1]) < 0.01)  # inside the self-stable range the lean dies out
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from robi.control.controller import Controller
from robi.integrate.checks import SimulationError, finite
from robi.integrate.result import Run
from robi.simulation import simulate
from robi.whipple.model import WhippleModel
from robi.whipple.nonlinear import WhippleBicycle
from robi.whipple.outputs import RIDER_TORQUES, TORQUES

__all__ = ["TORQUES", "simulate_whipple"]

_INPUT_SLOT = {"roll": "lean", "steer": "steer", "drive": "wheel", "rider_lean": "rider_lean"}


def simulate_whipple(
    model: WhippleBicycle,
    t_end: float,
    speed: float,
    roll0: float = 0.0,
    steer0: float = 0.0,
    roll_rate0: float = 0.0,
    steer_rate0: float = 0.0,
    torques: Mapping[str, object] | Sequence[object] | None = None,
    method: str = "DOP853",
    rtol: float = 1e-9,
    atol: float = 1e-9,
    fall_angle: float = 1.0,
    steer_limit: float = 1.4,
    t_eval: Sequence[float] | np.ndarray | None = None,
    output_dt: float = 0.01,
    max_step: float = math.inf,
    max_steps: int = 10_000_000,
    progress=None,
    controller: Controller | None = None,
    rider_lean0: float = 0.0,
    rider_lean_rate0: float = 0.0,
) -> Run:
    """Integrate the nonlinear Whipple bicycle from an initial state.

    Parameters
    ----------
    model
        The bicycle (:class:`~robi.whipple.model.WhippleModel`, or a
        :class:`~robi.whipple.nonlinear.WhippleBicycle` of benchmark parameters).
    t_end
        End time (s), > 0.
    speed
        Initial forward speed of the rear contact (m/s).
    roll0, steer0
        Initial roll (lean) φ and steer δ (rad; positive to the right).
    roll_rate0, steer_rate0
        Their rates (rad/s).
    torques
        None (all zero), a mapping ``{"roll": ..., "steer": ..., "drive": ...}`` (the actuators
        lean, steer and wheel; and ``"rider_lean"``, the hip torque on a leaning rider's upper
        body) or a sequence in that order; each a number (N m), a :mod:`robi.inputs` input or
        text. A positive drive torque speeds the bicycle up. Expressions read ``lean`` (q4),
        ``steer`` (q7), ``wheel`` (the rear wheel, −q6: positive forward), ``rider_lean`` (q9)
        and their rates.
    method
        "RK45", "RK23" or "DOP853".
    rtol, atol
        Tolerances as in :func:`scipy.integrate.solve_ivp`.
    fall_angle
        Terminal event when |roll| reaches it (rad), in (0, 1.5]; default 1 rad (57°): beyond it a
        falling bicycle soon lies on the ground, where the contact geometry of knife-edge wheels
        stops describing a bicycle.
    steer_limit
        Terminal event when |steer| reaches it (rad), in (0, 1.5]; default 1.4 rad (80°). Near 92°
        (benchmark bicycle) Moore's independent speeds (roll, rear wheel, steer rates) stop being
        independent: the rolling constraints no longer fix the others from them, and no real fork
        turns that far.
    t_eval, output_dt
        Output times (s), as in :func:`robi.simulate`.
    progress
        As in :func:`robi.simulate` (called with the time reached; False cancels).
    controller
        A :class:`robi.control.Controller`; ``torques`` then act as disturbances (see
        :func:`robi.simulation.simulate_controlled`).
    rider_lean0, rider_lean_rate0
        A leaning rider's initial lean on its hinge (rad, positive right) and its rate (rad/s);
        zero unless the model has one.

    Returns
    -------
        A :class:`~robi.Run` over ``time`` (s): coordinates, rates, speed, the rear and front
        contact paths, torques and energies, each with ``units`` and ``long_name``.
    """
    if not isinstance(model, WhippleBicycle):
        raise SimulationError(f"model = {type(model).__name__}: must be a WhippleBicycle")
    if not isinstance(model, WhippleModel) or steer_limit != model.steer_limit:
        model = WhippleModel(model.params, getattr(model, "bicycle", None),
                             steer_limit=finite("steer_limit", steer_limit, 0.0, 1.5,
                                                lo_open=True, unit=" rad"), rider=model.rider)
    torques = _joint_inputs(torques, model.n == 9)
    start = None
    if rider_lean0 or rider_lean_rate0:
        if model.n != 9:
            raise SimulationError("rider_lean0, rider_lean_rate0: allowed: 0 unless the rider "
                                  "has a hip hinge (rider.hinge)")
        start = {"rider_lean": rider_lean0, "rider_lean_rate": rider_lean_rate0}
    names = {"lean0": "roll0", "lean_rate0": "roll_rate0"}
    if controller is None:  # its own bounds (a controlled run has the control loop's)
        finite("roll0", roll0, -1.4, 1.4, unit=" rad")
        finite("steer0", steer0, -1.4, 1.4, unit=" rad")
        finite("roll_rate0", roll_rate0, -1e3, 1e3, unit=" rad/s")
        finite("steer_rate0", steer_rate0, -1e3, 1e3, unit=" rad/s")
        finite("fall_angle", fall_angle, 0.0, 1.5, lo_open=True, unit=" rad")
    try:
        return simulate(model, t_end, speed, roll0, steer0, roll_rate0, steer_rate0,
                        torques=torques, controller=controller, method=method, rtol=rtol,
                        atol=atol, fall_angle=fall_angle, t_eval=t_eval, output_dt=output_dt,
                        max_step=max_step, max_steps=max_steps, progress=progress, start=start)
    except SimulationError as exc:
        msg = str(exc)
        for name, slot in _INPUT_SLOT.items():
            msg = msg.replace(f"torques.{slot}", f"torques.{name}")
        for ours, theirs in names.items():
            msg = msg.replace(ours, theirs)
        raise SimulationError(msg) from None


def _joint_inputs(torques, rider: bool) -> dict | None:
    """Rename the Whipple inputs (roll, steer, drive) to the actuators (lean, steer, wheel).

    A leaning rider's ``rider_lean`` keeps its name.
    """
    names = RIDER_TORQUES if rider else TORQUES
    if isinstance(torques, Mapping):
        unknown = set(torques) - set(names)
        if unknown:
            raise SimulationError(f"torques has unknown input(s) {sorted(unknown)}; allowed: "
                                  f"{', '.join(names)}")
        return {_INPUT_SLOT[k]: v for k, v in torques.items()}
    if torques is None:
        return None
    torques = list(torques)
    if len(torques) != len(names):
        raise SimulationError(f"torques has {len(torques)} entries; allowed: {len(names)} "
                              f"({', '.join(names)})")
    return dict(zip([_INPUT_SLOT[k] for k in names], torques, strict=True))
