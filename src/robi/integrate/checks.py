"""Checks every simulate shares, public for plug-in models (robi.models).

As SciPy's ``_ivp/common.py`` holds ``validate_tol`` and ``validate_max_step``: finite numbers in
a range, output times, step limits, method names. Each refusal names the field, the value and
what is allowed.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence

import numpy as np

from robi.inputs import ACTUATORS, InputError, InputProgram, compile_inputs

__all__ = ["MAX_OUTPUT_POINTS", "MESSAGES", "SimulationError", "check_max_step", "check_start",
           "end_message",
           "check_max_steps", "check_method", "check_tolerances", "finite", "output_times",
           "torque_program"]

MAX_OUTPUT_POINTS = 2_000_000
#: status → message, as :func:`scipy.integrate.solve_ivp` words them (1: the first event)
MESSAGES = {
    0: "The solver successfully reached the end of the integration interval.",
    1: "A termination event occurred: the bicycle fell (|lean| reached fall_angle).",
    2: "A termination event occurred: a rider's |rider_lean| reached the hip's range of "
       "motion.",
    -1: "Integration step failed.",
    -2: "Cancelled.",
}


#: what each terminal event's |y| is, in words (a model's ``event_words`` names its events)
_LIMIT_WORDS = {"lean": ("the bicycle fell", "its lean", "the fall angle"),
                "steer": ("it stopped", "the steer", "the steer limit"),
                "rider_lean": ("it stopped", "the rider's lean on the hip",
                               "the hip's range of motion")}


def end_message(model, status: int, t_event: float, limits: Sequence[float],
                t_end: float) -> str:
    """Say how a run ended, in the field's words, angles in degrees.

    "The run reached the end, t = 10 s."; "The bicycle fell at t = 3.97 s: its lean reached
    90° (the fall angle)." Event ``k`` (status ``k``) is named by the model's ``event_words[k - 1]``
    (lean, steer, rider_lean); a model without them, or another status, keeps its
    ``messages``.
    """
    words = getattr(model, "event_words", None)
    if status == 0:
        return f"The run reached the end, t = {t_end:g} s."
    if status >= 1 and words is not None and status <= len(words) and \
            words[status - 1] in _LIMIT_WORDS:
        what, which, limit = _LIMIT_WORDS[words[status - 1]]
        angle = math.degrees(float(limits[status - 1]))
        return (f"{what[0].upper()}{what[1:]} at t = {t_event:.4g} s: {which} reached "
                f"{angle:.4g}° ({limit}).")
    return model.messages[int(status)]


class SimulationError(ValueError):
    """A simulation request that cannot be run; the message names the field, value and rule."""


def finite(name: str, value: object, lo: float = -math.inf, hi: float = math.inf,
           lo_open: bool = False, unit: str = "") -> float:
    """Check that ``value`` is a number in [lo, hi] (or (lo, hi] with ``lo_open``).

    Returns it as a float, else raises :class:`SimulationError`; ``unit`` (e.g. " rad") goes
    into the message.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise SimulationError(f"{name} = {value!r}: must be a number{unit}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        left = "(" if lo_open else "["
        raise SimulationError(f"{name} = {value!r}: allowed: a finite number in {left}{lo}, {hi}]"
                              f"{unit}")
    return v


def check_start(lean0: float, steer0: float, lean_rate0: float, steer_rate0: float,
                angle: float = 1e3, rate: float = 1e5) -> tuple[list[float], list[float]]:
    """Check a start: lean and steer within ±``angle`` (rad), their rates within ±``rate``.

    Returns ([lean0, steer0], [lean_rate0, steer_rate0]) as floats (rad, rad/s).
    """
    start = [finite(k, v, -angle, angle, unit=" rad") for k, v in (("lean0", lean0),
                                                                   ("steer0", steer0))]
    rates = [finite(k, v, -rate, rate, unit=" rad/s")
             for k, v in (("lean_rate0", lean_rate0), ("steer_rate0", steer_rate0))]
    return start, rates


def check_tolerances(rtol: float, atol: float) -> tuple[float, float]:
    """Check (rtol, atol); rtol below 100 machine epsilons is raised to that, as SciPy does.

    A raised rtol is said in a :class:`UserWarning` (the run's ``rtol`` attribute is the one
    used).
    """
    rtol = finite("rtol", rtol, 0.0, 1.0, lo_open=True)
    floor = 100 * np.finfo(float).eps
    if rtol < floor:
        warnings.warn(f"rtol = {rtol!r} is below 100 machine epsilons; the run uses rtol = "
                      f"{floor:.3g}", UserWarning, stacklevel=3)
        rtol = floor
    return rtol, finite("atol", atol, 0.0, 1e3, lo_open=True)


def check_max_step(max_step: float) -> float:
    """Check the largest step (s): a number > 0, inf for none."""
    if isinstance(max_step, bool) or not isinstance(max_step, int | float) or not max_step > 0:
        raise SimulationError(f"max_step = {max_step!r}: allowed: a number > 0 s (inf: none)")
    return float(max_step)


def check_max_steps(max_steps: int) -> int:
    """Check the most steps a run may take: a whole number ≥ 1."""
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise SimulationError(f"max_steps = {max_steps!r}: allowed: a whole number ≥ 1")
    return max_steps


def check_method(method: str, allowed: Sequence[str]) -> str:
    """Check that ``method`` is one of ``allowed``."""
    if method not in allowed:
        raise SimulationError(f"method = {method!r}: allowed: {', '.join(allowed)}")
    return method


def output_times(t_end: float, t_eval, output_dt: float) -> np.ndarray:
    """Give the output times (s).

    ``t_eval`` checked, or every ``output_dt`` (s) from 0 to ``t_end`` (and ``t_end`` itself);
    at most :data:`MAX_OUTPUT_POINTS`.
    """
    if t_eval is not None:
        times = np.asarray(t_eval, dtype=float)
        if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
            raise SimulationError("t_eval: allowed: a non-empty 1-D list of finite times (s)")
        if np.any(np.diff(times) <= 0) or times[0] < 0 or times[-1] > t_end:
            raise SimulationError(f"t_eval: allowed: strictly increasing times in [0, {t_end}] s")
    else:
        dt = finite("output_dt", output_dt, 0.0, t_end, lo_open=True, unit=" s")
        n = int(math.floor(t_end / dt + 1e-9))
        if n + 2 > MAX_OUTPUT_POINTS:
            raise SimulationError(
                f"output_dt = {dt}: gives {n + 1} points; allowed: at most {MAX_OUTPUT_POINTS}"
            )
        times = np.minimum(np.arange(n + 1) * dt, t_end)
        if t_end - times[-1] > 1e-9 * t_end:
            times = np.append(times, t_end)
    if times.size > MAX_OUTPUT_POINTS:
        raise SimulationError(f"t_eval: {times.size} points; allowed: at most {MAX_OUTPUT_POINTS}")
    return np.ascontiguousarray(times)


def torque_program(torques, held: bool = False, field_name: str = "torques",
                   actuators: Sequence[str] = ACTUATORS) -> InputProgram:
    """Compile the torque inputs of a model's actuators (N m; lean, steer, wheel by default).

    Refusals are :class:`SimulationError`; ``held`` gives each a slot a controller rewrites
    (then ``torques`` must be a mapping or None).
    """
    if held and torques is not None and not isinstance(torques, Mapping):
        raise SimulationError(f"{field_name}: allowed: a mapping {{lean, steer, wheel: input}}")
    try:
        return compile_inputs(torques, held=held, field_name=field_name, names=actuators)
    except InputError as exc:
        raise SimulationError(str(exc)) from None
