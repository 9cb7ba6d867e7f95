"""The analyses: eigenvalues against speed, a controller's design, the server's limits.

The numbers come from the library (:mod:`robi.study.compare`, :mod:`robi.control`); a route
checks the request, holds one of the analysis places (429 past them) and shapes the answer.
"""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robi.interfaces.web.answers import Design, Stability
from robi.interfaces.web.routes._common import BusyDep, finite_list, unprocessable
from robi.interfaces.web.schemas import LIMITS, DesignRequest, StabilityRequest

__all__ = ["router"]

router = APIRouter(tags=["analysis"])


@router.post("/api/stability", response_model=Stability, response_model_exclude_unset=True)
def stability(body: StabilityRequest, busy: BusyDep) -> dict:
    """Eigenvalues (1/s) against forward speed (m/s) of every model of the bicycle.

    Each registered model (``models``: kind, title, the real and imaginary parts by speed and
    mode, its self-stable ranges with the modes that cross at their ends, its modes' names at
    the top speed, its notes on the description), and with a controller its closed loop.
    """
    with busy.slot("eigenvalues against speed"):
        return _stability(body)


def _stability(body: StabilityRequest) -> dict:
    from robi.models import entry
    from robi.study.compare import EXPLANATION, closed_loop_over_speeds, compare

    speeds = np.linspace(0.0, body.speed_max, body.points)
    res = compare(body.bicycle, speeds)
    out = {"speed": speeds.tolist(), "wheel_rate": (speeds / body.bicycle.geometry
                                                     .wheel_radius).tolist(), "models": []}
    for kind in res.attrs["models"].split(","):
        a = {k.removeprefix(f"{kind}_"): v for k, v in res.attrs.items()
             if k.startswith(f"{kind}_")}
        pairs = np.asarray(a["stable_ranges"], float).reshape(-1, 2)
        crossing = (a["stable_modes"].split(",") if a["stable_modes"] else [])
        out["models"].append({
            "kind": kind, "title": entry(kind).title,
            "real": finite_list(res[f"{kind}_real"].values),
            "imag": finite_list(res[f"{kind}_imag"].values),
            "stable": [{"from": float(lo), "to": float(hi),
                        "from_mode": crossing[2 * k] if crossing else "",
                        "to_mode": crossing[2 * k + 1] if crossing else ""}
                       for k, (lo, hi) in enumerate(pairs)
                       if math.isfinite(lo) and math.isfinite(hi)],
            "modes": [m for m in a["modes_at_top"].split(",") if m] or None,
            "notes": a["notes"]})
    out["explanation"] = EXPLANATION
    if body.controller.kind != "none":
        from robi.interfaces.web.jobs import build_controller
        from robi.models import model_of

        model = model_of(body.bicycle, body.model)
        # a blank design speed means what it means in a run: the speed it runs at, so each
        # speed's closed loop is a design at that speed; a given one, one design for all
        fixed = body.controller.design_speed
        ctrl = build_controller(body.controller, model, fixed) if fixed else None

        def controller_at(v: float):
            return ctrl or build_controller(body.controller, model, max(v, 0.1))

        cl = closed_loop_over_speeds(model, speeds, controller_at)
        out["closed_loop_real"] = finite_list(cl.real)
        out["closed_loop_model"] = body.model
        out["closed_loop_name"] = (ctrl.name if ctrl is not None else
                                   f"{body.controller.kind} designed at each speed")
    return out


@router.post("/api/control/design", response_model=Design)
def design(body: DesignRequest, busy: BusyDep) -> dict:
    """A controller at a speed (m/s): its gains, eigenvalues and what a run does.

    The gain matrix K (rows lean, steer, wheel torque; columns lean, steer, lean rate, steer
    rate, lean integral) and the closed-loop and open-loop eigenvalues (1/s) of the
    linearised bicycle; the sampled loop's eigenvalues z (the controller's period and delay,
    its torques held: stable when every |z| < 1); and, with ``attraction``, the region of
    attraction along lean on the nonlinear model (rad), said in ``verdict``.
    """
    with busy.slot("a controller design"):
        return _design(body)


def _design(body: DesignRequest) -> dict:
    from robi.interfaces.web.jobs import build_controller
    from robi.models import model_of
    from robi.study.control import as_run

    model = model_of(body.bicycle, body.model)
    ctrl = build_controller(body.controller, model, body.speed)
    if ctrl is None:
        raise unprocessable(["body", "controller", "kind"], "kind = 'none' has no gains; "
                            "allowed: lqr, scheduled, pid")
    run = as_run(model, ctrl, body.speed, attraction=body.attraction)
    ev, z = run["closed_loop"], run["sampled"]
    A, _ = model.linearise(body.speed)
    ol = np.linalg.eigvals(A)
    return {"name": ctrl.name, "gains": finite_list(ctrl.gain_at(body.speed)),
            "closed_loop": {"real": finite_list(ev.real), "imag": finite_list(ev.imag)},
            "open_loop": {"real": finite_list(ol.real), "imag": finite_list(ol.imag)},
            "stable": bool(np.all(ev.real < 0)),
            "sampled": {"real": finite_list(z.real), "imag": finite_list(z.imag)},
            "sampled_stable": run["sampled_stable"], "period": ctrl.period,
            "delay": int(ctrl.delay), "attraction": run["attraction"],
            "attraction_max": run["attraction_max"], "verdict": run["verdict"]}


@router.get("/api/limits")
def limits() -> dict:
    """The server's request limits."""
    return LIMITS
