"""Designing controllers on any model's linearisation (:meth:`BicycleModel.linearise`).

LQR at a speed, gain scheduling over speed, closed-loop eigenvalues, and a controller by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from robi.control.controller import Controller, pid
from robi.protocol import ACTUATORS, BicycleModel

__all__ = ["KINDS", "closed_loop_eigenvalues", "gain_scheduled", "lqr", "make_controller"]


#: why a model with a leaning rider has no controller yet
LEANING_RIDER_CONTROL = (
    "controller: not available for a bicycle with a leaning rider (rider.hinge) yet: the "
    "controllers measure lean, steer and their rates and drive the lean, steer and wheel "
    "torques; run it open loop (torques, including rider_lean), or lock the hinge (a rider "
    "without rider.hinge)")


def lqr(model: BicycleModel, speed: float, actuators: Sequence[str] | None = None,
        Q: Sequence[float] | None = None, R: Sequence[float] | float | None = None,
        integral: float | None = None, name: str | None = None) -> Controller:
    """Design an LQR on the model linearised about upright.

    It minimises ∫ xᵀ diag(Q) x + uᵀ diag(R) u dt over the chosen actuators, x = (lean, steer,
    rates). Unset options take the model's ``lqr_defaults``.

    Parameters
    ----------
    model : BicycleModel
        Any model.
    speed : float
        The design speed (m/s).
    actuators : sequence of str, optional
        "lean" and/or "steer".
    Q : sequence of float, optional
        State weights (1/rad², 1/rad², 1/(rad/s)², 1/(rad/s)²).
    R : float or sequence of float, optional
        Torque weights (1/(N m)²).
    integral : float, optional
        > 0 adds the lean integral as a fifth state with this weight (1/(rad s)²), which
        removes the steady lean of a bicycle whose mass is off its mid-plane.
    name : str, optional
        A label.
    """
    from scipy.linalg import solve_continuous_are

    d = model.lqr_defaults
    actuators = d["actuators"] if actuators is None else tuple(actuators)
    Q = d["Q"] if Q is None else Q
    R = d["R"] if R is None else R
    integral = d["integral"] if integral is None else float(integral)
    cols = [ACTUATORS.index(a) for a in actuators]
    if not cols or any(a not in ACTUATORS[:2] for a in actuators):
        raise ValueError(f"actuators = {actuators!r}: allowed: lean and/or steer")
    if tuple(model.actuators) != ACTUATORS:
        raise ValueError(LEANING_RIDER_CONTROL)
    A, B = model.linearise(speed)
    Bc = B[:, cols]
    Rm = np.diag(np.broadcast_to(np.asarray(R, float), (len(cols),)))
    Qm = np.diag(np.asarray(Q, float))
    if integral > 0:
        A = np.block([[A, np.zeros((4, 1))], [np.eye(1, 4), np.zeros((1, 1))]])
        Bc = np.vstack([Bc, np.zeros((1, len(cols)))])
        Qm = np.diag([*np.asarray(Q, float), integral])
    P = solve_continuous_are(A, Bc, Qm, Rm)
    K = np.zeros((3, 5))
    K[np.ix_(cols, range(A.shape[0]))] = np.linalg.solve(Rm, Bc.T @ P)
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
                    delay: int = 0, seed: int = 0) -> Controller | None:
    """Make a controller by name, as the CLI and the web app ask for one.

    ``lqr`` at ``design_speed`` (default: ``speed``, m/s), ``scheduled`` LQR over 0.5 m/s to
    twice the speed, ``pid`` with the gains given (N m/rad, N m s/rad, N m/(rad s)) on
    ``actuator``, or ``none`` (None); then saturation ``limits`` (N m per actuator), a
    ``speed_hold`` (m/s, PI gains 20 and 10), the sampling ``period`` (s) and sensors
    (``noise``: standard deviations of lean, steer (rad), their rates (rad/s) and speed (m/s);
    ``delay`` in periods; ``seed``).
    """
    if kind not in KINDS:
        raise ValueError(f"controller = {kind!r}: allowed: {', '.join(KINDS)}")
    if kind == "none":
        return None
    design = design_speed or max(abs(speed), 0.1)
    if kind == "lqr":
        ctrl = lqr(model, design)
    elif kind == "scheduled":
        ctrl = gain_scheduled(model, np.linspace(0.5, 2.0 * max(design, abs(speed)), 8))
    else:
        ctrl = pid(kp, kd, ki, actuator=actuator)
    ctrl = replace(ctrl, period=period)
    if limits is not None:
        ctrl = ctrl.with_limits(limits=limits)
    if speed_hold is not None:
        ctrl = ctrl.with_speed_hold(speed_hold, kp=20.0, ki=10.0)
    if noise is not None or delay:
        ctrl = ctrl.with_sensors(noise if noise is not None else (0.0,) * 5, delay, seed)
    return ctrl


def closed_loop_eigenvalues(model: BicycleModel, controller: Controller,
                            speed: float) -> np.ndarray:
    """Give the eigenvalues (1/s) of the linearised closed loop at ``speed`` (m/s).

    Continuous time, without sampling, noise or delay; the lean integral as a fifth state.
    """
    A, B = model.linearise(speed)
    K = controller.gain_at(speed)
    Acl = np.zeros((5, 5))
    Acl[:4, :4] = A - B @ K[:, :4]
    Acl[:4, 4] = -B @ K[:, 4]
    Acl[4, 0] = 1.0
    ev = np.linalg.eigvals(Acl if np.any(K[:, 4]) else Acl[:4, :4])
    return ev[np.lexsort((ev.imag, ev.real))]
