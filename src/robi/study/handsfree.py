"""Hands-free balance: a leaning rider who balances the bicycle with the hip alone.

A rider with a hip hinge (:mod:`robi.bicycle.rider`) can balance without touching the
handlebar: the hip torque leans the upper body, and its reaction leans the bicycle. This study
designs an LQR on each model's linearisation (:func:`robi.control.lqr`) for three ways of
balancing — **hands-free** (the rider's hip torque alone), **steer** (the steer torque alone,
the rider's hands) and **steer + hip** — and measures them on the *nonlinear* models, against
speed, for the Whipple bicycle and ROBI (``robi hands-free``).

Definitions used in the report (and here):

* **the design**: LQR on x = (lean, steer, rider lean, their rates) and the lean integral, with
  the study's weights Q, R and integral weight (its parameters, below); the hinge's own
  stiffness k and damping c act as well (a passive rider who also balances); NaN where the
  LQR problem has no solution (the torques cannot balance that model at that speed);
* **closed-loop growth rate**: the largest real part (1/s) of the linearised closed loop's
  eigenvalues (:func:`robi.control.closed_loop_eigenvalues`), negative where it balances;
* **region of attraction along lean** (rad): the largest initial lean (all else upright) from
  which the controlled nonlinear bicycle is back within ``tolerance`` of upright after
  ``recover_time`` and stays there, with the torques **saturated** at human limits (the hip at
  ``hip_limit``, the steer at ``steer_limit``), found by bisection up to ``lean_max``
  (:func:`robi.study.control.region_of_attraction`);
* **peak torque** (N m): the largest steer and hip torque while recovering from
  ``start_lean``, unsaturated; NaN where that run does not recover;
* **hands-free from**: the lowest speed of the grid from which, at every faster speed of the
  grid, hands-free balance recovers from ``start_lean`` within the limits (its region of
  attraction is at least ``start_lean``); NaN if it never does.
"""

from __future__ import annotations

import html
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robi.bicycle import Bicycle
from robi.control import closed_loop_eigenvalues, lqr
from robi.integrate.result import save_dataset
from robi.models import entry, kinds, model_of
from robi.simulation import simulate_controlled
from robi.study._report import (
    figure_png,
    figure_sections,
    imports_for_reports,
    plain_log_ticks,
    rst_to_html,
    table_block,
    write_page,
)
from robi.study._tasks import run_tasks
from robi.study.control import region_of_attraction

if TYPE_CHECKING:  # imported while the runs are computed (imports_for_reports)
    import xarray as xr

__all__ = ["SCHEMES", "HandsFreeOptions", "hands_free_from", "run_hands_free_study",
           "write_hands_free_report"]

#: the ways of balancing: their LQR torques
SCHEMES = {"hands-free": ("rider_lean",), "steer": ("steer",),
           "steer + hip": ("steer", "rider_lean")}
#: the torques whose peaks are reported
TORQUES = ("steer", "rider_lean")


@dataclass(frozen=True)
class HandsFreeOptions:
    """What :func:`run_hands_free_study` computes (SI units, rad)."""

    speeds: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
    models: tuple[str, ...] = ("whipple", "robi")
    schemes: tuple[str, ...] = tuple(SCHEMES)
    rider_mass: float = 70.0
    stiffness: float = 400.0
    damping: float = 20.0
    #: the rider's arms on the handlebar: each arm's stiffness (N/m) and damping (N s/m); 0: no
    #: arms (a hands-free rider's are off the bar)
    arms: float = 0.0
    arms_damping: float = 50.0
    #: LQR weights on (lean, steer, rider lean, their rates), the torques and ∫lean
    Q: tuple[float, ...] = (1000.0, 10.0, 10.0, 10.0, 1.0, 1.0)
    R: float = 1e-3
    integral: float = 1e4
    hip_limit: float = 150.0
    steer_limit: float = 50.0
    start_lean: float = math.radians(3.0)
    recover_time: float = 5.0
    tolerance: float = math.radians(0.5)
    lean_max: float = 0.6
    bisections: int = 6
    #: the runs' integrator: one fixed RK4 step a control period, as in the control study
    #: (robi.study.control.ControlOptions.method); the default study's answers are RK45's
    method: str = "RK4"

    def __post_init__(self) -> None:
        """Check the options; a ValueError names the one refused."""
        if not self.speeds or any(not (0 < v <= 50) for v in self.speeds):
            raise ValueError(f"speeds = {self.speeds!r}: allowed: speeds in (0, 50] m/s")
        if list(self.speeds) != sorted(set(self.speeds)):
            raise ValueError(f"speeds = {self.speeds!r}: allowed: increasing speeds")
        for s in self.schemes:
            if s not in SCHEMES:
                raise ValueError(f"schemes: {s!r}; allowed: {', '.join(SCHEMES)}")
        for m in self.models:
            if m not in kinds():
                raise ValueError(f"models: {m!r}; allowed: {', '.join(kinds())}")
        for name in ("rider_mass", "hip_limit", "steer_limit", "start_lean", "lean_max", "R"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r}: allowed: a finite value > 0")
        for name in ("stiffness", "damping", "integral", "arms", "arms_damping"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} = {v!r}: allowed: a finite value ≥ 0")
        if len(self.Q) != 6 or not all(math.isfinite(q) and q >= 0 for q in self.Q):
            raise ValueError(f"Q = {self.Q!r}: allowed: six weights ≥ 0")


def _bicycle(bicycle: Bicycle, opt: HandsFreeOptions) -> Bicycle:
    """Seat the study's leaning rider (in its own rider's place and shape, if any)."""
    rider = bicycle.rider.model_dump(exclude_none=True) if bicycle.rider else {}
    hinge = {"stiffness": opt.stiffness, "damping": opt.damping}
    if opt.arms > 0:
        hinge["arms"] = {"stiffness": opt.arms, "damping": opt.arms_damping}
    rider.update(mass=opt.rider_mass, hinge=hinge)
    bike = bicycle.with_rider(**rider)
    if opt.arms > 0:
        bike.rider_arm_points()  # where the arms go, or the error that says what is missing
    return bike


def _one(plant, scheme: str, v: float, opt: HandsFreeOptions, guess: int | None):
    """(growth rate, region, grid point, peaks) of one scheme at one speed (NaN: no design)."""
    try:
        ctrl = lqr(plant, v, actuators=SCHEMES[scheme], Q=opt.Q, R=opt.R,
                   integral=opt.integral)
    except ValueError:
        return math.nan, math.nan, None, np.full(len(TORQUES), np.nan)
    growth = float(closed_loop_eigenvalues(plant, ctrl, v).real.max())
    run = simulate_controlled(plant, ctrl, opt.recover_time + 1.0, v, lean0=opt.start_lean,
                              output_dt=0.005, method=opt.method)
    u = np.abs(np.asarray(run["control_torque"]))
    t, lean = np.asarray(run["time"]), np.abs(np.asarray(run["lean"]))
    recovered = run.attrs["status"] == 0 and lean[t >= opt.recover_time].max() <= opt.tolerance
    peaks = np.array([u[:, list(plant.actuators).index(a)].max() if recovered else math.nan
                      for a in TORQUES])
    limited = ctrl.with_limits(limits=(math.inf, opt.steer_limit, math.inf, opt.hip_limit))
    region, guess = region_of_attraction(plant, limited, v, opt, guess)
    return growth, region, guess, peaks


def hands_free_from(speeds: np.ndarray, region: np.ndarray, start_lean: float) -> float:
    """Give the lowest speed from which every faster one recovers from ``start_lean`` (NaN: none).

    >>> hands_free_from(np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.0, 0.1, 0.0, 0.2]), 0.05)
    4.0
    """
    ok = np.asarray(region) >= start_lean
    if not ok[-1]:
        return math.nan
    k = len(ok) - 1
    while k > 0 and ok[k - 1]:
        k -= 1
    return float(speeds[k])


def run_hands_free_study(bicycle: Bicycle, options: HandsFreeOptions | None = None,
                         workers: int | None = None, progress=None,
                         scheduler: str | None = None) -> xr.Dataset:
    """Compute every quantity of the module docstring on the grid (model, scheme, speed).

    ``progress`` is called with the number of (model, scheme) cases just finished. Each case
    (one model and scheme, over the speeds) runs here, on ``workers`` processes, or with
    ``scheduler`` ("local" or a Dask scheduler's address, as :func:`robi.study.sweep.sweep`)
    on a Dask cluster.
    """
    opt = options or HandsFreeOptions()
    bike = _bicycle(bicycle, opt)
    speeds = np.asarray(opt.speeds, float)
    tasks = [(a, c) for a in range(len(opt.models)) for c in range(len(opt.schemes))]

    def work(task):
        a, c = task
        plant = model_of(bike, opt.models[a])
        out, guess = [], None
        for v in speeds:  # each region search starts from the previous speed's answer
            growth, region, found, peaks = _one(plant, opt.schemes[c], float(v), opt, guess)
            guess = found if found is not None else guess
            out.append((growth, region, peaks))
        return task, out

    # the dearest chains first (robi.models' costs), so the processes finish together
    tasks.sort(key=lambda t: -entry(opt.models[t[0]]).cost)
    # xarray (its first Dataset imports dask.array) and matplotlib meanwhile
    done = run_tasks(work, tasks, scheduler, workers, progress=progress,
                     meanwhile=imports_for_reports, threads=False)
    import xarray as xr

    shape = (len(opt.models), len(opt.schemes), speeds.size)
    growth, region = np.full(shape, np.nan), np.full(shape, np.nan)
    peak = np.full((*shape, len(TORQUES)), np.nan)
    for (a, c), rows in done:
        for s, (g, r, p) in enumerate(rows):
            growth[a, c, s], region[a, c, s], peak[a, c, s] = g, r, p
    start = np.array([[hands_free_from(speeds, region[a, c], opt.start_lean)
                       for c in range(len(opt.schemes))] for a in range(len(opt.models))])
    dims = ("model", "scheme", "speed")
    return xr.Dataset(
        {"closed_loop_growth_rate": (dims, growth, {"units": "1/s", "long_name":
                                     "largest real part of the linearised closed loop"}),
         "region_of_attraction": (dims, region, {"units": "rad", "long_name":
                                  "largest initial lean recovered, torques saturated"}),
         "peak_torque": ((*dims, "torque"), peak, {"units": "N m", "long_name":
                         f"peak torque from {opt.start_lean:.4g} rad of lean"}),
         "balances_from": (("model", "scheme"), start, {"units": "m/s", "long_name":
                           "lowest speed from which every faster one recovers"})},
        coords={"model": list(opt.models), "scheme": list(opt.schemes),
                "speed": ("speed", speeds, {"units": "m/s", "long_name": "forward speed"}),
                "torque": list(TORQUES)},
        attrs={"bicycle_name": bicycle.name, "bicycle_toml": bike.to_toml(),
               **{k: (str(v) if isinstance(v, tuple) else v) for k, v in asdict(opt).items()}})


def _findings(ds: xr.Dataset) -> list[str]:
    """Say what the study finds, in sentences computed from its numbers."""
    out = []
    start = float(ds.attrs["start_lean"])
    hip = float(ds.attrs["hip_limit"])
    for model in ds.model.values:
        parts = []
        for scheme in ds.scheme.values:
            v0 = float(ds.balances_from.sel(model=model, scheme=scheme))
            region = ds.region_of_attraction.sel(model=model, scheme=scheme).values
            best = float(np.nanmax(region)) if np.isfinite(region).any() else 0.0
            cap = "at least " if best >= float(ds.attrs["lean_max"]) else ""
            largest = f"largest region {cap}{math.degrees(best):.3g}°"
            if math.isfinite(v0):
                parts.append(f"{scheme} balance recovers from {math.degrees(start):.3g}° of lean "
                             f"at every speed from {v0:g} m/s ({largest})")
            else:
                parts.append(f"{scheme} balance recovers from {math.degrees(start):.3g}° at no "
                             f"speed up to the fastest tried ({largest})")
        hf = ds.peak_torque.sel(model=model, scheme="hands-free", torque="rider_lean") \
            if "hands-free" in ds.scheme.values else None
        if hf is not None and np.isfinite(hf.values).any():
            k = int(np.nanargmin(hf.values))
            parts.append(f"hands-free, the hip torque from {math.degrees(start):.3g}° peaks at "
                         f"{float(hf[k]):.3g} N m at best ({float(ds.speed[k]):g} m/s; the "
                         f"region is found with it saturated at {hip:g} N m)")
        out.append(f"<li>{html.escape(str(model))}: {html.escape('; '.join(parts))}.</li>")
    return out


def _figures(ds: xr.Dataset) -> dict[str, str]:
    from matplotlib.figure import Figure

    figs = {}
    v = ds.speed.values
    models = list(ds.model.values)

    def per_model(title, ylabel, curve, **axis):
        fig = Figure(figsize=(11, 4), layout="constrained")
        for k, model in enumerate(models):
            ax = fig.add_subplot(1, len(models), k + 1)
            for scheme in ds.scheme.values:
                ax.plot(v, curve(model, scheme), "o-", ms=3, label=str(scheme))
            ax.set(title=str(model), xlabel="speed v / (m/s)", ylabel=ylabel, **axis)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0)
        figs[title] = figure_png(fig)

    per_model("Region of attraction along lean (torques saturated)",
              "largest initial lean recovered / deg",
              lambda m, s: np.degrees(ds.region_of_attraction.sel(model=m, scheme=s)))
    per_model("Closed-loop growth rate of the linearised model", "largest Re λ / (1/s)",
              lambda m, s: ds.closed_loop_growth_rate.sel(model=m, scheme=s))
    start = math.degrees(float(ds.attrs["start_lean"]))
    fig = Figure(figsize=(11, 4), layout="constrained")
    for k, model in enumerate(models):
        ax = fig.add_subplot(1, len(models), k + 1)
        drawn = False
        for c, scheme in enumerate(ds.scheme.values):
            for torque, style in (("rider_lean", "o-"), ("steer", "s--")):
                y = ds.peak_torque.sel(model=model, scheme=scheme, torque=torque).values
                if np.any(np.isfinite(y) & (y > 0)):
                    ax.semilogy(v, np.where(y > 0, y, np.nan), style, ms=3, color=f"C{c}",
                                label=f"{scheme}: {'hip' if torque == 'rider_lean' else torque}")
                    drawn = True
        if not drawn:
            ax.text(0.5, 0.5, f"no run recovered from {start:.3g}°", ha="center",
                    transform=ax.transAxes)
        else:
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0)
        ax.set(title=str(model), xlabel="speed v / (m/s)", ylabel="peak torque / (N m)")
        if drawn:
            plain_log_ticks(ax.yaxis)
        ax.grid(alpha=0.3, which="both")
    figs[f"Peak hip (○) and steer (□) torque recovering from {start:.3g}° of lean"] = \
        figure_png(fig)
    return figs


def _table(ds: xr.Dataset) -> str:
    head = "".join(f"<th>{html.escape(str(m))}: {html.escape(str(s))}</th>"
                   for m in ds.model.values for s in ds.scheme.values)
    rows = [f"<table><tr><th>speed / (m/s)</th>{head}</tr>"]
    roa = np.degrees(ds.region_of_attraction)
    for k, v in enumerate(ds.speed.values):
        cells = "".join(f"<td>{float(roa.sel(model=m, scheme=s)[k]):.2f}</td>"
                        for m in ds.model.values for s in ds.scheme.values)
        rows.append(f"<tr><td>{v:g}</td>{cells}</tr>")
    return "".join(rows) + "</table>"


def write_hands_free_report(ds: xr.Dataset, folder: str | Path) -> Path:
    """Write ``hands-free.html`` (figures embedded) and ``hands-free.nc``; the report's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_dataset(ds, folder / "hands-free.nc")
    figs = _figures(ds)
    a = ds.attrs
    doc = rst_to_html((__doc__ or "").split("\n\n", 1)[1])
    params = "\n".join(f"{k} = {a[k]}" for k in (
        "rider_mass", "stiffness", "damping", "arms", "arms_damping", "Q", "R", "integral",
        "hip_limit", "steer_limit", "start_lean", "recover_time", "tolerance", "lean_max",
        "bisections", "method"))
    parts = [f"<h1>Hands-free balance: bicycle {html.escape(a['bicycle_name'])}</h1>",
             "<h2>Findings</h2><ul>", *_findings(ds), "</ul>",
             f"<h2>Definitions</h2>{doc}",
             "<h2>Region of attraction (deg)</h2>", table_block(_table(ds))]
    parts += figure_sections(figs)
    parts += ["<h2>Parameters used</h2>", f"<pre>{html.escape(params)}</pre>",
              f"<pre>{html.escape(a['bicycle_toml'])}</pre>"]
    title = f"ROBI hands-free balance: {a['bicycle_name']}"
    return write_page(folder / "hands-free.html", title, parts)
