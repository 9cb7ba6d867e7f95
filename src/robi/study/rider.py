"""The rider-effect study: a rigid rider against a rider whose upper body leans, in both models.

The thesis claims its rigid rider "postpones the stabilising effect" (the oscillatory regime
starts at a higher front-wheel rate with the rider on). This study asks what a *passive* rider
does instead: the upper body on a hip hinge with stiffness k and damping c
(:mod:`robi.bicycle.rider`), against the rigid rider of the same mass and place, over the same
speeds, for several rider masses and heights.

Definitions used in the report (and here):

* **runs**: autonomous ROBI runs (zero torques) from upright at each initial front-wheel rate
  ω0, as in the thesis' study (:mod:`robi.study.thesis`), through :func:`robi.study.sweep.sweep`;
* **time to fall**: the first time |lean| reaches the fall angle (s), NaN if the bicycle stays up
  until ``t_end``;
* **oscillatory**: at least 2 lean-rate sign changes before the fall (sampled every
  ``output_dt``);
* **onset speed**: the lowest ω0 (rad/s) from which every faster run is oscillatory, NaN if none;
* **passive rider**: k (N m/rad) and c (N m s/rad) on the hip hinge, no hip torque; the
  **rigid rider** is the same rider without the hinge (``k = ∞``);
* **largest growth rate**: the largest real part (1/s) of the eigenvalues of the model
  linearised about upright (its ``linearise``, :func:`robi.study.compare.eigenvalues`), with
  the rider's lean among the states for the passive rider;
* **rider height**: the height of the rider's block centre above the ground (m); the hinge and
  both halves of the rider move with it;
* **self-stable range** (the Whipple bicycle of the same bicycle and rider, linearised
  through the model interface): the forward speeds (m/s) between which every eigenvalue of
  the linear model has a negative real part — for the rigid rider from the weave speed to the
  capsize speed, for the passive rider over all six modes, the rider's own included
  (:func:`robi.study.compare.self_stable`, the first range); NaN where there is none in
  0.01–50 m/s.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from robi._parallel import fork_map
from robi.bicycle import Bicycle
from robi.integrate.result import save_dataset
from robi.models import entry, model_of
from robi.simulation import speed_of
from robi.study._report import figure_png, figure_sections, rst_to_html, table_block, write_page
from robi.study.compare import eigenvalues, self_stable
from robi.study.sweep import sweep
from robi.study.thesis import onset_speed

__all__ = ["RiderStudyOptions", "run_rider_study", "summary_lines", "write_rider_report"]


@dataclass(frozen=True)
class RiderStudyOptions:
    """What the study runs.

    Speeds (rad/s), the hinge's k (N m/rad) and c (N m s/rad), rider masses (kg) and heights
    (m; block centre above ground, or () for the rider's own), the runs' end (s), fall angle
    (rad), method and tolerance. ``model`` is the model whose runs and growth rates are
    studied, started at each ``omegas`` (its sensed wheel's rate, as the thesis starts ROBI);
    ``stable_model`` the rolling model whose self-stable ranges are reported (both through the
    model interface, :mod:`robi.models`).
    """

    omegas: tuple[float, ...] = tuple(float(w) for w in range(10, 121, 10))
    stiffness: tuple[float, ...] = (50.0, 100.0, 200.0, 400.0, 800.0, 1600.0)
    damping: tuple[float, ...] = (0.0, 20.0, 80.0)
    rider_masses: tuple[float, ...] = (50.5, 70.0, 90.0)
    rider_heights: tuple[float, ...] = ()
    t_end: float = 30.0
    fall_angle: float = math.pi / 2
    method: str = "DOP853"
    tolerance: float = 1e-10
    output_dt: float = 0.005
    model: str = "robi"
    stable_model: str = "whipple"

    def check(self) -> None:
        """Refuse what cannot be run, naming the field (ValueError)."""
        for name in ("model", "stable_model"):
            kind = getattr(self, name)
            if not entry(kind).can("rider_lean"):  # an unknown kind: named by the registry
                raise ValueError(f"{name} = {kind!r}: allowed: a model with a leaning rider "
                                 "(the study's passive rider leans)")
        for name, lo in (("omegas", 0.0), ("stiffness", 0.0), ("damping", -1e-300),
                         ("rider_masses", 0.0), ("rider_heights", 0.0)):
            values = getattr(self, name)
            if name != "rider_heights" and not values:
                raise ValueError(f"{name}: allowed: at least one value")
            bad = [v for v in values if not (math.isfinite(v) and v > lo)]
            if bad:
                raise ValueError(f"{name} = {bad[0]!r}: allowed: finite values > {max(lo, 0):g}")
        if len(self.omegas) * len(self.stiffness) * len(self.damping) * len(
                self.rider_masses) * max(1, len(self.rider_heights)) > 200_000:
            raise ValueError("the grid: allowed: at most 200,000 runs")


def _rider_at(bicycle: Bicycle, mass: float, height: float | None) -> Bicycle:
    """Seat a rigid cuboid rider of ``mass`` (kg), its block centre at ``height`` (m)."""
    rider = bicycle.rider.model_dump(exclude_none=True) if bicycle.rider else {}
    rider.pop("hinge", None)
    rider["mass"] = float(mass)
    bike = bicycle.with_rider(**rider)
    if height is not None:
        centre = bike.rider_body().placement.position
        bike = bike.with_rider(**{**rider, "position": (float(centre[0]), float(centre[1]),
                                                        float(height))})
    return bike


def run_rider_study(bicycle: Bicycle, options: RiderStudyOptions | None = None,
                    scheduler: str | None = None, progress: bool = False) -> xr.Dataset:
    """Run the study; the result has every run's summary and the onset speeds.

    ``scheduler`` as in :func:`robi.study.sweep.sweep` (None: here; "local" or an address: on
    Dask). The bicycle's own rider, if any, gives the place and shape (its mass and hinge are
    the study's).

    >>> from robi import load
    >>> res = run_rider_study(load("thesis-2006"), RiderStudyOptions(
    ...     omegas=(20.0, 60.0), stiffness=(400.0,), damping=(0.0,), rider_masses=(70.0,),
    ...     t_end=5.0))
    >>> sorted(res.data_vars)[:3]
    ['growth_rate_passive', 'growth_rate_rigid', 'onset_passive']
    """
    opt = options or RiderStudyOptions()
    opt.check()
    if bicycle.rider is not None and bicycle.rider.yeadon_measurements is not None:
        raise ValueError("bicycle.rider: the study moves and splits a cuboid rider; a Yeadon "
                         "rider is not one (remove it, or give a cuboid)")
    heights = opt.rider_heights or (None,)
    run_opts = {"method": opt.method, "rtol": opt.tolerance, "atol": opt.tolerance,
                "fall_angle": opt.fall_angle, "output_dt": opt.output_dt}
    omegas = np.array(opt.omegas, float)
    rigid, passive, g_rigid, g_passive = [], [], [], []
    for mass in opt.rider_masses:
        row_r, row_p, gr_r, gr_p = [], [], [], []
        for height in heights:
            bike = _rider_at(bicycle, mass, height)
            row_r.append(sweep(bike, {"omega0": omegas}, opt.t_end, scheduler=scheduler,
                               progress=progress, model=opt.model, **run_opts))
            hinged = bike.with_rider(**{**bike.rider.model_dump(exclude_none=True),
                                        "hinge": {"stiffness": opt.stiffness[0]}})
            row_p.append(sweep(hinged, {"rider.hinge.stiffness": list(opt.stiffness),
                                        "rider.hinge.damping": list(opt.damping),
                                        "omega0": omegas}, opt.t_end, scheduler=scheduler,
                               progress=progress, model=opt.model, **run_opts))
            gr_r.append(_growth(model_of(bike, opt.model), omegas))
            grid = np.zeros((len(opt.stiffness), len(opt.damping), omegas.size))
            for i, k in enumerate(opt.stiffness):
                for j, c in enumerate(opt.damping):
                    model = model_of(bike.with_rider(**{
                        **bike.rider.model_dump(exclude_none=True),
                        "hinge": {"stiffness": k, "damping": c}}), opt.model)
                    grid[i, j] = _growth(model, omegas)
            gr_p.append(grid)
        rigid.append(row_r)
        passive.append(row_p)
        g_rigid.append(gr_r)
        g_passive.append(gr_p)
    whipple_r, whipple_p = _whipple_ranges(bicycle, opt, heights)
    h_coord = np.array([np.nan if h is None else h for h in heights])
    dims_r = ("rider_mass", "rider_height", "omega0")
    dims_p = ("rider_mass", "rider_height", "stiffness", "damping", "omega0")

    def stack(rows, name):
        return np.array([[ds[name].values for ds in row] for row in rows])

    t_r, s_r = stack(rigid, "time_to_fall"), stack(rigid, "sign_changes")
    t_p, s_p = stack(passive, "time_to_fall"), stack(passive, "sign_changes")
    onset_r = np.apply_along_axis(lambda s: onset_speed(omegas, s >= 2), -1, s_r)
    onset_p = np.apply_along_axis(lambda s: onset_speed(omegas, s >= 2), -1, s_p)
    res = xr.Dataset(
        {"time_to_fall_rigid": (dims_r, t_r, {"units": "s", "long_name": "time to fall, "
                                                "rigid rider"}),
         "sign_changes_rigid": (dims_r, s_r, {"units": "1"}),
         "time_to_fall_passive": (dims_p, t_p, {"units": "s", "long_name": "time to fall, "
                                                  "passive leaning rider"}),
         "sign_changes_passive": (dims_p, s_p, {"units": "1"}),
         "onset_rigid": (dims_r[:-1], onset_r, {"units": "rad/s", "long_name":
                                                "onset of oscillation, rigid rider"}),
         "onset_passive": (dims_p[:-1], onset_p, {"units": "rad/s", "long_name":
                                                  "onset of oscillation, passive rider"}),
         "growth_rate_rigid": (dims_r, np.array(g_rigid), {"units": "1/s"}),
         "growth_rate_passive": (dims_p, np.array(g_passive), {"units": "1/s"}),
         "whipple_stable_low_rigid": (dims_r[:-1], whipple_r[..., 0], {
             "units": "m/s", "long_name": "Whipple: lowest self-stable speed (weave speed), "
             "rigid rider"}),
         "whipple_stable_high_rigid": (dims_r[:-1], whipple_r[..., 1], {
             "units": "m/s", "long_name": "Whipple: highest self-stable speed (capsize speed), "
             "rigid rider"}),
         "whipple_stable_low_passive": (dims_p[:-1], whipple_p[..., 0], {
             "units": "m/s", "long_name": "Whipple: lowest self-stable speed, passive rider"}),
         "whipple_stable_high_passive": (dims_p[:-1], whipple_p[..., 1], {
             "units": "m/s", "long_name": "Whipple: highest self-stable speed, passive rider"})},
        coords={"rider_mass": ("rider_mass", np.array(opt.rider_masses), {"units": "kg"}),
                "rider_height": ("rider_height", h_coord,
                                 {"units": "m", "long_name": "rider block centre above ground "
                                  "(NaN: the rider's own place)"}),
                "stiffness": ("stiffness", np.array(opt.stiffness), {"units": "N m/rad"}),
                "damping": ("damping", np.array(opt.damping), {"units": "N m s/rad"}),
                "omega0": ("omega0", omegas, {"units": "rad/s"})},
        attrs={"bicycle_name": bicycle.name, "bicycle_toml": bicycle.to_toml(),
               "t_end_s": opt.t_end, "fall_angle_rad": opt.fall_angle, "method": opt.method,
               "tolerance": opt.tolerance, "output_dt_s": opt.output_dt})
    return res


def _growth(model, omegas: np.ndarray) -> np.ndarray:
    """Give the largest real part (1/s) of the model linearised at each wheel rate (rad/s)."""
    speeds = np.array([speed_of(model, w) for w in omegas])  # by its sensed wheel
    return eigenvalues(model, speeds).real.max(axis=1)


#: the speeds (m/s) a self-stable range is looked for on
_STABLE_GRID = np.linspace(0.01, 50.0, 2000)


def _stable_range(model) -> tuple[float, float]:
    """Give the first self-stable range (m/s) in 0.01–50 m/s; NaN for an end not in it."""
    ranges = self_stable(model, _STABLE_GRID)
    if not ranges:
        return math.nan, math.nan
    lo, hi = ranges[0]
    return (math.nan if lo <= _STABLE_GRID[0] else lo,
            math.nan if hi >= _STABLE_GRID[-1] else hi)


def _whipple_ranges(bicycle: Bicycle, opt: RiderStudyOptions, heights: tuple
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Give the rolling model's (the Whipple bicycle's) self-stable ranges (m/s).

    Rigid rider: shape (mass, height, 2); passive: (mass, height, k, c, 2).
    """
    rigid = np.zeros((len(opt.rider_masses), len(heights), 2))
    passive = np.zeros((len(opt.rider_masses), len(heights), len(opt.stiffness),
                        len(opt.damping), 2))
    for mi, mass in enumerate(opt.rider_masses):
        for hi, height in enumerate(heights):
            bike = _rider_at(bicycle, mass, height)
            rigid[mi, hi] = _stable_range(model_of(bike, opt.stable_model))
            rider = bike.rider.model_dump(exclude_none=True)
            for i, k in enumerate(opt.stiffness):
                for j, c in enumerate(opt.damping):
                    passive[mi, hi, i, j] = _stable_range(model_of(bike.with_rider(**{
                        **rider, "hinge": {"stiffness": k, "damping": c}}), opt.stable_model))
    return rigid, passive


def _figures(res: xr.Dataset) -> list:
    """List the report's figures, each a function giving (title, base64 PNG)."""
    from matplotlib.figure import Figure

    w = res.omega0.values
    m0, h0 = 0, 0
    mass = float(res.rider_mass[m0])

    def falls() -> tuple[str, str]:
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        axes = fig.subplots(1, len(res.damping), sharey=True, squeeze=False)[0]
        for ax, (j, c) in zip(axes, enumerate(res.damping.values), strict=True):
            ax.plot(w, res.time_to_fall_rigid[m0, h0], "k--", lw=2, label="rigid")
            for i, k in enumerate(res.stiffness.values):
                ax.plot(w, res.time_to_fall_passive[m0, h0, i, j], lw=1.2, label=f"k = {k:g}")
            ax.set_title(f"c = {c:g} N m s/rad")
            ax.set_xlabel("initial wheel rate ω0 / (rad/s)")
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("time to fall / s")
        axes[-1].legend(title="k / (N m/rad)", fontsize=8, loc="upper left",
                        bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        return f"Time to fall against speed, rider {mass:g} kg", figure_png(fig)

    def onsets() -> tuple[str, str]:
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        ax = fig.subplots()
        k = res.stiffness.values
        for mi, m in enumerate(res.rider_mass.values):
            line = ax.axhline(float(res.onset_rigid[mi, h0]), ls="--", lw=1,
                              color=f"C{mi}")
            line.set_label(f"{m:g} kg rigid")
            for j, c in enumerate(res.damping.values):
                ax.semilogx(k, res.onset_passive[mi, h0, :, j], marker="os^v"[j % 4],
                            color=f"C{mi}", lw=1, label=f"{m:g} kg, c = {c:g}")
        ax.set_xlabel("hip stiffness k / (N m/rad)")
        ax.set_ylabel("onset of oscillation / (rad/s)")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        return "Onset of oscillation against hip stiffness", figure_png(fig)

    def growth() -> tuple[str, str]:
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        ax = fig.subplots()
        ax.plot(w, res.growth_rate_rigid[m0, h0], "k--", lw=2, label="rigid")
        for i, k in enumerate(res.stiffness.values):
            ax.plot(w, res.growth_rate_passive[m0, h0, i, 0], lw=1.2, label=f"k = {k:g}")
        ax.set_xlabel("wheel rate ω0 / (rad/s)")
        ax.set_ylabel("largest growth rate / (1/s)")
        ax.set_title(f"c = {float(res.damping[0]):g} N m s/rad, rider {mass:g} kg")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        return "Largest growth rate of the linearised model", figure_png(fig)

    def whipple() -> tuple[str, str]:
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        axes = fig.subplots(1, len(res.damping), sharey=True, squeeze=False)[0]
        k = res.stiffness.values
        for ax, (j, c) in zip(axes, enumerate(res.damping.values), strict=True):
            for mi, m in enumerate(res.rider_mass.values):
                lo_r = float(res.whipple_stable_low_rigid[mi, h0])
                hi_r = float(res.whipple_stable_high_rigid[mi, h0])
                for bound in (lo_r, hi_r):  # the rigid rider's range, dotted
                    ax.axhline(bound, color=f"C{mi}", ls=":", lw=1)
                ax.semilogx(k, res.whipple_stable_low_passive[mi, h0, :, j], "o-", ms=3,
                            color=f"C{mi}", lw=1, label=f"{m:g} kg (dotted: rigid)")
                ax.semilogx(k, res.whipple_stable_high_passive[mi, h0, :, j], "s--", ms=3,
                            color=f"C{mi}", lw=1)
            ax.set_title(f"c = {c:g} N m s/rad")
            ax.set_xlabel("hip stiffness k / (N m/rad)")
            ax.set_xscale("log")
            ax.set_xlim(k.min() / 1.3, k.max() * 1.3)
            ax.grid(True, alpha=0.3, which="both")
        axes[0].set_ylabel("self-stable from (○) to (□) / (m/s)")
        axes[-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                        borderaxespad=0.0)
        return "Whipple bicycle: the self-stable speed range against hip stiffness", \
            figure_png(fig)

    return [falls, onsets, growth, whipple]


def summary_lines(res: xr.Dataset) -> list[str]:
    """Say in one line per rider the onsets of oscillation and the self-stable ranges.

    For a terminal (``robi rider-study``): the rigid rider's onset (rad/s), the passive
    rider's over the hinges tried, the rolling model's self-stable range with the rigid rider
    (m/s) and for how many hinges the passive rider's is somewhere.
    """
    out = []
    for mi, m in enumerate(res.rider_mass.values):
        for hi, h in enumerate(res.rider_height.values):
            where = f"rider {m:g} kg" + ("" if np.isnan(h) else f" at {h:g} m")
            passive = res.onset_passive[mi, hi].values
            finite = passive[np.isfinite(passive)]
            span = f"{finite.min():g}–{finite.max():g}" if finite.size else "none"
            lo = float(res.whipple_stable_low_rigid[mi, hi])
            hi_ = float(res.whipple_stable_high_rigid[mi, hi])
            stable = np.isfinite(res.whipple_stable_low_passive[mi, hi].values)
            out.append(f"{where}: onset of oscillation {float(res.onset_rigid[mi, hi]):g} "
                       f"rad/s rigid, {span} rad/s passive; Whipple self-stable {lo:.3g}–"
                       f"{hi_:.3g} m/s rigid, passive self-stable somewhere for "
                       f"{int(stable.sum())} of {stable.size} hinges")
    return out


def _findings(res: xr.Dataset) -> list[str]:
    """Say what the study finds, in sentences computed from its numbers."""
    out = []
    for mi, m in enumerate(res.rider_mass.values):
        for hi, h in enumerate(res.rider_height.values):
            where = f"rider {m:g} kg" + ("" if np.isnan(h) else f" at {h:g} m")
            rigid = float(res.onset_rigid[mi, hi])
            passive = res.onset_passive[mi, hi].values
            finite = passive[np.isfinite(passive)]
            if not np.isfinite(rigid):
                text = "the rigid rider's runs never all oscillate in the range"
            else:
                text = f"the rigid rider's oscillation starts at {rigid:g} rad/s"
            if finite.size:
                lo, hi_ = float(finite.min()), float(finite.max())
                text += (f"; with the passive rider it starts at {lo:g}–{hi_:g} rad/s over the "
                         f"hinges tried")
                if np.isfinite(rigid):
                    later = int(np.sum(finite > rigid)), int(np.sum(finite < rigid))
                    text += (f" ({later[0]} of {passive.size} later than rigid, {later[1]} "
                             "earlier)")
            else:
                text += "; with the passive rider no hinge tried gives an all-oscillatory range"
            t_r = res.time_to_fall_rigid[mi, hi].values
            t_p = res.time_to_fall_passive[mi, hi].values
            gain = np.nanmedian(t_p - t_r[None, None, :])
            text += f"; the median change of the time to fall is {gain:+.3g} s"
            text += "; " + _whipple_finding(res, mi, hi)
            out.append(f"<li>{html.escape(where)}: {html.escape(text)}.</li>")
    return out


def _whipple_finding(res: xr.Dataset, mi: int, hi: int) -> str:
    """One clause on the Whipple bicycle's self-stable range, rigid against passive."""
    lo, up = (float(res.whipple_stable_low_rigid[mi, hi]),
              float(res.whipple_stable_high_rigid[mi, hi]))
    text = ("the Whipple bicycle with the rigid rider is self-stable at no speed"
            if not math.isfinite(lo) else
            f"the Whipple bicycle with the rigid rider is self-stable from {lo:.3g} to "
            f"{up:.3g} m/s")
    low = res.whipple_stable_low_passive[mi, hi].values
    high = res.whipple_stable_high_passive[mi, hi].values
    none = [(float(k), float(c)) for (i, k) in enumerate(res.stiffness.values)
            for (j, c) in enumerate(res.damping.values) if not math.isfinite(low[i, j])]
    ok = np.isfinite(low)
    if ok.any():
        width = np.where(ok, high - low, np.nan)
        i, j = np.unravel_index(np.nanargmax(width), width.shape)
        text += (f"; with the passive rider its widest range is {low[i, j]:.3g}–"
                 f"{high[i, j]:.3g} m/s (k = {res.stiffness.values[i]:g}, c = "
                 f"{res.damping.values[j]:g})")
    if none:
        shown = ", ".join(f"k = {k:g}, c = {c:g}" for k, c in none[:4])
        more = f" and {len(none) - 4} more" if len(none) > 4 else ""
        text += f"; it is self-stable at no speed for {shown}{more}"
    return text


def _table(res: xr.Dataset) -> str:
    """Tabulate the onset speeds: rows (mass, height, damping), columns stiffness and rigid."""
    head = "".join(f"<th>k = {k:g}</th>" for k in res.stiffness.values)
    rows = []
    for mi, m in enumerate(res.rider_mass.values):
        for hi, h in enumerate(res.rider_height.values):
            for j, c in enumerate(res.damping.values):
                cells = "".join(f"<td>{v:g}</td>" for v in res.onset_passive[mi, hi, :, j].values)
                label = f"{m:g} kg" + ("" if np.isnan(h) else f", {h:g} m") + f", c = {c:g}"
                rows.append(f"<tr><th>{label}</th>{cells}"
                            f"<td>{float(res.onset_rigid[mi, hi]):g}</td></tr>")
    return (f"<table><tr><th>rider, damping / (N m s/rad)</th>{head}<th>rigid</th></tr>"
            + "".join(rows) + "</table>")


def write_rider_report(res: xr.Dataset, folder: str | Path) -> Path:
    """Write ``rider-study.html`` (figures embedded) and ``rider-study.nc``; the report's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    jobs = [*_figures(res), lambda: save_dataset(res, folder / "rider-study.nc")]
    done = fork_map(lambda job: job(), jobs)
    figs = dict(done[:-1])
    a = res.attrs
    doc = rst_to_html((__doc__ or "").split("\n\n", 1)[1])
    parts = [
        f"<h1>The rider effect, rigid and passive: bicycle {html.escape(a['bicycle_name'])}</h1>",
        "<h2>Findings</h2><ul>", *_findings(res), "</ul>",
        "<p>ROBI's linearised model is never stable (a real eigenvalue stays positive at every "
        "speed, with the rider rigid or leaning), so every run falls: the rider changes when the "
        "oscillation starts and how long it delays the fall. The Whipple bicycle of the same "
        "bicycle and rider rolls on its wheels and is self-stable in a range of speeds: the "
        "leaning rider moves, narrows or removes that range.</p>",
        f"<h2>Definitions</h2>{doc}",
        "<h2>Onset of oscillation (rad/s)</h2>", table_block(_table(res)),
    ]
    parts += figure_sections(figs)
    parts += ["<h2>Parameters used</h2>",
              f"<p>method {html.escape(a['method'])}, rtol = atol = {a['tolerance']:g}, fall "
              f"angle {a['fall_angle_rad']:.4f} rad, t_end {a['t_end_s']:g} s, from upright; "
              f"sign changes sampled every {a['output_dt_s']:g} s</p>",
              f"<pre>{html.escape(a['bicycle_toml'])}</pre>"]
    title = f"ROBI rider-effect study: {a['bicycle_name']}"
    return write_page(folder / "rider-study.html", title, parts)
