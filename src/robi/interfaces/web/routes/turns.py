"""Steady turns and courses.

A turn and its stability, the hands-free circles (robi.study.turns), and a course ridden by the
path-following controller (robi.study.courses).
"""

from __future__ import annotations

import math

import numpy as np
from fastapi import APIRouter

from robi.interfaces.web.answers import CourseInfo, CourseRide, HandsFree, Turn, TurnMap
from robi.interfaces.web.routes._common import (
    BusyDep,
    finite_list,
    scene_answer,
    subsample,
    unprocessable,
)
from robi.interfaces.web.schemas import (
    LIMITS,
    CourseRequest,
    HandsFreeRequest,
    TurnMapRequest,
    TurnRequest,
)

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


@router.post("/api/turn/map", response_model=TurnMap)
def turn_map(body: TurnMapRequest, busy: BusyDep) -> dict:
    """A steer-torque map (a handling diagram): steady turns over speeds and leans.

    The steer torque that holds each turn and its stability, and for each lean the speed where
    the torque reverses; a leaning rider passive or held ``into_turn``. 422 where the model
    cannot turn, in words.
    """
    from robi.models import model_of
    from robi.study.turns import turn_map as solve_map

    speeds = np.linspace(body.speed_min, body.speed_max, body.speeds)
    with busy.slot("a steer-torque map"):
        try:
            ds = solve_map(model_of(body.bicycle, body.model), speeds, list(body.leans),
                           into_turn=body.into_turn)
        except ValueError as exc:  # TurnError, or a bicycle no model takes
            raise unprocessable(["body", "model"], str(exc)) from None
    return {"speed": speeds.tolist(), "lean": list(body.leans),
            "steer_torque": finite_list(ds.steer_torque.values.T),
            "growth_rate": finite_list(ds.growth_rate.values.T),
            "reversal_speed": finite_list(ds.reversal_speed.values),
            "failed": int(ds.attrs["failed"])}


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
            "stopped": branch.stopped, "growth_rate": finite_list(branch.growth_rate)}


@router.get("/api/courses", response_model=list[CourseInfo])
def courses() -> list[dict]:
    """The bundled courses (robi.course presets): name, description and file."""
    from robi.course import list_presets, preset

    out = []
    for name in list_presets():
        c = preset(name)
        path = c.path()
        j = subsample(path.s.size, 1000)
        out.append({"name": c.name, "description": c.description, "toml": c.to_toml(),
                    "x": path.x[j].tolist(), "y": path.y[j].tolist(),
                    "half_width": c.half_width, "cones": [k.model_dump() for k in c.cones]})
    return out


@router.post("/api/course", response_model=CourseRide)
def course(body: CourseRequest, busy: BusyDep) -> dict:
    """Ride a course (a preset or a file) at a speed on the nonlinear model.

    The path-following controller on the actuators asked for (steer; steer and hip; the hip
    alone), within a person's torques (steer 50, hip 150 N m); at most 120 s of riding. The
    course's centre line, the rear contact's track and lateral error (m), whether it
    finished, the RMS and largest errors and the peak torques; with ``max_frames`` the run's
    3D motion. 422 in words for a course or a model that cannot be.
    """
    from robi.course import Course, preset
    from robi.models import model_of
    from robi.study.courses import LIMITS as TORQUE_LIMITS
    from robi.study.courses import design_path_controller, ride

    with busy.slot("a course ride"):
        try:
            track = (Course.from_toml(body.course_toml, source="course_toml")
                     if body.course_toml is not None else preset(body.course))
            path = track.path()
            t_max = min(1.2 * path.length / body.speed, LIMITS["t_end_s"])
            model = model_of(body.bicycle, body.model)
            ctrl = design_path_controller(model, body.speed, actuators=body.actuators)
            run = ride(model, path, body.speed, controller=ctrl, t_max=t_max,
                       limits=[TORQUE_LIMITS[a] for a in body.actuators])
        except ValueError as exc:  # CourseError, or a model that cannot ride
            field = "course_toml" if body.course_toml is not None else "course"
            loc = "model" if "cannot ride" in str(exc) else field
            raise unprocessable(["body", loc], str(exc)) from None
    a = run.attrs
    scene = (scene_answer(body.bicycle, body.model, run, body.max_frames)
             if body.max_frames else None)
    k = subsample(len(run.time), body.max_points)
    j = subsample(path.s.size, 4000)
    return {"course": track.name, "course_x": path.x[j].tolist(), "course_y": path.y[j].tolist(),
            "half_width": track.half_width, "cones": [c.model_dump() for c in track.cones],
            "time": np.asarray(run.time)[k].tolist(), "x": np.asarray(run.x_rear)[k].tolist(),
            "y": np.asarray(run.y_rear)[k].tolist(),
            "lateral_error": np.asarray(run.lateral_error)[k].tolist(),
            "course_s": np.asarray(run.course_s)[k].tolist(),
            "finished": bool(a["finished"]), "message": a["message"],
            "lateral_rms": a["lateral_rms"], "lateral_max": a["lateral_max"],
            "heading_max": a["heading_max"],
            "peak_torques": {key.removeprefix("peak_").removesuffix("_torque"): float(v)
                             for key, v in a.items() if key.startswith("peak_")},
            "scene": scene}
