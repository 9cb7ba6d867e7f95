"""Optimal manoeuvres as jobs: submit, poll (iterations, cost, violation, result), cancel.

The reference lane change or a course ridden with the least effort (robi.optimal), solved on
the optimisations' thread (:class:`robi.interfaces.web.optimisations.Optimisations`).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi import Path as PathParam

from robi.interfaces.web.answers import OptimalJob
from robi.interfaces.web.optimisations import Optimisations, TooMany
from robi.interfaces.web.routes._common import (
    finite_list,
    scene_answer,
    subsample,
    unprocessable,
)
from robi.interfaces.web.schemas import OptimalRequest

__all__ = ["router"]

router = APIRouter(tags=["optimal"])

JobId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$", description="optimisation id")]


async def _optimisations(request: Request) -> Optimisations:
    return request.app.state.optimisations


OptimisationsDep = Annotated[Optimisations, Depends(_optimisations)]
#: the most IPOPT iterations and wall time (s) of one optimisation
MAX_ITERATIONS, MAX_SECONDS = 300, 120.0


@router.post("/api/optimal", status_code=202, response_model=OptimalJob)
def submit(body: OptimalRequest, optimisations: OptimisationsDep) -> dict:
    """Queue an optimal manoeuvre; poll ``GET /api/optimal/{id}``.

    422 at once, in words, for a model without the equations, a course that cannot be or a
    bicycle no model takes; 429 when too many are queued.
    """
    from robi.course import Course, preset
    from robi.models import entry, model_of

    try:
        model = model_of(body.bicycle, body.model)
        if not entry(body.model).can("optimal"):
            raise ValueError(f"model = {body.model!r}: it has no equations for the "
                             "collocation (allowed: a model with the capability 'optimal')")
    except ValueError as exc:
        raise unprocessable(["body", "model"], str(exc)) from None
    course = None
    if body.manoeuvre == "course":
        try:
            course = (Course.from_toml(body.course_toml, source="course_toml")
                      if body.course_toml is not None else preset(body.course))
        except ValueError as exc:
            raise unprocessable(["body", "course_toml" if body.course_toml else "course"],
                                str(exc)) from None
        takes = course.path().length / body.speed
        if takes > 40.0:
            raise unprocessable(["body", "speed"], f"the course takes {takes:.1f} s at "
                                f"{body.speed:g} m/s; allowed: at most 40 s (faster, or a "
                                "shorter course)")

    def work(progress):
        return _solve(body, model, course, progress)

    try:
        job_id = optimisations.submit(work)
    except TooMany as exc:
        raise HTTPException(429, str(exc), headers={"Retry-After": "2"}) from None
    return _answer(optimisations.get(job_id))


@router.get("/api/optimal/{job_id}", response_model=OptimalJob)
def status(job_id: JobId, optimisations: OptimisationsDep) -> dict:
    """The optimisation's state, its iterations so far and, once it has ended, its result."""
    job = optimisations.get(job_id)
    if job is None:
        raise HTTPException(404, f"no optimisation {job_id} (or it was long ago)")
    return _answer(job)


@router.post("/api/optimal/{job_id}/cancel", response_model=OptimalJob)
def cancel(job_id: JobId, optimisations: OptimisationsDep) -> dict:
    """Stop the optimisation at its next iteration (what it reached is kept)."""
    if not optimisations.cancel(job_id):
        raise HTTPException(404, f"no optimisation {job_id} (or it was long ago)")
    return _answer(optimisations.get(job_id))


def _answer(job) -> dict:
    return {"id": job.id, "status": job.status, "iteration": job.iteration,
            "cost": job.cost, "violation": job.violation,
            "history": [list(h) for h in job.history], "message": job.message,
            "result": job.result}


def _solve(body: OptimalRequest, model, course, progress) -> dict:
    """Solve, replay, and shape the result (in the optimisations' thread)."""
    from robi.optimal import course_manoeuvre, lane_change
    from robi.simulation import simulate

    bound = {"max_iterations": MAX_ITERATIONS, "max_time": MAX_SECONDS, "progress": progress}
    controller = None
    if course is None:
        solved = lane_change(model, speed=body.speed, offset=body.offset,
                             duration=body.duration, actuators=body.actuators,
                             nodes=body.nodes or 61, **bound)
    else:
        from robi.study.courses import LIMITS, design_path_controller, ride

        ctrl = design_path_controller(model, body.speed, actuators=body.actuators)
        controller = ride(model, course, body.speed, controller=ctrl,
                          limits=[LIMITS[a] for a in body.actuators])
        solved = course_manoeuvre(model, course, body.speed,
                                  actuators=(*body.actuators, "wheel"), nodes=body.nodes,
                                  guess=controller, **bound)
    names = list(model.actuators)
    nodes = solved.run()
    replay_error = float("nan")
    scene = None
    if solved.success:
        _, replay_error = solved.replay()
        if body.max_frames:
            t_end = float(solved.time[-1])
            run = simulate(model, t_end, body.speed, torques=solved.inputs(),
                           method="DOP853", rtol=1e-10, atol=1e-10,
                           output_dt=max(t_end / body.max_frames, 0.01), fall_angle=1.4)
            scene = scene_answer(body.bicycle, body.model, run, body.max_frames)
    path = course.path() if course is not None else None
    j = subsample(path.s.size, 2000) if path is not None else None
    c = subsample(len(controller.time), 2000) if controller is not None else None
    used = [*body.actuators, *(("wheel",) if course is not None else ())]
    words = (f"solved in {solved.iterations} iterations ({solved.solve_time:.2f} s): least "
             f"effort {solved.cost:.6g} N² m² s" if solved.success else
             f"not solved: IPOPT says {solved.status} after {solved.iterations} iterations")
    return {"success": solved.success, "status": solved.status, "message": words,
            "cost": solved.cost, "iterations": solved.iterations,
            "solve_time": solved.solve_time, "violation": solved.violation,
            "replay_error": replay_error if np.isfinite(replay_error) else -1.0,
            "time": solved.time.tolist(), "x": finite_list(nodes.x_rear),
            "y": finite_list(nodes.y_rear), "lean": finite_list(nodes.lean),
            "steer": finite_list(nodes.steer), "speed": finite_list(nodes.speed),
            "torques": {a: finite_list(solved.torques[:, names.index(a)]) for a in used},
            "course_x": path.x[j].tolist() if path is not None else [],
            "course_y": path.y[j].tolist() if path is not None else [],
            "half_width": course.half_width if course is not None else None,
            "cones": [k.model_dump() for k in course.cones] if course is not None else [],
            "controller_x": np.asarray(controller.x_rear)[c].tolist() if c is not None else [],
            "controller_y": np.asarray(controller.y_rear)[c].tolist() if c is not None else [],
            "scene": scene}
