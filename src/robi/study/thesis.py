"""The thesis' study in one call.

Velocity sweeps with and without a rider, regimes, onset, linear growth rates, the simplified model
fitted to every run, an HTML report and NetCDF data.

Definitions used in the report (and here):

* **time to fall**: the first time |lean| reaches ``fall_angle`` (rad), or NaN if it stays up
  until ``t_end``;
* **lean-rate sign changes**: how often χ̇ changes sign before the fall;
* **regime**: *oscillatory* with at least 2 sign changes, else *non-oscillatory* (the thesis'
  "sharp fall to one side" against "oscillation delays the fall");
* **onset speed**: the lowest wheel rate from which every faster run is oscillatory;
* **growth rate b and frequency ω**: of the model linearised about upright
  (:mod:`robi.arm.linearise`);
* **fit**: A·sin(ωt) + a(e^{bt} − 1) fitted to lean over the part of the run with |lean| < 0.2
  rad (:mod:`robi.study.fit`), with its RMSE;
* **fitted simplified model**: the per-run coefficients fitted across speeds in the thesis'
  forms (A, a, b: exp2; ω: poly1), for rider off and on; its RMSE and that of the thesis'
  published model (:data:`robi.study.fit.THESIS_2006`) against each run over the same window;
* **steer in the fits**: in the thesis' own sign (positive when the front turns left), the one
  its published model uses; the runs themselves follow the one convention (positive right).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robi._parallel import fork_call, fork_map
from robi.arm.linearise import growth_rate_and_frequency, lean_steer_eigenvalues
from robi.arm.model import RobiModel
from robi.arm.simulate import simulate
from robi.bicycle import Bicycle
from robi.bicycle.parts import Rider
from robi.integrate.result import Run, save_dataset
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
from robi.study.compare import comparison_dataset
from robi.study.fit import (
    THESIS_2006,
    CoefficientFunction,
    fit_coefficient,
    fit_run,
    simplified_form,
)

if TYPE_CHECKING:  # imported by run_study while the runs are computed (0.5-0.8 s)
    import xarray as xr
    from matplotlib.figure import Figure

__all__ = ["StudyOptions", "onset_speed", "run_study", "write_report"]


@dataclass(frozen=True)
class StudyOptions:
    """What to run (rad/s, s, rad)."""

    omegas: tuple[float, ...] = tuple(range(10, 101, 10))
    omegas_rider: tuple[float, ...] = tuple(range(10, 121, 10))
    rider: Rider = field(default_factory=Rider)
    t_end: float = 30.0
    fall_angle: float = math.pi / 2
    lean0: float = 0.0
    method: str = "DOP853"
    tolerance: float = 1e-10
    fit_window: float = 0.2
    output_dt: float = 0.005


def _sign_changes(x: np.ndarray) -> int:
    s = np.sign(x[np.abs(x) > 1e-12])
    return int(np.sum(s[1:] != s[:-1]))


def _in_thesis_signs(run: Run, angle: str) -> np.ndarray:
    """Return a run's lean or steer (rad) in the thesis' own convention.

    The one its simplified model was fitted in (steer positive when the front turns left): the edge
    where the thesis' numbers meet the model's.
    """
    index = ("lean", "steer").index(angle)
    return RobiModel.THESIS_SIGN[index] * run[angle]


def _one(model: RobiModel, omega0: float, opt: StudyOptions) -> tuple[dict, Run]:
    ds = simulate(model, opt.t_end, omega0, lean0=opt.lean0, method=opt.method,
                  rtol=opt.tolerance, atol=opt.tolerance, fall_angle=opt.fall_angle,
                  output_dt=opt.output_dt)
    b, w = growth_rate_and_frequency(lean_steer_eigenvalues(model, omega0))
    keep = np.abs(ds.lean) < opt.fit_window
    row = {"time_to_fall": ds.attrs["t_event"] if ds.attrs["status"] == 1 else math.nan,
           "sign_changes": _sign_changes(ds.lean_rate),
           "growth_rate": float(b[0]), "frequency": float(w[0])}
    for angle, prefix in (("lean", "fit_"), ("steer", "steer_fit_")):
        try:
            fit = fit_run(ds.time[keep], _in_thesis_signs(ds, angle)[keep], b0=row["growth_rate"],
                          omega0=max(row["frequency"], 0.1))
        except ValueError:
            fit = dict.fromkeys(("A", "omega", "a", "b", "rmse"), math.nan)
        row.update({f"{prefix}{k}": v for k, v in fit.items()})
    row["oscillatory"] = row["sign_changes"] >= 2
    return row, ds


def onset_speed(omegas: np.ndarray, oscillatory: np.ndarray) -> float:
    """Return the lowest of ``omegas`` from which every faster run is oscillatory (NaN if none).

    >>> onset_speed(np.array([10.0, 20.0, 30.0]), np.array([True, False, True]))
    30.0
    """
    for k in range(len(omegas)):
        if oscillatory[k:].all() and oscillatory[k:].size:
            return float(omegas[k])
    return math.nan


_COEFFS = ("A", "omega", "a", "b", "rmse")
#: the per-run results of the study's Dataset
_NAMES = ["time_to_fall", "sign_changes", "growth_rate", "frequency",
          *[f"fit_{k}" for k in _COEFFS], *[f"steer_fit_{k}" for k in _COEFFS]]


def _compute(cases: dict[str, Bicycle], omegas: np.ndarray, tasks: list, opt: StudyOptions,
             R: float, tick: Callable[[int], object]) -> tuple[list, dict, list, dict]:
    """Every run and fit of :func:`run_study` (no xarray): runs, the table, RMSEs, comparison.

    ``tasks``: (rider index, case, speed index, ω0) of each run; ``tick(1)`` after each run.
    Returns the (row, run) of each task, the table of :data:`_NAMES` (rider, ω0), for lean
    and steer the RMSEs of the fitted and the thesis' simplified models by name, and the
    comparison with the Whipple model (:func:`robi.study.compare.comparison`).
    """
    models = {case: RobiModel(bike) for case, bike in cases.items()}
    # the first here (it loads the compiled code and SciPy's optimiser once), the others shared
    # with a forked helper: the other core is the caller's, importing the report's libraries,
    # until it is free
    done = [_one(models[tasks[0][1]], tasks[0][3], opt)]
    tick(1)
    done += fork_map(lambda task: _one(models[task[1]], task[3], opt), tasks[1:], workers=2,
                     progress=tick)
    table = {n: np.full((2, omegas.size), np.nan) for n in _NAMES}
    runs: dict[str, list[Run]] = {"off": [], "on": []}
    for (r, case, k, _), (row, ds) in zip(tasks, done, strict=True):
        for n in _NAMES:
            table[n][r, k] = row[n]
        runs[case].append(ds)
    # the coefficient functions of each angle and case, independent fits shared between
    # processes, the steer's first (three Gaussians: the slowest)
    angles = (("lean", ""), ("steer", "steer_"))
    jobs = [(angle, prefix, r) for angle, prefix in angles[::-1] for r in (1, 0)]

    def fit(job: tuple[str, str, int]) -> dict[str, CoefficientFunction] | None:
        angle, prefix, r = job
        return _fit_coefficients(R * omegas, {k: table[f"{prefix}fit_{k}"][r] for k in
                                              ("A", "omega", "a", "b")}, angle)

    # with them, the report's comparison with the Whipple model (the compiled code is loaded
    # here, where the report's processes would load it afresh)
    from robi.study.compare import comparison

    compared, *fits = fork_map(
        lambda job: comparison(cases["off"], comparison_speeds(omegas, R)) if job is None
        else fit(job), [None, *jobs])
    fitted_of = {(angle, r): f for (angle, _, r), f in zip(jobs, fits, strict=True)}
    rmse_of = []
    for angle, _ in angles:
        rmse = {"fitted": np.full((2, omegas.size), np.nan),
                "thesis": np.full((2, omegas.size), np.nan)}
        for r, case in enumerate(("off", "on")):
            fitted = fitted_of[angle, r]
            for ds in runs[case]:
                k = int(np.argmin(np.abs(omegas - ds.attrs["omega0"])))
                keep = np.abs(ds.lean) < opt.fit_window
                t, x = ds.time[keep], _in_thesis_signs(ds, angle)[keep]
                v0 = R * omegas[k]
                for name, funcs in (("fitted", fitted), ("thesis", getattr(THESIS_2006, angle))):
                    if funcs is not None:
                        pred = simplified_form(t, **{c: float(f(v0)) for c, f in funcs.items()})
                        rmse[name][r, k] = float(np.sqrt(np.mean((pred - x) ** 2)))
        rmse_of.append(rmse)
    return done, table, rmse_of, compared


def run_study(bicycle: Bicycle, options: StudyOptions | None = None,
              progress: Callable[[int], object] | None = None
              ) -> tuple[xr.Dataset, dict[str, list[xr.Dataset]]]:
    """Run the sweeps without and with the rider.

    Returns the per-speed results as a Dataset over (``rider``, ``omega0``) and every run's time
    series. ``progress`` is called with the number of runs just finished (a tqdm ``update``).
    """
    opt = options or StudyOptions()
    cases = {"off": bicycle.without_rider(),
             "on": bicycle.without_rider().with_rider(opt.rider)}
    omegas = np.array(sorted(set(opt.omegas) | set(opt.omegas_rider)), float)
    names = _NAMES
    wanted = {"off": set(opt.omegas), "on": set(opt.omegas_rider)}
    tasks = [(r, case, k, float(w)) for r, case in enumerate(cases) for k, w in enumerate(omegas)
             if w in wanted[case]]
    R = bicycle.geometry.wheel_radius
    # the runs and fits in a forked helper from the start (it loads the compiled code and
    # SciPy's optimiser as it goes), while this process imports xarray (its first Dataset
    # imports dask.array) and matplotlib for the report: the longest part, overlapped
    done, table, rmse_of, compared = fork_call(
        lambda tick: _compute(cases, omegas, tasks, opt, R, tick), meanwhile=imports_for_reports,
        progress=progress)
    import xarray as xr

    osc = np.zeros((2, omegas.size), bool)
    runs: dict[str, list[xr.Dataset]] = {"off": [], "on": []}
    for (r, case, k, _), (row, ds) in zip(tasks, done, strict=True):
        osc[r, k] = row["oscillatory"]
        runs[case].append(ds)
    onset = {}
    for r, case in enumerate(cases):
        mask = np.array([w in wanted[case] for w in omegas])
        onset[case] = onset_speed(omegas[mask], osc[r, mask])
    units = {"time_to_fall": "s", "sign_changes": "1", "growth_rate": "1/s",
             "frequency": "rad/s"}
    for prefix in ("fit_", "steer_fit_"):
        units.update({f"{prefix}A": "rad", f"{prefix}omega": "rad/s", f"{prefix}a": "rad",
                      f"{prefix}b": "1/s", f"{prefix}rmse": "rad"})
    out = xr.Dataset(
        {n: (("rider", "omega0"), table[n], {"units": units[n], "long_name": n.replace("_", " ")})
         for n in names},
        coords={"rider": ["off", "on"],
                "omega0": ("omega0", omegas, {"units": "rad/s",
                                              "long_name": "initial front-wheel rate"}),
                "speed": ("omega0", R * omegas, {"units": "m/s", "long_name": "R·ω0"})},
    )
    out["oscillatory"] = (("rider", "omega0"), osc.astype(np.int8),
                          {"long_name": "regime: 1 oscillatory, 0 non-oscillatory"})
    for (angle, prefix), rmse in zip((("lean", ""), ("steer", "steer_")), rmse_of, strict=True):
        for name, arr in rmse.items():
            out[f"{prefix}rmse_{name}_model"] = (("rider", "omega0"), arr, {
                "units": "rad",
                "long_name": f"RMSE of the {name} simplified {angle} model against the run"})
    _add_comparison(out, compared)
    out.attrs.update({"bicycle_name": bicycle.name,
                      "bicycle_toml": bicycle.without_rider().to_toml(),
                      "rider": opt.rider.model_dump_json(exclude_none=True),
                      "onset_off_rad_s": onset["off"], "onset_on_rad_s": onset["on"],
                      "t_end_s": opt.t_end, "fall_angle_rad": opt.fall_angle,
                      "lean0_rad": opt.lean0, "method": opt.method, "tolerance": opt.tolerance})
    return out, runs


def _fit_coefficients(v0: np.ndarray, coeffs: dict[str, np.ndarray], angle: str
                      ) -> dict[str, CoefficientFunction] | None:
    """Fit the coefficient functions of v0 in the thesis' forms through the per-run fits.

    Steer A takes three Gaussians, which need ten speeds; None if there are too few or a fit
    fails.
    """
    ok = np.all([np.isfinite(c) for c in coeffs.values()], axis=0)
    forms = {"A": "exp2", "omega": "poly1", "a": "exp2", "b": "exp2"}
    if angle == "steer":
        forms["A"] = "gauss3"
    if ok.sum() < (10 if angle == "steer" else 5):
        return None
    try:
        return {k: fit_coefficient(forms[k], v0[ok], coeffs[k][ok]) for k in forms}
    except (RuntimeError, ValueError):
        return None


def _figures(res: xr.Dataset, runs: dict[str, list[xr.Dataset]]) -> list:
    """Give the report's figures: functions that each make one, (title, Figure)."""
    from matplotlib.figure import Figure

    v = res.speed.values

    def _figure_0() -> tuple[str, Figure]:
        fig = Figure(figsize=(11, 4.5))
        axes = side_legend_panels(fig, 1, 2, legend=1.35, only_last=True, sharey=True)
        for ax, case in zip(axes, ("off", "on"), strict=True):
            for ds in runs[case]:
                ax.plot(ds.time, ds.lean, lw=1, label=f"{ds.attrs['omega0']:g}")
            ax.set_title(f"rider {case}")
            ax.set_xlabel("time t / s")
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("lean χ / rad")
        legend_right(axes[1], title="ω0 / (rad/s)", ncol=2)
        return "lean against time", fig

    def _figure_1() -> tuple[str, Figure]:
        fig = Figure(figsize=(11, 4.5))
        a1, a2 = side_legend_panels(fig, 1, 2, legend=1.0)
        for case, marker in (("off", "o-"), ("on", "s-")):
            sel = res.sel(rider=case)
            a1.plot(res.omega0, sel.time_to_fall, marker, label=f"rider {case}")
            a2.plot(res.omega0, sel.sign_changes, marker, label=f"rider {case}")
        a1.set_ylabel("time to fall / s")
        a2.set_ylabel("lean-rate sign changes before the fall")
        for a in (a1, a2):
            a.set_xlabel("ω0 / (rad/s)")
            a.grid(True, alpha=0.3)
            legend_right(a)
        return "time to fall and oscillation", fig

    def _figure_2() -> tuple[str, Figure]:
        fig = Figure(figsize=(11, 4.5))
        a1, a2 = side_legend_panels(fig, 1, 2, legend=1.95)
        for case, marker in (("off", "o"), ("on", "s")):
            sel = res.sel(rider=case)
            a1.plot(v, sel.growth_rate, marker, label=f"linearised, rider {case}")
            a2.plot(v, sel.frequency, marker, label=f"linearised, rider {case}")
            a1.plot(v, sel.fit_b, marker, mfc="none", label=f"fitted to the run, rider {case}")
            a2.plot(v, sel.fit_omega, marker, mfc="none", label=f"fitted to the run, rider {case}")
        vv = np.linspace(v.min(), v.max(), 200)
        a1.plot(vv, THESIS_2006.lean["b"](vv), "k--", label="thesis fit (lean)")
        a2.plot(vv, THESIS_2006.lean["omega"](vv), "k--", label="thesis fit (lean)")
        a1.set_ylabel("growth rate b / (1/s)")
        a2.set_ylabel("frequency ω / (rad/s)")
        for a in (a1, a2):
            a.set_xlabel("initial speed v0 = R·ω0 / (m/s)")
            a.grid(True, alpha=0.3)
            legend_right(a)
        return "growth rate and frequency", fig

    def _figure_3() -> tuple[str, Figure]:
        fig = Figure(figsize=(12, 4.8))
        axes = side_legend_panels(fig, 1, 2, legend=2.4, only_last=True, sharey=True)
        for ax, (angle, prefix) in zip(axes, (("lean", ""), ("steer", "steer_")), strict=True):
            for case, marker in (("off", "o"), ("on", "s")):
                sel = res.sel(rider=case)
                ax.semilogy(v, sel[f"{prefix}fit_rmse"], marker + "-",
                            label=f"per-run fit, rider {case}")
                ax.semilogy(v, sel[f"{prefix}rmse_fitted_model"], marker + "--", mfc="none",
                            label=f"fitted coefficient model, rider {case}")
                ax.semilogy(v, sel[f"{prefix}rmse_thesis_model"], marker + ":", mfc="none",
                            label=f"thesis' published model, rider {case}")
            ax.set_title(angle)
            ax.set_xlabel("initial speed v0 / (m/s)")
            ax.grid(True, alpha=0.3)
            plain_log_ticks(ax.yaxis)
        axes[0].set_ylabel("RMSE of the simplified model / rad")
        legend_right(axes[1])
        return ("RMSE of the simplified lean and steer models against v0 (cf. thesis Figures "
                "16-17)", fig)

    return [_figure_0, _figure_1, _figure_2, _figure_3]

def _png(title: str, fig: Figure) -> tuple[str, str]:
    return title, figure_png(fig)


def _table(res: xr.Dataset, case: str) -> str:
    sel = res.sel(rider=case)
    head = ("<tr><th>ω0 (rad/s)</th><th>v0 (m/s)</th><th>time to fall (s)</th>"
            "<th>sign changes</th><th>regime</th><th>b linear (1/s)</th><th>ω linear (rad/s)</th>"
            "<th>b fit (1/s)</th><th>ω fit (rad/s)</th><th>fit RMSE (rad)</th>"
            "<th>fitted model RMSE (rad)</th><th>thesis model RMSE (rad)</th></tr>")
    rows = []
    for k, w in enumerate(res.omega0.values):
        if np.isnan(sel.growth_rate.values[k]):
            continue
        regime = "oscillatory" if sel.oscillatory.values[k] else "non-oscillatory"
        vals = [f"{w:g}", f"{res.speed.values[k]:.2f}", f"{sel.time_to_fall.values[k]:.3f}",
                f"{int(sel.sign_changes.values[k])}", regime,
                f"{sel.growth_rate.values[k]:.3f}", f"{sel.frequency.values[k]:.2f}",
                f"{sel.fit_b.values[k]:.3f}", f"{sel.fit_omega.values[k]:.2f}",
                f"{sel.fit_rmse.values[k]:.4f}", f"{sel.rmse_fitted_model.values[k]:.4f}",
                f"{sel.rmse_thesis_model.values[k]:.4f}"]
        rows.append("<tr>" + "".join(f"<td>{x}</td>" for x in vals) + "</tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def comparison_speeds(omegas: np.ndarray, wheel_radius: float) -> np.ndarray:
    """Give the speeds (m/s) ROBI and Whipple are compared at: 300, to the study's fastest."""
    v_max = float(np.nanmax(omegas)) * wheel_radius
    return np.linspace(v_max / 300, v_max, 300)


#: the comparison's attributes not kept in the study's Dataset (it has its own)
_NOT_KEPT = ("bicycle_name", "explanation")


def _add_comparison(out: xr.Dataset, numbers: dict) -> None:
    """Keep the comparison of the models in the study's Dataset (``compare_*``)."""
    dims = ("compare_speed", "compare_mode")
    out.coords["compare_speed"] = ("compare_speed", numbers["speed"], {
        "units": "m/s", "long_name": "forward speed of the comparison (ROBI: ω0 = v/R)"})
    ds = comparison_dataset(numbers)
    for model in numbers["attrs"]["models"].split(","):
        for part in ("real", "imag"):
            var = ds[f"{model}_{part}"]
            out[f"compare_{model}_{part}"] = (dims, var.values, dict(var.attrs))
    out.attrs.update({f"compare_{k}": v for k, v in numbers["attrs"].items()
                      if k not in _NOT_KEPT})


def _kept_comparison(res: xr.Dataset) -> bool:
    """Tell whether the study holds its comparison whole.

    One saved before 2026-12-24 has no self-stable ranges: the report computes it again.
    """
    models = str(res.attrs.get("compare_models", ""))
    return bool(models) and all(f"compare_{m}_real" in res and
                                f"compare_{m}_stable_ranges" in res.attrs
                                for m in models.split(","))


def _comparison_of(res: xr.Dataset) -> dict:
    """Give the comparison numbers (:func:`robi.study.compare.comparison`) kept in a study."""
    from robi.study.compare import EXPLANATION

    def ev(model: str) -> np.ndarray:
        return (res[f"compare_{model}_real"].values + 1j * res[f"compare_{model}_imag"].values)

    models = str(res.attrs["compare_models"])
    kept = {k.removeprefix("compare_"): v for k, v in res.attrs.items()
            if k.startswith("compare_")}
    return {"speed": res.compare_speed.values, **{m: ev(m) for m in models.split(",")},
            "attrs": {"bicycle_name": res.attrs["bicycle_name"], "explanation": EXPLANATION,
                      **kept}}


def _comparison_section(numbers: dict, folder: Path) -> list[str]:
    from robi.study.compare import comparison_lines
    from robi.viz.plots import plot_comparison

    ds = comparison_dataset(numbers)
    png = plot_comparison(ds, folder / "compare.png")
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    said = " ".join(html.escape(line) for line in comparison_lines(ds))
    return ["<h2>The models of this bicycle, linearised</h2>",
            f"<p>{said} {html.escape(ds.attrs['explanation'])}</p>",
            "<img alt='the models\' eigenvalues against speed' "
            f"src='data:image/png;base64,{data}'>"]


def write_report(res: xr.Dataset, runs: dict[str, list[xr.Dataset]], folder: str | Path,
                 bicycle: Bicycle | None = None) -> Path:
    """Write ``report.html`` (self-contained: figures embedded) and ``study.nc``.

    Returns the report's path. With ``bicycle``, a section compares ROBI with the Whipple model of
    it.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    # the figures, the comparison with the Whipple model and the data file, side by side
    # (robi._parallel.fork_map: each holds the GIL)
    # the slowest first (each process takes the next job as it finishes one)
    figures = [lambda make=make: _png(*make()) for make in _figures(res, runs)]
    jobs = [figures[-1], *figures[:-1], lambda: save_dataset(res, folder / "study.nc")]
    if bicycle is not None:
        def compared() -> list[str]:
            if _kept_comparison(res):  # computed with the runs
                return _comparison_section(_comparison_of(res), folder)
            from robi.study.compare import comparison

            return _comparison_section(comparison(bicycle.without_rider(), comparison_speeds(
                res.omega0.values, bicycle.geometry.wheel_radius)), folder)

        jobs.insert(0, compared)
    done = fork_map(lambda job: job(), jobs)
    comparison = done.pop(0) if bicycle is not None else []
    drawn = done[:len(figures)]
    figs = dict([*drawn[1:], drawn[0]])  # in the report's order
    a = res.attrs
    # the definitions: the docstring after its summary and the paragraph that sums it up
    doc = rst_to_html((__doc__ or "").split("\n\n", 1)[1])

    def onset(x: float) -> str:
        return "none in the range" if not np.isfinite(x) else f"{x:g} rad/s"

    parts = [f"<h1>ROBI study of bicycle {html.escape(a['bicycle_name'])}</h1>",
        "<p>Autonomous runs (zero torques) from upright at each initial front-wheel rate, "
        "without and with the rigid rider, as in the 2006 thesis.</p>",
        f"<h2>Regimes</h2><p>Onset of the oscillatory regime: without the rider "
        f"{onset(a['onset_off_rad_s'])}, with the rider {onset(a['onset_on_rad_s'])}. "
        "The linearised model is never stable (its largest real part stays positive), so every "
        "run falls; the oscillation only delays the fall.</p>",
        f"<h2>Definitions</h2>{doc}",
        "<h2>Without the rider</h2>", table_block(_table(res, "off")),
        "<h2>With the rider</h2>", table_block(_table(res, "on")),
    ]
    parts += figure_sections(figs)
    if bicycle is not None:
        parts += comparison
    parts += ["<h2>Parameters used</h2>",
              f"<p>method {a['method']}, rtol = atol = {a['tolerance']:g}, fall angle "
              f"{a['fall_angle_rad']:.4f} rad, t_end {a['t_end_s']:g} s, initial lean "
              f"{a['lean0_rad']:g} rad; rider {html.escape(a['rider'])}</p>",
              f"<pre>{html.escape(a['bicycle_toml'])}</pre>"]
    title = f"ROBI study: {a['bicycle_name']}"
    return write_page(folder / "report.html", title, parts)
