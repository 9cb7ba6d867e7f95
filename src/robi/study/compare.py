"""ROBI and the Whipple bicycle on the same bicycle: eigenvalues against forward speed.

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

from typing import TYPE_CHECKING

import numpy as np

from robi.arm.linearise import lean_steer_eigenvalues
from robi.arm.model import RobiModel
from robi.bicycle import Bicycle
from robi.whipple.convert import benchmark_from_bicycle
from robi.whipple.linear import LinearWhipple

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["EXPLANATION", "closed_loop_over_speeds", "compare", "comparison",
           "comparison_dataset"]

EXPLANATION = " ".join(__doc__.split("\n\n", 1)[1].split())


def compare(bicycle: Bicycle, speeds: np.ndarray) -> xr.Dataset:
    """Eigenvalues (1/s) of ROBI and of the Whipple model of ``bicycle`` at forward speeds (m/s).

    ROBI runs at wheel rate ω0 = v / R. The Dataset has dimensions ``speed`` and ``mode`` (4,
    or 6 with a leaning rider: both models then have the rider's lean), and the Whipple weave
    and capsize speeds in ``attrs`` (with a leaning rider, the ends of its self-stable range).
    """
    return comparison_dataset(comparison(bicycle, speeds))


def comparison(bicycle: Bicycle, speeds: np.ndarray) -> dict:
    """Compute what :func:`compare` gives, as plain arrays (no xarray): for a helper process.

    Keys: ``speed`` (m/s), ``robi`` and ``whipple`` (complex eigenvalues, 1/s, by speed and
    mode) and ``attrs``; :func:`comparison_dataset` makes the Dataset of it.
    """
    speeds = np.asarray(speeds, float)
    robi_ev = lean_steer_eigenvalues(RobiModel(bicycle), speeds / bicycle.geometry.wheel_radius)
    conv = benchmark_from_bicycle(bicycle)
    whipple = LinearWhipple(conv.parameters, conv.rider)
    w_ev = whipple.eigenvalues(speeds)
    return {"speed": speeds, "robi": robi_ev, "whipple": w_ev,
            "attrs": {"bicycle_name": bicycle.name, "models": "robi,whipple",
                      "weave_speed": whipple.weave_speed,
                      "capsize_speed": whipple.capsize_speed, "rear_wheel": conv.rear_wheel,
                      "dropped_com_y_m": conv.dropped["com_y"],
                      "dropped_products_kg_m2": conv.dropped["products"],
                      "whipple_modes_at_top": ",".join(whipple.mode_names(float(speeds[-1]))),
                      "explanation": EXPLANATION}}


def comparison_dataset(numbers: dict) -> xr.Dataset:
    """Make :func:`compare`'s Dataset of :func:`comparison`'s numbers."""
    import xarray as xr

    attr = {"units": "1/s"}
    robi_ev, w_ev = numbers["robi"], numbers["whipple"]
    return xr.Dataset(
        {
            "robi_real": (("speed", "mode"), robi_ev.real, {**attr, "long_name": "ROBI Re λ"}),
            "robi_imag": (("speed", "mode"), robi_ev.imag, {**attr, "long_name": "ROBI Im λ"}),
            "whipple_real": (("speed", "mode"), w_ev.real, {**attr, "long_name": "Whipple Re λ"}),
            "whipple_imag": (("speed", "mode"), w_ev.imag, {**attr, "long_name": "Whipple Im λ"}),
        },
        coords={"speed": ("speed", numbers["speed"], {"units": "m/s",
                                                      "long_name": "forward speed"}),
                "mode": np.arange(w_ev.shape[-1])},
        attrs=dict(numbers["attrs"]),
    )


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

