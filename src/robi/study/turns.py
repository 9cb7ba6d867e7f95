"""Steady turns of a rolling bicycle model: the nonlinear equations of a steady motion, solved.

A **steady turn** is a motion in which lean φ, steer δ and pitch stay constant, the bicycle
yaws at a constant rate and its wheels spin at constant rates: every independent speed of the
model but the wheel's is zero, and every acceleration is zero. Given the forward speed v of
the rear contact (m/s) and the lean (rad) — or the radius of the rear contact's circle (m)
instead of the lean — the steer and the steer torque T_δ (N m) that hold the turn follow from
two equations, the lean and steer accelerations being zero; with a leaning rider a third, the
rider's lean acceleration, gives the upper body's lean where its hinge spring balances it
(passive), or the hip torque that holds a given rider lean. No drive torque is needed (the
energy is constant): the rear wheel's acceleration, not imposed, is reported and is zero to
round-off at a solution.

Everything comes through the model interface (:mod:`robi.protocol`): the state of a lean and
steer from ``initial_state`` (the pitch and the dependent speeds solved), the accelerations
from the compiled right-hand side the model registered (affine in the torques: evaluated at
zero torque and at unit torques), yaw rate and pitch from ``outputs``. A model that cannot
turn (ROBI, which has no ground contact: the registry's capability ``turns``) is refused in
words. Signs are the project's: lean, steer and a turn to the right positive (yaw rate
positive turning right, z down), the radius positive for a right turn.

>>> import robi
>>> from robi.models import model_of
>>> from robi.whipple.measured import measured_bicycle
>>> turn = steady_turn(model_of(measured_bicycle("Benchmark"), "whipple"), 5.0, lean=0.1)
>>> round(turn.radius, 3) > 0 and abs(turn.wheel_acceleration) < 1e-9
True
"""

from __future__ import annotations

import math
import weakref
from dataclasses import asdict, dataclass

import numpy as np

from robi.inputs import STACK_SIZE, compile_inputs
from robi.integrate import rk
from robi.models import entry
from robi.protocol import BicycleModel

__all__ = ["HandsFreeBranch", "SteadyTurn", "TurnError", "branch_dataset", "hands_free_branch",
           "hands_free_turn", "steady_turn", "turn_eigenvalues", "turn_linearisation",
           "turn_map", "write_turn_report"]

#: a steer-torque map's quantities: name → (units, long name)
MAP_VARIABLES = {
    "steer": ("rad", "steady steer, positive to the right"),
    "steer_torque": ("N m", "steer torque that holds the turn"),
    "radius": ("m", "rear contact's radius, positive turning right"),
    "yaw_rate": ("rad/s", "yaw rate, positive turning right"),
    "lateral_acceleration": ("m/s^2", "lateral acceleration v × yaw rate"),
    "pitch": ("rad", "rear frame pitch"),
    "rider_lean": ("rad", "rider lean relative to the rear frame"),
    "hip_torque": ("N m", "hip torque holding the rider's lean"),
    "growth_rate": ("1/s", "largest real part of the eigenvalues about the turn"),
}


class TurnError(ValueError):
    """No steady turn where one was asked for (said in words: which, and why)."""


@dataclass(frozen=True)
class SteadyTurn:
    """A steady turn of a model, SI units and radians.

    Attributes
    ----------
    speed : float
        Forward speed of the rear contact (m/s).
    lean, steer, pitch : float
        Lean and steer (rad, positive to the right) and the rear frame's pitch (rad).
    steer_torque : float
        The steer torque that holds the turn (N m, positive to the right).
    yaw_rate : float
        Heading rate (rad/s, positive turning right).
    radius : float
        Radius of the rear contact's circle, v / yaw rate (m; positive turning right, inf
        going straight).
    lateral_acceleration : float
        v × yaw rate (m/s², towards the centre of the turn for a positive value).
    rider_lean, hip_torque : float
        A leaning rider's lean relative to the rear frame (rad) and the hip torque holding
        it (N m); NaN without one.
    wheel_acceleration : float
        The rear wheel's acceleration in the turn (rad/s²; zero: no drive torque is needed).
    residual : float
        The largest acceleration the solution leaves (rad/s²).
    state : ndarray
        The model's integrated state of the turn (``model.state``).
    """

    speed: float
    lean: float
    steer: float
    pitch: float
    steer_torque: float
    yaw_rate: float
    radius: float
    lateral_acceleration: float
    rider_lean: float
    hip_torque: float
    wheel_acceleration: float
    residual: float
    state: np.ndarray

    def as_dict(self) -> dict[str, float]:
        """Give the turn's numbers by name (the state left out)."""
        return {k: float(v) for k, v in asdict(self).items() if k != "state"}


class _Equations:
    """A model's accelerations at a lean, steer (and rider lean) under steer and hip torques."""

    def __init__(self, model: BicycleModel) -> None:
        kind = getattr(model, "kind", type(model).__name__)
        if not entry(kind).can("turns"):
            from robi.models import entries

            able = [e.kind for e in entries() if e.can("turns")]
            raise TurnError(f"model = {kind!r} ({entry(kind).title}) cannot turn: a steady turn "
                            "needs a model that rolls on the ground, and this one does not "
                            f"(its description: {entry(kind).description or 'none'}); allowed: "
                            f"{', '.join(able) or 'none registered'}")
        # weakly: the equations are kept in _MADE for as long as the model lives, and a strong
        # reference from them would keep every model ever turned alive (one a web request)
        try:
            self._model = weakref.ref(model)
        except TypeError:  # a model that cannot be weakly referenced is not kept in _MADE
            self._model = lambda: model
        index, _ = model.sensors
        self.lean_rate, self.steer_rate, self.wheel = int(index[2]), int(index[3]), int(index[4])
        self.rider = "rider_lean" in model.state
        names = model.actuators
        self.programs = [compile_inputs(None, names=names),
                         compile_inputs({"steer": 1.0}, names=names)]
        if self.rider:
            self.rider_at = model.state.index("rider_lean")
            self.rider_rate = model.state.index("rider_lean_rate")
            self.programs.append(compile_inputs({"rider_lean": 1.0}, names=names))
        self.work, self.stack = rk.workspace(model.dynamics), np.zeros(STACK_SIZE)
        self.tau, self.out = np.zeros(len(names)), np.zeros((1, len(model.state)))

    @property
    def model(self) -> BicycleModel:
        """The model these are the equations of."""
        return self._model()

    def state(self, speed: float, lean: float, steer: float, rider_lean: float = 0.0
              ) -> np.ndarray:
        y = np.array(self.model.initial_state(speed, lean, steer, 0.0, 0.0), dtype=float)
        if self.rider:
            y[self.rider_at] = rider_lean
        return y

    def rates(self, y: np.ndarray) -> list[np.ndarray]:
        """ẏ at zero torque, then the change per unit steer (and hip) torque."""
        out = []
        for prog in self.programs:
            rk.rhs_into(0.0, y, self.out, 0, self.model.dynamics, *prog.arrays, self.work,
                        self.tau, self.stack)
            out.append(self.out[0].copy())
        return [out[0], *(o - out[0] for o in out[1:])]

    def accelerations(self, y: np.ndarray, steer_torque: float, hip_torque: float = 0.0
                      ) -> np.ndarray:
        base, *per = self.rates(y)
        f = base + steer_torque * per[0] + (hip_torque * per[1] if self.rider else 0.0)
        picks = [self.lean_rate, self.steer_rate] + ([self.rider_rate] if self.rider else [])
        return np.append(f[picks], f[self.wheel])

    def turn_outputs(self, y: np.ndarray) -> tuple[float, float, float]:
        """(speed m/s, yaw rate rad/s, pitch rad) of a state, from the model's outputs."""
        run = self.model.outputs(np.zeros(1), y[None, :], self.programs[0], {})
        return (float(run["speed"][0]), float(run["yaw_rate"][0]),
                float(run["pitch"][0]) if "pitch" in run else math.nan)


#: each model's equations, made once (their torque programs and scratch memory)
_MADE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _equations(model: BicycleModel) -> _Equations:
    """Give the model's :class:`_Equations`, made on first use, kept while the model lives."""
    try:
        made = _MADE.get(model)
    except TypeError:  # a model that cannot be weakly referenced: made each time
        return _Equations(model)
    if made is None:
        made = _MADE[model] = _Equations(model)
    return made


def steady_turn(model: BicycleModel, speed: float, lean: float | None = None,
                radius: float | None = None, rider_lean: float | None = None,
                guess: SteadyTurn | None = None, tolerance: float = 1e-12) -> SteadyTurn:
    """Solve for the steady turn of ``model`` at ``speed`` (m/s) and a lean or a radius.

    Parameters
    ----------
    model : BicycleModel
        A model that turns (:func:`robi.models.entry` capability ``turns``: the Whipple
        bicycle, with or without a leaning rider).
    speed : float
        Forward speed of the rear contact (m/s), > 0.
    lean : float, optional
        The rear frame's lean (rad, positive to the right), |lean| < 1.4.
    radius : float, optional
        Or the rear contact's radius (m; positive turning right), |radius| ≥ 0.5 m.
    rider_lean : float, optional
        A leaning rider's lean relative to the rear frame (rad), held by a hip torque; none:
        passive, where the hinge's spring balances it.
    guess : SteadyTurn, optional
        A nearby turn to start from (a continuation's last); default: the linearised model's
        steady state.
    tolerance : float
        Largest acceleration left (rad/s²) for a solution.

    Returns
    -------
    SteadyTurn

    Raises
    ------
    TurnError
        The model cannot turn, the input is out of bounds, or no steady turn was found (said
        with the residual reached).
    """
    eq = _equations(model)
    speed = _bounded("speed", speed, 1e-3, 100.0, "m/s")
    if (lean is None) == (radius is None):
        raise TurnError("lean, radius: allowed: exactly one of them (rad, or m)")
    if lean is not None:
        lean = _bounded("lean", lean, -1.4, 1.4, "rad")
    if radius is not None:
        radius = float(radius)
        if not (math.isfinite(radius) and abs(radius) >= 0.5):
            raise TurnError(f"radius = {radius!r}: allowed: a finite radius of at least 0.5 m "
                            "(positive turning right)")
    if rider_lean is not None:
        if not eq.rider:
            raise TurnError("rider_lean: the bicycle has no leaning rider (give the rider a "
                            "hip hinge: rider.hinge)")
        rider_lean = _bounded("rider_lean", rider_lean, -1.2, 1.2, "rad")
    from scipy.optimize import root

    start = _first_guess(eq, speed, lean, radius, rider_lean, guess)
    # unknowns: [lean if a radius is given], steer, steer torque, [rider lean (passive) or hip
    # torque (rider lean given)]
    def unpack(x):
        k = 0
        phi = lean
        if radius is not None:
            phi, k = x[0], 1
        delta, torque = x[k], x[k + 1]
        q9, hip = 0.0, 0.0
        if eq.rider:
            q9, hip = (x[k + 2], 0.0) if rider_lean is None else (rider_lean, x[k + 2])
        return phi, delta, torque, q9, hip

    def residual(x):
        phi, delta, torque, q9, hip = unpack(x)
        y = eq.state(speed, phi, delta, q9)
        acc = eq.accelerations(y, torque, hip)[:-1]
        if radius is None:
            return acc
        _, yaw_rate, _ = eq.turn_outputs(y)
        return np.append(acc, yaw_rate - speed / radius)  # 1/s: the radius asked for

    try:
        if radius is None and not eq.rider:
            x = _lean_given(eq, speed, lean, start)
        else:
            x = root(residual, start, method="hybr", options={"xtol": 1e-14, "maxfev": 200}).x
        phi, delta, torque, q9, hip = unpack(x)
        left = float(np.max(np.abs(residual(x)))) if np.all(np.isfinite(x)) else math.inf
    except (ValueError, np.linalg.LinAlgError) as exc:  # a lean and steer no bicycle takes
        if isinstance(exc, TurnError):
            raise
        x = np.full(len(start), np.nan)
        phi, delta, torque, q9, hip = unpack(x)
        left = math.inf
    if not (left <= tolerance and abs(phi) < 1.5 and abs(delta) < 1.5):
        asked = f"lean = {lean:g} rad" if lean is not None else f"radius = {radius:g} m"
        raise TurnError(f"no steady turn at speed = {speed:g} m/s, {asked}: the equations "
                        f"were left at {left:.3g} rad/s² (lean {phi:.3g}, steer {delta:.3g} "
                        "rad); there may be none (the bicycle would lie on the ground or "
                        "steer past its limit)")
    return _result(eq, speed, phi, delta, torque, q9, hip)


def _lean_given(eq: _Equations, speed: float, lean: float, start: np.ndarray) -> np.ndarray:
    """Solve a rigid rider's turn of a given lean for (steer, steer torque), by the steer alone.

    The accelerations are affine in the torque, a + T b: a turn is a steer at which a and b
    are parallel (a₁b₂ − a₂b₁ = 0), found by the secant method; T is then −a·b / b·b. Half
    the work of solving for both together. NaN where the secant method finds none.
    """
    from scipy.optimize import newton

    def parts(delta: float) -> tuple[np.ndarray, np.ndarray]:
        base, steer = eq.rates(eq.state(speed, lean, delta))
        picks = [eq.lean_rate, eq.steer_rate]
        return base[picks], steer[picks]

    def cross(delta: float) -> float:
        a, b = parts(delta)
        return a[0] * b[1] - a[1] * b[0]

    try:
        delta = float(newton(cross, start[0], x1=start[0] * (1 + 1e-4) + 1e-7, tol=1e-14,
                             maxiter=20))
    except (RuntimeError, OverflowError, ZeroDivisionError):
        return np.array([np.nan, np.nan])
    a, b = parts(delta)
    return np.array([delta, -float(a @ b) / float(b @ b)])


def _first_guess(eq: _Equations, speed: float, lean, radius, rider_lean, guess) -> np.ndarray:
    """Start from the linearised model's steady state, 0 = K q + B u (or a nearby turn)."""
    if guess is not None:
        x = [guess.steer, guess.steer_torque]
        if radius is not None:
            x = [guess.lean, *x]
        if eq.rider:
            x.append(guess.rider_lean if rider_lean is None else guess.hip_torque)
        return np.array(x, float)
    A, B = eq.model.linearise(speed)
    m = A.shape[0] // 2  # (lean, steer[, rider lean]) then their rates
    K, Bq = A[m:, :m], B[m:]  # q̈ = K q + B u at rest: 0 = K q + B u
    if radius is not None:  # lean from the kinematic turn of a small steer: φ ≈ v² / (g R)
        lean = math.atan(speed * speed / (9.81 * radius))
    actuators = list(eq.model.actuators)
    cols = [K[:, 1], Bq[:, actuators.index("steer")]]  # unknowns steer, steer torque, …
    rhs = -K[:, 0] * lean
    if eq.rider and rider_lean is None:  # … the passive rider's lean
        cols.append(K[:, 2])
    elif eq.rider:  # … the hip torque that holds the rider's lean
        cols.append(Bq[:, actuators.index("rider_lean")])
        rhs = rhs - K[:, 2] * rider_lean
    sol, *_ = np.linalg.lstsq(np.column_stack(cols), rhs, rcond=None)
    x = list(sol)
    if radius is not None:
        x = [lean, *x]
    return np.array(x, float)


def _bounded(name: str, value: float, lo: float, hi: float, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and lo <= value <= hi):
        raise TurnError(f"{name} = {value!r}: allowed: {lo:g} to {hi:g} {unit}")
    return value


def turn_linearisation(model: BicycleModel, turn: SteadyTurn, step: float = 1e-4,
                       richardson: bool = True) -> tuple[np.ndarray, tuple[str, ...]]:
    """Linearise ``model`` about a steady turn: ẋ = A x, and the names of x.

    x is the state that is not cyclic — lean, steer (a leaning rider's lean), then their rates
    (rad, rad/s) — at the turn's wheel rate and steer torque held; heading, position and wheel
    angles do not enter the motion. A is the central difference of the compiled right-hand
    side, Richardson-extrapolated (steps ``step`` and ``step``/2: error O(step⁴)), or with
    ``richardson=False`` the plain central difference (error O(step²), half the work). About a
    straight run (lean 0) it is ``model.linearise(speed)``'s A.
    """
    eq = _equations(model)
    names = ("lean", "steer", *(("rider_lean",) if eq.rider else ()))
    names = (*names, *(f"{n}_rate" for n in names))
    at = [model.state.index(n) for n in names]
    y0 = np.array(turn.state, float)
    torque = turn.steer_torque
    hip = turn.hip_torque if eq.rider and math.isfinite(turn.hip_torque) else 0.0

    def f(y):
        base, *per = eq.rates(y)
        out = base + torque * per[0] + (hip * per[1] if eq.rider else 0.0)
        return out[at]

    def central(h):
        cols = []
        for j in at:
            e = np.zeros_like(y0)
            e[j] = h
            cols.append((f(y0 + e) - f(y0 - e)) / (2 * h))
        return np.column_stack(cols)

    if not richardson:
        return central(step), names
    return (4 * central(step / 2) - central(step)) / 3, names


def turn_eigenvalues(model: BicycleModel, turn: SteadyTurn, richardson: bool = True
                     ) -> np.ndarray:
    """Give the eigenvalues (1/s) of the model linearised about a steady turn, by real part.

    A turn is stable where every real part is negative (:func:`turn_linearisation`).
    """
    A, _ = (turn_linearisation(model, turn) if richardson else
            turn_linearisation(model, turn, step=1e-5, richardson=False))
    ev = np.linalg.eigvals(A)
    return ev[np.lexsort((ev.imag, ev.real))]


# ------------------------------------------------------------------ hands-free circles -------
def _result(eq: _Equations, speed: float, lean: float, steer: float, torque: float,
            rider_lean: float, hip: float) -> SteadyTurn:
    """Make the :class:`SteadyTurn` of a solution: its state, outputs and what it leaves."""
    y = eq.state(speed, lean, steer, rider_lean)
    acc = eq.accelerations(y, torque, hip)
    v, yaw_rate, pitch = eq.turn_outputs(y)
    return SteadyTurn(
        speed=v, lean=float(lean), steer=float(steer), pitch=pitch, steer_torque=float(torque),
        yaw_rate=yaw_rate, radius=v / yaw_rate if yaw_rate != 0 else math.inf,
        lateral_acceleration=v * yaw_rate, rider_lean=float(rider_lean) if eq.rider else math.nan,
        hip_torque=float(hip) if eq.rider else math.nan, wheel_acceleration=float(acc[-1]),
        residual=float(np.max(np.abs(acc[:-1]))), state=y)


def _free(eq: _Equations, z: np.ndarray) -> np.ndarray:
    """Give the accelerations (rad/s²) with no torque at z = (lean, steer, speed[, rider]).

    The lean and steer in rad, the speed in m/s, a passive rider's lean in rad.
    """
    y = eq.state(z[2], z[0], z[1], z[3] if eq.rider else 0.0)
    return eq.accelerations(y, 0.0, 0.0)[:-1]


def hands_free_turn(model: BicycleModel, lean: float, guess: SteadyTurn,
                    tolerance: float = 1e-12) -> SteadyTurn:
    """Solve for the hands-free circle (steer torque zero) at ``lean`` (rad), near ``guess``.

    The unknowns are the steer and the speed (and a passive rider's lean); which of the
    branches (:func:`hands_free_branch`) is found depends on the guess. TurnError if none
    is found near it.
    """
    from scipy.optimize import root

    eq = _equations(model)
    lean = _bounded("lean", lean, -1.4, 1.4, "rad")
    x0 = [guess.steer, guess.speed, *([guess.rider_lean] if eq.rider else [])]

    def residual(x):
        return _free(eq, np.array([lean, *x]))

    sol = root(residual, x0, method="hybr", options={"xtol": 1e-14, "maxfev": 400})
    left = float(np.max(np.abs(residual(sol.x))))
    if not (left <= tolerance and 1e-3 <= sol.x[1] <= 100.0):
        raise TurnError(f"no hands-free circle at lean = {lean:g} rad near speed "
                        f"{guess.speed:g} m/s: the equations were left at {left:.3g} rad/s²")
    q9 = sol.x[2] if eq.rider else 0.0
    return _result(eq, sol.x[1], lean, sol.x[0], 0.0, q9, 0.0)


@dataclass(frozen=True)
class HandsFreeBranch:
    """A branch of hands-free circles (steer torque zero), point by point along its arc.

    Attributes
    ----------
    lean, steer, speed, radius, rider_lean : ndarray
        Each point's lean and steer (rad), speed (m/s), rear-contact radius (m) and a passive
        rider's lean (rad; NaN without one).
    start_speed : float
        Where the branch leaves straight running: a speed (m/s) at which the linearised
        model's stiffness is singular, det K(v) = 0 (the capsize speed for the benchmark).
    folds : ndarray
        Indices of the points where the lean turns back along the branch (a fold: two circles
        of one lean on either side).
    stopped : str
        Why the continuation stopped, in words.
    growth_rate : ndarray
        The largest real part (1/s) of the eigenvalues about each circle (negative: stable).
    """

    lean: np.ndarray
    steer: np.ndarray
    speed: np.ndarray
    radius: np.ndarray
    rider_lean: np.ndarray
    start_speed: float
    folds: np.ndarray
    stopped: str
    growth_rate: np.ndarray

    def turns_at(self, model: BicycleModel, lean: float) -> list[SteadyTurn]:
        """Solve for every circle of the branch at ``lean`` (rad), in the branch's order.

        One for each time the branch passes that lean (two where it folds back), each from
        the branch's point just before it.
        """
        out = []
        for k in np.nonzero((self.lean[:-1] - lean) * (self.lean[1:] - lean) <= 0)[0]:
            guess = SteadyTurn(self.speed[k], self.lean[k], self.steer[k], math.nan, 0.0,
                               math.nan, self.radius[k], math.nan, self.rider_lean[k], 0.0,
                               math.nan, math.nan, np.zeros(0))
            out.append(hands_free_turn(model, lean, guess))
        return out


def _singular_speeds(model: BicycleModel, top: float = 50.0) -> list[float]:
    """Find the speeds (m/s) at which the linearised stiffness K(v) is singular.

    There, steady states with no torque exist at vanishing lean; found by the sign changes of
    det K on 0.01–``top`` m/s.
    """
    from scipy.optimize import brentq

    def det(v: float) -> float:
        A, _ = model.linearise(v)
        m = A.shape[0] // 2
        return float(np.linalg.det(A[m:, :m]))

    grid = np.linspace(0.01, top, 1000)
    vals = [det(v) for v in grid]
    return [float(brentq(det, grid[k], grid[k + 1], xtol=1e-14))
            for k in range(len(grid) - 1) if vals[k] * vals[k + 1] < 0]


def hands_free_branch(model: BicycleModel, lean_max: float = 0.6, step: float = 0.01,
                      max_points: int = 2000, start: int = 0) -> HandsFreeBranch:
    """Follow the hands-free circles from straight running, by pseudo-arclength continuation.

    Parameters
    ----------
    model : BicycleModel
        A model that turns.
    lean_max : float
        Stop where |lean| passes it (rad), ≤ 1.3.
    step : float
        Arclength step in (lean rad, steer rad, speed/10 m/s) space.
    max_points : int
        At most this many points (≤ 20,000).
    start : int
        Which singular speed of the linearised stiffness to start from, lowest first.

    Returns
    -------
    HandsFreeBranch
        Its points; the folds where the lean turns back.
    """
    eq = _equations(model)
    lean_max = _bounded("lean_max", lean_max, 0.01, 1.3, "rad")
    step = _bounded("step", step, 1e-4, 0.1, "")
    if not (isinstance(max_points, int) and 2 <= max_points <= 20_000):
        raise TurnError(f"max_points = {max_points!r}: allowed: a whole number 2 to 20,000")
    starts = _singular_speeds(model)
    if not starts:
        raise TurnError("no hands-free circles leave straight running: the linearised "
                        "stiffness K(v) is singular at no speed in 0.01–50 m/s")
    if not (isinstance(start, int) and 0 <= start < len(starts)):
        raise TurnError(f"start = {start!r}: allowed: 0 to {len(starts) - 1} (K(v) is singular "
                        f"at {', '.join(f'{v:.6g}' for v in starts)} m/s)")
    v0 = starts[start]
    # the first point: a small lean, steer (and rider lean) along K(v0)'s null vector
    A, _ = model.linearise(v0)
    m = A.shape[0] // 2
    null = np.linalg.svd(A[m:, :m])[2][-1]
    null = null / null[0]
    lean0 = 1e-3
    first = _result(eq, v0, lean0, null[1] * lean0, 0.0,
                    null[2] * lean0 if eq.rider else 0.0, 0.0)
    first = hands_free_turn(model, lean0, first)
    scale = np.array([1.0, 1.0, 0.1, *([1.0] if eq.rider else [])])  # speed in tens of m/s
    z = np.array([first.lean, first.steer, first.speed, *([first.rider_lean] if eq.rider
                                                          else [])])

    def jacobian(z: np.ndarray) -> np.ndarray:
        h = 1e-7
        cols = []
        for j in range(z.size):
            e = np.zeros_like(z)
            e[j] = h
            cols.append((_free(eq, z + e) - _free(eq, z - e)) / (2 * h))
        return np.column_stack(cols)

    def tangent(z: np.ndarray, before: np.ndarray | None) -> np.ndarray:
        t = np.linalg.svd(jacobian(z) * (1 / scale))[2][-1] / scale
        t /= np.linalg.norm(t * scale)
        if before is not None and t @ (before * scale * scale) < 0:
            t = -t
        elif before is None and t[0] < 0:
            t = -t  # away from straight running, leaning to the right
        return t

    points, t = [z], tangent(z, None)
    stopped = f"max_points = {max_points} reached"
    while len(points) < max_points:
        predicted = z + step * t
        w = predicted.copy()
        try:
            for _ in range(20):  # Newton on [R(w); t·(w − predicted)] = 0
                J = np.vstack([jacobian(w), t * scale * scale])
                r = np.append(_free(eq, w), (w - predicted) @ (t * scale * scale))
                dw = np.linalg.solve(J, -r)
                w = w + dw
                if np.max(np.abs(dw * scale)) < 1e-13:
                    break
            bad = not np.all(np.isfinite(w)) or np.max(np.abs(_free(eq, w))) > 1e-9
        except (ValueError, np.linalg.LinAlgError):  # no configuration there, or singular
            bad = True
        if w[0] * points[0][0] < 0:  # through upright again: this branch ends there
            stopped = f"the branch returns to upright near {z[2]:.4g} m/s"
            break
        if bad:
            stopped = f"the corrector did not converge near lean {z[0]:.4g} rad"
            break
        z, t = w, tangent(w, t)
        points.append(z)
        if abs(z[0]) > lean_max:
            stopped = f"|lean| passed lean_max = {lean_max:g} rad"
            break
        if not (0.01 < z[2] < 100.0):
            stopped = f"the speed left 0.01–100 m/s ({z[2]:.4g} m/s)"
            break
        if abs(z[1]) > 1.4:
            stopped = f"the steer passed 1.4 rad ({z[1]:.4g} rad)"
            break
    P = np.array(points)
    dlean = np.diff(P[:, 0])
    folds = np.nonzero(np.sign(dlean[1:]) != np.sign(dlean[:-1]))[0] + 1
    radius, growth = [], []
    for p in P:
        circle = _result(eq, p[2], p[0], p[1], 0.0, p[3] if eq.rider else 0.0, 0.0)
        radius.append(circle.radius)
        growth.append(float(turn_eigenvalues(model, circle, richardson=False).real.max()))
    return HandsFreeBranch(lean=P[:, 0], steer=P[:, 1], speed=P[:, 2], radius=np.array(radius),
                           rider_lean=P[:, 3] if eq.rider else np.full(len(P), np.nan),
                           start_speed=v0, folds=folds, stopped=stopped,
                           growth_rate=np.array(growth))


# ------------------------------------------------------------------ maps and files ------------
def turn_map(model: BicycleModel, speeds, leans, rider_lean: float | None = None,
             into_turn: float | None = None):
    """Steady turns over a grid of speeds (m/s) and leans (rad): a steer-torque map.

    A leaning rider is passive (its hinge's spring holds it), or held by the hip at
    ``rider_lean`` (rad, to the right), or leaning ``into_turn`` (rad: into each turn, negative
    out of it; the same handling diagram for right and left turns).

    Each lean's turns are solved speed after speed from the fastest down, each from the one
    before; one that has no solution is NaN (``attrs["failed"]`` counts them).
    ``reversal_speed`` (lean): where the steer torque changes sign along the speeds (the
    fastest such speed: slow, steep turns can reverse again), refined by Brent's method (NaN
    if it does not in the range); ``growth_rate``: the largest real part of the eigenvalues
    about each turn (negative: a stable turn).

    Returns
    -------
    xarray.Dataset
        :data:`MAP_VARIABLES` over (speed, lean), with units.
    """
    import xarray as xr
    from scipy.optimize import brentq

    _equations(model)  # a model that cannot turn is refused here, not turn by turn
    if rider_lean is not None and into_turn is not None:
        raise TurnError("rider_lean, into_turn: allowed: one of them (rad)")
    speeds = np.asarray(speeds, float)
    leans = np.asarray(leans, float)
    if speeds.ndim != 1 or leans.ndim != 1 or not (1 <= speeds.size * leans.size <= 250_000):
        raise TurnError("speeds, leans: allowed: lists whose grid has 1 to 250,000 turns")
    if np.any(np.diff(speeds) <= 0):
        raise TurnError("speeds: allowed: increasing speeds (m/s)")
    out = {k: np.full((speeds.size, leans.size), np.nan) for k in MAP_VARIABLES}
    failed = 0
    reversal = np.full(leans.size, np.nan)
    fixed = rider_lean
    for j, lean in enumerate(leans):
        if into_turn is not None:
            rider_lean = float(into_turn * np.sign(lean))
        guess = None
        solved: list[SteadyTurn | None] = [None] * speeds.size
        # from the fastest down: there the steer is small and the linear guess good, so the
        # turns followed are those joined to the gentle fast ones (slow, a lean also has
        # tight turns of large steer, which a climb from the slowest speed can land on)
        for i in range(speeds.size - 1, -1, -1):
            v = speeds[i]
            try:
                turn = steady_turn(model, v, lean=lean, rider_lean=rider_lean, guess=guess)
            except TurnError:
                failed += 1
                guess = None
                continue
            guess = solved[i] = turn
            for k in MAP_VARIABLES:
                if k != "growth_rate":
                    out[k][i, j] = getattr(turn, k)
            # the plain central difference (1e-10 here): a map's stability at half the work
            out["growth_rate"][i, j] = float(turn_eigenvalues(model, turn, richardson=False)
                                             .real.max())
        torque = out["steer_torque"][:, j]
        for i in range(speeds.size - 2, -1, -1):  # the fastest reversal (slow, steep turns
            # can reverse again)
            a, b = torque[i], torque[i + 1]
            if np.isfinite(a) and np.isfinite(b) and a * b < 0 and lean != 0:
                near = solved[i]

                def held(v: float, lean=lean, near=near, rider_lean=rider_lean) -> float:
                    return steady_turn(model, v, lean=lean, rider_lean=rider_lean,
                                       guess=near).steer_torque

                try:
                    reversal[j] = brentq(held, speeds[i], speeds[i + 1], xtol=1e-12)
                except (TurnError, ValueError):
                    reversal[j] = speeds[i] - a * (speeds[i + 1] - speeds[i]) / (b - a)
                break
    units = {"units": "m/s"}
    data = {k: (("speed", "lean"), out[k], {"units": u, "long_name": n})
            for k, (u, n) in MAP_VARIABLES.items()}
    data["reversal_speed"] = (("lean",), reversal, {**units, "long_name": "speed where the "
                              "steady steer torque changes sign"})
    return xr.Dataset(data, coords={"speed": ("speed", speeds, {**units, "long_name":
                                                                 "forward speed, rear contact"}),
                                    "lean": ("lean", leans, {"units": "rad", "long_name":
                                                             "lean of the rear frame"})},
                      attrs={"model": getattr(model, "kind", ""), "failed": failed,
                             "rider": ("passive" if fixed is None and into_turn is None else
                                       f"held at {fixed:g} rad" if fixed is not None else
                                       f"leaning into the turn by {into_turn:g} rad")})


def branch_dataset(branch: HandsFreeBranch):
    """Make a hands-free branch a Dataset over its points (for NetCDF), with units."""
    import xarray as xr

    point = np.arange(branch.lean.size)
    return xr.Dataset(
        {"branch_lean": ("point", branch.lean, {"units": "rad", "long_name": "lean"}),
         "branch_steer": ("point", branch.steer, {"units": "rad", "long_name": "steer"}),
         "branch_speed": ("point", branch.speed, {"units": "m/s", "long_name": "speed"}),
         "branch_radius": ("point", branch.radius, {"units": "m", "long_name":
                                                    "rear contact's radius"}),
         "branch_rider_lean": ("point", branch.rider_lean, {"units": "rad"}),
         "branch_growth_rate": ("point", branch.growth_rate, {
             "units": "1/s", "long_name": "largest real part of the eigenvalues about it"})},
        coords={"point": point},
        attrs={"start_speed": branch.start_speed, "folds": ",".join(map(str, branch.folds)),
               "stopped": branch.stopped})


def write_turn_report(ds, path) -> object:
    """Write a steer-torque map (and a hands-free branch merged in) as an HTML report.

    ``ds``: :func:`turn_map`'s Dataset, with :func:`branch_dataset`'s variables if the branch
    was followed. Figures: the steer torque against speed per lean (solid where the turn is
    stable, dashed where not, a dot at each reversal), the steer, the largest real part of the
    eigenvalues about each turn, and the branch's lean against speed with its folds; a table
    of the reversal speeds. Atomic; returns the path.
    """
    import html
    from pathlib import Path

    from matplotlib.figure import Figure

    from robi.study._report import figure_png, figure_sections, table_block, write_page

    path = Path(path)
    v = ds.speed.values
    figs = {}
    panels = (("steer_torque", "steady steer torque / (N m)", 1.0),
              ("steer", "steady steer / (°)", 180.0 / math.pi),
              ("growth_rate", "largest real part of the eigenvalues / (1/s)", 1.0))
    for key, label, scale in panels:
        fig = Figure(figsize=(7.5, 3.8), layout="constrained")
        ax = fig.subplots()
        for j, lean in enumerate(ds.lean.values):
            y = ds[key].values[:, j] * scale
            stable = ds.growth_rate.values[:, j] < 0
            # the solid line runs on to the unstable points either side, so that they join
            near = stable.copy()
            near[1:] |= stable[:-1]
            near[:-1] |= stable[1:]
            solid, dashed = np.where(near, y, np.nan), np.where(stable, np.nan, y)
            colour = f"C{j % 10}"
            ax.plot(v, solid, "-", color=colour, label=f"lean {math.degrees(lean):.3g}°")
            ax.plot(v, dashed, "--", color=colour, lw=1.2)
            vr = float(ds.reversal_speed.values[j])
            if key == "steer_torque" and math.isfinite(vr):
                ax.plot([vr], [0.0], "o", color=colour)
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("forward speed of the rear contact / (m/s)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        figs[f"{label} against speed (solid: a stable turn, dashed: unstable"
             f"{'; dots: the torque reverses' if key == 'steer_torque' else ''})"] = \
            figure_png(fig)
    if "branch_lean" in ds:
        fig = Figure(figsize=(7.5, 3.8), layout="constrained")
        ax = fig.subplots()
        sv, lean = ds.branch_speed.values, np.degrees(ds.branch_lean.values)
        stable = ds.branch_growth_rate.values < 0
        ax.plot(sv, lean, "-", color="0.3", label="hands-free circles")
        ax.plot(sv[stable], lean[stable], "o", ms=3, color="C2", label="stable")
        folds = [int(k) for k in str(ds.attrs.get("folds", "")).split(",") if k]
        ax.plot(sv[folds], lean[folds], "o", color="C3", ms=8, label="fold")
        ax.set_xlabel("forward speed of the rear contact / (m/s)")
        ax.set_ylabel("lean / (°)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        figs["The hands-free circles: lean against speed (no steer torque)"] = figure_png(fig)
    rows = "".join(
        f"<tr><td>{math.degrees(lean):.4g}° ({lean:.4g} rad)</td><td>"
        f"{f'{vr:.6g} m/s' if math.isfinite(vr) else 'none in the range'}</td></tr>"
        for lean, vr in zip(ds.lean.values, ds.reversal_speed.values, strict=True))
    table = f"<table><tr><th>lean</th><th>the steer torque reverses at</th></tr>{rows}</table>"
    a = ds.attrs
    parts = [f"<h1>Steady turns: model {html.escape(str(a.get('model', '')))}</h1>",
             f"<p>{v.size} speeds ({v[0]:g} to {v[-1]:g} m/s) × {ds.lean.size} leans, solved "
             "from the nonlinear equations (robi.study.turns); the rider: "
             f"{html.escape(str(a.get('rider', 'none')))}; "
             f"{int(a.get('failed', 0))} turns without a solution.</p>", table_block(table)]
    if "branch_lean" in ds:
        parts.append(f"<p>The hands-free circles leave straight running at "
                     f"{float(a['start_speed']):.6g} m/s; {html.escape(str(a['stopped']))}.</p>")
    parts += figure_sections(figs)
    return write_page(path, "ROBI steady turns", parts)
