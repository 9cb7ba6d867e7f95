"""Simulate the nonlinear Whipple bicycle: a start and torque inputs in, an ``xarray.Dataset`` out.

The run uses the same compiled Runge–Kutta integrator as ROBI (:mod:`robi.integrate.rk`), with the
Whipple right-hand side of :mod:`robi.whipple.nonlinear`; ``rtol``/``atol``, ``status`` and
``message`` mean what they mean in :func:`robi.simulate`.

>>> from robi.whipple.nonlinear import WhippleBicycle
>>> ds = simulate_whipple(WhippleBicycle(), t_end=10.0, speed=5.0, roll0=0.05)
>>> bool(abs(ds.lean[-1]) < 0.01)  # inside the self-stable range the lean dies out
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from robi.arm.simulate import (
    MESSAGES,
    RunData,
    SimulationError,
    __version__,
    _finite,
    _output_times,
    _prog_tuple,
)
from robi.inputs import InputError, compile_inputs
from robi.integrate import rk
from robi.whipple.nonlinear import WhippleBicycle, samples

__all__ = ["TORQUES", "simulate_whipple"]

#: input names: roll torque T4, steer torque T7, rear-wheel drive torque T6 (N m; about the
#: axle, which points right: a negative drive torque drives the bicycle forward)
TORQUES = ("roll", "steer", "drive")
#: terminal events: roll (state 3) reaching fall_angle, steer (state 5) reaching steer_limit
_EVENTS = np.array([3, 5], dtype=np.int64)
WHIPPLE_MESSAGES = {**MESSAGES,
                    1: "A termination event occurred: the bicycle fell (|roll| reached "
                       "fall_angle).",
                    2: "A termination event occurred: |steer| reached steer_limit."}
_INPUT_SLOT = {"roll": "lean", "steer": "steer", "drive": "wheel"}

_VARS = {
    "x_rear": ("rear contact x (q1)", "m"), "y_rear": ("rear contact y (q2)", "m"),
    "x_front": ("front contact x", "m"), "y_front": ("front contact y", "m"),
    "yaw": ("yaw, heading of the rear frame (q3)", "rad"),
    "lean": ("roll φ of the rear frame, positive to the right (q4)", "rad"),
    "pitch": ("rear frame pitch (q5)", "rad"),
    "rear_wheel_angle": ("rear wheel angle (q6)", "rad"),
    "steer": ("steer angle δ, positive to the right (q7)", "rad"),
    "front_wheel_angle": ("front wheel angle (q8)", "rad"),
    "yaw_rate": ("yaw rate (u3)", "rad/s"), "lean_rate": ("roll rate (u4)", "rad/s"),
    "pitch_rate": ("pitch rate (u5)", "rad/s"),
    "rear_wheel_rate": ("rear wheel rate, negative rolling forward (u6)", "rad/s"),
    "steer_rate": ("steer rate (u7)", "rad/s"),
    "front_wheel_rate": ("front wheel rate, negative rolling forward (u8)", "rad/s"),
    "lean_acceleration": ("roll acceleration (u̇4)", "rad/s^2"),
    "steer_acceleration": ("steer acceleration (u̇7)", "rad/s^2"),
    "speed": ("forward speed of the rear contact", "m/s"),
    "torque": ("input torque (roll T4, steer T7, drive T6)", "N m"),
    "kinetic_energy": ("kinetic energy", "J"),
    "potential_energy": ("gravitational potential energy (zero: mass centres on the ground)",
                         "J"),
    "total_energy": ("kinetic + potential energy", "J"),
    "pitch_residual": ("front contact height above the ground (holonomic residual)", "m"),
}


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
    as_arrays: bool = False,
    progress=None,
    controller=None,
):
    """Integrate the nonlinear Whipple bicycle from an initial state.

    Args:
        model: the bicycle (:class:`~robi.whipple.nonlinear.WhippleBicycle`).
        t_end: end time (s), > 0.
        speed: initial forward speed of the rear contact (m/s).
        roll0, steer0: initial roll (lean) φ and steer δ (rad; positive to the right).
        roll_rate0, steer_rate0: their rates (rad/s).
        torques: None (all zero), a mapping ``{"roll": ..., "steer": ..., "drive": ...}`` or a
            3-sequence in that order; each a number (N m), a :mod:`robi.inputs` input or text.
            Expressions read ``lean`` (q4), ``steer`` (q7), ``wheel`` (q6) and their rates.
        method: "RK45", "RK23" or "DOP853".
        rtol, atol: tolerances as in :func:`scipy.integrate.solve_ivp`.
        fall_angle: terminal event when |roll| reaches it (rad), in (0, 1.5]; default 1 rad
            (57°): beyond it a falling bicycle soon lies on the ground, where the contact
            geometry of knife-edge wheels stops describing a bicycle.
        steer_limit: terminal event when |steer| reaches it (rad), in (0, 1.5]; default 1.4 rad
            (80°). Near 92° (benchmark bicycle) Moore's independent speeds (roll, rear wheel,
            steer rates) stop being independent: the rolling constraints no longer fix the
            others from them, and no real fork turns that far.
        t_eval, output_dt: output times (s), as in :func:`robi.simulate`.
        as_arrays: return the plain-array :class:`~robi.arm.simulate.RunData`.
        progress: as in :func:`robi.simulate` (called with the time reached; False cancels).
        controller: a :class:`robi.control.Controller`; ``torques`` then act as disturbances
            (see :func:`robi.control.simulate_controlled`).

    Returns:
        An ``xarray.Dataset`` over ``time`` (s): coordinates q1…q8, rates, speed, the rear and
        front contact paths, torques and energies, each with ``units`` and ``long_name``.
    """
    if not isinstance(model, WhippleBicycle):
        raise SimulationError(f"model = {type(model).__name__}: must be a WhippleBicycle")
    torques = _joint_inputs(torques)
    if controller is not None:
        from robi.control import Plant, simulate_controlled

        return simulate_controlled(
            Plant(None, "whipple", whipple_model=model), controller, t_end, speed, roll0,
            steer0, roll_rate0, steer_rate0, disturbances=torques, method=method, rtol=rtol,
            atol=atol, fall_angle=fall_angle, output_dt=output_dt, max_steps=max_steps,
            as_arrays=as_arrays)
    t_end = _finite("t_end", t_end, 0.0, 1e6, lo_open=True, unit=" s")
    speed = _finite("speed", speed, -1e3, 1e3, unit=" m/s")
    roll0 = _finite("roll0", roll0, -1.4, 1.4, unit=" rad")
    steer0 = _finite("steer0", steer0, -1.4, 1.4, unit=" rad")
    roll_rate0 = _finite("roll_rate0", roll_rate0, -1e3, 1e3, unit=" rad/s")
    steer_rate0 = _finite("steer_rate0", steer_rate0, -1e3, 1e3, unit=" rad/s")
    rtol = max(_finite("rtol", rtol, 0.0, 1.0, lo_open=True), 100 * np.finfo(float).eps)
    atol = _finite("atol", atol, 0.0, 1e3, lo_open=True)
    fall_angle = _finite("fall_angle", fall_angle, 0.0, 1.5, lo_open=True, unit=" rad")
    steer_limit = _finite("steer_limit", steer_limit, 0.0, 1.5, lo_open=True, unit=" rad")
    if isinstance(max_step, bool) or not isinstance(max_step, int | float) or not max_step > 0:
        raise SimulationError(f"max_step = {max_step!r}: allowed: a number > 0 s (inf: none)")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise SimulationError(f"max_steps = {max_steps!r}: allowed: a whole number ≥ 1")
    if method not in rk.COMPILED_METHODS:
        raise SimulationError(f"method = {method!r}: allowed: "
                              f"{', '.join(rk.COMPILED_METHODS)}")
    try:
        prog = compile_inputs(torques, n=3)
    except InputError as exc:
        msg = str(exc)
        for name, slot in _INPUT_SLOT.items():
            msg = msg.replace(f"torques.{slot}", f"torques.{name}")
        raise SimulationError(msg) from None
    times = _output_times(t_end, t_eval, output_dt)
    try:
        q, u = model.upright(speed, roll0, steer0, roll_rate0, steer_rate0)
    except ValueError as exc:
        raise SimulationError(f"roll0, steer0 = {roll0!r}, {steer0!r}: {exc}") from None
    y0 = np.array([q[0], q[1], q[2], q[3], q[5], q[6], q[7], u[3], u[5], u[6]])
    status, T, Y, t_event, stats = rk.run(
        y0, t_end, times, rtol, atol, float(max_step), np.array([fall_angle, steer_limit]),
        _EVENTS, method, (model.P, model.nominal_pitch), _prog_tuple(prog), max_steps,
        progress=progress)
    run = {"method": method, "rtol": rtol, "atol": atol, "fall_angle": fall_angle,
           "steer_limit": steer_limit, "t_end": t_end, "status": int(status),
           "message": WHIPPLE_MESSAGES[int(status)], "t_event": float(t_event), **stats,
           "speed0": speed, "roll0": roll0,
           "steer0": steer0, "roll_rate0": roll_rate0, "steer_rate0": steer_rate0}
    data = whipple_run_data(model, T, Y, prog, run)
    return data if as_arrays else data.to_dataset()


def _joint_inputs(torques) -> dict | None:
    """The Whipple inputs (roll, steer, drive) as the input compiler's joints (lean, steer,
    wheel)."""
    if isinstance(torques, Mapping):
        unknown = set(torques) - set(TORQUES)
        if unknown:
            raise SimulationError(f"torques has unknown input(s) {sorted(unknown)}; allowed: "
                                  f"{', '.join(TORQUES)}")
        return {_INPUT_SLOT[k]: v for k, v in torques.items()}
    if torques is None:
        return None
    torques = list(torques)
    if len(torques) != 3:
        raise SimulationError(f"torques has {len(torques)} entries; allowed: 3 (roll, steer, "
                              "drive)")
    return dict(zip(("lean", "steer", "wheel"), torques, strict=True))


def input_view(Y: np.ndarray) -> np.ndarray:
    """The torque inputs' view of integrator states Y: (lean, steer, wheel) = (q4, q7, q6) and
    their rates (u4, u7, u6), as :func:`robi.whipple.nonlinear.whipple_rhs_into` builds it."""
    out = np.zeros((Y.shape[0], 6))
    out[:, 0], out[:, 1], out[:, 2] = Y[:, 3], Y[:, 5], Y[:, 4]
    out[:, 3], out[:, 4], out[:, 5] = Y[:, 7], Y[:, 9], Y[:, 8]
    return out


def whipple_run_data(model: WhippleBicycle, T: np.ndarray, Y: np.ndarray, prog, run: dict,
                     tau: np.ndarray | None = None) -> RunData:
    """Every output over ``time`` from sampled integrator states Y (see
    :data:`robi.whipple.nonlinear.STATE`) at times T (s); torques (roll, steer, drive; N m) from
    the inputs unless ``tau`` gives them per sample."""
    m = T.shape[0]
    if tau is None:
        tau = np.zeros((m, 3))
        rk.torques_batch(T, input_view(Y), _prog_tuple(prog), tau)  # lean, steer, wheel
    tau = np.ascontiguousarray(tau, dtype=float)
    kernel_T = np.ascontiguousarray(tau[:, [0, 2, 1]])  # (T4, T6, T7)
    q, u, ud = np.zeros((m, 8)), np.zeros((m, 8)), np.zeros((m, 8))
    energy, points = np.zeros((m, 3)), np.zeros((m, 5, 3))
    samples(Y, kernel_T, model.P, model.nominal_pitch, q, u, ud, energy, points)
    data = {
        "x_rear": q[:, 0], "y_rear": q[:, 1], "x_front": points[:, 0, 0],
        "y_front": points[:, 0, 1], "yaw": q[:, 2], "lean": q[:, 3], "pitch": q[:, 4],
        "rear_wheel_angle": q[:, 5], "steer": q[:, 6], "front_wheel_angle": q[:, 7],
        "yaw_rate": u[:, 2], "lean_rate": u[:, 3], "pitch_rate": u[:, 4],
        "rear_wheel_rate": u[:, 5], "steer_rate": u[:, 6], "front_wheel_rate": u[:, 7],
        "lean_acceleration": ud[:, 3], "steer_acceleration": ud[:, 6],
        "speed": u[:, 0] * np.cos(q[:, 2]) + u[:, 1] * np.sin(q[:, 2]),
        "kinetic_energy": energy[:, 0], "potential_energy": energy[:, 1],
        "total_energy": energy[:, 0] + energy[:, 1], "pitch_residual": -energy[:, 2],
    }
    variables = {k: (("time",), np.ascontiguousarray(v),
                     {"long_name": _VARS[k][0], "units": _VARS[k][1]}) for k, v in data.items()}
    variables["torque"] = (("time", "input"), tau,
                           {"long_name": _VARS["torque"][0], "units": "N m"})
    coords = {"time": (("time",), T, {"long_name": "time", "units": "s"}),
              "input": (("input",), np.array(TORQUES), {"long_name": "torque input"})}
    attrs = {"title": "nonlinear Whipple bicycle (Moore's coordinates)", "model": "whipple",
             "benchmark_parameters": model.params.model_dump_json(),
             "torque_roll": prog.descriptions[0], "torque_steer": prog.descriptions[1],
             "torque_drive": prog.descriptions[2], "robi_version": __version__,
             "units": "SI; angles in rad; ground axes x forward, y right, z down",
             **{k: (float(v) if isinstance(v, float) else v) for k, v in run.items()}}
    return RunData(variables, coords, attrs)
