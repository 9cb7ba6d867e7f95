"""Steady turns: one turn and its stability, and the hands-free circles (robi.study.turns)."""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robi.interfaces.web.answers import HandsFree, Turn
from robi.interfaces.web.routes._common import BusyDep, finite_list, unprocessable
from robi.interfaces.web.schemas import HandsFreeRequest, TurnRequest

__all__ = ["router"]

router = APIRouter(tags=["turns"])


@router.post("/api/turn", response_model=Turn)
def turn(body: TurnRequest, busy: BusyDep) -> dict:
    """A steady turn at a speed (m/s) and a lean (rad) or a radius (m), and its stability.

    The steer and the steer torque that hold it, the pitch, yaw rate, radius, lateral
    acceleration, a leaning rider's lean or hip torque, and the eigenvalues (1/s) of the model
    linearised about it (stable: every real part negative). 422 where the model cannot turn or
    there is no such turn, in words.
    """
    from robi.models import model_of
    from robi.study.turns import steady_turn, turn_eigenvalues

    with busy.slot("a steady turn"):
        try:
            model = model_of(body.bicycle, body.model)
            found = steady_turn(model, body.speed, lean=body.lean, radius=body.radius,
                                rider_lean=body.rider_lean)
            ev = turn_eigenvalues(model, found)
        except ValueError as exc:  # TurnError, or a bicycle no model takes
            raise unprocessable(["body", "model" if "cannot turn" in str(exc) else "speed"],
                                str(exc)) from None
    out = found.as_dict()
    for key in ("radius", "rider_lean", "hip_torque"):
        out[key] = out[key] if math.isfinite(out[key]) else None
    out["eigenvalues"] = {"real": finite_list(ev.real), "imag": finite_list(ev.imag)}
    out["stable"] = bool(np.all(ev.real < 0))
    return out


@router.post("/api/turn/hands-free", response_model=HandsFree)
def hands_free(body: HandsFreeRequest, busy: BusyDep) -> dict:
    """The circles a bicycle rides with no steer torque, from straight running (a branch).

    Followed by pseudo-arclength continuation from the speed where the linearised stiffness
    is singular (the capsize speed of the benchmark), with its folds (indices of the points
    where the lean turns back); why it stopped, in words.
    """
    from robi.models import model_of
    from robi.study.turns import hands_free_branch

    with busy.slot("the hands-free circles"):
        try:
            branch = hands_free_branch(model_of(body.bicycle, body.model),
                                       lean_max=body.lean_max, step=body.step,
                                       max_points=body.max_points)
        except ValueError as exc:  # TurnError, or a bicycle no model takes
            raise unprocessable(["body", "model"], str(exc)) from None
    return {"lean": branch.lean.tolist(), "steer": branch.steer.tolist(),
            "speed": branch.speed.tolist(), "radius": finite_list(branch.radius),
            "start_speed": branch.start_speed, "folds": branch.folds.tolist(),
            "stopped": branch.stopped}
