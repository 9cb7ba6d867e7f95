"""Optimal manoeuvres of the nonlinear Whipple bicycle by direct collocation (CasADi + IPOPT).

The state is the simulator's (the coordinates but the pitch, then the independent speeds), the
pitch an algebraic unknown at every node held by the front wheel touching the ground; the
dynamics are :mod:`robi.optimal.equations` (the compiled kernel's own expressions). The
Hermite–Simpson rule joins the nodes (each step's midpoint collocated too, its pitch held
there as well: fourth order, the replay error falls sixteen times when the nodes double; or
the trapezoidal rule, second order), the torques are piecewise linear between nodes (as
:class:`robi.inputs.kinds.PiecewiseLinear` replays them), and IPOPT solves the problem with
CasADi's exact derivatives.

A lane change: from upright straight running at a speed (the rear contact at the origin,
heading 0) to upright straight running ``offset`` m to the right after ``duration`` s (the
lean, steer and their rates zero, heading 0; a leaning rider's lean free), the speed free (no
drive torque), minimising ∫ Σ w_a T_a² dt over the actuators chosen (N² m² s).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from robi.optimal.equations import casadi, equations_of

__all__ = ["COMPARED", "OptimalError", "OptimalManoeuvre", "course_manoeuvre", "lane_change"]


class OptimalError(ValueError):
    """A manoeuvre that cannot be posed: the field, the value and what is allowed."""


@dataclass
class OptimalManoeuvre:
    """An optimal manoeuvre: the collocation's nodes and how the solver ended.

    Attributes
    ----------
    model : BicycleModel
        The Whipple model it was solved for.
    time : ndarray
        Node times (s).
    state : ndarray
        The integrated state at each node (``model.state``), (nodes, nx).
    pitch : ndarray
        The rear frame's pitch at each node (rad).
    torques : ndarray
        Every actuator's torque at each node (N m), (nodes, ``model.actuators``); the
        unused ones zero.
    actuators : tuple of str
        The torques it was free to use.
    cost : float
        The objective ∫ Σ w_a T_a² dt (N² m² s), by the trapezoidal rule.
    success : bool
        Whether IPOPT converged.
    status : str
        IPOPT's word for how it ended.
    iterations : int
        IPOPT's iterations.
    solve_time : float
        Wall time of the solve (s), set-up excluded.
    violation : float
        The largest constraint residual at the solution (collocation defects, m or rad, and
        the front contact's height, m).
    """

    model: object
    time: np.ndarray
    state: np.ndarray
    pitch: np.ndarray
    torques: np.ndarray
    actuators: tuple[str, ...]
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time: float
    violation: float
    problem: dict = field(default_factory=dict)

    def inputs(self) -> dict:
        """Give the optimal torques as tables (:class:`robi.inputs.kinds.PiecewiseLinear`)."""
        from robi.inputs.kinds import PiecewiseLinear

        names = list(self.model.actuators)
        return {a: PiecewiseLinear(tuple(self.time.tolist()),
                                   tuple(self.torques[:, names.index(a)].tolist()))
                for a in self.actuators}

    def run(self):
        """Give the nodes as a :class:`robi.integrate.result.Run` (every output)."""
        from robi.inputs import compile_inputs

        names = list(self.model.actuators)
        return self.model.outputs(self.time, self.state, compile_inputs(None, names=names), {
            "model": self.model.kind, "manoeuvre": "lane change", "cost": self.cost,
            "solver": "IPOPT (CasADi)", "status": self.status, "nodes": int(self.time.size),
            **{k: v for k, v in self.problem.items() if not isinstance(v, dict)}},
            torques=self.torques)

    def replay(self, rtol: float = 1e-11, atol: float = 1e-11):
        """Run the optimal torques open loop through :func:`robi.simulation.simulate`.

        Returns
        -------
        (Run, float)
            The run, sampled at the nodes, and its largest difference from the collocation's
            nodes in :data:`COMPARED` (m, rad, rad/s).
        """
        from robi.simulation import simulate

        run = simulate(self.model, float(self.time[-1]), self.problem["speed"],
                       torques=self.inputs(), method="DOP853", rtol=rtol, atol=atol,
                       t_eval=self.time, fall_angle=1.4)
        nodes = self.run()
        k = min(len(run.time), len(nodes.time))
        worst = max(float(np.abs(np.asarray(run[v])[:k] - np.asarray(nodes[v])[:k]).max())
                    for v in COMPARED if v in nodes.variables)
        return run, worst


#: what a replay is compared on: the rear contact, the frame's angles, the speeds
COMPARED = ("x_rear", "y_rear", "yaw", "lean", "pitch", "steer", "lean_rate", "steer_rate",
            "speed", "rider_lean", "rider_lean_rate")


_JIT: dict = {}


def lane_change(model, speed: float = 5.0, offset: float = 3.0, duration: float = 4.0,
                actuators: Sequence[str] = ("steer",),
                weights: Mapping[str, float] | None = None, nodes: int = 101,
                method: str = "hermite-simpson",
                tolerance: float = 1e-10, max_iterations: int = 500,
                guess: OptimalManoeuvre | None = None, progress=None,
                max_time: float | None = None, limits: Mapping[str, float] | None = None,
                time_weight: float | None = None) -> OptimalManoeuvre:
    """Solve the least-effort lane change of a Whipple model.

    Parameters
    ----------
    model : BicycleModel
        A Whipple model (``robi.models.model_of(bicycle, "whipple")``), with or without a
        leaning rider (no arms).
    speed : float
        The speed at the start (m/s, rear contact); free afterwards (no drive torque).
    offset : float
        The rear contact's lateral position at the end (m, positive to the right).
    duration : float
        The time to do it in (s).
    actuators : sequence of str
        The torques free to use: ("steer",), ("steer", "rider_lean"), ("rider_lean",)
        (hands-free).
    weights : mapping, optional
        Each actuator's weight in the objective (default 1).
    nodes : int
        Collocation nodes (equal steps), 11 to 2001.
    method : str
        "hermite-simpson" (the midpoint of each step collocated too: fourth order) or
        "trapezoidal" (second order).
    tolerance : float
        IPOPT's tolerance.
    max_iterations : int
        IPOPT's most iterations.
    guess : OptimalManoeuvre, optional
        A solution to start from (interpolated to these nodes); default: straight running
        at the speed along a smooth step to the offset.
    progress : callable, optional
        Called each IPOPT iteration with (iteration, cost N² m² s, largest constraint
        residual); returning False stops the solve (``success`` False).
    max_time : float, optional
        The most wall time IPOPT may take (s).
    limits : mapping, optional
        The largest |torque| (N m) of any of the actuators.
    time_weight : float, optional
        Make the duration free too (``duration`` its first guess), this weight (N² m²) times
        it added to the objective: the least effort plus time.

    Returns
    -------
    OptimalManoeuvre
    """
    _check_model(model)
    eq = equations_of(model)
    names = tuple(model.actuators)
    actuators = tuple(actuators)
    allowed = [a for a in names if a in ("steer", "rider_lean")]
    if not actuators or len(set(actuators)) != len(actuators) or any(
            a not in allowed for a in actuators):
        raise OptimalError(f"actuators = {list(actuators)}: allowed: distinct ones of "
                           f"{', '.join(allowed)}")
    weights = _weights(actuators, weights)
    for name, value, lo, hi, unit in (("speed", speed, 0.5, 30.0, "m/s"),
                                      ("offset", offset, -100.0, 100.0, "m"),
                                      ("duration", duration, 0.2, 120.0, "s")):
        if not (math.isfinite(value) and lo <= value <= hi):
            raise OptimalError(f"{name} = {value!r}: allowed: {lo:g} to {hi:g} {unit}")
    _check_mesh(nodes, method)
    state = tuple(model.state)
    t = np.linspace(0.0, duration, nodes)
    y0 = np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0), float)
    # (a leaning rider's own lean is left free at the end: held to zero there, a stiff
    # hinge's small oscillation, which the steer hardly reaches, would cost the most)
    end = {"y_rear": offset, "yaw": 0.0, "lean": 0.0, "steer": 0.0, "lean_rate": 0.0,
           "steer_rate": 0.0}
    ends = [(state.index(k), v) for k, v in end.items() if k in state]
    X0, U0 = _guess(model, t, speed, offset, actuators, guess)
    limits, time_weight = _limits(actuators, limits), _time_weight(time_weight)
    solved = _collocate(model, eq, t, actuators, weights, y0, ends, X0, U0, method,
                        tolerance, max_iterations, progress=progress, max_time=max_time,
                        limits=limits, time_weight=time_weight)
    solved.problem.update({"speed": float(speed), "offset": float(offset),
                           "duration": float(solved.time[-1]), "weights": weights,
                           "nodes": nodes, "method": method, "limits": limits or {},
                           "time_weight": time_weight})
    return solved


def _watcher(ca, n_x: int, lo: np.ndarray, hi: np.ndarray, progress):
    """Make an IPOPT iteration callback that calls ``progress(iteration, cost, violation)``.

    Its returning False stops the solver (status User_Requested_Stop).
    """

    class Watch(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.iteration = 0
            self.construct("watch", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "stop"

        def get_sparsity_in(self, i: int):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(n_x)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(lo.size)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            g = np.array(arg[ca.nlpsol_out().index("g")]).ravel()
            violation = float(np.max(np.maximum(lo - g, g - hi), initial=0.0))
            keep = progress(self.iteration, float(arg[ca.nlpsol_out().index("f")]),
                            violation)
            self.iteration += 1
            return [0 if keep is not False else 1]

    return Watch()


def _collocate(model, eq, t, actuators, weights, y0, ends, X0, U0, method, tolerance,
               max_iterations, corridor=None, progress=None,
               max_time: float | None = None, limits: Mapping[str, float] | None = None,
               time_weight: float | None = None) -> OptimalManoeuvre:
    """Pose and solve the collocation problem.

    ``corridor``: (path, half width m, first guess of each node's arclength m): the rear
    contact held within the half width of the path at every node, each node's nearest point
    of the path an unknown too (its arclength, never going back), the last at the path's end.
    ``progress(iteration, cost, violation)`` is called each iteration (False stops it);
    ``max_time`` bounds IPOPT's wall time (s). ``limits``: the largest |torque| (N m) of
    actuators. ``time_weight`` (N² m²): the duration is free too (from t[-1]), its weight
    added to the objective.
    """
    ca = casadi()
    names = tuple(model.actuators)
    state = tuple(model.state)
    nodes = t.size
    nx, na, N = eq.nx, len(actuators), nodes - 1
    free_time = time_weight is not None
    Tf = ca.MX.sym("duration") if free_time else None
    dt = Tf / N if free_time else float(t[1] - t[0])
    X = ca.MX.sym("X", nx, nodes)
    Pt = ca.MX.sym("pitch", 1, nodes)
    U = ca.MX.sym("U", na, nodes)
    # every actuator's torque: the free ones from U, the others zero
    full = ca.vertcat(*[U[actuators.index(a), :] if a in actuators else ca.MX.zeros(1, nodes)
                        for a in names])
    F = eq.rates.map(nodes)(X, Pt, full)
    heights = [eq.pitch.map(nodes)(X, Pt)]
    hermite = method == "hermite-simpson"
    if hermite:  # the midpoints' states and pitches are unknowns too; the torques linear there
        Xm = ca.MX.sym("Xm", nx, N)
        Pm = ca.MX.sym("pitch_m", 1, N)
        Fm = eq.rates.map(N)(Xm, Pm, (full[:, 1:] + full[:, :-1]) / 2)
        heights.append(eq.pitch.map(N)(Xm, Pm))
        defects = ca.vertcat(
            Xm - (X[:, 1:] + X[:, :-1]) / 2 - dt / 8 * (F[:, :-1] - F[:, 1:]),
            X[:, 1:] - X[:, :-1] - dt / 6 * (F[:, :-1] + 4 * Fm + F[:, 1:]))
    else:
        defects = X[:, 1:] - X[:, :-1] - dt / 2 * (F[:, 1:] + F[:, :-1])
    g = [ca.vec(defects), *[ca.vec(h) for h in heights], X[:, 0] - y0,
         ca.vertcat(*[X[i, -1] - v for i, v in ends])]
    n_eq = sum(int(e.shape[0]) for e in g)
    g_lo, g_hi = [np.zeros(n_eq)], [np.zeros(n_eq)]
    extra, extra_lb, extra_ub, extra_start = [], [], [], []
    if corridor is not None:
        path, half_width, s_guess, cones, clearance = corridor
        S = ca.MX.sym("s", 1, nodes)
        cx, cy, ch = (ca.interpolant(name, "linear", [path.s], values) for name, values in
                      (("cx", path.x), ("cy", path.y), ("heading", path.heading)))
        px, py = X[state.index("x_rear"), :], X[state.index("y_rear"), :]
        cxs, cys, chs = cx(S), cy(S), ch(S)
        dx, dy = px - cxs, py - cys
        along = dx * ca.cos(chs) + dy * ca.sin(chs)  # zero: the nearest point's arclength
        lateral = -dx * ca.sin(chs) + dy * ca.cos(chs)  # positive to the right (y right)
        advance = S[1:] - S[:-1]
        g += [ca.vec(along), ca.vec(lateral), ca.vec(advance), S[0], S[-1]]
        g_lo += [np.zeros(nodes), np.full(nodes, -half_width), np.zeros(N), [0.0],
                 [path.length]]
        g_hi += [np.zeros(nodes), np.full(nodes, half_width), np.full(N, np.inf), [0.0],
                 [path.length]]
        # each cone passed on its side, ``clearance`` m clear of it, at the nodes abreast
        # of it (the first guess's, and one either side)
        for cone in cones:
            s_cone, e_cone, _ = path.nearest(cone.x, cone.y)
            j = int(np.argmin(np.abs(s_guess - s_cone[0])))
            side = 1.0 if cone.pass_on == "left" else -1.0  # left: the bicycle right of it
            for k in range(max(j - 1, 0), min(j + 2, nodes)):
                g.append(side * (lateral[k] - float(e_cone[0])))
                g_lo.append([clearance])
                g_hi.append([np.inf])
        extra, extra_lb, extra_ub = [S], [np.zeros(nodes)], [np.full(nodes, path.length)]
        extra_start = [np.clip(s_guess, 0.0, path.length)]
    # ∫ T² dt of the piecewise linear torques, exactly: dt/3 (a² + a b + b²) a step
    cost = sum(weights[a] * dt / 3 * ca.sum2(U[k, :-1] ** 2 + U[k, :-1] * U[k, 1:]
                                             + U[k, 1:] ** 2)
               for k, a in enumerate(actuators))
    if free_time:
        cost = cost + time_weight * Tf
        extra, extra_lb, extra_ub = [*extra, Tf], [*extra_lb, [0.2]], [*extra_ub, [120.0]]
        extra_start = [*extra_start, [float(t[-1])]]
    unknowns = [X, Pt, U, *((Xm, Pm) if hermite else ()), *extra]
    nlp = {"x": ca.veccat(*unknowns), "f": cost, "g": ca.vertcat(*g)}
    options = {"ipopt.tol": tolerance, "ipopt.max_iter": int(max_iterations),
               "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", **_JIT}
    if max_time is not None:
        options["ipopt.max_wall_time"] = float(max_time)
    watch = None
    if progress is not None:
        watch = _watcher(ca, int(nlp["x"].shape[0]), np.concatenate(g_lo),
                         np.concatenate(g_hi), progress)
        options["iteration_callback"] = watch
    solver = ca.nlpsol("collocation", "ipopt", nlp, options)
    # bounds: the lean and steer within what the model rides, the pitch near its nominal
    p0 = float(model.dynamics.nominal_pitch)
    xlo, xhi = np.full(nx, -np.inf), np.full(nx, np.inf)
    for name, limit in (("lean", 1.3), ("steer", 1.3)):
        xlo[state.index(name)], xhi[state.index(name)] = -limit, limit
    P0 = np.full(nodes, p0)
    bound = np.array([float((limits or {}).get(a, np.inf)) for a in actuators])
    lb = [np.tile(xlo, nodes), P0 - 0.5, np.tile(-bound, nodes)]
    ub = [np.tile(xhi, nodes), P0 + 0.5, np.tile(bound, nodes)]
    start = [X0.ravel(), P0, U0.ravel()]
    if hermite:
        lb += [np.tile(xlo, N), P0[1:] - 0.5]
        ub += [np.tile(xhi, N), P0[1:] + 0.5]
        start += [((X0[1:] + X0[:-1]) / 2).ravel(), P0[1:]]
    lb, ub, start = lb + extra_lb, ub + extra_ub, start + extra_start
    started = time.perf_counter()
    sol = solver(x0=np.concatenate(start), lbx=np.concatenate(lb), ubx=np.concatenate(ub),
                 lbg=np.concatenate(g_lo), ubg=np.concatenate(g_hi))
    solve_time = time.perf_counter() - started
    stats = solver.stats()
    zs = np.array(sol["x"]).ravel()
    Xs = zs[: nx * nodes].reshape((nodes, nx))
    pitch = zs[nx * nodes: (nx + 1) * nodes]
    Us = zs[(nx + 1) * nodes: (nx + 1 + na) * nodes].reshape((nodes, na))
    torques = np.zeros((nodes, len(names)))
    for k, a in enumerate(actuators):
        torques[:, names.index(a)] = Us[:, k]
    if free_time:
        t = np.linspace(0.0, float(zs[-1]), nodes)
    g_val = np.array(sol["g"]).ravel()
    lo, hi = np.concatenate(g_lo), np.concatenate(g_hi)
    violation = float(np.max(np.maximum(lo - g_val, g_val - hi), initial=0.0))
    return OptimalManoeuvre(
        model=model, time=t, state=Xs, pitch=pitch, torques=torques,
        actuators=tuple(actuators), cost=float(sol["f"]), success=bool(stats["success"]),
        status=str(stats["return_status"]), iterations=int(stats["iter_count"]),
        solve_time=solve_time, violation=violation, problem={})


def _guess(model, t: np.ndarray, speed: float, offset: float,
           actuators: tuple[str, ...], guess: OptimalManoeuvre | None):
    """Start: a solution interpolated to the nodes, or straight running along a smooth step.

    Returns (states (nodes, nx), torques (nodes, actuators)).
    """
    nodes = t.size
    na = len(actuators)
    names = list(model.actuators)
    state = list(model.state)
    y0 = np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0), float)
    if guess is not None:  # by the states' names: a rigid rider's solution starts a leaning one
        tg = guess.time * (t[-1] / guess.time[-1])
        have = list(guess.model.state)
        X = np.column_stack([np.interp(t, tg, guess.state[:, have.index(name)])
                             if name in have else np.full(nodes, y0[k])
                             for k, name in enumerate(state)])
        U = np.column_stack([np.interp(t, tg, guess.torques[:, names.index(a)])
                             if a in guess.actuators else np.zeros(nodes) for a in actuators])
        return X, U
    X = np.tile(y0, (nodes, 1))
    s = t / t[-1]
    X[:, state.index("x_rear")] = speed * t
    X[:, state.index("y_rear")] = offset * (3 * s**2 - 2 * s**3)
    X[:, state.index("yaw")] = np.arctan2(offset * 6 * (s - s**2) / t[-1], speed)
    rear = [k for k, name in enumerate(state) if name.startswith("rear_wheel_angle")]
    rate = [k for k, name in enumerate(state) if name.startswith("rear_wheel_rate")]
    if rear and rate:
        X[:, rear[0]] = y0[rate[0]] * t
    return X, np.zeros((nodes, na))


def course_manoeuvre(model, course, speed: float, actuators: Sequence[str] = ("steer",),
                     weights: Mapping[str, float] | None = None, nodes: int | None = None,
                     duration: float | None = None, guess=None, tolerance: float = 1e-9,
                     max_iterations: int = 500, method: str = "hermite-simpson",
                     progress=None, max_time: float | None = None,
                     clearance: float = 0.3, limits: Mapping[str, float] | None = None,
                     time_weight: float | None = None) -> OptimalManoeuvre:
    """Solve the least-effort ride of a course: within its corridor, start to end.

    From upright straight running at ``speed`` (m/s) at the course's start, along its
    heading, to upright straight running along its heading at its end after ``duration``
    s (default: the course's length at the speed), the rear contact within the corridor
    (``course.half_width``) of the centre line at every node, each cone passed on its side
    at least ``clearance`` m clear of it (0.3 m: half a handlebar), minimising
    ∫ Σ w_a T_a² dt.
    ``actuators`` may include ``"wheel"`` (the drive torque: the speed then free to be
    held); without it the speed is free but undriven.

    Parameters
    ----------
    model : BicycleModel
        A model with the capability ``optimal``.
    course : robi.course.Course
        The course (its path sampled every 5 cm).
    speed : float
        The speed at the start (m/s).
    actuators, weights, tolerance, max_iterations, method, progress, max_time, limits
        As :func:`lane_change`; the actuators of ``("steer", "rider_lean", "wheel")``.
    time_weight : float, optional
        As :func:`lane_change`: the duration free, ``duration`` its first guess.
    clearance : float
        How far clear of each cone (m).
    nodes : int, optional
        Collocation nodes; default one every 0.2 s (at least 21).
    duration : float, optional
        The time to ride it (s).
    guess : Run or OptimalManoeuvre, optional
        Where to start: a run of the course (the path-following controller's,
        :func:`robi.study.courses.ride`, as by default) or an optimum.

    Returns
    -------
    OptimalManoeuvre
        ``problem`` has the course's name and file, and each node's lateral distance from
        the centre line (``lateral``, m, positive right).
    """
    from robi.course import Course

    _check_model(model)
    if not isinstance(course, Course):
        raise OptimalError(f"course: {type(course).__name__}; allowed: a robi.course.Course")
    names = tuple(model.actuators)
    actuators = tuple(actuators)
    allowed = [a for a in names if a in ("steer", "rider_lean", "wheel")]
    if not actuators or len(set(actuators)) != len(actuators) or any(
            a not in allowed for a in actuators) or actuators == ("wheel",):
        raise OptimalError(f"actuators = {list(actuators)}: allowed: distinct ones of "
                           f"{', '.join(allowed)}, one of them to steer or lean")
    weights = _weights(actuators, weights)
    if not (math.isfinite(speed) and 0.5 <= speed <= 30.0):
        raise OptimalError(f"speed = {speed!r}: allowed: 0.5 to 30 m/s")
    if not (math.isfinite(clearance) and 0.0 <= clearance <= 5.0):
        raise OptimalError(f"clearance = {clearance!r}: allowed: 0 to 5 m")
    path = course.path()
    duration = path.length / speed if duration is None else float(duration)
    if not (math.isfinite(duration) and 0.2 <= duration <= 120.0):
        raise OptimalError(f"duration = {duration!r}: allowed: 0.2 to 120 s")
    nodes = max(21, int(round(duration / 0.2)) + 1) if nodes is None else nodes
    _check_mesh(nodes, method)
    eq = equations_of(model)
    state = tuple(model.state)
    t = np.linspace(0.0, duration, nodes)
    y0 = np.array(model.initial_state(speed, 0.0, 0.0, 0.0, 0.0), float)
    y0[[state.index("x_rear"), state.index("y_rear"), state.index("yaw")]] = (
        path.x[0], path.y[0], path.heading[0])
    ends = [(state.index(k), v) for k, v in (
        ("yaw", float(path.heading[-1])), ("lean", 0.0), ("steer", 0.0), ("lean_rate", 0.0),
        ("steer_rate", 0.0))]
    if guess is None:
        from robi.study.courses import LIMITS, design_path_controller, ride

        steer_by = tuple(a for a in actuators if a != "wheel")
        ctrl = design_path_controller(model, speed, actuators=steer_by)
        guess = ride(model, path, speed, controller=ctrl, t_max=duration * 1.5,
                     limits=[LIMITS[a] for a in steer_by])
    X0, U0 = _from_guess(model, guess, t, actuators)
    # each node's nearest point looked for near the last one's: where the course crosses
    # itself (a figure of eight) the nearest point overall may be on the other branch
    s0, reached = np.zeros(nodes), 0.0
    step = 3.0 * speed * float(t[1] - t[0]) + 2.0
    for k in range(nodes):
        found = path.nearest(X0[k, state.index("x_rear")], X0[k, state.index("y_rear")],
                             near=reached, window=step)[0]
        s0[k] = reached = max(reached, float(found[0]))
    solved = _collocate(model, eq, t, actuators, weights, y0, ends, X0, U0, method,
                        tolerance, max_iterations,
                        corridor=(path, course.half_width, s0, course.cones, clearance),
                        progress=progress, max_time=max_time,
                        limits=_limits(actuators, limits),
                        time_weight=_time_weight(time_weight))
    lateral, reached = np.zeros(nodes), 0.0
    for k in range(nodes):  # along the course, as the first guess's
        found, off, _ = path.nearest(solved.state[k, state.index("x_rear")],
                                     solved.state[k, state.index("y_rear")], near=reached,
                                     window=step)
        reached, lateral[k] = max(reached, float(found[0])), float(off[0])
    solved.problem.update({"speed": float(speed), "duration": float(solved.time[-1]),
                           "weights": weights,
                           "nodes": nodes, "method": method, "course": course.name,
                           "course_toml": course.to_toml(), "lateral": lateral,
                           "half_width": course.half_width})
    return solved


def _check_model(model) -> None:
    from robi.models import entry, kinds

    kind = getattr(model, "kind", "")
    if kind not in kinds() or not entry(kind).can("optimal"):
        able = [k for k in kinds() if entry(k).can("optimal")]
        raise OptimalError(f"model = {kind!r}: allowed: {', '.join(able)} (a model whose "
                           "equations the collocation has)")


def _check_mesh(nodes, method) -> None:
    if not (isinstance(nodes, int) and 11 <= nodes <= 2001):
        raise OptimalError(f"nodes = {nodes!r}: allowed: 11 to 2001")
    if method not in ("hermite-simpson", "trapezoidal"):
        raise OptimalError(f"method = {str(method)[:40]!r}: allowed: hermite-simpson, "
                           "trapezoidal")


def _limits(actuators, limits) -> dict | None:
    if limits is None:
        return None
    limits = dict(limits)
    for a, v in limits.items():
        if a not in actuators or not (isinstance(v, int | float) and v > 0):
            raise OptimalError(f"limits.{a} = {v!r}: allowed: a torque > 0 N m for any of "
                               f"{', '.join(actuators)}")
    return {a: float(v) for a, v in limits.items()}


def _time_weight(weight) -> float | None:
    if weight is not None and not (math.isfinite(weight) and weight > 0):
        raise OptimalError(f"time_weight = {weight!r}: allowed: a weight > 0 (N² m²), or None")
    return None if weight is None else float(weight)


def _weights(actuators, weights) -> dict:
    weights = {a: 1.0 for a in actuators} | dict(weights or {})
    for a, w in weights.items():
        if a not in actuators or not (math.isfinite(w) and w > 0):
            raise OptimalError(f"weights.{a} = {w!r}: allowed: a weight > 0 for each of "
                               f"{', '.join(actuators)}")
    return weights


def _from_guess(model, guess, t: np.ndarray, actuators: tuple[str, ...]):
    """Sample a run (or an optimum) at the node times: states and torques, held past its end."""
    names = list(model.actuators)
    if isinstance(guess, OptimalManoeuvre):
        return _guess(model, t, 0.0, 0.0, actuators, guess)
    T = np.asarray(guess.time)
    sign = {"rear_wheel_angle_q6": ("rear_wheel_angle", -1.0),
            "front_wheel_angle_q8": ("front_wheel_angle", -1.0),
            "rear_wheel_rate_u6": ("rear_wheel_rate", -1.0)}
    cols = []
    for name in model.state:
        var, k = sign.get(name, (name, 1.0))
        cols.append(k * np.interp(t, T, np.asarray(guess[var])))
    torque = np.asarray(guess.torque)
    U = np.column_stack([np.interp(t, T, torque[:, names.index(a)]) for a in actuators])
    return np.column_stack(cols), U
