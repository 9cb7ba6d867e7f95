"""Simulate the nonlinear Whipple bicycle: a start and torque inputs in, a :class:`~robi.Run` out.

The run goes through :func:`robi.simulation.simulate`, the compiled integrator that every model
shares, with the Whipple right-hand side of :mod:`robi.whipple.nonlinear`; ``rtol``/``atol``,
``status`` and ``message`` mean what they mean in :func:`robi.simulate`. Inputs and outputs
follow the one sign convention and vocabulary: lean (Moore's roll) and steer positive to the
right, a positive wheel torque speeds the bicycle up, wheel rates positive rolling forward.

>>> from robi.whipple.model import WhippleModel
>>> run = simulate_whipple(WhippleModel(), t_end=10.0, speed=5.0, lean0=0.05)
>>> bool(abs(run.lean[-1]) < 0.01)  # inside the self-stable range the lean dies out
True
"""

from __future__ import annotations

import math
import warnings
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

#: the old words (before 0.x: roll, drive), taken for one release with a warning
_OLD_WORDS = {"roll": "lean", "drive": "wheel", "roll0": "lean0", "roll_rate0": "lean_rate0"}


def _renamed(old: str) -> str:
    new = _OLD_WORDS[old]
    warnings.warn(f"simulate_whipple: {old!r} is now {new!r} (one vocabulary for every model); "
                  "the old word goes in the next release", FutureWarning, stacklevel=3)
    return new


def simulate_whipple(
    model: WhippleBicycle,
    t_end: float,
    speed: float,
    lean0: float = 0.0,
    steer0: float = 0.0,
    lean_rate0: float = 0.0,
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
    **old: float,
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
    lean0, steer0
        Initial lean φ (Moore's roll) and steer δ (rad; positive to the right).
    lean_rate0, steer_rate0
        Their rates (rad/s).
    torques
        None (all zero), a mapping ``{"lean": ..., "steer": ..., "wheel": ...}`` (the actuators;
        and ``"rider_lean"``, the hip torque on a leaning rider's upper body) or a sequence in
        that order; each a number (N m), a :mod:`robi.inputs` input or text. A positive wheel
        torque (on the rear wheel) speeds the bicycle up. Expressions read ``lean`` (q4),
        ``steer`` (q7), ``wheel`` (the rear wheel, −q6: positive forward), ``rider_lean`` (q9)
        and their rates.
    method
        "RK45", "RK23" or "DOP853".
    rtol, atol
        Tolerances as in :func:`scipy.integrate.solve_ivp`.
    fall_angle
        Terminal event when |lean| reaches it (rad), in (0, 1.5]; default 1 rad (57°): beyond it a
        falling bicycle soon lies on the ground, where the contact geometry of knife-edge wheels
        stops describing a bicycle.
    steer_limit
        Terminal event when |steer| reaches it (rad), in (0, 1.5]; default 1.4 rad (80°). Near 92°
        (benchmark bicycle) Moore's independent speeds (lean, rear wheel, steer rates) stop being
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
    **old
        ``roll0`` and ``roll_rate0``, the old words for ``lean0`` and ``lean_rate0`` (a
        FutureWarning; they go in the next release).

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
                                                lo_open=True, unit=" rad"), rider=model.rider,
                             hip_range=getattr(model, "_hip_range", None))
    for word, value in old.items():
        if word not in ("roll0", "roll_rate0"):
            raise TypeError(f"simulate_whipple() got an unexpected keyword argument {word!r}")
        if _renamed(word) == "lean0":
            lean0 = value
        else:
            lean_rate0 = value
    torques = _joint_inputs(torques, model.n == 9)
    start = None
    if rider_lean0 or rider_lean_rate0:
        if model.n != 9:
            raise SimulationError("rider_lean0, rider_lean_rate0: allowed: 0 unless the rider "
                                  "has a hip hinge (rider.hinge)")
        start = {"rider_lean": rider_lean0, "rider_lean_rate": rider_lean_rate0}
    if controller is None:  # its own bounds (a controlled run has the control loop's)
        finite("lean0", lean0, -1.4, 1.4, unit=" rad")
        finite("steer0", steer0, -1.4, 1.4, unit=" rad")
        finite("lean_rate0", lean_rate0, -1e3, 1e3, unit=" rad/s")
        finite("steer_rate0", steer_rate0, -1e3, 1e3, unit=" rad/s")
        finite("fall_angle", fall_angle, 0.0, 1.5, lo_open=True, unit=" rad")
    return simulate(model, t_end, speed, lean0, steer0, lean_rate0, steer_rate0,
                    torques=torques, controller=controller, method=method, rtol=rtol,
                    atol=atol, fall_angle=fall_angle, t_eval=t_eval, output_dt=output_dt,
                    max_step=max_step, max_steps=max_steps, progress=progress, start=start)


def _joint_inputs(torques, rider: bool) -> dict | None:
    """Check the torque inputs' names (lean, steer, wheel; a leaning rider's rider_lean).

    The old words roll and drive are taken for one release, with a FutureWarning.
    """
    names = RIDER_TORQUES if rider else TORQUES
    if isinstance(torques, Mapping):
        torques = {(_renamed(k) if k in ("roll", "drive") else k): v for k, v in torques.items()}
        unknown = set(torques) - set(names)
        if unknown:
            raise SimulationError(f"torques has unknown input(s) {sorted(unknown)}; allowed: "
                                  f"{', '.join(names)}")
        return torques
    if torques is None:
        return None
    torques = list(torques)
    if len(torques) != len(names):
        raise SimulationError(f"torques has {len(torques)} entries; allowed: {len(names)} "
                              f"({', '.join(names)})")
    return dict(zip(names, torques, strict=True))
