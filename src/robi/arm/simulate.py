"""Simulate a ROBI bicycle: initial conditions and torque inputs in, an ``xarray.Dataset`` out.

:func:`simulate` mirrors :func:`scipy.integrate.solve_ivp`: method names, ``rtol``/``atol``, a
terminal event (the fall), ``status`` and ``message``. RK23, RK45 and DOP853 run in the compiled
integrator (:mod:`robi.integrate.rk`); Radau and LSODA use SciPy with the compiled right-hand side.
``engine="reference"`` integrates the textbook Lagrange–Euler equations with SciPy instead (slow;
for checks and benchmarks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from robi.arm.kernels import make_work, terms_batch
from robi.arm.model import JOINTS, LINKS, RobiModel
from robi.inputs import InputProgram, compile_inputs
from robi.integrate import rk

__all__ = ["METHODS", "RunData", "SimulationError", "read_netcdf", "run_data", "simulate",
           "to_csv", "to_netcdf"]

METHODS = ("RK45", "RK23", "DOP853", "Radau", "LSODA")
ENGINES = ("auto", "compiled", "scipy", "reference")
MAX_OUTPUT_POINTS = 2_000_000
MESSAGES = {
    0: "The solver successfully reached the end of the integration interval.",
    1: "A termination event occurred: the bicycle fell (|lean| reached fall_angle).",
    -1: "Integration step failed.",
    -2: "Cancelled.",
}

try:
    __version__ = version("robi")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"


class SimulationError(ValueError):
    """A simulation request that cannot be run; the message names the field, value and rule."""


def _finite(name: str, value: object, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise SimulationError(f"{name} = {value!r}: must be a number{unit}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        left = "(" if lo_open else "["
        raise SimulationError(f"{name} = {value!r}: allowed: a finite number in {left}{lo}, {hi}]"
                              f"{unit}")
    return v


def simulate(
    model: RobiModel,
    t_end: float,
    omega0: float,
    lean0: float = 0.0,
    steer0: float = 0.0,
    lean_rate0: float = 0.0,
    steer_rate0: float = 0.0,
    torques: Mapping[str, object] | Sequence[object] | None = None,
    method: str = "RK45",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    fall_angle: float = math.pi / 2,
    t_eval: Sequence[float] | np.ndarray | None = None,
    output_dt: float = 0.01,
    max_step: float = math.inf,
    engine: str = "auto",
    max_steps: int = 10_000_000,
    as_arrays: bool = False,
    progress=None,
    controller=None,
):
    """Integrate the ROBI bicycle from an initial state.

    Args:
        model: the bicycle model.
        t_end: end time (s), > 0.
        omega0: initial front-wheel angular velocity θ̇(0) (rad/s); linear speed is R·θ̇.
        lean0, steer0: initial lean χ and steer ψ (rad).
        lean_rate0, steer_rate0: their rates (rad/s).
        torques: inputs on the joints — None (all zero), a mapping ``{"lean": ..., "steer": ...,
            "wheel": ...}`` or a 3-sequence; each a number (N m), a :mod:`robi.inputs` input, or
            text for :func:`robi.inputs.parse_input`.
        method: "RK45", "RK23" (the thesis' ode45/ode23), "DOP853", "Radau" or "LSODA".
        rtol, atol: tolerances as in :func:`scipy.integrate.solve_ivp`.
        fall_angle: terminal event when |lean| reaches it (rad), in (0, π]; default π/2.
        t_eval: output times (s); default every ``output_dt`` s from 0 to ``t_end``.
        max_step: largest step (s).
        engine: "auto" (compiled for RK methods, SciPy otherwise), "compiled", "scipy" or
            "reference" (SciPy on the textbook L-E equations).
        as_arrays: return the plain-array :class:`RunData` instead of the Dataset.
        progress: a callable given the time reached (s) about 20 times during a compiled run;
            returning False cancels it (status −2). The run is then integrated in 20 pieces,
            each restarting the step-size control (results agree to the tolerances).
        controller: a :class:`robi.control.Controller` sampled along the run; ``torques`` then
            add to its torques (disturbances). See :func:`robi.control.simulate_controlled`.

    Returns:
        An ``xarray.Dataset`` over ``time`` (s) with every output of spec §3; see the README.

    >>> from robi import load, RobiModel
    >>> ds = simulate(RobiModel(load("thesis-2006")), t_end=1.0, omega0=40.0)
    >>> float(ds.speed[0])
    14.2
    """
    if not isinstance(model, RobiModel):
        raise SimulationError(f"model = {type(model).__name__}: must be a RobiModel")
    if controller is not None:
        from robi.control import Plant, simulate_controlled

        return simulate_controlled(
            Plant(model.bicycle, "robi"), controller, t_end, omega0 * model.wheel_radius,
            lean0, steer0, lean_rate0, steer_rate0, disturbances=torques, method=method,
            rtol=rtol, atol=atol, fall_angle=fall_angle, output_dt=output_dt,
            max_steps=max_steps, as_arrays=as_arrays)
    t_end = _finite("t_end", t_end, 0.0, 1e6, lo_open=True, unit=" s")
    omega0 = _finite("omega0", omega0, -1e5, 1e5, unit=" rad/s")
    init = [_finite(k, v, -1e3, 1e3) for k, v in (
        ("lean0", lean0), ("steer0", steer0))]
    rates = [_finite(k, v, -1e5, 1e5) for k, v in (
        ("lean_rate0", lean_rate0), ("steer_rate0", steer_rate0))]
    rtol = _finite("rtol", rtol, 0.0, 1.0, lo_open=True)
    rtol = max(rtol, 100 * np.finfo(float).eps)
    atol = _finite("atol", atol, 0.0, 1e3, lo_open=True)
    fall_angle = _finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True, unit=" rad")
    if isinstance(max_step, bool) or not isinstance(max_step, int | float) or not max_step > 0:
        raise SimulationError(f"max_step = {max_step!r}: allowed: a number > 0 s (inf: none)")
    max_step = float(max_step)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise SimulationError(f"max_steps = {max_steps!r}: allowed: a whole number ≥ 1")
    if method not in METHODS:
        raise SimulationError(f"method = {method!r}: allowed: {', '.join(METHODS)}")
    if engine not in ENGINES:
        raise SimulationError(f"engine = {engine!r}: allowed: {', '.join(ENGINES)}")
    if engine == "auto":
        engine = "compiled" if method in rk.COMPILED_METHODS else "scipy"
    if engine == "compiled" and method not in rk.COMPILED_METHODS:
        raise SimulationError(
            f"method = {method!r}: the compiled engine runs "
            f"{', '.join(rk.COMPILED_METHODS)}; use engine='scipy'"
        )
    times = _output_times(t_end, t_eval, output_dt)
    try:
        prog = compile_inputs(torques, n=3)
    except ValueError as exc:
        raise SimulationError(str(exc)) from None
    y0 = np.array([init[0], init[1], 0.0, rates[0], rates[1], omega0])

    if engine == "compiled":
        status, T, Y, t_event, stats = rk.run(
            y0, t_end, times, rtol, atol, max_step, np.array([fall_angle]),
            rk.LEAN_EVENT, method,
            model.kernel.dynamics, _prog_tuple(prog), max_steps, progress=progress)
    else:
        T, Y, status, t_event, stats = _solve_scipy(
            model, y0, t_end, times, method, rtol, atol, max_step, fall_angle, prog,
            reference=(engine == "reference"),
        )
    run = {
        "method": method, "engine": engine, "rtol": rtol, "atol": atol, "fall_angle": fall_angle,
        "t_end": t_end, "status": int(status), "message": MESSAGES[int(status)],
        "t_event": float(t_event), **stats,
        "lean0": init[0], "steer0": init[1], "lean_rate0": rates[0], "steer_rate0": rates[1],
        "omega0": omega0,
    }
    data = run_data(model, T, Y, prog, run)
    return data if as_arrays else data.to_dataset()


def _prog_tuple(prog: InputProgram) -> tuple[np.ndarray, ...]:
    return (prog.ops, prog.args, prog.starts, prog.pool)


def _output_times(t_end: float, t_eval, output_dt: float) -> np.ndarray:
    if t_eval is not None:
        times = np.asarray(t_eval, dtype=float)
        if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
            raise SimulationError("t_eval: allowed: a non-empty 1-D list of finite times (s)")
        if np.any(np.diff(times) <= 0) or times[0] < 0 or times[-1] > t_end:
            raise SimulationError(f"t_eval: allowed: strictly increasing times in [0, {t_end}] s")
    else:
        dt = _finite("output_dt", output_dt, 0.0, t_end, lo_open=True, unit=" s")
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


def _solve_scipy(model, y0, t_end, times, method, rtol, atol, max_step, fall_angle, prog,
                 reference: bool):
    from scipy.integrate import solve_ivp  # only here: importing it costs a quarter second

    n = 3
    if reference:
        chain = model.reference

        def fun(t, y):
            tau = prog.evaluate(t, y[:n], y[n:])
            return np.concatenate([y[n:], chain.forward_dynamics(y[:n], y[n:], tau)])
    else:
        work, zeros, tau, stack = make_work(n), np.zeros(n), np.zeros(n), np.zeros(64)
        args, ptuple = model.kernel.dynamics, _prog_tuple(prog)

        def fun(t, y):
            f = np.empty((1, 2 * n))
            rk.rhs_into(t, y, f, 0, args, *ptuple, work, zeros, tau, stack)
            return f[0]

    def fall(t, y):
        return abs(y[0]) - fall_angle

    fall.terminal = True
    fall.direction = 1
    sol = solve_ivp(fun, (0.0, t_end), y0, method=method, t_eval=times, rtol=rtol, atol=atol,
                    max_step=max_step, events=fall, dense_output=False)
    T, Y = sol.t, sol.y.T
    t_event = np.nan
    if sol.status == 1 and len(sol.t_events[0]):
        t_event = float(sol.t_events[0][0])
        if T.size == 0 or T[-1] < t_event:
            T = np.append(T, t_event)
            Y = np.vstack([Y, sol.y_events[0][0]])
    stats = {"nfev": int(sol.nfev), "n_steps": -1, "n_rejected": -1}
    return np.ascontiguousarray(T), np.ascontiguousarray(Y), sol.status, t_event, stats


_VARS = {
    # name: (long_name, units)
    "lean": ("lean angle χ (positive: leaning right)", "rad"),
    "steer": ("steer angle ψ (positive: front turns left)", "rad"),
    "wheel_angle": ("front-wheel rotation angle θ", "rad"),
    "lean_rate": ("lean rate dχ/dt", "rad/s"),
    "steer_rate": ("steer rate dψ/dt", "rad/s"),
    "wheel_rate": ("front-wheel angular velocity ω = dθ/dt", "rad/s"),
    "lean_acceleration": ("lean acceleration", "rad/s^2"),
    "steer_acceleration": ("steer acceleration", "rad/s^2"),
    "wheel_acceleration": ("front-wheel angular acceleration", "rad/s^2"),
    "speed": ("linear speed R·ω", "m/s"),
    "torque": ("applied joint torque τ (lean, steer, speed torque)", "N m"),
    "inertial": ("inertial term Σ_k D_ik q̈_k per joint", "N m"),
    "gravity": ("gravity term c_i per joint", "N m"),
    "coriolis": ("Coriolis and centrifugal term h_i per joint", "N m"),
    "kinetic_energy": ("kinetic energy K_i per link", "J"),
    "potential_energy": ("potential energy P_i per link (above the ground)", "J"),
    "kinetic_energy_total": ("total kinetic energy", "J"),
    "potential_energy_total": ("total potential energy", "J"),
    "total_energy": ("total energy K + P", "J"),
}


class RunData:
    """The outputs of a run as plain arrays, before (or instead of) an ``xarray.Dataset``.

    ``variables`` and ``coords`` map names to (dims, array, attrs); ``attrs`` is the metadata.
    ``run[name]`` gives the array; :meth:`to_dataset` the Dataset. The CLI writes files from
    it directly: building a first Dataset in a process costs xarray's import and its search for
    dask, about half a second.
    """

    def __init__(self, variables: dict, coords: dict, attrs: dict) -> None:
        self.variables, self.coords, self.attrs = variables, coords, attrs

    def __getitem__(self, name: str) -> np.ndarray:
        return ({**self.coords, **self.variables})[name][1]

    @property
    def sizes(self) -> dict[str, int]:
        """Dimension lengths."""
        return {name: len(values) for name, (_, values, _) in self.coords.items()}

    def to_dataset(self):
        """The ``xarray.Dataset``."""
        import xarray as xr

        ds = xr.Dataset(
            {k: xr.Variable(dims, v, attrs) for k, (dims, v, attrs) in self.variables.items()},
            coords={k: (dims, v, attrs) for k, (dims, v, attrs) in self.coords.items()},
        )
        ds.attrs.update(self.attrs)
        return ds

    @classmethod
    def from_dataset(cls, ds) -> RunData:
        """The arrays of an in-memory Dataset."""
        def triple(var):
            return (var.dims, var.values, dict(var.attrs))

        return cls({k: triple(v) for k, v in ds.data_vars.items()},
                   {k: triple(v) for k, v in ds.coords.items()}, dict(ds.attrs))


def run_data(model: RobiModel, T: np.ndarray, Y: np.ndarray, prog: InputProgram,
             run: dict, tau: np.ndarray | None = None) -> RunData:
    """Every output of spec §3 over ``time`` from sampled states Y = [q, q̇] at times T; the
    torques are the inputs' at each sample unless ``tau`` (N m, one row per sample) is given."""
    m = T.shape[0]
    if tau is None:
        tau = np.zeros((m, 3))
        rk.torques_batch(T, Y, _prog_tuple(prog), tau)
    tau = np.ascontiguousarray(tau, dtype=float)
    qdd, h, c = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros((m, 3))
    K, P = np.zeros((m, 3)), np.zeros((m, 3))
    terms_batch(Y, tau, *model.kernel.args, qdd, h, c, K, P)
    inertial = tau - h - c  # = D q̈
    data = {
        "lean": ("time", Y[:, 0]), "steer": ("time", Y[:, 1]), "wheel_angle": ("time", Y[:, 2]),
        "lean_rate": ("time", Y[:, 3]), "steer_rate": ("time", Y[:, 4]),
        "wheel_rate": ("time", Y[:, 5]),
        "lean_acceleration": ("time", qdd[:, 0]), "steer_acceleration": ("time", qdd[:, 1]),
        "wheel_acceleration": ("time", qdd[:, 2]),
        "speed": ("time", model.wheel_radius * Y[:, 5]),
        "torque": (("time", "joint"), tau), "inertial": (("time", "joint"), inertial),
        "gravity": (("time", "joint"), c), "coriolis": (("time", "joint"), h),
        "kinetic_energy": (("time", "link"), K), "potential_energy": (("time", "link"), P),
        "kinetic_energy_total": ("time", K.sum(1)), "potential_energy_total": ("time", P.sum(1)),
        "total_energy": ("time", K.sum(1) + P.sum(1)),
    }
    variables = {k: ((dims,) if isinstance(dims, str) else dims, np.ascontiguousarray(v),
                     {"long_name": _VARS[k][0], "units": _VARS[k][1]})
                 for k, (dims, v) in data.items()}
    coords = {
        "time": (("time",), T, {"long_name": "time", "units": "s"}),
        "joint": (("joint",), np.array(JOINTS), {"long_name": "joint (lean χ, steer ψ, wheel θ)"}),
        "link": (("link",), np.array(LINKS), {"long_name": "rigid link"}),
    }
    attrs = {
        "title": f"ROBI simulation of bicycle {model.bicycle.name!r}",
        "bicycle_name": model.bicycle.name, "bicycle_toml": model.bicycle_toml,
        "torque_lean": prog.descriptions[0], "torque_steer": prog.descriptions[1],
        "torque_wheel": prog.descriptions[2], "robi_version": __version__,
        "wheel_radius_m": model.wheel_radius, "units": "SI; angles in rad",
        **{k: (float(v) if isinstance(v, float) else v) for k, v in run.items()},
    }
    return RunData(variables, coords, attrs)


def _as_run_data(data) -> RunData:
    return data if isinstance(data, RunData) else RunData.from_dataset(data)


def to_netcdf(data, path) -> None:
    """Write a run (a Dataset or :class:`RunData`) to NetCDF-4, atomically.

    It writes through h5netcdf directly, which needs neither xarray's writer nor its search for
    a Dask scheduler; the file reads back with ``xarray.open_dataset``.
    """
    from pathlib import Path

    import h5netcdf
    import h5py

    run = _as_run_data(data)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with h5netcdf.File(tmp, "w") as f:
        f.dimensions = run.sizes
        for name, (dims, values, attrs) in {**run.coords, **run.variables}.items():
            values = np.asarray(values)
            if values.dtype.kind in "UO":
                out = f.create_variable(str(name), dims, dtype=h5py.string_dtype())
                out[...] = values.astype(object)
            else:
                out = f.create_variable(str(name), dims, data=values)
            for key, value in attrs.items():
                out.attrs[key] = value
        for key, value in run.attrs.items():
            f.attrs[key] = value
    tmp.replace(path)


def read_netcdf(path) -> RunData:
    """A run written by :func:`to_netcdf` (or xarray), read back as :class:`RunData` with
    h5netcdf (no xarray import)."""
    import h5netcdf

    def value(v):
        return v.item() if hasattr(v, "item") else v

    with h5netcdf.File(path, "r") as f:
        dims = set(f.dimensions)
        coords, variables = {}, {}
        for name, var in f.variables.items():
            values = var[...]
            if values.dtype.kind in "OS":
                values = np.array([v.decode() if isinstance(v, bytes) else str(v)
                                   for v in values])
            attrs = {k: value(v) for k, v in var.attrs.items() if not k.startswith("_")}
            entry = (tuple(var.dimensions), np.asarray(values), attrs)
            (coords if name in dims else variables)[name] = entry
        attrs = {k: value(v) for k, v in f.attrs.items() if not k.startswith("_")}
    return RunData(variables, coords, attrs)


def to_csv(data, path) -> None:
    """Write a run (a Dataset or :class:`RunData`) to CSV: one row per time, one column per
    output (units in the header)."""
    from pathlib import Path

    run = _as_run_data(data)
    cols: dict[str, np.ndarray] = {"time [s]": run["time"]}
    for name, (dims, values, attrs) in run.variables.items():
        unit = attrs.get("units", "")
        if tuple(dims) == ("time",):
            cols[f"{name} [{unit}]"] = values
        else:
            for j, label in enumerate(run[dims[1]]):
                cols[f"{name}_{label} [{unit}]"] = values[:, j]
    header = ",".join(cols)
    table = np.column_stack(list(cols.values()))
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    np.savetxt(tmp, table, delimiter=",", header=header, comments="", fmt="%.12g")
    tmp.replace(path)
