"""Figures of runs (matplotlib, written to files). Axis labels carry SI units."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import xarray as xr
from matplotlib.figure import Figure  # no pyplot: no GUI backend, and a faster import

__all__ = ["plot_run", "plot_runs"]


def _label(ds: xr.Dataset) -> str:
    return f"ω0 = {ds.attrs.get('omega0', float(ds.wheel_rate[0])):g} rad/s"


def plot_runs(runs: Sequence[xr.Dataset], path: str | Path, title: str | None = None) -> Path:
    """Lean, steer, wheel rate, lean/steer rates and energies of one or more runs, overlaid.

    Returns the path of the PNG written.
    """
    fig = Figure(figsize=(11, 9))
    axes = fig.subplots(3, 2, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.94, hspace=0.12, wspace=0.22)
    ax = axes.ravel()
    for ds in runs:
        lab = _label(ds)
        t = ds.time.values
        ax[0].plot(t, ds.lean, label=lab)
        ax[1].plot(t, ds.steer, label=lab)
        ax[2].plot(t, ds.wheel_rate, label=lab)
        ax[3].plot(t, ds.lean_rate, label=lab)
        ax[4].plot(t, ds.steer_rate, label=lab)
        line, = ax[5].plot(t, ds.total_energy, label=f"{lab}: total")
        if len(runs) == 1:
            ax[5].plot(t, ds.kinetic_energy_total, "--", label="kinetic")
            ax[5].plot(t, ds.potential_energy_total, ":", label="potential")
    labels = ["lean χ / rad", "steer ψ / rad", "wheel rate ω / (rad/s)",
              "lean rate / (rad/s)", "steer rate / (rad/s)", "energy / J"]
    for a, lab in zip(ax, labels, strict=True):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("time t / s")
    ax[0].legend(fontsize=8)
    ax[5].legend(fontsize=8)
    first = runs[0]
    fig.suptitle(title or f"ROBI, bicycle {first.attrs.get('bicycle_name', '?')!r}, "
                 f"{first.attrs.get('method', '')}")
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def plot_run(ds: xr.Dataset, path: str | Path) -> Path:
    """The standard figure of one run (see :func:`plot_runs`)."""
    return plot_runs([ds], path)
