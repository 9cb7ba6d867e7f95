"""Figures of runs (matplotlib, written to files). Axis labels carry SI units."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no GUI backend, and a faster import

from robi._files import write_atomic
from robi.models import entry, kinds

if TYPE_CHECKING:  # runs are robi.Run or xarray Datasets; xarray is not needed here
    import xarray as xr

__all__ = ["LAYOUT_FIGURES", "WARM_LAYOUTS", "any_run_figure", "draw_bicycle", "layout_of",
           "model_run_figure", "model_run_png", "plot_any_run", "plot_comparison",
           "plot_eigenvalues", "plot_model_run", "plot_run", "plot_runs", "plot_whipple_run",
           "png_bytes", "runs_figure", "save_figure", "warm_up", "whipple_run_figure"]

#: the dots per inch of the run figures (their panels are built and drawn at it)
RUN_DPI = 110


def _label(ds) -> str:
    return f"ω0 = {ds.attrs.get('omega0', float(np.asarray(ds['wheel_rate'])[0])):g} rad/s"


def plot_runs(runs: Sequence, path: str | Path, title: str | None = None,
              processes: int = 1) -> Path:
    """Plot one or more runs overlaid: lean, steer, wheel rate, their rates and energies.

    Runs are :class:`robi.Run` or Datasets. Returns the path of the PNG written. With
    ``processes`` 2, half the panels are drawn by a forked process (see :func:`save_figure`).
    """
    path = Path(path)
    save_figure(runs_figure(runs, title), path, dpi=RUN_DPI, processes=processes)
    return path


def runs_figure(runs: Sequence, title: str | None = None) -> Figure:
    """Return the figure :func:`plot_runs` saves (on warmed panels where there are some)."""
    fig, ax = _panels("chain")
    for ds in runs:
        lab = _label(ds)

        def get(name, ds=ds):
            return np.asarray(ds[name])

        t = get("time")
        for a, name in zip(ax[:5], ("lean", "steer", "wheel_rate", "lean_rate", "steer_rate"),
                           strict=True):
            a.plot(t, get(name), label=lab)
        if "rider_lean" in ds:  # a leaning rider: the upper body's lean beside the bicycle's
            ax[0].plot(t, get("rider_lean"), "--", label=f"{lab}: rider lean φ")
            ax[3].plot(t, get("rider_lean_rate"), "--", label=f"{lab}: rider lean rate")
        ax[5].plot(t, get("total_energy"), label=f"{lab}: total")
        if len(runs) == 1:
            ax[5].plot(t, get("kinetic_energy_total"), "--", label="kinetic")
            ax[5].plot(t, get("potential_energy_total"), ":", label="potential")
    ax[0].legend(fontsize=8)
    if "rider_lean" in runs[0]:
        ax[0].set_ylabel("lean χ (rider lean φ) / rad")
        ax[3].legend(fontsize=8)
    ax[5].legend(fontsize=8)
    first = runs[0]
    fig.suptitle(title or f"ROBI, bicycle {first.attrs.get('bicycle_name', '?')!r}, "
                 f"{first.attrs.get('method', '')}")
    return fig


def _at_least(ax, y: np.ndarray, relative: float = 1e-6) -> None:
    """Give a conserved quantity's axis a span of at least ``relative`` × its size.

    Conserved to round-off (1e-8 of it), it is drawn flat, not as noise magnified to fill
    the panel; a real drift larger than that keeps the automatic limits.
    """
    y = np.asarray(y, float)
    y = y[np.isfinite(y)]
    if not y.size:
        return
    lo, hi = float(y.min()), float(y.max())
    least = relative * max(abs(lo), abs(hi), 1.0)
    if hi - lo < least:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - least, mid + least)


def _few_ticks():
    """Return a y locator of at most six round values for a run figure's panel.

    matplotlib's own gives up to nine on these 2.4-inch panels, and ticks are most of drawing
    the figure (with these, drawing a run on warmed panels took 641 ms against 744 ms).
    """
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10])


def _runs_panels() -> tuple[Figure, np.ndarray]:
    """Build the empty panels of :func:`plot_runs`: the figure and its six axes (flat)."""
    fig = Figure(figsize=(11, 9), dpi=RUN_DPI)
    axes = fig.subplots(3, 2, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.94, hspace=0.12, wspace=0.22)
    labels = ["lean χ / rad", "steer ψ / rad", "wheel rate ω / (rad/s)",
              "lean rate / (rad/s)", "steer rate / (rad/s)", "energy / J"]
    for a, lab in zip(axes.ravel(), labels, strict=True):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
        a.yaxis.set_major_locator(_few_ticks())
    # energies are conserved to round-off: an offset would make 1e-8 J look like a signal
    axes[2, 1].ticklabel_format(axis="y", useOffset=False)
    for a in axes[-1]:
        a.set_xlabel("time t / s")
    return fig, axes.ravel()


def _whipple_panels() -> tuple[Figure, list]:
    """Build the empty panels of :func:`plot_whipple_run`: four time series, the top view."""
    fig = Figure(figsize=(11, 9), dpi=RUN_DPI)
    grid = fig.add_gridspec(3, 2)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.94, hspace=0.3, wspace=0.28)
    axes = []
    for k, label in enumerate(("lean φ / rad", "steer δ / rad", "speed v / (m/s)",
                               "total energy / J")):
        a = fig.add_subplot(grid[k // 2, k % 2])
        a.set_ylabel(label)
        a.set_xlabel("time t / s")
        a.grid(True, alpha=0.3)
        a.yaxis.set_major_locator(_few_ticks())
        axes.append(a)
    # conserved to round-off: no offset that magnifies it
    axes[3].ticklabel_format(axis="y", useOffset=False)
    a = fig.add_subplot(grid[2, :])
    a.set_xlabel("x / m")
    a.set_ylabel("−y (left) / m")
    a.set_aspect("equal", adjustable="datalim")
    a.grid(True, alpha=0.3)
    axes.append(a)
    return fig, axes


#: the figure layouts (:data:`robi.models.FIGURE_LAYOUTS`) whose empty panels can be warmed
_PANELS = {"chain": _runs_panels, "rolling": _whipple_panels}
WARM_LAYOUTS = tuple(_PANELS)
#: empty panels already drawn once (:func:`warm_up`), each taken by the next figure of its kind
_WARM: dict[str, list] = {}


def _panels(kind: str):
    """Return a figure of layout ``kind`` ("chain", "rolling") and its axes, a warmed one if any."""
    try:
        return _WARM.get(kind, []).pop()
    except IndexError:
        return _PANELS[kind]()


def warm_up(kind: str = "chain", keep: int | None = None,
            wanted: Callable[[], bool] | None = None) -> None:
    """Build the empty panels of a standard run figure and draw them once, for the next one.

    A figure's first drawing makes its ticks and lays out its text: about half of what drawing
    it costs. A process that knows a figure is coming (the command line's figure helper, while
    the run is computed) does that part ahead, and the next :func:`plot_runs` (layout
    ``kind`` "chain") or :func:`plot_whipple_run` ("rolling") takes these panels.

    Parameters
    ----------
    kind : {"chain", "rolling"}
        Which figure layout (:data:`robi.models.FIGURE_LAYOUTS`; "any" has no panels to warm).
    keep : int, optional
        Only if fewer than this many are ready (a server refilling its stock after each
        figure).
    wanted : callable, optional
        Asked before each panel is drawn: once it answers True (the figure's data have come),
        the rest are left undrawn, to be drawn with the figure. Without it, the whole figure
        is drawn.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if kind not in _PANELS:
        raise ValueError(f"kind = {kind!r}: allowed: {', '.join(_PANELS)}")
    if keep is not None and len(_WARM.get(kind, ())) >= keep:
        return
    fig, axes = _PANELS[kind]()
    canvas = FigureCanvasAgg(fig)  # the canvas savefig will use: its renderer and text kept
    if wanted is None:
        canvas.draw()
    else:
        # panel by panel, in the order the two drawing processes share them out
        # (:func:`_drawn`): a figure wanted halfway waits for no more than one panel
        canvas.get_renderer()
        for a in axes:
            if wanted():
                break
            fig.draw_artist(a)
    _WARM.setdefault(kind, []).append((fig, axes))


def plot_run(ds, path: str | Path, processes: int = 1) -> Path:
    """Return the standard figure of one run (see :func:`plot_runs`)."""
    return plot_runs([ds], path, processes=processes)


def plot_whipple_run(ds, path: str | Path, title: str | None = None,
                     processes: int = 1) -> Path:
    """Plot one run of a rolling model: lean, steer, speed, energy and the contact paths.

    The run is a :class:`robi.Run` or a Dataset; the paths are a top view. Returns the PNG's
    path. With ``processes`` 2, half the panels are drawn by a forked process (see
    :func:`save_figure`).
    """
    path = Path(path)
    save_figure(whipple_run_figure(ds, title), path, dpi=RUN_DPI, processes=processes)
    return path


def whipple_run_figure(ds, title: str | None = None) -> Figure:
    """Return the figure :func:`plot_whipple_run` saves."""
    def get(name):
        return np.asarray(ds[name])

    fig, axes = _panels("rolling")
    t = get("time")
    leaning = "rider_lean" in ds
    for a, name in zip(axes[:4], ("lean", "steer", "speed", "total_energy"), strict=True):
        a.plot(t, get(name))
    _at_least(axes[3], get("total_energy"))
    if leaning:  # the upper body on its hinge, beside the frame's roll
        axes[0].plot(t, get("rider_lean"), "--")
        axes[0].set_ylabel("lean φ (rider lean φ_r, dashed) / rad")
    a = axes[4]
    # ground axes: x forward, y right; drawn with y to the right of the direction of travel
    a.plot(get("x_rear"), -get("y_rear"), label="rear contact")
    a.plot(get("x_front"), -get("y_front"), label="front contact")
    a.legend(fontsize=8)
    at = ds.attrs
    fig.suptitle(title or f"nonlinear Whipple bicycle, v0 = {at.get('speed0', 0):g} m/s, "
                 f"{at.get('message', '')}", fontsize=10)
    return fig


def _ellipse_points(S: np.ndarray, centre: np.ndarray, n: int = 60) -> np.ndarray:
    """Boundary of {c + x : xᵀ S⁻¹ x = 1} for a 2×2 positive semi-definite S."""
    vals, vecs = np.linalg.eigh(S)
    phi = np.linspace(0, 2 * np.pi, n)
    circle = np.stack([np.cos(phi), np.sin(phi)])
    return (vecs @ (np.sqrt(np.maximum(vals, 0))[:, None] * circle)).T + centre


def draw_bicycle(bicycle, path: str | Path) -> Path:
    """Side view (x forward, z up) and top view (x forward, y left) of a bicycle at rest.

    Its parts, the steer axis, each link's centre of mass and its ellipse of gyration (see
    :func:`bicycle_figure`), saved as PNG (or the suffix's format); returns the path.
    """
    path = Path(path)
    save_figure(bicycle_figure(bicycle), path, dpi=100)
    return path


def bicycle_svg(bicycle) -> bytes:
    """Return the drawing of :func:`draw_bicycle` as SVG (the GUI's side and top views)."""
    import io

    buf = io.BytesIO()
    bicycle_figure(bicycle, size=(9.0, 6.4)).savefig(buf, format="svg")
    return buf.getvalue()


def bicycle_figure(bicycle, size: tuple[float, float] = (12.0, 8.5)) -> Figure:
    """Draw a bicycle at rest from the side (x forward, z up) and from above (x, y left).

    Its parts, the steer axis, each link's centre of mass and its ellipse of gyration. The
    ellipse of gyration of a link has the semi-axes of its radii of gyration: the projection
    of {x : xᵀ S⁻¹ x = 1}, S = (½ tr I − I)/m (second moments about the COM per unit mass).
    ``size`` is the figure's (width, height) in inches.
    """
    from robi.bicycle.geometry import dh_frames_at_rest

    fig = Figure(figsize=size)
    side, top = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1.4, 1]})
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.9, hspace=0.25)
    geo = bicycle.geometry
    R, w = geo.wheel_radius, geo.wheelbase
    colours = ["tab:blue", "tab:orange", "tab:green"]
    parts = bicycle.parts()
    for part in parts:
        c = colours[part.link]
        if part.start is not None:
            lw = max(1.0, 120 * part.body.shape.outer_radius)
            for ax, (i, j) in ((side, (0, 2)), (top, (0, 1))):
                ax.plot([part.start[i], part.end[i]], [part.start[j], part.end[j]], color=c,
                        lw=lw, solid_capstyle="round")
        else:
            centre = part.body.placement.position
            shape = part.body.shape
            if hasattr(shape, "outer_radius"):  # wheels: circles side-on, bars from above
                r = shape.outer_radius
                phi = np.linspace(0, 2 * np.pi, 90)
                side.plot(centre[0] + r * np.cos(phi), centre[2] + r * np.sin(phi), color=c)
                top.plot([centre[0] - r, centre[0] + r], [centre[1], centre[1]], color=c,
                         lw=max(1.0, 200 * shape.length))
            elif hasattr(shape, "radius"):  # hub, pedal disk
                r = shape.radius
                phi = np.linspace(0, 2 * np.pi, 60)
                side.fill(centre[0] + r * np.cos(phi), centre[2] + r * np.sin(phi), color=c,
                          alpha=0.5)
            else:  # the seat block
                side.add_patch(_rect(centre[0], centre[2], shape.lx, shape.lz, c))
                top.add_patch(_rect(centre[0], centre[1], shape.lx, shape.ly, c))
    if not parts:  # a links-only bicycle: wheels as circles (a measured rear wheel its own)
        phi = np.linspace(0, 2 * np.pi, 90)
        for x, r in ((0.0, bicycle.rear_wheel_radius), (w, R)):
            side.plot(x + r * np.cos(phi), r + r * np.sin(phi), color="0.5")
    rider = bicycle.rider_body()
    if rider is not None:
        p, s = rider.placement.position, rider.shape
        side.add_patch(_rect(p[0], p[2], s.lx, s.lz, "tab:purple", alpha=0.25))
        top.add_patch(_rect(p[0], p[1], s.lx, s.ly, "tab:purple", alpha=0.25))
    elif bicycle.rider is not None:  # a Yeadon human: its centre of mass
        c = bicycle.rider_mass_properties().com
        side.plot(c[0], c[2], "P", color="tab:purple", ms=12, label="rider (Yeadon) COM")
        top.plot(c[0], c[1], "P", color="tab:purple", ms=12)
    # steer axis
    a, b = geo.steer_axis_point(0.0), geo.steer_axis_point(1.25)
    side.plot([a[0], b[0]], [a[2], b[2]], "k--", lw=0.8, label="steer axis")
    names = ("rear part", "front part", "front wheel")
    for k, ((origin, axes), link) in enumerate(zip(dh_frames_at_rest(geo), bicycle.links,
                                                     strict=True)):
        com = origin + axes @ np.array(link.com)
        inertia = axes @ link.inertia_about_com() @ axes.T
        S = (0.5 * np.trace(inertia) * np.eye(3) - inertia) / link.mass
        for ax, idx in ((side, [0, 2]), (top, [0, 1])):
            pts = _ellipse_points(S[np.ix_(idx, idx)], com[idx])
            ax.plot(pts[:, 0], pts[:, 1], color=colours[k], lw=1.2, alpha=0.9)
            ax.plot(*com[idx], "o", color=colours[k], mec="k", ms=8,
                    label=f"{names[k]}: {link.mass:.2f} kg" if ax is side else None)
    side.plot([-R - 0.1, w + R + 0.3], [0, 0], color="0.3", lw=1)
    side.set_ylabel("z (up) / m")
    top.set_ylabel("y (left) / m")
    top.set_xlabel("x (forward from the rear contact) / m")
    for ax in (side, top):
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    side.tick_params(labelbottom=True)  # shared with the top view, labelled on both
    side.set_xlabel("x (forward from the rear contact) / m")
    side.legend(loc="upper right", fontsize=8)
    side.set_title("side view")
    top.set_title("top view")
    fig.suptitle(f"bicycle {bicycle.name!r}: parts, link centres of mass and ellipses of gyration")
    return fig


def _rect(cx: float, cy: float, wx: float, wy: float, colour: str, alpha: float = 0.6):
    from matplotlib.patches import Rectangle

    return Rectangle((cx - wx / 2, cy - wy / 2), wx, wy, color=colour, alpha=alpha)


def plot_eigenvalues(omega: np.ndarray, results: dict[str, np.ndarray], path: str | Path,
                     title: str = "", xlabel: str = "front-wheel rate ω0 / (rad/s)") -> Path:
    """Plot the real and imaginary parts of eigenvalues (1/s) against wheel rate ω0 (rad/s).

    Or another abscissa; one colour per case (e.g. rider off and on).
    """
    fig = Figure(figsize=(10, 7))
    re, im = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.93, hspace=0.08)
    for k, (name, ev) in enumerate(results.items()):
        c = f"C{k}"
        for j in range(ev.shape[1]):
            re.plot(omega, ev[:, j].real, ".", ms=2, color=c, label=name if j == 0 else None)
            im.plot(omega, ev[:, j].imag, ".", ms=2, color=c)
    re.axhline(0, color="k", lw=0.8)
    re.set_ylabel("real part / (1/s)")
    im.set_ylabel("imaginary part / (rad/s)")
    im.set_xlabel(xlabel)
    for ax in (re, im):
        ax.grid(True, alpha=0.3)
    re.legend(markerscale=5)
    fig.suptitle(title)
    path = Path(path)
    save_figure(fig, path, dpi=110)
    return path


def _compared(ds) -> list[str]:
    """Name the models a comparison Dataset holds (its ``models`` attribute, in its order)."""
    return [m for m in str(ds.attrs.get("models", "")).split(",") if f"{m}_real" in ds]


def _ranges(flat) -> list[tuple[float, float]]:
    """Pair a comparison's ``{kind}_stable_ranges`` (m/s) as (lo, hi); none if NaN."""
    pairs = np.asarray(flat if flat is not None else [], float).reshape(-1, 2)
    return [(float(lo), float(hi)) for lo, hi in pairs if np.isfinite(lo) and np.isfinite(hi)]


def plot_comparison(ds: xr.Dataset, path: str | Path) -> Path:
    """Plot the eigenvalues of the models compared against speed.

    From a :func:`robi.study.compare.compare` Dataset; each model's self-stable speed ranges
    shaded in its colour.
    """
    fig = Figure(figsize=(10, 7))
    re, im = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.92, hspace=0.08)
    v = ds.speed.values
    for k, name in enumerate(_compared(ds)):
        colour = ("C3", "C0", "C1", "C4", "C5")[k % 5]
        title = entry(name).title if name in kinds() else name
        for j in range(ds.sizes["mode"]):
            label = title if j == 0 else None
            re.plot(v, ds[f"{name}_real"][:, j], ".", ms=2, color=colour, label=label)
            im.plot(v, ds[f"{name}_imag"][:, j], ".", ms=2, color=colour)
        for lo, hi in _ranges(ds.attrs.get(f"{name}_stable_ranges")):
            for ax in (re, im):
                ax.axvspan(lo, hi, color=colour, alpha=0.12, label=(
                    f"{title} self-stable {lo:.2f}–{hi:.2f} m/s" if ax is re else None))
    re.axhline(0, color="k", lw=0.8)
    re.set_ylim(-12, 12)
    re.set_ylabel("real part / (1/s)")
    im.set_ylabel("imaginary part / (rad/s)")
    im.set_xlabel("forward speed v / (m/s)")
    for ax in (re, im):
        ax.grid(True, alpha=0.3)
    re.legend(markerscale=5, fontsize=8)
    names = " and ".join(entry(m).title if m in kinds() else m for m in _compared(ds))
    fig.suptitle(f"{ds.attrs.get('bicycle_name', '')}: eigenvalues of {names}")
    path = Path(path)
    save_figure(fig, path, dpi=110)
    return path


def plot_any_run(run, path: str | Path, title: str | None = None, processes: int = 1) -> Path:
    """Lean, steer, speed, their rates and the torques of a run of any model.

    Returns the PNG's path (``processes``: see :func:`save_figure`).
    """
    path = Path(path)
    save_figure(any_run_figure(run, title), path, dpi=RUN_DPI, processes=processes)
    return path


def any_run_figure(run, title: str | None = None) -> Figure:
    """Return the figure :func:`plot_any_run` saves."""
    fig = Figure(figsize=(11, 9), dpi=RUN_DPI)
    axes = fig.subplots(3, 2, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.94, hspace=0.12, wspace=0.22)
    t = np.asarray(run["time"])
    for a, name in zip(axes.ravel()[:5], ("lean", "steer", "speed", "lean_rate", "steer_rate"),
                       strict=True):
        a.plot(t, np.asarray(run[name]))
        a.set_ylabel(f"{name.replace('_', ' ')} / ({_units(run, name)})")
    torque = np.asarray(run["torque"])
    for j, label in enumerate(("lean", "steer", "wheel")):
        axes[2, 1].plot(t, torque[:, j], label=label)
    axes[2, 1].set_ylabel("torque / (N m)")
    axes[2, 1].legend(fontsize=8)
    for a in axes.ravel():
        a.grid(True, alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("time t / s")
    fig.suptitle(title or run.attrs.get("title", ""))
    return fig


def _units(run, name: str) -> str:
    return run.units(name) if hasattr(run, "units") else run[name].attrs.get("units", "")


#: each figure layout (:data:`robi.models.FIGURE_LAYOUTS`): figure(run, title) → Figure
LAYOUT_FIGURES = {"chain": lambda run, title=None: runs_figure([run], title),
                  "rolling": lambda run, title=None: whipple_run_figure(run, title),
                  "any": lambda run, title=None: any_run_figure(run, title)}


def layout_of(run) -> str:
    """Name the layout of a run's standard figure: its model's (:mod:`robi.models`), or "any"."""
    kind = str(getattr(run, "attrs", {}).get("model", ""))
    return entry(kind).figure if kind in kinds() else "any"


def model_run_figure(run, title: str | None = None) -> Figure:
    """Return the standard figure of one run of any model (its layout, :func:`layout_of`)."""
    return LAYOUT_FIGURES[layout_of(run)](run, title)


def plot_model_run(run, path: str | Path, title: str | None = None,
                   processes: int = 1) -> Path:
    """Save the standard figure of one run of any model as a PNG (:func:`model_run_figure`).

    Returns the path; ``processes``: see :func:`save_figure`.
    """
    path = Path(path)
    save_figure(model_run_figure(run, title), path, dpi=RUN_DPI, processes=processes)
    return path


def model_run_png(run, title: str | None = None, processes: int = 1) -> bytes:
    """Return the PNG file :func:`plot_model_run` would save, as bytes."""
    return png_bytes(model_run_figure(run, title), RUN_DPI, processes)


def save_figure(fig, path: str | Path, dpi: int = 110, processes: int = 1) -> None:
    """Save a figure atomically (:func:`robi._files.write_atomic`), its format from the suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The file (``.png``, ``.svg``, ``.pdf``, …).
    dpi : int
        Dots per inch (raster formats).
    processes : int
        2: every second axes of a PNG is drawn by a forked process while this one draws the
        others (:func:`_drawn`); for a caller whose other cores are idle, on a figure whose
        axes and their contents do not overlap, on a white background. 1: all here.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    if fmt == "png":
        write_atomic(path, lambda f: _write_png(fig, f, dpi, processes))
    else:
        write_atomic(path, lambda f: fig.savefig(f, format=fmt, dpi=dpi))


def png_bytes(fig, dpi: int = 110, processes: int = 1) -> bytes:
    """Return a figure as PNG (see :func:`save_figure`: savefig's pixels, quicker)."""
    import io

    buf = io.BytesIO()
    _write_png(fig, buf, dpi, processes)
    return buf.getvalue()


def _write_png(fig, f, dpi: int, processes: int = 1) -> None:
    """Write the PNG ``savefig`` would: the same pixels, encoded in a fifth of Pillow's time.

    RGB where opaque (matplotlib writes an alpha channel every pixel has), encoded by
    :func:`_png`; drawn by :func:`_drawn`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if fig.dpi != dpi:
        fig.set_dpi(dpi)
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    rgba = _drawn(canvas, processes)
    opaque = bool(rgba[..., 3].min() == 255)
    f.write(_png(rgba[..., :3] if opaque else rgba))


def _png(pixels: np.ndarray, level: int = 3) -> bytes:
    """Encode 8-bit RGB or RGBA pixels (height, width, 3 or 4) as a PNG file's bytes.

    Every row with PNG's "Up" filter (each byte less the one above it: one numpy
    subtraction), deflated by zlib at ``level``. Pillow (matplotlib's encoder) tries all five
    filters on every row to pick one: on a run figure of 1210 × 990 pixels 108 ms and
    102 kB at level 3, against 24 ms and 111 kB here (level 6: 52 ms, 97 kB).
    """
    import struct
    import zlib

    height, width, channels = pixels.shape
    if pixels.dtype != np.uint8 or channels not in (3, 4):
        raise ValueError(f"pixels: allowed: uint8 (height, width, 3 or 4), got {pixels.dtype} "
                         f"{pixels.shape}")
    rows = np.ascontiguousarray(pixels).reshape(height, width * channels)
    filtered = np.empty((height, width * channels + 1), np.uint8)
    filtered[:, 0] = 2  # the filter type of each row: Up (the first row's "above" is zeros)
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # modulo 256, as PNG defines it

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2 if channels == 3 else 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(filtered.tobytes(), level)) + chunk(b"IEND", b""))


def _drawn(canvas, processes: int = 1) -> np.ndarray:
    """Draw an Agg canvas; its RGBA pixels. With ``processes`` 2, in two processes at once.

    Drawing is matplotlib laying out and rasterising each axes' ticks, text and lines, one
    axes after another: a run figure's six panels took 0.5-0.6 s here. A forked copy of this
    process draws every second axes (nothing else of the figure but its background)
    into shared memory while this one draws the rest; on a white background, where the two
    halves' ink does not overlap, the darker of the two pixels is the pixel the whole drawing
    has (tested: identical bytes). Where ``fork`` is not allowed
    (:func:`robi._parallel.forking_allowed`), the background is not opaque white, or the
    forked process fails, everything is drawn here.
    """
    fig = canvas.figure
    axes = [a for a in fig.axes if a.get_visible()]

    def alone() -> np.ndarray:
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())

    if processes < 2 or len(axes) < 2 or tuple(fig.get_facecolor()) != (1.0, 1.0, 1.0, 1.0):
        return alone()
    import mmap
    import os

    from robi._parallel import forking_allowed

    if not forking_allowed():
        return alone()
    # every second one: a run figure's columns, each about half the cost (the bottom row's
    # tick labels and the energy panel's three lines and legend cost most)
    theirs = axes[1::2]
    renderer = canvas.get_renderer()  # the pixel buffer both draw into, at its size
    width, height = int(renderer.width), int(renderer.height)
    shared = mmap.mmap(-1, width * height * 4)  # anonymous and shared with the child
    try:
        pid = os.fork()
    except OSError:  # no process to be had (a limit): all here
        return alone()
    if pid == 0:  # the child: only its axes, over the figure's background
        code = 1
        try:
            for artist in fig.get_children():
                if artist is not fig.patch and artist not in theirs:
                    artist.set_visible(False)
            pixels = alone()
            if pixels.shape == (height, width, 4):
                np.frombuffer(shared, np.uint8)[:] = pixels.reshape(-1)
                code = 0
        finally:
            os._exit(code)  # never back into the caller's code, whatever happened
    try:
        for a in theirs:
            a.set_visible(False)
        canvas.draw()
    finally:
        for a in theirs:
            a.set_visible(True)
        _, status = os.waitpid(pid, 0)
    mine = np.asarray(canvas.buffer_rgba())
    if status != 0 or mine.shape != (height, width, 4):
        return alone()
    return np.minimum(mine, np.frombuffer(shared, np.uint8).reshape(height, width, 4))
