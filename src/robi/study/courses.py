"""Riding a course: a path-following controller over the balance loop, on the nonlinear model.

The controller is designed through the model interface: the model linearised about upright at
the course speed (``linearise``: lean, steer, a rider's lean and their rates), augmented with
the heading error e_ψ and the lateral error e_y of the rear contact from the path, whose rates
are ė_ψ = h·x − v κ(s) and ė_y = v e_ψ (h the heading rate per state, found from the model's
own yaw-rate output near upright, by central differences). An LQR on that system with the
actuators chosen (steer; steer and hip; the hip alone: the rider steers by leaning) is the
feedback; the feedforward is the linear steady turn of the path's curvature κ (the state and
torques that hold ė = 0 there), so a constant curve is followed with no error in the linear
model. The wheel torque holds the speed (proportional on the sensed wheel rate).

The run samples the controller every ``period`` s (zero-order hold, the torques clipped to
``limits``) and integrates the nonlinear model between samples, the whole loop — the nearest
point of the path, the curvature ahead, the torques and the integrator — in compiled code
(:func:`robi.integrate.sampled.course_loop`):
a course run is a :class:`robi.integrate.result.Run` like every other, with the course's
``lateral_error`` (m, positive right of the path), ``heading_error`` (rad) and ``course_s``
(m along the path), and in ``attrs`` whether it finished, the RMS and largest errors and the
peak torques.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robi.course import Course, CourseError, CoursePath
from robi.inputs import compile_inputs
from robi.integrate import rk, sampled
from robi.models import entry
from robi.protocol import BicycleModel

__all__ = ["LIMITS", "RESULTS", "RIDERS", "CourseError", "PathController", "design_path_controller",
           "ride", "rider_bicycles", "rider_speed_table", "run_course_study",
           "write_course_report"]

#: what a rolling model's state names its ground position and heading
_GROUND = ("x_rear", "y_rear", "yaw")


@dataclass(frozen=True)
class PathController:
    """A path-following controller at a speed: gains on (balance states, e_ψ, e_y).

    Attributes
    ----------
    speed : float
        The design speed (m/s).
    actuators : tuple of str
        The torques it uses (of the model's actuators).
    states : tuple of str
        Its states: the model's linearised ones, then ``heading_error`` and ``lateral_error``.
    K : ndarray
        Gains, (actuators, states): u = u_ss(κ) − K (z − z_ss(κ)).
    A, B, E : ndarray
        The augmented linear model ż = A z + B u + E κ.
    feedforward : (ndarray, ndarray, ndarray), optional
        The nonlinear steady turns by curvature: κ (1/m, increasing), z_ss (κ, states) and
        u_ss (κ, actuators), interpolated between; None: the linear steady turn.
    """

    speed: float
    actuators: tuple[str, ...]
    states: tuple[str, ...]
    K: np.ndarray
    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    feedforward: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def steady(self, curvature: float) -> tuple[np.ndarray, np.ndarray]:
        """Give the linear steady turn of a curvature (1/m): (z_ss, u_ss), errors zero."""
        n = self.A.shape[0] - 2
        m = n // 2
        # unknowns: the coordinates (lean, steer[, rider]) and the torques; rates and errors 0
        M = np.hstack([self.A[:, :m], self.B])
        sol, *_ = np.linalg.lstsq(M, -self.E * curvature, rcond=None)
        z = np.zeros(self.A.shape[0])
        z[:m] = sol[:m]
        return z, sol[m:]

    def table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Give the steady turns by curvature the run interpolates: (κ, z_ss, u_ss).

        The nonlinear ones where they were made, else the linear steady turn (exact: it is
        linear in κ) on a grid wide enough for any course (|κ| ≤ 1000 1/m).
        """
        if self.feedforward is not None:
            return self.feedforward
        z1, u1 = self.steady(1.0)
        k = np.array([-1e3, 0.0, 1e3])
        return k, np.outer(k, z1), np.outer(k, u1)

    def reference(self, curvature: float) -> tuple[np.ndarray, np.ndarray]:
        """Give the steady turn (z_ss, u_ss) the controller holds at a curvature (1/m)."""
        k, Z, U = self.table()
        return (np.array([np.interp(curvature, k, Z[:, i]) for i in range(Z.shape[1])]),
                np.array([np.interp(curvature, k, U[:, i]) for i in range(U.shape[1])]))

    def torques(self, z: np.ndarray, curvature: float) -> np.ndarray:
        """Give the torques (N m) at state z and the path's curvature (1/m)."""
        z_ss, u_ss = self.reference(curvature)
        return u_ss - self.K @ (z - z_ss)


def _heading_row(model: BicycleModel, speed: float, names: Sequence[str]) -> np.ndarray:
    """∂(yaw rate)/∂x at upright straight running, x the linearised states (central diff.)."""
    prog = compile_inputs(None, names=model.actuators)
    h = 1e-6

    def yaw_rate(values: dict) -> float:
        y = np.array(model.initial_state(speed, values.get("lean", 0.0),
                                         values.get("steer", 0.0),
                                         values.get("lean_rate", 0.0),
                                         values.get("steer_rate", 0.0)), float)
        for k in ("rider_lean", "rider_lean_rate"):
            if k in values:
                y[model.state.index(k)] = values[k]
        return float(model.outputs(np.zeros(1), y[None, :], prog, {})["yaw_rate"][0])

    return np.array([(yaw_rate({n: h}) - yaw_rate({n: -h})) / (2 * h) for n in names])


def _steady_turns(model: BicycleModel, speed: float, names: Sequence[str],
                  actuators: Sequence[str], curvature_max: float, points: int = 24):
    """Solve the nonlinear steady turns of curvatures 0 to ``curvature_max`` (1/m), mirrored.

    Steered (the steer among the actuators): the turn of that radius with a leaning rider
    passive (no hip torque: the hip works in the transients); by the hip alone: the rider's
    lean for which the turn needs no steer torque. Followed from straight running, turn by
    turn, up to the first curvature with no such turn.
    """
    from scipy.optimize import brentq

    from robi.study.turns import TurnError, steady_turn

    at = [model.state.index(n) for n in names]
    grid = curvature_max * (np.arange(1, points + 1) / points) ** 1.5  # finer where gentle
    K, Z, U = [0.0], [np.zeros(len(names) + 2)], [np.zeros(len(actuators))]
    guess = None
    for kappa in grid:
        try:
            if "steer" in actuators:
                turn = steady_turn(model, speed, radius=1.0 / kappa, guess=guess)
            else:  # hands-free: the rider's lean that holds it with no steer torque
                def no_hands(r: float, kappa=kappa, guess=guess) -> float:
                    try:
                        return steady_turn(model, speed, radius=1.0 / kappa, rider_lean=r,
                                           guess=guess).steer_torque
                    except TurnError:  # from the linear guess instead of the last turn
                        return steady_turn(model, speed, radius=1.0 / kappa,
                                           rider_lean=r).steer_torque
                # the last turn's rider lean, scaled to this curvature
                r0 = Z[-1][names.index("rider_lean")] * (kappa / K[-1] if K[-1] else 0.0)
                step = 0.02 + 0.2 * abs(r0)
                lo, hi = r0 - step, r0 + step
                f_lo, f_hi = no_hands(lo), no_hands(hi)
                for _ in range(6):  # widen until the torque changes sign between them
                    if f_lo * f_hi < 0:
                        break
                    lo, hi = lo - step, hi + step
                    f_lo, f_hi = no_hands(lo), no_hands(hi)
                r = brentq(no_hands, lo, hi, xtol=1e-12)
                turn = steady_turn(model, speed, radius=1.0 / kappa, rider_lean=r,
                                   guess=guess)
        except (TurnError, ValueError):
            break
        guess = turn
        torque = {"steer": turn.steer_torque if "steer" in actuators else 0.0,
                  "rider_lean": 0.0 if "steer" in actuators else turn.hip_torque}
        K.append(kappa)
        Z.append(np.append(turn.state[at], [0.0, 0.0]))
        U.append(np.array([torque[a] for a in actuators]))
    k, z, u = np.array(K), np.array(Z), np.array(U)
    return (np.concatenate([-k[:0:-1], k]), np.concatenate([-z[:0:-1], z]),
            np.concatenate([-u[:0:-1], u]))


def design_path_controller(model: BicycleModel, speed: float,
                           actuators: Sequence[str] = ("steer",),
                           lateral_weight: float = 30.0, heading_weight: float = 5.0,
                           lean_weight: float = 10.0,
                           effort: float | Sequence[float] = 1.0,
                           curvature_max: float | None = 0.5) -> PathController:
    """Design the path-following LQR of ``model`` at ``speed`` (m/s).

    Parameters
    ----------
    model : BicycleModel
        A model that rolls and turns (the registry's ``turns``).
    speed : float
        The design speed (m/s), > 0.
    actuators : sequence of str
        The torques it may use: ("steer",), ("steer", "rider_lean") or ("rider_lean",).
    lateral_weight, heading_weight, lean_weight : float
        State weights: per m² of lateral error, per rad² of heading error and of lean.
    effort : float or sequence of float
        The weight per (N m)² of each torque, or one per actuator.
    curvature_max : float or None
        The feedforward holds the nonlinear steady turns of the path's curvature up to this
        (1/m; where the model has such turns), interpolated; None: the linear steady turn.
    """
    from scipy.linalg import solve_continuous_are

    kind = getattr(model, "kind", "")
    if not entry(kind).can("turns"):
        raise CourseError(f"model = {kind!r} cannot ride a course: it does not roll on the "
                          "ground (no position, no heading)")
    if not (math.isfinite(speed) and 0.5 <= speed <= 30.0):
        raise CourseError(f"speed = {speed!r}: allowed: 0.5 to 30 m/s")
    actuators = tuple(actuators)
    unknown = [a for a in actuators if a not in model.actuators or a == "wheel"]
    if not actuators or unknown or len(set(actuators)) != len(actuators):
        allowed = [a for a in model.actuators if a not in ("wheel", "lean")]
        raise CourseError(f"actuators = {list(actuators)}: allowed: distinct ones of "
                          f"{', '.join(allowed)}")
    efforts = np.broadcast_to(np.asarray(effort, dtype=float), (len(actuators),)) if (
        np.ndim(effort) == 0 or np.size(effort) == len(actuators)) else None
    if efforts is None:
        raise CourseError(f"effort = {effort!r}: allowed: a weight > 0, or one per actuator "
                          f"({', '.join(actuators)})")
    for name, w in (("lateral_weight", lateral_weight), ("heading_weight", heading_weight),
                    ("lean_weight", lean_weight), *(("effort", e) for e in efforts)):
        if not (math.isfinite(w) and w > 0):
            raise CourseError(f"{name} = {w!r}: allowed: a weight > 0")
    A0, B0 = model.linearise(speed)
    n = A0.shape[0]
    m = n // 2
    coords = ("lean", "steer", *(("rider_lean",) if m == 3 else ()))
    names = (*coords, *(f"{c}_rate" for c in coords))
    h = _heading_row(model, speed, names)
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = A0
    A[n, :n] = h  # ė_ψ = h·x − v κ
    A[n + 1, n] = speed  # ė_y = v e_ψ
    cols = [list(model.actuators).index(a) for a in actuators]
    B = np.zeros((n + 2, len(cols)))
    B[:n] = B0[:, cols]
    E = np.zeros(n + 2)
    E[n] = -speed
    q = np.full(n + 2, 1e-2)
    q[0] = lean_weight
    q[n], q[n + 1] = heading_weight, lateral_weight
    if curvature_max is not None and not (math.isfinite(curvature_max) and
                                          0 < curvature_max <= 2.0):
        raise CourseError(f"curvature_max = {curvature_max!r}: allowed: 0 to 2 1/m, or None")
    R = np.diag(efforts)
    P = solve_continuous_are(A, B, np.diag(q), R)
    K = np.linalg.solve(R, B.T @ P)
    table = (None if curvature_max is None else
             _steady_turns(model, speed, names, actuators, curvature_max))
    return PathController(speed=float(speed), actuators=actuators,
                          states=(*names, "heading_error", "lateral_error"), K=K, A=A, B=B,
                          E=E, feedforward=table)


def ride(model: BicycleModel, course: Course | CoursePath, speed: float,
         controller: PathController | None = None, period: float = 0.01,
         limits: Sequence[float] | None = None, t_max: float | None = None,
         preview: float | None = None, speed_gain: float = 50.0, method: str = "RK45",
         rtol: float = 1e-9, atol: float = 1e-9):
    """Ride ``course`` at ``speed`` (m/s) on the nonlinear ``model`` under a path controller.

    Parameters
    ----------
    model : BicycleModel
        A rolling model.
    course : Course or CoursePath
        The course (its path sampled every 5 cm) or a path.
    speed : float
        The speed held (m/s) by the wheel torque, and the controller's design speed.
    controller : PathController, optional
        Default: :func:`design_path_controller` on the steer at ``speed``.
    period : float
        The control period (s; zero-order hold), 1 ms to 0.1 s.
    limits : sequence of float, optional
        The largest |torque| (N m) of each of the controller's actuators.
    t_max : float, optional
        The most time (s); default the course's length at the speed, plus 20 %.
    preview : float, optional
        The feedforward's curvature is the path's mean over this far ahead (m); default the
        distance ridden in 0.75 s, or in 1.5 s steered by the hip alone (0: the curvature at
        the nearest point).
    speed_gain : float
        Wheel torque per (m/s) of speed error (N m s/m).
    method : str
        The integrator between samples: "RK45", "DOP853", "RK23" (adaptive, to ``rtol`` and
        ``atol`` as :func:`scipy.integrate.solve_ivp`, in compiled code) or "RK4" (one fixed
        step a period, no error control).
    rtol, atol : float
        Tolerances of the adaptive methods.

    Returns
    -------
    Run
        Every output of the model, and ``lateral_error``, ``heading_error``, ``course_s``;
        ``attrs``: ``finished``, ``lateral_rms``, ``lateral_max``, ``heading_rms``,
        ``heading_max``, ``peak_steer_torque`` (and ``peak_hip_torque``), the course's name.
    """
    ctrl = controller or design_path_controller(model, speed)
    path = course.path() if isinstance(course, Course) else course
    missing = [g for g in _GROUND if g not in model.state]
    if missing:
        raise CourseError(f"model = {getattr(model, 'kind', '')!r}: its state has no "
                          f"{', '.join(missing)}: it cannot ride a course")
    if not (1e-3 <= period <= 0.1):
        raise CourseError(f"period = {period!r}: allowed: 0.001 to 0.1 s")
    if limits is not None and (len(limits) != len(ctrl.actuators) or
                               not all(math.isfinite(v) and v > 0 for v in limits)):
        raise CourseError(f"limits = {list(limits)}: allowed: one torque > 0 N m per actuator "
                          f"({', '.join(ctrl.actuators)})")
    t_max = 1.2 * path.length / speed if t_max is None else float(t_max)
    if preview is None:  # the hip alone steers late (the frame first leans away): farther
        preview = (1.5 if "steer" not in ctrl.actuators else 0.75) * speed
    preview = float(preview)
    if not (0.0 <= preview <= 100.0):
        raise CourseError(f"preview = {preview!r}: allowed: 0 to 100 m")
    if not (0 < t_max <= 600.0):
        raise CourseError(f"t_max = {t_max!r}: allowed: up to 600 s")
    if method not in (*rk.COMPILED_METHODS, *rk.FIXED_METHODS):
        raise CourseError(f"method = {str(method)[:40]!r}: allowed: "
                          f"{', '.join((*rk.COMPILED_METHODS, *rk.FIXED_METHODS))}")
    index, scale = model.sensors
    names = tuple(model.actuators)
    at = np.array([model.state.index(n) for n in ctrl.states[:-2]], dtype=np.int64)
    ground = np.array([model.state.index(g) for g in _GROUND], dtype=np.int64)
    limits_fall, event_index = model.events(model.default_fall_angle)
    y = np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0), float)
    y[ground] = path.x[0], path.y[0], path.heading[0]
    ff_k, ff_z, ff_u = (np.ascontiguousarray(a, dtype=float) for a in ctrl.table())
    prog = compile_inputs(None, held=True, names=names)
    cols = np.array([names.index(a) for a in ctrl.actuators], dtype=np.int64)
    bound = (np.full(len(cols), np.inf) if limits is None else
             np.asarray(limits, dtype=float))
    monitor = np.zeros(2)
    status, finished, T, Y, U, err, n = sampled.course_loop(
        y, t_max, period, rtol, atol, math.inf, limits_fall, event_index, rk.TABLEAUX[method],
        model.dynamics, (prog.ops, prog.args.copy(), prog.starts, prog.pool), prog.slots, at,
        ground, int(index[4]), float(scale), cols, names.index("wheel"),
        np.ascontiguousarray(ctrl.K, dtype=float), ff_k, ff_z, ff_u, bound, float(speed),
        float(speed_gain), path.s, path.x, path.y, path.heading, path.curvature, preview,
        max(2.0, 20 * speed * period), 10_000_000, monitor)
    T_arr, Y_arr, U_arr, err = T[:n], Y[:n], U[:n], err[:n]
    run = model.outputs(T_arr, Y_arr, compile_inputs(None, names=names), {
        "model": getattr(model, "kind", ""), "course": getattr(course, "name", "path"),
        "speed0": speed, "period": period, "method": method, "status": int(status),
        "finished": int(finished),
        "message": ("finished the course" if finished else
                    "fell or hit the steer limit" if status != 0 else
                    f"did not finish within t_max = {t_max:g} s")}, torques=U_arr)
    run.add("course_s", ("time",), err[:, 0], "arclength along the course", "m")
    run.add("lateral_error", ("time",), err[:, 1], "rear contact's distance from the course "
            "(positive to its right)", "m")
    run.add("heading_error", ("time",), err[:, 2], "heading minus the course's heading", "rad")
    run.attrs.update({
        "lateral_rms": float(np.sqrt(np.mean(err[:, 1] ** 2))),
        "lateral_max": float(np.abs(err[:, 1]).max()),
        "heading_rms": float(np.sqrt(np.mean(err[:, 2] ** 2))),
        "heading_max": float(np.abs(err[:, 2]).max()),
        **{f"peak_{'hip' if a == 'rider_lean' else a}_torque":
           float(np.abs(U_arr[:, list(names).index(a)]).max()) for a in ctrl.actuators}})
    return run


# ------------------------------------------------------------------ the course study ----------
#: the riders a course study compares: name → (hinged, the controller's actuators)
RIDERS = {"rigid": (False, ("steer",)), "passive": (True, ("steer",)),
          "active": (True, ("steer", "rider_lean")), "hands-free": (True, ("rider_lean",))}
#: a course study's torque limits (N m): a person's, as the hands-free study takes them
LIMITS = {"steer": 50.0, "rider_lean": 150.0}
#: a course study's results per (rider, speed), with units
RESULTS = {"finished": "1", "lateral_rms": "m", "lateral_max": "m", "heading_rms": "rad",
           "heading_max": "rad", "peak_steer_torque": "N m", "peak_hip_torque": "N m",
           "time": "s"}


def rider_bicycles(bicycle, riders: Sequence[str], rider_mass: float, stiffness: float,
                   damping: float):
    """Check the riders (of :data:`RIDERS`) and give the bicycles they ride: (base, hinged).

    ``base``: ``bicycle`` with a rigid rider of ``rider_mass`` kg (or as it is, 0 kg);
    ``hinged``: the same rider's upper body on a hip hinge of ``stiffness`` N m/rad and
    ``damping`` N m s/rad, where a rider leans (else ``base``). :class:`CourseError` names
    a rider that is not one, or a leaning rider without a mass.
    """
    unknown = [r for r in riders if r not in RIDERS]
    if not riders or unknown or len(set(riders)) != len(riders):
        raise CourseError(f"riders = {list(riders)}: allowed: distinct ones of "
                          f"{', '.join(RIDERS)}")
    leaning = [r for r in riders if RIDERS[r][0]]
    if leaning and not (math.isfinite(rider_mass) and rider_mass > 0):
        raise CourseError(f"riders {', '.join(leaning)}: a leaning rider needs a mass; "
                          f"rider_mass = {rider_mass!r}: allowed: > 0 kg")
    base = bicycle if rider_mass == 0 else bicycle.without_rider().with_rider(mass=rider_mass)
    hinged = (base.with_rider(mass=rider_mass, hinge={"stiffness": stiffness,
                                                      "damping": damping})
              if leaning else base)
    return base, hinged


def rider_speed_table(done, riders: Sequence[str], speeds: Sequence[float],
                      results: dict[str, str], attrs: dict):
    """Give a study's results over (rider, speed) as a Dataset, each with its unit.

    ``done``: ((rider, speed), row) per case, in any order, each row a value per name of
    ``results`` (name → unit); a case not done stays NaN.
    """
    import xarray as xr

    table = {k: np.full((len(riders), len(speeds)), np.nan) for k in results}
    for (rider, v), row in done:
        i, j = list(riders).index(rider), list(speeds).index(v)
        for k in results:
            table[k][i, j] = row[k]
    return xr.Dataset(
        {k: (("rider", "speed"), table[k], {"units": u}) for k, u in results.items()},
        coords={"rider": list(riders), "speed": ("speed", list(speeds), {"units": "m/s"})},
        attrs=attrs)


def run_course_study(bicycle, course: Course, speeds: Sequence[float],
                     riders: Sequence[str] = ("rigid",), model: str = "whipple",
                     rider_mass: float = 0.0, stiffness: float = 400.0,
                     damping: float = 20.0, scheduler: str | None = None,
                     progress=None):
    """Ride ``course`` at each speed with each rider; the results as a Dataset.

    The riders (:data:`RIDERS`): ``rigid`` (a rider of ``rider_mass`` kg rigid on the frame,
    or with 0 kg the bicycle as it is, steered), ``passive`` (the rider's upper body on a hip
    hinge of ``stiffness`` N m/rad and ``damping`` N m s/rad, steered), ``active`` (steer and
    hip torque), ``hands-free`` (the hip torque alone); the hinged ones need a mass. The
    torques are held within a person's (:data:`LIMITS`: steer 50 N m, hip 150 N m). Each
    (rider, speed) is one case, run here (a process per core) or with ``scheduler`` on a Dask
    cluster (as :func:`robi.study.sweep.sweep`).

    Returns
    -------
    xarray.Dataset
        :data:`RESULTS` over (rider, speed), with units; the course's file in ``attrs``.
    """
    from robi.models import model_of
    from robi.study._tasks import run_tasks

    base, hinged = rider_bicycles(bicycle, riders, rider_mass, stiffness, damping)
    speeds = [float(v) for v in speeds]
    if not speeds or len(speeds) > 200 or not all(0.5 <= v <= 30.0 for v in speeds):
        raise CourseError(f"speeds = {speeds[:5]}: allowed: 1 to 200 speeds of 0.5 to 30 m/s")
    tasks = [(r, v) for r in riders for v in speeds]

    def case(task):
        rider, v = task
        lean, actuators = RIDERS[rider]
        plant = model_of(hinged if lean else base, model)
        run = ride(plant, course, v, controller=design_path_controller(
            plant, v, actuators=actuators), limits=[LIMITS[a] for a in actuators])
        a = run.attrs
        return task, {"finished": a["finished"], "lateral_rms": a["lateral_rms"],
                      "lateral_max": a["lateral_max"], "heading_rms": a["heading_rms"],
                      "heading_max": a["heading_max"],
                      "peak_steer_torque": a.get("peak_steer_torque", 0.0),
                      "peak_hip_torque": a.get("peak_hip_torque", 0.0),
                      "time": float(run.time[-1])}

    done = run_tasks(case, tasks, scheduler, progress=progress)
    return rider_speed_table(done, riders, speeds, RESULTS, {
        "course": course.name, "course_toml": course.to_toml(), "model": model,
        "bicycle_name": bicycle.name, "rider_mass_kg": rider_mass,
        "stiffness_n_m_per_rad": stiffness, "damping_n_m_s_per_rad": damping})


def write_course_report(ds, folder) -> object:
    """Write ``course.html`` (a table and a figure per quantity) and ``course.nc``."""
    import html
    from pathlib import Path

    from matplotlib.figure import Figure

    from robi.integrate.result import save_dataset
    from robi.study._report import figure_png, figure_sections, table_block, write_page

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_dataset(ds, folder / "course.nc")
    figs = {}
    for key, label in (("lateral_max", "largest lateral error / m"),
                       ("lateral_rms", "RMS lateral error / m"),
                       ("peak_steer_torque", "peak steer torque / (N m)"),
                       ("peak_hip_torque", "peak hip torque / (N m)")):
        fig = Figure(figsize=(7, 3.6), layout="constrained")
        ax = fig.subplots()
        for rider in ds.rider.values:
            row = ds.sel(rider=rider)
            ax.plot(ds.speed, row[key], "o-", label=str(rider))
            failed = row.finished.values == 0
            ax.plot(ds.speed.values[failed], row[key].values[failed], "kx", ms=9)
        ax.set_xlabel("speed / (m/s)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        figs[f"{label} (× did not finish)"] = figure_png(fig)
    head = "".join(f"<th>{html.escape(str(v))} m/s</th>" for v in ds.speed.values)
    rows = []
    for rider in ds.rider.values:
        cells = []
        for v in ds.speed.values:
            c = ds.sel(rider=rider, speed=v)
            cells.append(f"<td>{'✓' if c.finished else '✗'} {float(c.lateral_max):.3f} m</td>")
        rows.append(f"<tr><th>{html.escape(str(rider))}</th>{''.join(cells)}</tr>")
    table = f"<table><tr><th>rider</th>{head}</tr>{''.join(rows)}</table>"
    a = ds.attrs
    parts = [f"<h1>Course {html.escape(a['course'])}: bicycle "
             f"{html.escape(a['bicycle_name'])}</h1>",
             "<p>Ridden on the nonlinear model by the path-following controller "
             "(robi.study.courses); each cell: finished (✓) or not (✗) and the largest "
             "lateral error of the rear contact from the course.</p>", table_block(table)]
    parts += figure_sections(figs)
    parts += ["<h2>The course</h2>", f"<pre>{html.escape(a['course_toml'])}</pre>"]
    return write_page(folder / "course.html", f"ROBI course {a['course']}", parts)
