"""Balance it: sampled-data controllers on lean, steer and wheel torque, for ROBI and the Whipple
bicycle (the thesis' future work).

A :class:`Controller` is a digital state feedback, run every ``period`` seconds with the torques
held in between (zero-order hold), in compiled code beside the integrator:

    x = (lean, steer, lean rate, steer rate, ∫lean dt)   measured (noise, delay optional)
    u = u0 − K(v) x                                        K: 3×5, interpolated over speed v
    u_wheel += kp_v (v_ref − v) + ki_v ∫(v_ref − v) dt     optional speed hold
    u ← rate-limited, then saturated                       per actuator (lean, steer, wheel)

which covers PD and PID on lean (:func:`pid`), LQR designed on the linearised model at a speed
(:func:`lqr`), gain scheduling over speed (:func:`gain_scheduled`) and speed control
(:meth:`Controller.with_speed_hold`). Units: rad, rad/s, m/s, N m, s. The actuators are the
models' three inputs: ROBI's lean, steer and front-wheel torques; the Whipple bicycle's roll,
steer and rear-wheel drive torques. The speed v is ROBI's R·θ̇ or the Whipple bicycle's −r_R·u6
(a wheel-speed sensor). The speed hold drives forward in both models (on the Whipple
bicycle, whose axles point right, forward drive torque is negative).

:func:`simulate_controlled` runs a bicycle (either model) with a controller and disturbances
(torque inputs added to the controller's, e.g. a lateral push; and a step in the rider's
position at a given time) and returns the run as :func:`robi.simulate` does, with the
controller's torques.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from robi._jit import jit
from robi.arm.simulate import MESSAGES, SimulationError, _finite, _output_times
from robi.bicycle import Bicycle
from robi.inputs import InputError, InputProgram, compile_inputs
from robi.integrate import rk

__all__ = ["KINDS", "LQR_DEFAULTS", "Controller", "Plant", "closed_loop_eigenvalues",
           "gain_scheduled", "lqr", "make_controller", "pid", "simulate_controlled"]

ACTUATORS = ("lean", "steer", "wheel")
STATE = ("lean", "steer", "lean_rate", "steer_rate", "lean_integral")


@dataclass(frozen=True)
class Controller:
    """A sampled state-feedback controller (see the module docstring).

    Args:
        gains: K, shape (3, 5) or (n, 3, 5) for a schedule over ``schedule`` speeds (m/s);
            rows are the actuators (lean, steer, wheel), columns :data:`STATE`.
        schedule: the speeds (m/s) of a gain schedule, increasing; K is interpolated linearly
            (held constant outside).
        reference: x_ref (5): the state the controller drives to (default upright, zero).
        offset: u0 (3, N m).
        limits: saturation |u_i| ≤ limits_i (N m); inf: none.
        rate_limits: |du_i/dt| ≤ rate_limits_i (N m/s); inf: none.
        period: the sampling period (s).
        noise: standard deviations of the measured lean, steer (rad), rates (rad/s) and speed
            (m/s), Gaussian, from ``seed``.
        delay: the measurement is this many periods old.
        speed_ref, speed_kp, speed_ki: the speed hold on the wheel torque (m/s, N m s/m, N m/m).
        name: a label.
    """

    gains: np.ndarray
    schedule: np.ndarray = field(default_factory=lambda: np.zeros(1))
    reference: np.ndarray = field(default_factory=lambda: np.zeros(5))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    limits: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    rate_limits: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    period: float = 0.002
    noise: np.ndarray = field(default_factory=lambda: np.zeros(5))
    delay: int = 0
    seed: int = 0
    speed_ref: float = math.nan
    speed_kp: float = 0.0
    speed_ki: float = 0.0
    name: str = "controller"

    def __post_init__(self) -> None:
        K = np.asarray(self.gains, float)
        if K.ndim == 2:
            K = K[None]
        if K.ndim != 3 or K.shape[1:] != (3, 5) or not np.all(np.isfinite(K)):
            raise ValueError(f"gains: allowed: finite (3, 5) or (n, 3, 5) arrays, got shape "
                             f"{np.shape(self.gains)}")
        s = np.atleast_1d(np.asarray(self.schedule, float))
        if s.shape != (K.shape[0],) or np.any(np.diff(s) <= 0) or not np.all(np.isfinite(s)):
            raise ValueError(f"schedule: allowed: {K.shape[0]} increasing speeds (m/s), one per "
                             f"gain matrix, got {s.tolist()}")
        object.__setattr__(self, "gains", K)
        object.__setattr__(self, "schedule", s)
        for name, n in (("reference", 5), ("offset", 3), ("limits", 3), ("rate_limits", 3),
                        ("noise", 5)):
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

    def with_limits(self, limits: Sequence[float] | None = None,
                    rate_limits: Sequence[float] | None = None) -> Controller:
        """The same controller with saturation (N m) and rate limits (N m/s) per actuator."""
        return replace(self, limits=np.asarray(limits if limits is not None else self.limits,
                                               float),
                       rate_limits=np.asarray(rate_limits if rate_limits is not None
                                              else self.rate_limits, float))

    def with_speed_hold(self, speed: float, kp: float, ki: float = 0.0) -> Controller:
        """Add a PI speed hold on the wheel (drive) torque: v → ``speed`` (m/s)."""
        return replace(self, speed_ref=float(speed), speed_kp=float(kp), speed_ki=float(ki))

    def with_sensors(self, noise: Sequence[float] = (0, 0, 0, 0, 0), delay: int = 0,
                     seed: int = 0) -> Controller:
        """Measurement noise (standard deviations, :data:`STATE` units then m/s) and delay."""
        return replace(self, noise=np.asarray(noise, float), delay=int(delay), seed=int(seed))

    def gain_at(self, speed: float) -> np.ndarray:
        """K (3×5) at a speed (m/s)."""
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
        name: str | None = None) -> Controller:
    """PD or PID on the lean angle through one actuator: u = kp·lean + kd·lean rate +
    ki·∫lean dt (N m per rad, rad/s, rad s). With the steer actuator and gains of the right
    sign this steers into the fall; with the lean actuator (negative gains) it pushes the
    bicycle upright directly."""
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator = {actuator!r}: allowed: {', '.join(ACTUATORS)}")
    K = np.zeros((3, 5))
    row = ACTUATORS.index(actuator)
    K[row, 0], K[row, 2], K[row, 4] = -kp, -kd, -ki  # u = −K x
    return Controller(K, name=name or f"PID on lean → {actuator} torque")


# ------------------------------------------------------------------ the two plants ----------
@dataclass
class Plant:
    """One bicycle as ROBI or as the Whipple bicycle, as the controller sees it: from a
    bicycle description, or (``whipple_model``) from a Whipple bicycle's benchmark parameters
    directly (then without a rider to move)."""

    bicycle: Bicycle | None
    model: str = "robi"
    whipple_model: object = None

    def __post_init__(self) -> None:
        if self.model not in ("robi", "whipple"):
            raise ValueError(f"model = {self.model!r}: allowed: robi, whipple")
        if self.whipple_model is not None:
            self.model = "whipple"
            self.whipple = self.whipple_model
            self.radius = self.whipple.params.rR
        elif self.bicycle is None:
            raise ValueError("bicycle: a bicycle description is needed")
        elif self.model == "robi":
            from robi.arm.model import RobiModel

            self.robi = RobiModel(self.bicycle)
            self.radius = self.bicycle.geometry.wheel_radius
        else:
            from robi.whipple.convert import benchmark_from_bicycle
            from robi.whipple.nonlinear import WhippleBicycle

            self.whipple = WhippleBicycle(benchmark_from_bicycle(self.bicycle).parameters)
            self.radius = self.whipple.params.rR

    # sensing: indices of (lean, steer, lean rate, steer rate, wheel rate) in the state, and
    # the speed per unit wheel rate
    @property
    def sense(self) -> tuple[np.ndarray, float]:
        if self.model == "robi":
            return np.array([0, 1, 3, 4, 5], dtype=np.int64), self.radius
        return np.array([3, 5, 7, 9, 8], dtype=np.int64), -self.radius

    @property
    def dynamics(self):
        if self.model == "robi":
            return self.robi.kernel.dynamics
        return (self.whipple.P, self.whipple.nominal_pitch)

    def linear(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """(A 4×4, B 4×3) about upright at ``speed`` (m/s), x = (lean, steer, rates), u =
        (lean, steer, wheel) torques (the wheel column is zero: speed is decoupled)."""
        B = np.zeros((4, 3))
        if self.model == "robi":
            from robi.arm.linearise import linearise

            J = linearise(self.robi, speed / self.radius)
            idx = [0, 1, 3, 4]
            A = J[np.ix_(idx, idx)]
            Dinv = np.linalg.inv(self.robi.mass_matrix(np.zeros(3)))
            B[2:, :2] = Dinv[:2, :2]
            return A, B
        from robi.whipple import LinearWhipple

        lin = LinearWhipple(self.whipple.params)
        A = lin.state_matrix(speed)
        M = lin.matrices[0]
        B[2:, :2] = np.linalg.inv(M)
        return A, B

    def initial_state(self, speed: float, lean: float, steer: float, lean_rate: float,
                      steer_rate: float) -> np.ndarray:
        if self.model == "robi":
            return np.array([lean, steer, 0.0, lean_rate, steer_rate, speed / self.radius])
        q, u = self.whipple.upright(speed, lean, steer, lean_rate, steer_rate)
        return np.array([q[0], q[1], q[2], q[3], q[5], q[6], q[7], u[3], u[5], u[6]])

    def events(self, fall_angle: float) -> tuple[np.ndarray, np.ndarray]:
        if self.model == "robi":
            return np.array([fall_angle]), rk.LEAN_EVENT
        return np.array([min(fall_angle, 1.0), 1.4]), np.array([3, 5], dtype=np.int64)

    def moved(self, bicycle: Bicycle) -> Plant:
        return Plant(bicycle, self.model)


#: LQR weights by model: ROBI balances with lean and steer torque (its steer alone cannot move a
#: ground contact under it), the Whipple bicycle with steer torque alone, the way a rider does
LQR_DEFAULTS = {
    "robi": {"actuators": ("lean", "steer"), "Q": (1000.0, 10.0, 10.0, 1.0), "R": 1e-3,
             "integral": 1e4},
    "whipple": {"actuators": ("steer",), "Q": (100.0, 10.0, 1.0, 1.0), "R": 0.01,
                "integral": 0.0},
}


def lqr(plant: Plant, speed: float, actuators: Sequence[str] | None = None,
        Q: Sequence[float] | None = None, R: Sequence[float] | float | None = None,
        integral: float | None = None, name: str | None = None) -> Controller:
    """LQR on the plant linearised about upright at ``speed`` (m/s): minimises
    ∫ xᵀ diag(Q) x + uᵀ diag(R) u dt over the chosen actuators (x = lean, steer, rates; units
    1/rad², 1/(rad/s)², 1/(N m)²). ``integral`` > 0 adds the lean integral as a fifth state
    with that weight (1/(rad s)²), which removes the steady lean of a bicycle whose mass is off
    its mid-plane. Unset options take the model's :data:`LQR_DEFAULTS`."""
    from scipy.linalg import solve_continuous_are

    d = LQR_DEFAULTS[plant.model]
    actuators = d["actuators"] if actuators is None else tuple(actuators)
    Q = d["Q"] if Q is None else Q
    R = d["R"] if R is None else R
    integral = d["integral"] if integral is None else float(integral)
    cols = [ACTUATORS.index(a) for a in actuators]
    if not cols or any(a not in ACTUATORS[:2] for a in actuators):
        raise ValueError(f"actuators = {actuators!r}: allowed: lean and/or steer")
    A, B = plant.linear(speed)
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


def gain_scheduled(plant: Plant, speeds: Sequence[float], **lqr_options) -> Controller:
    """LQR designed at each of ``speeds`` (m/s), interpolated over the measured speed."""
    speeds = np.asarray(sorted(speeds), float)
    Ks = np.stack([lqr(plant, v, **lqr_options).gains[0] for v in speeds])
    return Controller(Ks, schedule=speeds,
                      name=f"gain-scheduled LQR ({speeds[0]:g}–{speeds[-1]:g} m/s)")


KINDS = ("none", "lqr", "scheduled", "pid")


def make_controller(kind: str, plant: Plant, speed: float, design_speed: float | None = None,
                    kp: float = 0.0, kd: float = 0.0, ki: float = 0.0, actuator: str = "steer",
                    limits: Sequence[float] | None = None, speed_hold: float | None = None,
                    period: float = 0.002, noise: Sequence[float] | None = None,
                    delay: int = 0, seed: int = 0) -> Controller | None:
    """A controller by name, as the CLI and the web app ask for one: ``lqr`` at
    ``design_speed`` (default: ``speed``, m/s), ``scheduled`` LQR over 0.5 m/s to twice the
    speed, ``pid`` with the gains given, or ``none`` (None); then saturation ``limits`` (N m
    per actuator), a ``speed_hold`` (m/s, PI gains 20 and 10) and sensors (``noise``: standard
    deviations of lean, steer, their rates and speed; ``delay`` in periods; ``seed``)."""
    if kind not in KINDS:
        raise ValueError(f"controller = {kind!r}: allowed: {', '.join(KINDS)}")
    if kind == "none":
        return None
    design = design_speed or max(abs(speed), 0.1)
    if kind == "lqr":
        ctrl = lqr(plant, design)
    elif kind == "scheduled":
        ctrl = gain_scheduled(plant, np.linspace(0.5, 2.0 * max(design, abs(speed)), 8))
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


def closed_loop_eigenvalues(plant: Plant, controller: Controller, speed: float) -> np.ndarray:
    """Eigenvalues (1/s) of the linearised closed loop at ``speed`` (continuous time, without
    sampling, noise or delay; the lean integral as a fifth state)."""
    A, B = plant.linear(speed)
    K = controller.gain_at(speed)
    Acl = np.zeros((5, 5))
    Acl[:4, :4] = A - B @ K[:, :4]
    Acl[:4, 4] = -B @ K[:, 4]
    Acl[4, 0] = 1.0
    ev = np.linalg.eigvals(Acl if np.any(K[:, 4]) else Acl[:4, :4])
    return ev[np.lexsort((ev.imag, ev.real))]


# ------------------------------------------------------------------ the compiled loop --------
@jit
def _closed_loop(y0, t_end, rtol, atol, event_limit, event_index, kind, n_stages, error_order,
                 A, B, C, E, E3, P, dyn_a, dyn_b, t_switch, prog, slots, sense, speed_scale,
                 cf, gains, schedule, max_steps, monitor):  # noqa: C901 - one loop, in order
    """Integrate with the controller sampled every period; returns (status, t_event, T, Y, U,
    n): the state and the controller's torques at every sample. ``monitor`` is shared with
    the caller: monitor[1] is set to the time reached, and monitor[0] ≠ 0 cancels the run
    (status −2) at the next sample."""
    ops, args, starts, pool = prog
    ref, u0, lim, rate, sigma = cf[0:5], cf[5:8], cf[8:11], cf[11:14], cf[14:19]
    period, v_ref, kp_v, ki_v = cf[19], cf[20], cf[21], cf[22]
    delay, seed = int(cf[23]), int(cf[24])
    np.random.seed(seed)  # noqa: NPY002 - numba's own (per-thread) generator
    n_samples = int(math.ceil(t_end / period - 1e-9))
    N = y0.shape[0]
    T = np.zeros(n_samples + 2)
    Y = np.zeros((n_samples + 2, N))
    U = np.zeros((n_samples + 2, 3))
    buf = np.zeros((delay + 1, 5))
    meas = np.zeros(5)
    x = np.zeros(5)
    u = np.zeros(3)
    u_prev = u0.copy()
    K = np.zeros((3, 5))
    t_eval = np.zeros(1)
    y = y0.copy()
    integral = 0.0
    v_integral = 0.0
    status = 0
    t_event = np.nan
    steps = 0
    n = 0
    for k in range(n_samples + 1):
        t0 = k * period
        if t0 >= t_end - 1e-12 * t_end and k > 0:
            break
        monitor[1] = t0
        if monitor[0] != 0.0:  # read after every integrate call: another thread may set it
            status = -2
            T[n] = t0
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
        # measure
        for i in range(4):
            meas[i] = y[sense[i]] + (sigma[i] * np.random.randn()  # noqa: NPY002
                                     if sigma[i] > 0 else 0.0)
        meas[4] = speed_scale * y[sense[4]] + (sigma[4] * np.random.randn()  # noqa: NPY002
                                               if sigma[4] > 0 else 0.0)
        if k == 0:
            for j in range(delay + 1):
                buf[j, :] = meas
        else:
            for j in range(delay):
                buf[j, :] = buf[j + 1, :]
            buf[delay, :] = meas
        for i in range(5):
            x[i] = buf[0, i]
        v = x[4]
        x[4] = integral
        # gains at the measured speed
        m = schedule.shape[0]
        if m == 1:
            K[:, :] = gains[0]
        else:
            j = 0
            while j < m - 2 and v > schedule[j + 1]:
                j += 1
            w = (v - schedule[j]) / (schedule[j + 1] - schedule[j])
            w = min(1.0, max(0.0, w))
            K[:, :] = (1.0 - w) * gains[j] + w * gains[j + 1]
        for a in range(3):
            acc = u0[a]
            for s in range(5):
                acc -= K[a, s] * (x[s] - ref[s])
            u[a] = acc
        if v_ref == v_ref:  # a speed hold
            u[2] += kp_v * (v_ref - v) + ki_v * v_integral
        saturated = False
        for a in range(3):
            if k > 0 and rate[a] < np.inf:
                step = rate[a] * period
                u[a] = min(u_prev[a] + step, max(u_prev[a] - step, u[a]))
            if u[a] > lim[a]:
                u[a] = lim[a]
                saturated = True
            elif u[a] < -lim[a]:
                u[a] = -lim[a]
                saturated = True
            u_prev[a] = u[a]
            args[slots[a]] = u[a]
        T[n] = t0
        Y[n, :] = y
        U[n, :] = u
        n += 1
        if not saturated:  # conditional integration: no wind-up while saturated
            integral += buf[0, 0] * period
            if v_ref == v_ref:
                v_integral += (v_ref - v) * period
        t1 = min(t_end, t0 + period)
        t_eval[0] = t1
        dyn = dyn_a if t0 < t_switch else dyn_b
        st, t_out, Y_out, n_out, t_ev, nfev, nacc, nrej = rk.integrate(
            y, t0, t1, t_eval, rtol, atol, np.inf, period, event_limit, event_index, kind,
            n_stages, error_order, A, B, C, E, E3, P, dyn, prog, max_steps - steps)
        steps += nacc + nrej
        if n_out > 0:
            for i in range(N):
                y[i] = Y_out[n_out - 1, i]
        if st != 0:
            status = st
            t_event = t_ev
            T[n] = t_out[n_out - 1] if n_out > 0 else t0
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
        if k == n_samples or t1 >= t_end:
            T[n] = t1
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
    return status, t_event, T, Y, U, n


def _program(disturbances) -> tuple[InputProgram, np.ndarray]:
    """Per actuator: the controller's torque, held in a slot rewritten every period, plus the
    disturbance input."""
    if disturbances is not None and not isinstance(disturbances, Mapping):
        raise SimulationError("disturbances: allowed: a mapping {lean, steer, wheel: input}")
    try:
        prog = compile_inputs(disturbances, held=True, field_name="disturbances")
    except InputError as exc:
        raise SimulationError(str(exc)) from None
    return prog, prog.slots


def simulate_controlled(
    plant: Plant,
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
    max_steps: int = 10_000_000,
    as_arrays: bool = False,
    progress=None,
):
    """Run ``plant`` (ROBI or Whipple) under ``controller`` (None: no control) from the given
    start: speed (m/s; ROBI's ω0 = v/R), lean and steer (rad), their rates (rad/s).

    ``progress``, if given, is called about every 0.05 s of wall time with the simulated time
    reached (s); returning False cancels the run (status −2), keeping what it reached.

    ``disturbances`` adds torque inputs (N m; numbers, :mod:`robi.inputs` inputs or text) to the
    actuators, e.g. ``{"lean": "pulse:amplitude=50,period=100,width=0.1,start=1"}`` for a
    lateral push. ``rider_shift = (t, (dx, dy, dz))`` moves the rider (which the bicycle must
    have) by (dx, dy, dz) m in the design frame at time t (s). Returns the run (Dataset, or
    RunData with ``as_arrays``) with ``control_torque`` (the controller's part) and ``torque``
    (the total), sampled every ``output_dt`` s.
    """
    if not isinstance(plant, Plant):
        raise SimulationError(f"plant = {type(plant).__name__}: must be a robi.control.Plant")
    t_end = _finite("t_end", t_end, 0.0, 1e4, lo_open=True, unit=" s")
    speed = _finite("speed", speed, -100.0, 100.0, unit=" m/s")
    start = [_finite(k, v, -1.4, 1.4, unit=" rad") for k, v in (("lean0", lean0),
                                                                ("steer0", steer0))]
    rates = [_finite(k, v, -100.0, 100.0, unit=" rad/s")
             for k, v in (("lean_rate0", lean_rate0), ("steer_rate0", steer_rate0))]
    fall_angle = _finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True, unit=" rad")
    if method not in rk.COMPILED_METHODS:
        raise SimulationError(f"method = {method!r}: allowed: "
                              f"{', '.join(rk.COMPILED_METHODS)}")
    times = _output_times(t_end, None, output_dt)
    ctrl = controller if controller is not None else Controller(np.zeros((3, 5)), name="off")
    prog, slots = _program(disturbances)
    y0 = plant.initial_state(speed, start[0], start[1], rates[0], rates[1])
    after, t_switch = plant, math.inf
    if rider_shift is not None:
        t_switch, delta = float(rider_shift[0]), np.asarray(rider_shift[1], float)
        rider = plant.bicycle.rider if plant.bicycle is not None else None
        if rider is None:
            raise SimulationError("rider_shift: the bicycle has no rider to move")
        if rider.position is not None:
            position = np.asarray(rider.position)
        elif rider.yeadon_measurements is None:  # a cuboid: its centre
            position = plant.bicycle.rider_body().placement.position
        else:  # a Yeadon rider's position is its hip joint, which only the file's build knows
            raise SimulationError("rider_shift: give the Yeadon rider a position (its hip "
                                  "joint, m) to move it from")
        moved = plant.bicycle.with_rider(rider.model_copy(update={
            "position": tuple(float(v) for v in np.asarray(position) + delta)}))
        after = plant.moved(moved)
    limits, indices = plant.events(fall_angle)
    tab = rk.TABLEAUX[method]
    sense, scale = plant.sense
    cf, gains, schedule = ctrl.packed
    if plant.model == "whipple":  # its drive torque turns the wheel about an axle pointing
        cf[21], cf[22] = -cf[21], -cf[22]  # right: forward drive is negative
    monitor = np.zeros(2)
    loop_args = (y0, t_end, max(rtol, 1e-13), atol, limits, indices, tab.kind, tab.n_stages,
                 tab.error_order, tab.A, tab.B, tab.C, tab.E, tab.E3, tab.P, plant.dynamics,
                 after.dynamics, t_switch, (prog.ops, prog.args.copy(), prog.starts, prog.pool),
                 slots, sense, scale, cf, gains, schedule, max_steps, monitor)
    if progress is None:
        status, t_event, T, Y, U, n = _closed_loop(*loop_args)
    else:  # the compiled loop runs on a thread (it releases the GIL); this one watches it
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(1, thread_name_prefix="robi-control") as pool:
            future = pool.submit(_closed_loop, *loop_args)
            while True:
                try:
                    status, t_event, T, Y, U, n = future.result(timeout=0.05)
                    break
                except TimeoutError:
                    if progress(float(monitor[1])) is False:
                        monitor[0] = 1.0  # the loop stops at its next sample
                        status, t_event, T, Y, U, n = future.result()
                        break
    T, Y, U = T[:n], Y[:n], U[:n]
    # outputs every output_dt (and the final sample): the controller's torque is held
    keep = np.unique(np.concatenate([np.searchsorted(T, times[times <= T[-1]] - 1e-12),
                                     [n - 1]]))
    keep = keep[keep < n]
    Ts, Ys, Us = T[keep], Y[keep], U[keep]
    tau = Us.copy()
    dist_args = prog.args.copy()
    dist_args[slots] = 0.0
    dist = np.zeros_like(Us)
    slots_state = _input_view(plant, Ys)
    rk.torques_batch(Ts, slots_state, (prog.ops, dist_args, prog.starts, prog.pool), dist)
    tau += dist
    run = {"controller": ctrl.name, "model": plant.model, "status": int(status),
           "message": _message(plant, int(status)), "t_event": float(t_event), "method": method,
           "rtol": rtol, "atol": atol, "t_end": t_end, "speed0": speed, "lean0": start[0],
           "steer0": start[1], "lean_rate0": rates[0], "steer_rate0": rates[1],
           "control_period": ctrl.period, "fall_angle": fall_angle}
    if plant.model == "robi":
        from robi.arm.simulate import run_data

        data = run_data(plant.robi, Ts, Ys, prog, run, tau=tau)
    else:
        from robi.whipple.simulate import whipple_run_data

        data = whipple_run_data(plant.whipple, Ts, Ys, prog, run, tau=tau)
    dims = ("time", "joint" if plant.model == "robi" else "input")
    data.variables["control_torque"] = (dims, Us, {
        "long_name": "controller torque (lean, steer, wheel)", "units": "N m"})
    data.variables["disturbance_torque"] = (dims, dist, {
        "long_name": "disturbance torque (lean, steer, wheel)", "units": "N m"})
    return data if as_arrays else data.to_dataset()


def _input_view(plant: Plant, Y: np.ndarray) -> np.ndarray:
    """The inputs' view of the state: ROBI's y itself; the Whipple bicycle's (lean, steer,
    wheel, rates)."""
    if plant.model == "robi":
        return np.ascontiguousarray(Y)
    from robi.whipple.simulate import input_view

    return input_view(Y)


def _message(plant: Plant, status: int) -> str:
    if plant.model == "whipple":
        from robi.whipple.simulate import WHIPPLE_MESSAGES

        return WHIPPLE_MESSAGES[status]
    return MESSAGES[status]
