"""Designing controllers on any model's linearisation (:meth:`BicycleModel.linearise`).

LQR at a speed, gain scheduling over speed, closed-loop eigenvalues, and a controller by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from robi.control.controller import Controller, pid
from robi.protocol import BicycleModel

__all__ = ["KINDS", "check_fits", "closed_loop_eigenvalues", "closed_loop_matrix",
           "gain_scheduled", "lean_forecast", "lqr", "make_controller", "sampled_loop_matrix",
           "sampled_loop_eigenvalues"]


def _columns(n_angles: int) -> list[int]:
    """Give the controller-state index of each entry of the model's linearised state.

    x = (angles, their rates); the controller's state is :data:`~robi.control.controller.STATE`
    or ``RIDER_STATE``.
    """
    return [0, 1, 2, 3] if n_angles == 2 else [0, 1, 5, 2, 3, 6]


def lqr(model: BicycleModel, speed: float, actuators: Sequence[str] | None = None,
        Q: Sequence[float] | None = None, R: Sequence[float] | float | None = None,
        integral: float | None = None, name: str | None = None) -> Controller:
    """Design an LQR on the model linearised about upright.

    It minimises ∫ xᵀ diag(Q) x + uᵀ diag(R) u dt over the chosen actuators, x = (lean, steer,
    rates), or with a leaning rider x = (lean, steer, rider lean, their rates). Unset options
    take the model's ``lqr_defaults`` (with a leaning rider the rider's lean and rate weighed
    as the steer's).

    Parameters
    ----------
    model : BicycleModel
        Any model.
    speed : float
        The design speed (m/s).
    actuators : sequence of str, optional
        "lean" and/or "steer", and with a leaning rider "rider_lean" (its hip torque): hands-free
        balance is ``("rider_lean",)``.
    Q : sequence of float, optional
        State weights (1/rad², 1/rad², 1/(rad/s)², 1/(rad/s)²), one per entry of x.
    R : float or sequence of float, optional
        Torque weights (1/(N m)²).
    integral : float, optional
        > 0 adds the lean integral as a state with this weight (1/(rad s)²), which removes the
        steady lean of a bicycle whose mass is off its mid-plane.
    name : str, optional
        A label.

    Raises
    ------
    ValueError
        Naming the option: an actuator the model does not have, Q of the wrong length, or
        actuators that cannot stabilise the model at this speed.
    """
    from scipy.linalg import solve_continuous_are

    d = model.lqr_defaults
    leaning = "rider_lean" in model.actuators
    allowed = ("lean", "steer", "rider_lean") if leaning else ("lean", "steer")
    actuators = d["actuators"] if actuators is None else tuple(actuators)
    if not actuators or any(a not in allowed for a in actuators) or len(set(actuators)) < len(
            actuators):
        raise ValueError(f"actuators = {actuators!r}: allowed: {', '.join(allowed[:-1])} and/or "
                         f"{allowed[-1]}" + ("" if leaning else " (rider_lean needs a leaning "
                                             "rider: rider.hinge)"))
    A, B = model.linearise(speed)
    m = A.shape[0]
    cols = [list(model.actuators).index(a) for a in actuators]
    if Q is None:
        q = tuple(float(v) for v in d["Q"])
        Q = q if not leaning else (q[0], q[1], q[1], q[2], q[3], q[3])
    if len(Q) != m:
        raise ValueError(f"Q = {tuple(Q)!r}: allowed: {m} weights, one per entry of x")
    R = d["R"] if R is None else R
    integral = d["integral"] if integral is None else float(integral)
    Bc = B[:, cols]
    Rm = np.diag(np.broadcast_to(np.asarray(R, float), (len(cols),)))
    Qm = np.diag(np.asarray(Q, float))
    if integral > 0:
        A = np.block([[A, np.zeros((m, 1))], [np.eye(1, m), np.zeros((1, 1))]])
        Bc = np.vstack([Bc, np.zeros((1, len(cols)))])
        Qm = np.diag([*np.asarray(Q, float), integral])
    try:
        P = solve_continuous_are(A, Bc, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError):
        raise ValueError(f"actuators = {actuators!r}: they cannot balance this {model.kind} "
                         f"model at {speed:g} m/s (the LQR problem has no solution)") from None
    Km = np.linalg.solve(Rm, Bc.T @ P)
    na, nx = (4, 7) if leaning else (3, 5)
    K = np.zeros((na, nx))
    state_cols = _columns(m // 2) + ([4] if integral > 0 else [])
    K[np.ix_(cols, state_cols)] = Km
    return Controller(K, schedule=np.array([speed]),
                      name=name or f"LQR at {speed:g} m/s on {' + '.join(actuators)} torque")


def gain_scheduled(model: BicycleModel, speeds: Sequence[float], **lqr_options) -> Controller:
    """LQR designed at each of ``speeds`` (m/s), interpolated over the measured speed."""
    speeds = np.asarray(sorted(speeds), float)
    Ks = np.stack([lqr(model, v, **lqr_options).gains[0] for v in speeds])
    return Controller(Ks, schedule=speeds,
                      name=f"gain-scheduled LQR ({speeds[0]:g}–{speeds[-1]:g} m/s)")


KINDS = ("none", "lqr", "scheduled", "pid")


def make_controller(kind: str, model: BicycleModel, speed: float, design_speed: float | None = None,
                    kp: float = 0.0, kd: float = 0.0, ki: float = 0.0, actuator: str = "steer",
                    limits: Sequence[float] | None = None, speed_hold: float | None = None,
                    period: float = 0.002, noise: Sequence[float] | None = None,
                    delay: int = 0, seed: int = 0,
                    actuators: Sequence[str] | None = None) -> Controller | None:
    """Make a controller by name, as the CLI and the web app ask for one.

    ``lqr`` at ``design_speed`` (default: ``speed``, m/s), ``scheduled`` LQR over 0.5 m/s to
    twice the speed, ``pid`` with the gains given (N m/rad, N m s/rad, N m/(rad s)) on
    ``actuator``, or ``none`` (None); then saturation ``limits`` (N m per actuator), a
    ``speed_hold`` (m/s, PI gains 20 and 10), the sampling ``period`` (s) and sensors
    (``noise``: standard deviations of lean, steer (rad), their rates (rad/s) and speed (m/s);
    ``delay`` in periods; ``seed``). ``actuators`` are the LQR's (default the model's
    ``lqr_defaults``; ``("rider_lean",)``: hands-free, for a leaning rider).
    """
    if kind not in KINDS:
        raise ValueError(f"controller = {kind!r}: allowed: {', '.join(KINDS)}")
    if kind == "none":
        return None
    design = design_speed or max(abs(speed), 0.1)
    if kind == "lqr":
        ctrl = lqr(model, design, actuators=actuators)
    elif kind == "scheduled":
        ctrl = gain_scheduled(model, np.linspace(0.5, 2.0 * max(design, abs(speed)), 8),
                              actuators=actuators)
    else:
        ctrl = pid(kp, kd, ki, actuator=actuator, leaning="rider_lean" in model.actuators)
    ctrl = replace(ctrl, period=period)
    if ctrl.leaning:  # three limits or five noise figures leave the rider's free and exact
        if limits is not None and len(limits) == 3:
            limits = (*limits, np.inf)
        if noise is not None and len(noise) == 5:
            noise = (*noise, 0.0, 0.0)
    if limits is not None:
        ctrl = ctrl.with_limits(limits=limits)
    if speed_hold is not None:
        ctrl = ctrl.with_speed_hold(speed_hold, kp=20.0, ki=10.0)
    if noise is not None or delay:
        ctrl = ctrl.with_sensors(noise, delay, seed)
    return ctrl


def closed_loop_eigenvalues(model: BicycleModel, controller: Controller,
                            speed: float) -> np.ndarray:
    """Give the eigenvalues (1/s) of the linearised closed loop at ``speed`` (m/s).

    Continuous time, without sampling, noise or delay; the lean integral as a last state (when
    the controller uses it).
    """
    ev = np.linalg.eigvals(closed_loop_matrix(model, controller, speed))
    return ev[np.lexsort((ev.imag, ev.real))]


def closed_loop_matrix(model: BicycleModel, controller: Controller, speed: float) -> np.ndarray:
    """Give the linearised closed loop's state matrix (1/s) at ``speed`` (m/s).

    Its state: the model's (angles, then their rates), and the lean integral last when the
    controller uses it; continuous time, as :func:`closed_loop_eigenvalues`.
    """
    check_fits(model, controller)
    A, B = model.linearise(speed)
    K = controller.gain_at(speed)
    m = A.shape[0]
    Kx = K[:, _columns(m // 2)]
    Acl = np.zeros((m + 1, m + 1))
    Acl[:m, :m] = A - B @ Kx
    Acl[:m, m] = -B @ K[:, 4]
    Acl[m, 0] = 1.0
    return Acl if np.any(K[:, 4]) else Acl[:m, :m]


def sampled_loop_matrix(model: BicycleModel, controller: Controller,
                        speed: float) -> np.ndarray:
    """Give the linearised sampled loop's transition matrix over one period at ``speed`` (m/s).

    What a run does near upright: the bicycle linearised (``model.linearise``) under the
    controller's torques held over each ``period`` (zero-order hold), computed from what was
    measured ``delay`` periods before, the lean integral summed once a period. Its state: the
    model's now, then its ``delay`` earlier samples, then the lean integral (where the gains use
    it). Saturation and rate limits are not in it (they hold only while the torques stay inside
    them); nor are noise, a reference or a speed hold.
    """
    import scipy.linalg

    check_fits(model, controller)
    A, B = model.linearise(speed)
    T, d = controller.period, int(controller.delay)
    K = controller.gain_at(speed)
    n, r = A.shape[0], B.shape[1]
    Kx, Ki = K[:, _columns(n // 2)], K[:, 4]
    M = np.zeros((n + r, n + r))
    M[:n, :n], M[:n, n:] = A * T, B * T
    E = scipy.linalg.expm(M)  # the hold: [[Ad, Bd], [0, I]]
    Ad, Bd = E[:n, :n], E[:n, n:]
    integral = bool(np.any(Ki))
    size = n * (d + 1) + integral
    P = np.zeros((size, size))
    P[:n, :n] = Ad
    P[:n, d * n:(d + 1) * n] -= Bd @ Kx  # the torques from the sample d periods back
    for j in range(1, d + 1):  # the samples shift back
        P[j * n:(j + 1) * n, (j - 1) * n:j * n] = np.eye(n)
    if integral:
        P[:n, -1] = -Bd @ Ki
        P[-1, -1] = 1.0
        P[-1, d * n] = T  # the delayed lean, summed after the torques are set
    return P


def sampled_loop_eigenvalues(model: BicycleModel, controller: Controller,
                             speed: float) -> np.ndarray:
    """Give the eigenvalues z of :func:`sampled_loop_matrix` (per period; stable: all |z| < 1).

    ln(z)/period is the continuous rate (1/s) each stands for, and tends to the eigenvalues
    of :func:`closed_loop_eigenvalues` as the period goes to zero without delay.
    """
    z = np.linalg.eigvals(sampled_loop_matrix(model, controller, speed))
    return z[np.argsort(-np.abs(z), kind="stable")]


#: the time step (s) of :func:`lean_forecast`'s rows, as the sampled loop reads them
FORECAST_STEP = 0.01


def lean_forecast(model: BicycleModel, controller: Controller, speed: float,
                  horizon: float) -> np.ndarray | None:
    """Give the lean the linearised closed loop forecasts from each controller state.

    Row j, column s: the lean (rad) at time j·h (h = :data:`FORECAST_STEP` s, j = 0 …
    ⌈horizon/h⌉ + 1) after a start with controller state s at one unit (rad, rad/s; the lean
    integral in rad s) and every other at zero: the lean row of e^{A t}, A the closed loop's
    (:func:`closed_loop_matrix`) at ``speed`` (m/s), in the controller's state order. The
    sampled loop uses it to stop a run once its lean band is decided kept
    (:func:`robi.integrate.sampled.closed_loop`).

    None where the linearised loop does not describe the runs near upright: a closed loop
    that is not asymptotically stable (the nonlinear loop then wanders from upright, e.g.
    ROBI's free steer spinning under a lean PID), a controller with sensor noise or delay, a
    reference or an offset.
    """
    import scipy.linalg

    if (np.any(controller.noise) or controller.delay or np.any(controller.reference)
            or np.any(controller.offset)):
        return None
    Acl = closed_loop_matrix(model, controller, speed)
    if not np.linalg.eigvals(Acl).real.max() < 0:
        return None
    m = Acl.shape[0] - int(np.any(controller.gain_at(speed)[:, 4]))  # the model's states
    E = scipy.linalg.expm(Acl * FORECAST_STEP)
    n = int(np.ceil(horizon / FORECAST_STEP)) + 2
    rows = np.zeros((1, Acl.shape[0]))
    rows[0, 0] = 1.0
    while rows.shape[0] < n:  # rows k … 2k−1 are rows 0 … k−1 times e^{A k h}
        rows = np.vstack([rows, rows @ E])
        E = E @ E
    rows = rows[:n]
    out = np.zeros((rows.shape[0], controller.gains.shape[2]))
    out[:, _columns(m // 2)] = rows[:, :m]
    if Acl.shape[0] > m:  # the lean integral
        out[:, 4] = rows[:, m]
    return out


def check_fits(model: BicycleModel, controller: Controller) -> None:
    """Refuse (ValueError, in words) a controller made for a model with(out) a leaning rider."""
    if controller.actuators != len(model.actuators):
        have = "a leaning rider" if controller.leaning else "no leaning rider"
        need = "one" if len(model.actuators) > 3 else "none"
        raise ValueError(f"controller: made for a bicycle with {have} ({controller.actuators} "
                         f"actuators); this {model.kind} model has {need} "
                         f"({len(model.actuators)}: {', '.join(model.actuators)})")
