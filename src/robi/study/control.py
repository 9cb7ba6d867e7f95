"""The controllers compared.

Closed-loop eigenvalues, region of attraction, torque and energy, against speed, with and without
the rider, for ROBI and the Whipple bicycle (``robi control``).

* **closed-loop eigenvalues** (1/s): of the linearised closed loop at each speed
  (:func:`robi.control.closed_loop_eigenvalues`), beside the open loop's;
* **region of attraction along lean** (rad): the largest initial lean (all else upright) from
  which the controlled *nonlinear* bicycle is back within ``tolerance`` (0.5°) of upright after
  ``recover_time`` (5 s) and stays there to the end of the run, found by bisection between 0
  and ``lean_max`` (1 rad, 57.3°; a value of ``lean_max`` means at least that much);
* **peak torque** (N m) per actuator and **actuator energy** ∫ Σ|u_i q̇_i| dt (J) from a 10°
  start, to recover: until the run has settled as a region run does (every controller state
  within ``tolerance`` of upright, and the linearised loop keeping the lean within half of
  it to the end), or over the whole run where it does not settle or the loop cannot be
  forecast (:func:`robi.control.design.lean_forecast`);
* **a push**: the time history of recovering from a lateral push (a lean-torque pulse) at the
  design speed.

Controllers: ``lqr`` (designed at ``design_speed`` with the model's defaults), ``scheduled``
(LQR at every speed of the study, interpolated) and ``pid`` (ROBI: PID on lean through the lean
torque; Whipple: PD steer-into-the-fall).
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robi._parallel import fork_map
from robi.bicycle import Bicycle
from robi.control import (
    closed_loop_eigenvalues,
    gain_scheduled,
    lqr,
    pid,
    sampled_loop_eigenvalues,
)
from robi.control.design import lean_forecast
from robi.integrate.result import save_dataset
from robi.integrate.sampled import SETTLED
from robi.models import entry, kinds, model_of
from robi.protocol import BicycleModel
from robi.simulation import simulate_controlled
from robi.study._report import (
    figure_png,
    figure_sections,
    imports_for_reports,
    legend_right,
    plain_log_ticks,
    rst_to_html,
    side_legend_panels,
    table_block,
    write_page,
)
from robi.study._tasks import run_tasks

if TYPE_CHECKING:  # imported while the runs are computed (imports_for_reports)
    import xarray as xr
    from matplotlib.figure import Figure

__all__ = ["CONTROLLERS", "MAX_SAMPLED_STATES", "ControlOptions", "as_run", "controller_for",
           "region_of_attraction", "run_control_study", "write_control_report"]

CONTROLLERS = ("lqr", "scheduled", "pid")


@dataclass(frozen=True)
class ControlOptions:
    """What :func:`run_control_study` computes (SI units, rad)."""

    speeds: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)
    design_speed: float = 3.0
    models: tuple[str, ...] = ("robi", "whipple")
    controllers: tuple[str, ...] = CONTROLLERS
    rider_mass: float = 50.5
    recover_time: float = 5.0
    tolerance: float = math.radians(0.5)
    lean_max: float = 1.0
    bisections: int = 7
    start_lean: float = math.radians(10.0)
    push: float = 100.0  # N m of lean torque for 0.1 s at t = 1 s
    #: the integrator of every run: classical Runge–Kutta, one fixed step per 2 ms control
    #: period (its torques are held over the period): within 2e-9 rad of DOP853 at rtol 1e-13,
    #: with 4 right-hand sides a period where RK45 takes 7 (and DOP853 12); the default
    #: study's regions of attraction are RK45's to the grid point
    method: str = "RK4"

    def __post_init__(self) -> None:
        """Check the options; a ValueError names the one refused."""
        if not self.speeds or any(not (0 < v <= 50) for v in self.speeds):
            raise ValueError(f"speeds = {self.speeds!r}: allowed: speeds in (0, 50] m/s")
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise ValueError(f"controllers: {c!r}; allowed: {', '.join(CONTROLLERS)}")
        for m in self.models:
            if m not in kinds():
                raise ValueError(f"models: {m!r}; allowed: {', '.join(kinds())}")
        if self.rider_mass <= 0:
            raise ValueError(f"rider_mass = {self.rider_mass!r}: allowed: a mass > 0 kg")


def controller_for(name: str, plant: BicycleModel, options: ControlOptions):
    """Return the named controller for a model (PID: the model's ``pid_defaults``)."""
    if name == "lqr":
        return lqr(plant, options.design_speed)
    if name == "scheduled":
        speeds = sorted(set(options.speeds) | {options.design_speed})
        return gain_scheduled(plant, speeds) if len(speeds) > 1 else lqr(plant, speeds[0])
    g = plant.pid_defaults
    return pid(g["kp"], g["kd"], g.get("ki", 0.0), actuator=g["actuator"])


def _recovers(plant, ctrl, v, lean0, opt: ControlOptions, decide: bool = True,
              forecast: np.ndarray | None = None) -> bool:
    """Tell whether the run from ``lean0`` keeps |lean| ≤ tolerance from recover_time on.

    At every control sample from ``recover_time`` to the end of the run, which must neither
    fall nor reach the steer limit. With ``decide`` the run stops once that is decided
    (:func:`robi.simulation.simulate_controlled`'s ``lean_band``, with ``forecast``: the
    loop's :func:`robi.control.design.lean_forecast` over the run); else it is run to the end
    and checked.
    """
    t_end = opt.recover_time + 1.0
    if decide:
        ds = simulate_controlled(plant, ctrl, t_end, v, lean0=lean0, output_dt=1.0,
                                 method=opt.method,
                                 lean_band=(opt.recover_time, opt.tolerance, forecast))
        return ds.attrs["status"] in (0, SETTLED)
    ds = simulate_controlled(plant, ctrl, t_end, v, lean0=lean0, output_dt=ctrl.period,
                             method=opt.method)
    t, lean = ds["time"], ds["lean"]
    return ds.attrs["status"] == 0 and bool(
        np.max(np.abs(lean[t >= opt.recover_time - 1e-9])) <= opt.tolerance)


def region_of_attraction(plant, ctrl, v, opt: ControlOptions, guess: int | None = None,
                         step: int = 1, decide: bool = True,
                         forecast: np.ndarray | None = None) -> tuple[float, int | None]:
    """Find the region of attraction along lean (rad), and its place on the grid (None: none).

    ``opt`` gives ``bisections``, ``lean_max`` (rad), ``recover_time`` (s), ``tolerance`` (rad)
    and ``method`` (a :class:`ControlOptions`, or any options with those fields).

    The answer is the bisection's: the largest point of the grid 1e-3 + k·(lean_max − 1e-3)/2ⁿ
    (n = ``bisections``, k = 0 … 2ⁿ) from which the bicycle recovers, recovery being taken as
    monotone in the initial lean. With ``guess`` (the grid point found at the previous speed)
    the boundary is looked for by galloping out from there and bisecting the bracket found,
    which asks for the same answer in a few runs instead of n + 2.

    With ``decide`` (the default), each run stops once its outcome is decided: at its first
    sample outside the tolerance from ``recover_time`` on, or once the linearised closed loop
    keeps it within half the tolerance to the end (:func:`_recovers`); the same answers as
    full runs (tested on the default study), the runs shorter. ``forecast``: the loop's
    :func:`~robi.control.design.lean_forecast` over ``recover_time`` + 1 s, where the caller
    has made it (None: made here).
    """
    top = 2 ** opt.bisections
    width = (opt.lean_max - 1e-3) / top
    memo: dict[int, bool] = {}
    if not decide:
        forecast = None
    elif forecast is None:
        forecast = lean_forecast(plant, ctrl, v, opt.recover_time + 1.0)

    def ok(k: int) -> bool:
        if k not in memo:
            lean0 = opt.lean_max if k == top else 1e-3 + k * width
            memo[k] = _recovers(plant, ctrl, v, lean0, opt, decide, forecast)
        return memo[k]

    if guess is None:  # the bisection itself
        if not ok(0):
            return 0.0, None
        if ok(top):
            return opt.lean_max, top
        lo, hi = 0, top
    else:
        g = min(max(guess, 0), top)
        step = max(1, step)
        if ok(g):
            lo, hi = g, None
            while hi is None:
                k = min(lo + step, top)
                if ok(k):
                    if k == top:
                        return opt.lean_max, top
                    lo, step = k, 2 * step
                else:
                    hi = k
        else:
            hi, lo = g, None
            while lo is None:
                k = max(hi - step, 0)
                if ok(k):
                    lo = k
                elif k == 0:
                    return 0.0, None
                else:
                    hi, step = k, 2 * step
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return 1e-3 + lo * width, lo


#: the largest sampled loop :func:`as_run` analyses (its state: the model's times delay + 1)
MAX_SAMPLED_STATES = 1200


def as_run(plant, ctrl, speed: float, attraction: bool = True,
           opt: ControlOptions | None = None) -> dict:
    """Say what a run with ``ctrl`` does near upright at ``speed`` (m/s), and from how far.

    The sampled loop's eigenvalues z (:func:`robi.control.sampled_loop_eigenvalues`: stable
    when every |z| < 1; not analysed past :data:`MAX_SAMPLED_STATES` states, a long delay),
    and, with ``attraction``, the region of attraction along lean on the nonlinear model
    (:func:`region_of_attraction`, rad; ``opt`` its options, default the study's), in words.

    Returns
    -------
    dict
        ``closed_loop`` (the continuous loop's eigenvalues, 1/s), ``sampled`` (z, complex
        array; empty if not analysed), ``sampled_stable`` (bool or None), ``attraction`` (rad,
        or None), ``attraction_max`` (rad), ``verdict`` (str).
    """
    opt = opt or ControlOptions(speeds=(speed,), design_speed=speed)
    n = plant.linearise(speed)[0].shape[0]
    if (ctrl.delay + 1) * n > MAX_SAMPLED_STATES:  # its matrix too large to ask here
        z, stable = np.zeros(0, complex), None
    else:
        z = sampled_loop_eigenvalues(plant, ctrl, speed)
        stable = bool(np.all(np.abs(z) < 1))
    region = region_of_attraction(plant, ctrl, speed, opt)[0] if attraction and stable else None
    ev = closed_loop_eigenvalues(plant, ctrl, speed)
    return {"closed_loop": ev, "sampled": z, "sampled_stable": stable, "attraction": region,
            "attraction_max": opt.lean_max, "verdict": _verdict(ev, z, ctrl, region, opt)}


def _verdict(ev, z, ctrl, region: float | None, opt: ControlOptions) -> str:
    """Say what a run with this controller does near upright, and from how far, in words."""
    held = (f"sampled every {ctrl.period * 1e3:g} ms"
            + (f", acting on what was measured {ctrl.delay} periods before" if ctrl.delay else ""))
    limited = bool(np.any(np.isfinite(ctrl.limits)) or np.any(np.isfinite(ctrl.rate_limits)))
    if limited and region is not None:  # the nonlinear runs hold the limits; eigenvalues do not
        held += ", its torques saturating at their limits"
    if not z.size:
        return (f"Not analysed as run: {held}, its sampled loop has more than "
                f"{MAX_SAMPLED_STATES} states (a delay this long is simulated, not analysed "
                "here); the continuous loop's eigenvalues are no guide to it.")
    top = float(np.abs(z).max())
    if top >= 1:
        rate = math.log(top) / ctrl.period
        cont = ("though the continuous loop's eigenvalues all have negative real parts"
                if np.all(ev.real < 0) else "as the continuous loop is")
        return (f"NOT stable as run: {held}, the loop has an eigenvalue of modulus "
                f"{top:.4g} > 1 per period (a small lean grows as e^({rate:.3g} t)), {cont}.")
    if region is None:
        return f"Stable near upright as run ({held}: every |z| < 1, the largest {top:.4g})."
    tol, by = math.degrees(opt.tolerance), opt.recover_time
    if region <= 0.0:
        return (f"Stable near upright as run ({held}: every |z| < 1), but on the nonlinear "
                f"model no lean start of 0.06° or more recovers (within {tol:g}° by {by:g} s).")
    if region >= opt.lean_max:
        return (f"Stable as run ({held}), and on the nonlinear model it recovers from every "
                f"lean start tried, up to {math.degrees(opt.lean_max):.3g}° (within {tol:g}° by "
                f"{by:g} s).")
    return (f"Stable only for starts below {math.degrees(region):.3g}° of lean: {held}, the "
            f"linearised loop is stable (every |z| < 1), and on the nonlinear model a lean "
            f"start (all else upright) up to {math.degrees(region):.3g}° recovers within "
            f"{tol:g}° by {by:g} s; from more it does not.")


def _next_guess(found: list[tuple[float, int]], v: float) -> tuple[int | None, int]:
    """Where to look for the region at speed v (m/s): (grid point, first galloping step).

    ``found``: (speed, grid point) of the answers so far. None (bisect) without one; the last
    answer after one; after two, the straight line through the last two, which it misses by a
    few grid points where the last answer misses by ten or more (the region grows with speed):
    a first step of 4 then brackets it in fewest runs (counted on the default study).
    """
    if not found:
        return None, 1
    v1, k1 = found[-1]
    if len(found) == 1 or found[-2][0] == v1:
        return k1, 1
    v0, k0 = found[-2]
    return round(k1 + (k1 - k0) * (v - v1) / (v1 - v0)), 4


def _effort(plant, ctrl, v, opt: ControlOptions,
            forecast: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Peak torque per actuator (N m) and actuator energy (J) to recover from ``start_lean``.

    The energy by the trapezoidal rule on 5 ms samples, until the run has settled: with the
    loop's ``forecast`` (:func:`~robi.control.design.lean_forecast` over the run) it stops
    there, as a region run does (its lean band from the end of the run: only the settling
    decides); without one it runs to the end.
    """
    t_end = opt.recover_time + 1.0
    band = None if forecast is None else (t_end, opt.tolerance, forecast)
    ds = simulate_controlled(plant, ctrl, t_end, v, lean0=opt.start_lean, output_dt=0.005,
                             method=opt.method, lean_band=band)
    u = np.asarray(ds["control_torque"])
    rates = np.column_stack([ds["lean_rate"], ds["steer_rate"], ds["wheel_rate"]])
    power = np.abs(u * rates).sum(axis=1)
    t = ds["time"]
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
    return np.abs(u).max(axis=0), energy


def run_control_study(bicycle: Bicycle, options: ControlOptions | None = None,
                      workers: int | None = None,
                      progress: Callable[[int], object] | None = None,
                      scheduler: str | None = None) -> xr.Dataset:
    """Compute every quantity of the module docstring on a grid (model, rider, controller, speed).

    ``progress`` is called with the number of (model, rider, controller) cases just finished.
    Each case (one controller on one bicycle, over the speeds) runs here, on ``workers``
    processes, or with ``scheduler`` ("local" or a Dask scheduler's address, as
    :func:`robi.study.sweep.sweep`) on a Dask cluster.
    """
    opt = options or ControlOptions()
    riders = {"off": bicycle.without_rider(), "on": bicycle.without_rider().with_rider(
        mass=opt.rider_mass)}
    speeds = np.asarray(opt.speeds, float)
    shape = (len(opt.models), 2, len(opt.controllers), len(speeds))
    cl = np.full((*shape, 5), np.nan, complex)
    ol = np.full((len(opt.models), 2, len(speeds), 4), np.nan, complex)
    roa = np.full(shape, np.nan)
    peak = np.full((*shape, 3), np.nan)
    energy = np.full(shape, np.nan)
    tasks = []
    for a, model in enumerate(opt.models):
        for b, (_, bike) in enumerate(riders.items()):
            plant = model_of(bike, model)
            for s, v in enumerate(speeds):  # (and what a model keeps of it, made once for all)
                ev = np.linalg.eigvals(plant.linearise(float(v))[0])
                ol[a, b, s] = ev[np.lexsort((ev.imag, ev.real))]
            tasks += [((a, b, c), plant, name) for c, name in enumerate(opt.controllers)]
    push_time = np.round(np.arange(0.0, PUSH_TIME + 1e-9, 0.01), 10)
    push_lean = np.full((len(opt.models), len(opt.controllers), push_time.size), np.nan)
    push_torque = np.full((*push_lean.shape, 3), np.nan)
    import scipy.linalg  # noqa: F401 - the designs' (0.3 s), once for every process

    def work(task):
        # one controller on one bicycle, designed here (each case in its process), then speed
        # after speed: each region search starts from the answers at the previous speeds;
        # then, rider off, the push at the design speed
        idx, plant, name = task
        ctrl = controller_for(name, plant, opt)
        eig = np.full((len(speeds), 5), np.nan, complex)
        out, found = [], []
        for s, v in enumerate(speeds):
            ev = closed_loop_eigenvalues(plant, ctrl, float(v))
            eig[s, :ev.size] = ev
            guess, step = _next_guess(found, float(v))
            forecast = lean_forecast(plant, ctrl, float(v), opt.recover_time + 1.0)
            r, k = region_of_attraction(plant, ctrl, float(v), opt, guess, step,
                                        forecast=forecast)
            found.append((float(v), 0 if k is None else k))
            out.append((r, *_effort(plant, ctrl, float(v), opt, forecast)))
        push = None
        if idx[1] == 0:
            run = _push(plant, ctrl, opt)
            push = (np.asarray(run["time"]), np.asarray(run["lean"]),
                    np.asarray(run["control_torque"])[:, :3])
        return idx, out, push, eig

    # the dearest chains first (robi.models' costs), so the processes finish together
    tasks.sort(key=lambda task: -entry(task[1].kind).cost)
    # xarray (its first Dataset imports dask.array) and matplotlib meanwhile
    done = run_tasks(work, tasks, scheduler, workers, progress=progress,
                     meanwhile=imports_for_reports)
    import xarray as xr

    for idx, rows, push, eig in done:
        cl[idx] = eig
        if push is not None:
            t, lean, u = push
            push_lean[idx[0], idx[2], :t.size] = lean
            push_torque[idx[0], idx[2], :t.size] = u
        for s, (r, p, e) in enumerate(rows):
            roa[(*idx, s)], peak[(*idx, s)], energy[(*idx, s)] = r, p, e
    dims = ("model", "rider", "controller", "speed")
    ds = xr.Dataset(
        {
            "closed_loop_real": ((*dims, "mode"), cl.real, {"units": "1/s", "long_name":
                                 "closed-loop eigenvalue, real part"}),
            "closed_loop_imag": ((*dims, "mode"), cl.imag, {"units": "1/s", "long_name":
                                 "closed-loop eigenvalue, imaginary part"}),
            "open_loop_real": (("model", "rider", "speed", "open_mode"), ol.real,
                               {"units": "1/s", "long_name": "open-loop eigenvalue, real part"}),
            "region_of_attraction": (dims, roa, {"units": "rad", "long_name":
                                     "largest initial lean recovered"}),
            "peak_torque": ((*dims, "actuator"), peak, {"units": "N m", "long_name":
                            f"peak torque from {math.degrees(opt.start_lean):g}° of lean"}),
            "energy": (dims, energy, {"units": "J", "long_name": "actuator energy ∫Σ|u q̇|dt "
                       f"from {math.degrees(opt.start_lean):g}° of lean until settled"}),
            "push_lean": (("model", "controller", "push_time"), push_lean, {
                "units": "rad", "long_name": f"lean after a push of {opt.push:g} N m for 0.1 s "
                f"at 1 s, {opt.design_speed:g} m/s, rider off"}),
            "push_torque": (("model", "controller", "push_time", "actuator"), push_torque, {
                "units": "N m", "long_name": "controller torque after the push"}),
        },
        coords={"model": list(opt.models), "rider": ["off", "on"],
                "controller": list(opt.controllers),
                "speed": ("speed", speeds, {"units": "m/s", "long_name": "forward speed"}),
                "push_time": ("push_time", push_time, {"units": "s", "long_name": "time"}),
                "actuator": ["lean", "steer", "wheel"]},
        attrs={"bicycle_name": bicycle.name, "bicycle_toml": bicycle.to_toml(),
               **{k: (str(v) if isinstance(v, tuple) else v) for k, v in asdict(opt).items()}},
    )
    return ds


def _per_model(ds: xr.Dataset, ylabel: str, curve, open_loop: bool = False,
               **axis) -> Figure:
    """One panel per model: ``curve(model, rider, controller)`` against speed."""
    from matplotlib.figure import Figure

    models, v = list(ds.model.values), ds.speed.values
    fig = Figure(figsize=(11, 4))
    for ax, model in zip(side_legend_panels(fig, 1, len(models)), models, strict=True):
        for rider in ("off", "on"):
            if open_loop:
                ax.plot(v, ds.open_loop_real.sel(model=model, rider=rider).max("open_mode"),
                        "k" + _STYLES[rider], label=f"open loop, rider {rider}")
            for c in ds.controller.values:
                ax.plot(v, curve(model, rider, c), _STYLES[rider] + ("" if open_loop else "o"),
                        ms=3, label=f"{c}, rider {rider}")
        if open_loop:
            ax.axhline(0, color="grey", lw=0.8)
        ax.set(title=model, xlabel="speed v / (m/s)", ylabel=ylabel, **axis)
        if ax.get_yscale() == "log":
            plain_log_ticks(ax.yaxis)
        legend_right(ax)
        ax.grid(alpha=0.3)
    return fig


#: how long the push runs (s)
PUSH_TIME = 6.0


def _push(plant, ctrl, opt: ControlOptions):
    """Run the push: a lean-torque pulse of ``opt.push`` N m for 0.1 s at 1 s."""
    return simulate_controlled(plant, ctrl, PUSH_TIME, opt.design_speed, method=opt.method,
                               disturbances={"lean": f"pulse:amplitude={opt.push},period=100,"
                                                     "width=0.1,start=1"})


def _push_figure(ds: xr.Dataset, opt: ControlOptions) -> Figure:
    """Each controller's recovery from a lateral push at the design speed (the study's runs)."""
    from matplotlib.figure import Figure

    models = list(ds.model.values)
    fig = Figure(figsize=(11, 6))
    axes = side_legend_panels(fig, 2, len(models), legend=1.85)  # "scheduled: steer torque"
    t = ds.push_time.values
    for k, model in enumerate(models):
        ax, ax2 = axes[k], axes[len(models) + k]
        for c in ds.controller.values:
            lean = ds.push_lean.sel(model=model, controller=c).values
            (line,) = ax.plot(t, np.degrees(lean), label=str(c))
            u = ds.push_torque.sel(model=model, controller=c).values
            for a, (name, style) in enumerate((("lean", "-"), ("steer", ":"))):
                if np.any(u[:, a][np.isfinite(u[:, a])] != 0):  # an actuator it does not use:
                    ax2.plot(t, u[:, a], style, color=line.get_color(),  # no line
                             label=f"{c}: {name} torque")
        ax.set(title=f"{model}: push of {opt.push:g} N m for 0.1 s at 1 s, "
               f"{opt.design_speed:g} m/s", ylabel="lean / deg")
        ax2.set(xlabel="time t / s", ylabel="controller torque / N m")
        for a in (ax, ax2):
            legend_right(a)
            a.grid(alpha=0.3)
    return fig


_STYLES = {"off": "-", "on": "--"}


def _figures(ds: xr.Dataset, opt: ControlOptions) -> dict[str, str]:
    """Draw the report's figures (base64 PNG by title), forked helpers beside this process."""
    jobs = {  # the push figure first: it is the slowest to draw
        "recovery from a lateral push": lambda: _push_figure(ds, opt),
        "closed-loop eigenvalues against speed": lambda: _per_model(
            ds, "largest Re λ / (1/s)", lambda m, r, c: ds.closed_loop_real.sel(
                model=m, rider=r, controller=c).max("mode"), open_loop=True),
        "region of attraction along lean": lambda: _per_model(
            ds, "largest lean recovered / deg", lambda m, r, c: np.degrees(
                ds.region_of_attraction.sel(model=m, rider=r, controller=c))),
        "actuator energy to recover from 10° of lean": lambda: _per_model(
            ds, "actuator energy / J", lambda m, r, c: ds.energy.sel(
                model=m, rider=r, controller=c), yscale="log"),
    }
    drawn = dict(fork_map(lambda item: (item[0], figure_png(item[1]())), list(jobs.items())))
    order = [*list(jobs)[1:], next(iter(jobs))]  # in the report: the push last
    return {title: drawn[title] for title in order}


def _table(ds: xr.Dataset, model: str) -> str:
    rows = ["<table><tr><th>speed / (m/s)</th>" + "".join(
        f"<th>{c}, rider {r}: ROA / deg</th>" for r in ("off", "on")
        for c in ds.controller.values) + "</tr>"]
    roa = np.degrees(ds.region_of_attraction.sel(model=model))
    for s, v in enumerate(ds.speed.values):
        cells = "".join(f"<td>{float(roa.sel(rider=r, controller=c)[s]):.1f}</td>"
                        for r in ("off", "on") for c in ds.controller.values)
        rows.append(f"<tr><td>{v:g}</td>{cells}</tr>")
    return "".join(rows) + "</table>"


def write_control_report(ds: xr.Dataset, folder: str | Path, bicycle: Bicycle,
                         options: ControlOptions | None = None) -> Path:
    """Write ``control.html`` (figures embedded) and ``control.nc``; the report's path.

    Everything drawn comes from ``ds`` (the push's runs too); ``bicycle`` is the study's.
    """
    opt = options or ControlOptions()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = ds.copy()
    save_dataset(out, folder / "control.nc")
    figs = _figures(ds, opt)
    # the definitions: the docstring after its summary and the paragraph that sums it up
    doc = rst_to_html((__doc__ or "").split("\n\n", 1)[1])
    parts = [f"<h1>Balancing bicycle {html.escape(ds.attrs['bicycle_name'])}</h1>",
             "<p>The thesis' future work: a controller balances the bicycle with lean, steer and "
             "speed torques. ROBI (no ground contact) is balanced with lean and steer torque; "
             "the Whipple bicycle with steer torque alone, as a rider does.</p>",
             f"<h2>Definitions</h2>{doc}"]
    for model in ds.model.values:
        parts += [f"<h2>Region of attraction: {html.escape(str(model))}</h2>",
                  table_block(_table(ds, str(model)))]
    parts += figure_sections(figs)
    parts += ["<h2>Parameters used</h2>",
              "<pre>" + html.escape("\n".join(f"{k} = {v}" for k, v in asdict(opt).items()))
              + "</pre>", f"<pre>{html.escape(ds.attrs['bicycle_toml'])}</pre>"]
    title = f"ROBI control: {ds.attrs['bicycle_name']}"
    return write_page(folder / "control.html", title, parts)
