"""Every model of one bicycle, linearised: eigenvalues against forward speed, self-stable ranges.

Each model comes through the model interface (:mod:`robi.models`, :mod:`robi.protocol`): its
``linearise(speed)`` about upright straight running gives the eigenvalues (1/s) at each forward
speed (m/s), and a self-stable range is where every real part is negative, its ends refined
to round-off (Brent's method on the largest real part between the speeds that bracket them). A
model may name its modes (``mode_names(speed)``) and say what it made of the description
(``notes``); the Whipple bicycle does both.

ROBI (the thesis' model) is an open chain on a treadmill: no ground contact at the front wheel
and no rear-wheel spin. Its gravity stiffness has det K < 0 at every speed (lean falls like an
inverted pendulum, steer hangs stably), and gyroscopic coupling alone cannot stabilise such a
system (Kelvin–Tait–Chetaev), so one real eigenvalue stays positive at every speed (spec §9).
The Whipple bicycle rolls on knife-edge wheels without slip: steering moves the front contact
sideways under the falling bicycle, and the trail makes the front steer into the fall. That
speed-dependent coupling (the v·C1 and v²·K2 terms) makes it self-stable between its weave and
capsize speeds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from robi.bicycle import Bicycle
from robi.models import entry, kinds, model_of
from robi.protocol import BicycleModel

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["EXPLANATION", "closed_loop_over_speeds", "compare", "comparison",
           "comparison_dataset", "comparison_lines", "crossing_modes", "eigenvalues",
           "self_stable"]

#: why the thesis' model and the Whipple bicycle differ (the module docstring's last paragraph)
EXPLANATION = " ".join(__doc__.rsplit("\n\n", 1)[1].split())


def eigenvalues(model: BicycleModel, speeds: Sequence[float] | np.ndarray) -> np.ndarray:
    """Eigenvalues (1/s) of ``model`` linearised at each forward speed (m/s).

    Shape (speeds, modes); each row sorted by real, then imaginary part (the order a model's
    ``mode_names`` follows).
    """
    rows = []
    for v in np.asarray(speeds, float):
        ev = np.linalg.eigvals(model.linearise(float(v))[0])
        rows.append(ev[np.lexsort((ev.imag, ev.real))])
    return np.array(rows, dtype=complex).reshape(len(rows), -1)


def self_stable(model: BicycleModel, speeds: Sequence[float] | np.ndarray,
                ev: np.ndarray | None = None) -> list[tuple[float, float]]:
    """Find the speed ranges (m/s) where every eigenvalue's real part is negative.

    Found on ``speeds`` (increasing; ``ev`` their :func:`eigenvalues`, if known), each end
    between two of them refined by Brent's method on the largest real part; an end at the first
    or last speed is that speed (the range may go on beyond).
    """
    from scipy.optimize import brentq

    speeds = np.asarray(speeds, float)
    ev = eigenvalues(model, speeds) if ev is None else ev
    grow = np.nanmax(ev.real, axis=1)
    stable = grow < 0

    def largest(v: float) -> float:
        return float(np.linalg.eigvals(model.linearise(v)[0]).real.max())

    def edge(k: int) -> float:  # the crossing between speeds k and k + 1
        a, b = speeds[k], speeds[k + 1]
        return float(brentq(largest, a, b, xtol=1e-14, rtol=1e-14, maxiter=200))

    out, start = [], None
    for k in range(speeds.size):
        if stable[k] and start is None:
            start = speeds[0] if k == 0 else edge(k - 1)
        if start is not None and (k == speeds.size - 1 or not stable[k + 1]):
            out.append((float(start), float(speeds[k] if k == speeds.size - 1 else edge(k))))
            start = None
    return out


def crossing_modes(model: BicycleModel, speeds: Sequence[float] | np.ndarray,
                   ranges: list[tuple[float, float]]) -> list[tuple[str, str]]:
    """Name the mode that crosses at each end of each self-stable range (``mode_names``).

    Just outside an end, the mode with the largest real part is the one that turns stable
    there (the Whipple bicycle's weave at the lower end, its capsize at the upper). "" for an
    end at the first or last speed (no crossing seen) or a model that names no modes.
    """
    if not hasattr(model, "mode_names"):
        return [("", "")] * len(ranges)
    first, last = float(np.min(speeds)), float(np.max(speeds))

    def named(v: float) -> str:
        ev = np.linalg.eigvals(model.linearise(v)[0])
        order = np.lexsort((ev.imag, ev.real))
        return str(model.mode_names(v)[int(np.argmax(ev[order].real))])

    step = 1e-6 * max(last - first, 1.0)
    return [(named(lo - step) if lo > first else "", named(hi + step) if hi < last else "")
            for lo, hi in ranges]


def compare(bicycle: Bicycle, speeds: np.ndarray, models: Sequence[str] | None = None
            ) -> xr.Dataset:
    """Eigenvalues (1/s) of the models of ``bicycle`` at forward speeds (m/s), as a Dataset.

    ``models``: kinds (:func:`robi.models.kinds`; default every registered one). For each,
    ``{kind}_real`` and ``{kind}_imag`` over ``speed`` and ``mode`` (NaN where a model has
    fewer modes: 4, or 6 with a leaning rider), and in ``attrs`` its first self-stable range
    (``{kind}_stable_from``, ``{kind}_stable_to``, m/s, NaN if none), every range
    (``{kind}_stable_ranges``: lo, hi, lo, hi, … m/s; ``{kind}_self_stable`` in words), the
    modes that cross at those ends (``{kind}_stable_modes``, "weave,capsize"), its modes'
    names at the last speed (``{kind}_modes_at_top``) and its notes on the description
    (``{kind}_notes``).
    """
    return comparison_dataset(comparison(bicycle, speeds, models))


def comparison(bicycle: Bicycle, speeds: np.ndarray, models: Sequence[str] | None = None
               ) -> dict:
    """Compute what :func:`compare` gives, as plain arrays (no xarray): for a helper process.

    Keys: ``speed`` (m/s), each model's kind (complex eigenvalues, 1/s, by speed and mode) and
    ``attrs``; :func:`comparison_dataset` makes the Dataset of it.
    """
    speeds = np.asarray(speeds, float)
    chosen = list(kinds() if models is None else models)
    out: dict = {"speed": speeds}
    attrs: dict = {"bicycle_name": bicycle.name, "models": ",".join(chosen),
                   "explanation": EXPLANATION}
    for kind in chosen:
        model = model_of(bicycle, kind)
        ev = out[kind] = eigenvalues(model, speeds)
        ranges = self_stable(model, speeds, ev)
        lo, hi = ranges[0] if ranges else (math.nan, math.nan)
        names = model.mode_names(float(speeds[-1])) if hasattr(model, "mode_names") else []
        ends = crossing_modes(model, speeds, ranges)
        notes = getattr(model, "notes", None) or {}
        attrs.update({f"{kind}_stable_from": lo, f"{kind}_stable_to": hi,
                      f"{kind}_stable_ranges": np.array(ranges or [(math.nan, math.nan)],
                                                        float).ravel(),
                      f"{kind}_self_stable": "; ".join(f"{a:.6g}–{b:.6g} m/s"
                                                       for a, b in ranges) or "none",
                      f"{kind}_stable_modes": ",".join(n for pair in ends for n in pair),
                      f"{kind}_modes_at_top": ",".join(names),
                      f"{kind}_notes": "; ".join(f"{k}: {v}" for k, v in notes.items())})
    out["attrs"] = attrs
    return out


def comparison_dataset(numbers: dict) -> xr.Dataset:
    """Make :func:`compare`'s Dataset of :func:`comparison`'s numbers."""
    import xarray as xr

    attr = {"units": "1/s"}
    chosen = [m for m in numbers["attrs"]["models"].split(",") if m]
    width = max((numbers[m].shape[-1] for m in chosen), default=0)
    data = {}
    for kind in chosen:
        ev = np.full((numbers["speed"].size, width), np.nan, complex)
        ev[:, :numbers[kind].shape[-1]] = numbers[kind]
        title = entry(kind).title if kind in kinds() else kind
        data[f"{kind}_real"] = (("speed", "mode"), ev.real, {**attr, "long_name":
                                                             f"{title} Re λ"})
        data[f"{kind}_imag"] = (("speed", "mode"), ev.imag, {**attr, "long_name":
                                                             f"{title} Im λ"})
    return xr.Dataset(
        data,
        coords={"speed": ("speed", numbers["speed"], {"units": "m/s",
                                                      "long_name": "forward speed"}),
                "mode": np.arange(width)},
        attrs=dict(numbers["attrs"]),
    )


def comparison_lines(ds: xr.Dataset) -> list[str]:
    """Say for each model of a :func:`compare` Dataset where it is self-stable, in words."""
    out = []
    for kind in [m for m in str(ds.attrs.get("models", "")).split(",") if m]:
        title = entry(kind).title if kind in kinds() else kind
        a = {k.removeprefix(f"{kind}_"): v for k, v in ds.attrs.items()
             if k.startswith(f"{kind}_")}
        grow = ds[f"{kind}_real"].max("mode")
        v0, v1 = float(ds.speed[0]), float(ds.speed[-1])
        if a.get("self_stable", "none") == "none":
            line = (f"{title}: not self-stable from {v0:g} to {v1:g} m/s; its largest real "
                    f"part stays between {float(grow.min()):.4f} and {float(grow.max()):.4f} "
                    "1/s.")
        else:
            pairs = np.asarray(a["stable_ranges"], float).reshape(-1, 2)
            line = f"{title}: self-stable " + " and ".join(
                f"from {lo:.4f} to {hi:.4f} m/s" for lo, hi in pairs)
            if a.get("modes_at_top"):
                line += f" (modes at {v1:g} m/s: {a['modes_at_top'].replace(',', ', ')})"
            line += "."
        if a.get("notes"):
            line += f" Of the description: {a['notes']}."
        out.append(line)
    return out


def closed_loop_over_speeds(model, speeds: np.ndarray, controller_at, width: int = 7
                            ) -> np.ndarray:
    """Closed-loop eigenvalues (1/s) of ``model`` at each forward speed (m/s).

    ``controller_at(v)`` gives the controller at speed v (one design for all, or a design at
    each); a speed below 1 mm/s is taken as 1 mm/s. Shape (speeds, ``width``), NaN-padded:
    a leaning rider's loop with an integral has 7.
    """
    from robi.control import closed_loop_eigenvalues

    speeds = np.asarray(speeds, float)
    out = np.full((speeds.size, width), np.nan, complex)
    for k, v in enumerate(speeds):
        v = max(float(v), 1e-3)
        ev = closed_loop_eigenvalues(model, controller_at(v), v)
        out[k, :ev.size] = ev
    return out

