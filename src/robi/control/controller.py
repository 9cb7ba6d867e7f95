"""Balance it: sampled-data controllers on lean, steer and wheel torque, for any model.

The thesis' future work.

A :class:`Controller` is a digital state feedback, run every ``period`` seconds with the torques
held in between (zero-order hold), in compiled code beside the integrator:

    x = (lean, steer, lean rate, steer rate, ∫lean dt)   measured (noise, delay optional)
    u = u0 − K(v) x                                        K: 3×5, interpolated over speed v
    u_wheel += kp_v (v_ref − v) + ki_v ∫(v_ref − v) dt     optional speed hold
    u ← rate-limited, then saturated                       per actuator (lean, steer, wheel)

which covers PD and PID on lean (:func:`pid`), LQR designed on the linearised model at a speed
(:func:`lqr`), gain scheduling over speed (:func:`gain_scheduled`) and speed control
(:meth:`Controller.with_speed_hold`). Units: rad, rad/s, m/s, N m, s. The actuators are every
model's three inputs (:data:`robi.protocol.ACTUATORS`: lean, steer and wheel torque, in the one
sign convention: a positive wheel torque speeds the bicycle up); the speed v comes from the
model's wheel-speed sensor (:attr:`robi.protocol.BicycleModel.sensors`).

**A leaning rider** adds the rider's lean and its rate to x (:data:`RIDER_STATE`, 7 entries)
and the rider's hip torque ``rider_lean`` to u (4 actuators): K is then 4×7. Hands-free
balance is a K whose only non-zero row is the rider's.

The design functions (:mod:`robi.control.design`) use only the model interface;
:func:`robi.simulation.simulate` runs a model under a controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from robi.protocol import ACTUATORS

__all__ = ["RIDER_STATE", "STATE", "Controller", "pid"]

#: the controller's state x, in this order (rad, rad, rad/s, rad/s, rad s)
STATE = ("lean", "steer", "lean_rate", "steer_rate", "lean_integral")
#: with a leaning rider: its lean (rad) and lean rate (rad/s) after :data:`STATE`
RIDER_STATE = (*STATE, "rider_lean", "rider_lean_rate")
#: the shapes K may have: (actuators, state)
SHAPES = ((3, 5), (4, 7))


@dataclass(frozen=True)
class Controller:
    """A sampled state-feedback controller (see the module docstring).

    Parameters
    ----------
    gains
        K, shape (3, 5) or (n, 3, 5) for a schedule over ``schedule`` speeds (m/s); rows are the
        actuators (lean, steer, wheel), columns :data:`STATE`. With a leaning rider (4, 7):
        rows lean, steer, wheel, rider_lean; columns :data:`RIDER_STATE`.
    schedule
        The speeds (m/s) of a gain schedule, increasing; K is interpolated linearly (held constant
        outside).
    reference
        x_ref (5, or 7): the state the controller drives to (default upright, zero).
    offset
        u0 (one per actuator, N m).
    limits
        Saturation |u_i| ≤ limits_i (N m); inf: none.
    rate_limits
        |du_i/dt| ≤ rate_limits_i (N m/s); inf: none.
    period
        The sampling period (s).
    noise
        Standard deviations of the measured lean, steer (rad), rates (rad/s) and speed (m/s)
        (and a leaning rider's lean, rad, and rate, rad/s), Gaussian, from ``seed``.
    delay
        The measurement is this many periods old.
    speed_ref, speed_kp, speed_ki
        The speed hold on the wheel torque (m/s, N m s/m, N m/m).
    name
        A label.
    """

    gains: np.ndarray
    schedule: np.ndarray = field(default_factory=lambda: np.zeros(1))
    reference: np.ndarray | None = None
    offset: np.ndarray | None = None
    limits: np.ndarray | None = None
    rate_limits: np.ndarray | None = None
    period: float = 0.002
    noise: np.ndarray | None = None
    delay: int = 0
    seed: int = 0
    speed_ref: float = math.nan
    speed_kp: float = 0.0
    speed_ki: float = 0.0
    name: str = "controller"

    def __post_init__(self) -> None:
        """Check every field (ValueError names it) and store the arrays' float copies."""
        K = np.asarray(self.gains, float)
        if K.ndim == 2:
            K = K[None]
        if K.ndim != 3 or K.shape[1:] not in SHAPES or not np.all(np.isfinite(K)):
            raise ValueError(f"gains: allowed: finite (3, 5) or (n, 3, 5) arrays (a leaning "
                             f"rider's: (4, 7) or (n, 4, 7)), got shape {np.shape(self.gains)}")
        na, nx = K.shape[1:]
        defaults = {"reference": np.zeros(nx), "offset": np.zeros(na),
                    "limits": np.full(na, np.inf), "rate_limits": np.full(na, np.inf),
                    "noise": np.zeros(nx)}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        s = np.atleast_1d(np.asarray(self.schedule, float))
        if s.shape != (K.shape[0],) or np.any(np.diff(s) <= 0) or not np.all(np.isfinite(s)):
            raise ValueError(f"schedule: allowed: {K.shape[0]} increasing speeds (m/s), one per "
                             f"gain matrix, got {s.tolist()}")
        object.__setattr__(self, "gains", K)
        object.__setattr__(self, "schedule", s)
        for name, n in (("reference", nx), ("offset", na), ("limits", na), ("rate_limits", na),
                        ("noise", nx)):
            v = np.asarray(getattr(self, name), float).reshape(-1)
            if v.shape != (n,) or np.any(np.isnan(v)):
                raise ValueError(f"{name} = {getattr(self, name)!r}: allowed: {n} numbers")
            if name in ("reference", "offset") and not np.all(np.isfinite(v)):
                raise ValueError(f"{name} = {v.tolist()}: allowed: finite numbers")
            if name in ("limits", "rate_limits") and np.any(v <= 0):
                raise ValueError(f"{name} = {v.tolist()}: allowed: numbers > 0 (inf: none)")
            if name == "noise" and (np.any(v < 0) or not np.all(np.isfinite(v))):
                raise ValueError(f"noise = {v.tolist()}: allowed: standard deviations ≥ 0")
            object.__setattr__(self, name, v)
        if not (math.isfinite(self.period) and 1e-5 <= self.period <= 0.5):
            raise ValueError(f"period = {self.period!r}: allowed: 1e-5 to 0.5 s")
        if not (isinstance(self.delay, int) and 0 <= self.delay <= 1000):
            raise ValueError(f"delay = {self.delay!r}: allowed: a whole number of periods, 0–1000")

    @property
    def actuators(self) -> int:
        """Number of actuators it drives: 3, or 4 with a leaning rider's hip torque."""
        return self.gains.shape[1]

    @property
    def leaning(self) -> bool:
        """Whether it is a leaning rider's controller (K 4×7)."""
        return self.gains.shape[1] == 4

    def with_limits(self, limits: Sequence[float] | None = None,
                    rate_limits: Sequence[float] | None = None) -> Controller:
        """Copy the controller with saturation (N m) and rate limits (N m/s) per actuator."""
        return replace(self, limits=np.asarray(limits if limits is not None else self.limits,
                                               float),
                       rate_limits=np.asarray(rate_limits if rate_limits is not None
                                              else self.rate_limits, float))

    def with_speed_hold(self, speed: float, kp: float, ki: float = 0.0) -> Controller:
        """Add a PI speed hold on the wheel (drive) torque: v → ``speed`` (m/s)."""
        return replace(self, speed_ref=float(speed), speed_kp=float(kp), speed_ki=float(ki))

    def with_sensors(self, noise: Sequence[float] | None = None, delay: int = 0,
                     seed: int = 0) -> Controller:
        """Measurement noise (standard deviations, :data:`STATE` units then m/s) and delay.

        Default no noise; a leaning rider's controller takes two more (its lean and rate).
        """
        if noise is None:
            noise = np.zeros(self.gains.shape[2])
        return replace(self, noise=np.asarray(noise, float), delay=int(delay), seed=int(seed))

    def gain_at(self, speed: float) -> np.ndarray:
        """K (3×5, or 4×7) at a speed (m/s)."""
        s, K = self.schedule, self.gains
        if s.size == 1:
            return K[0]
        j = int(np.clip(np.searchsorted(s, speed) - 1, 0, s.size - 2))
        w = float(np.clip((speed - s[j]) / (s[j + 1] - s[j]), 0.0, 1.0))
        return (1 - w) * K[j] + w * K[j + 1]

    @property
    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(floats, gains, schedule) for the compiled loop."""
        f = np.concatenate([self.reference, self.offset, self.limits, self.rate_limits,
                            self.noise, [self.period, self.speed_ref, self.speed_kp,
                                         self.speed_ki, float(self.delay), float(self.seed)]])
        return f, np.ascontiguousarray(self.gains), np.ascontiguousarray(self.schedule)


def pid(kp: float, kd: float = 0.0, ki: float = 0.0, actuator: str = "steer",
        name: str | None = None, leaning: bool = False) -> Controller:
    """Make a PD or PID on the lean angle through one actuator.

    u = kp·lean + kd·lean rate + ki·∫lean dt. With the steer actuator and gains of the right
    sign this steers into the fall; with the lean actuator (negative gains) it pushes the
    bicycle upright directly.

    Parameters
    ----------
    kp, kd, ki : float
        Gains (N m/rad, N m s/rad, N m/(rad s)).
    actuator : str
        "lean", "steer" or "wheel" (or "rider_lean", a leaning rider's hip torque).
    name : str, optional
        A label.
    leaning : bool
        For a model with a leaning rider (K 4×7); implied by ``actuator="rider_lean"``.
    """
    names = (*ACTUATORS, "rider_lean")
    if actuator not in names:
        raise ValueError(f"actuator = {actuator!r}: allowed: {', '.join(names)}")
    leaning = leaning or actuator == "rider_lean"
    K = np.zeros((4, 7) if leaning else (3, 5))
    row = names.index(actuator)
    K[row, 0], K[row, 2], K[row, 4] = -kp, -kd, -ki  # u = −K x
    return Controller(K, name=name or f"PID on lean → {actuator} torque")
