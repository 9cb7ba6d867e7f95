"""Simulations off the event loop: a thread pool, progress, cancellation and a wall-time limit.

The compiled integrator releases the GIL (numba ``nogil``), so runs on the pool's threads go on
in parallel while the server keeps answering. Each run reports the simulated time it has reached
(:func:`robi.simulate`'s ``progress``), can be cancelled between pieces, and is stopped once it
has run longer than the wall-time limit.
"""

from __future__ import annotations

import os
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from robi.interfaces.web.schemas import LIMITS, RunRequest
from robi.interfaces.web.store import RunStore

__all__ = ["Jobs", "QueueFull"]


class QueueFull(RuntimeError):
    """Too many runs waiting."""


@dataclass
class _Job:
    id: str
    request: RunRequest
    cancel: threading.Event = field(default_factory=threading.Event)
    progress: float = 0.0
    status: str = "queued"
    started: float = 0.0


class Jobs:
    """Runs submitted to the web app."""

    def __init__(self, store: RunStore, workers: int | None = None) -> None:
        self.store = store
        self.pool = ThreadPoolExecutor(max_workers=workers or max(2, os.cpu_count() or 2),
                                       thread_name_prefix="robi-run")
        self.active: dict[str, _Job] = {}
        self.results: OrderedDict[str, object] = OrderedDict()  # recent runs (robi.Run)
        self._file_locks: dict[str, threading.Lock] = {}
        self._lock = threading.Lock()

    def file_lock(self, run_id: str) -> threading.Lock:
        """The lock held while a run's results file is written."""
        with self._lock:
            return self._file_locks.setdefault(run_id, threading.Lock())

    def remember(self, run_id: str, data, keep: int = 32) -> None:
        """Keep a run's results in memory (the ``keep`` most recent)."""
        with self._lock:
            self.results[run_id] = data
            self.results.move_to_end(run_id)
            while len(self.results) > keep:
                self.results.popitem(last=False)

    def submit(self, request: RunRequest) -> str:
        """Queue a run; its id. Raises :class:`QueueFull` beyond the queue limit."""
        with self._lock:
            if len(self.active) >= LIMITS["queued_runs"]:
                raise QueueFull(f"{len(self.active)} runs are queued or running; allowed: at "
                                f"most {LIMITS['queued_runs']}")
            run_id = uuid.uuid4().hex[:16]
            job = _Job(run_id, request)
            self.active[run_id] = job
        name = request.name or _default_name(request)
        self.store.add(run_id, name, request.model, request.model_dump(mode="json"))
        self.pool.submit(self._run, job)
        return run_id

    def warm_up(self) -> None:
        """Load the compiled code (numba's cache) on a pool thread, so the first run is quick."""
        def warm() -> None:
            from robi.arm.model import RobiModel
            from robi.arm.simulate import simulate
            from robi.bicycle import load

            simulate(RobiModel(load("thesis-2006")), 0.05, 10.0, method="DOP853",
                     progress=lambda t: True)

        self.pool.submit(warm)

    def progress(self, run_id: str) -> tuple[str, float] | None:
        """(status, fraction done) of an active run, or None."""
        job = self.active.get(run_id)
        return None if job is None else (job.status, job.progress)

    def cancel(self, run_id: str) -> bool:
        """Ask an active run to stop; False if it is not active."""
        job = self.active.get(run_id)
        if job is None or job.status not in ("queued", "running"):
            return False
        job.cancel.set()
        return True

    def stop_all(self, timeout: float = 30.0) -> None:
        """Cancel every active run and wait (up to ``timeout`` s) until they have ended.

        The pool stays ready for new runs (an ASGI app may be started and stopped many times).
        """
        for job in list(self.active.values()):
            job.cancel.set()
        end = time.monotonic() + timeout
        while self.active and time.monotonic() < end:
            time.sleep(0.01)

    # ------------------------------------------------------------------ the work ---------
    def _run(self, job: _Job) -> None:
        job.status, job.started = "running", time.perf_counter()
        self.store.update(job.id, status="running")
        req = job.request
        if job.cancel.is_set():
            self._finish(job, "cancelled", "Cancelled before it started.", {})
            return

        def progress(t: float) -> bool:
            job.progress = t / req.solver.t_end
            if time.perf_counter() - job.started > LIMITS["run_wall_s"]:
                job.cancel.set()
            return not job.cancel.is_set()

        try:
            data = self._simulate(req, progress)
            wall = time.perf_counter() - job.started
            status = data.attrs["status"]
            timed_out = status == -2 and wall > LIMITS["run_wall_s"]
            message = (f"Stopped: ran longer than the {LIMITS['run_wall_s']:g} s wall-time "
                       "limit." if timed_out else data.attrs["message"])
            summary = _summary(data, wall)
            self.remember(job.id, data)
            state = "cancelled" if status == -2 else "done"
            # the file first (atomically), then the row: a run shown done has its results on
            # disk, whenever the server is stopped
            with self.file_lock(job.id):
                data.to_netcdf(self.store.path(job.id))
                self._finish(job, state, message, summary, release=False)
            self._release(job)
        except Exception as exc:  # noqa: BLE001 - any failure is reported on the run
            self._finish(job, "failed", f"{type(exc).__name__}: {exc}", {})

    @staticmethod
    def _simulate(req: RunRequest, progress):
        """Run what a request asks for, on the model it names (:func:`robi.models.model_of`).

        With a controller its torque inputs are disturbances.
        """
        from robi.models import model_of
        from robi.simulation import simulate

        s, i = req.solver, req.initial
        model = model_of(req.bicycle, req.model)
        speed = _speed(req)
        controller = (build_controller(req.controller, model, speed)
                      if req.controller.kind != "none" else None)
        data = simulate(model, s.t_end, speed, i.lean0, i.steer0, i.lean_rate0, i.steer_rate0,
                        torques=req.torques.as_inputs(), controller=controller, method=s.method,
                        rtol=s.rtol, atol=s.atol, fall_angle=s.fall_angle,
                        output_dt=s.output_dt, max_steps=LIMITS["max_steps"], progress=progress)
        data.attrs["bicycle_toml"] = req.bicycle.to_toml()  # every model's file names its bicycle
        data.attrs["bicycle_name"] = req.bicycle.name
        data.attrs.setdefault("omega0", i.omega0)
        return data

    def _finish(self, job: _Job, status: str, message: str, summary: dict,
                release: bool = True) -> None:
        job.status = status
        job.progress = 1.0 if status == "done" else job.progress
        self.store.update(job.id, status=status, message=message, progress=job.progress,
                          summary=summary)
        if release:
            self._release(job)

    def _release(self, job: _Job) -> None:
        with self._lock:
            self.active.pop(job.id, None)


def _speed(req: RunRequest) -> float:
    """The start's forward speed (m/s): ``initial.speed``, or ω0·R when only ω0 is given."""
    i = req.initial
    if "speed" in i.model_fields_set or "omega0" not in i.model_fields_set:
        return i.speed
    return i.omega0 * req.bicycle.geometry.wheel_radius


def _default_name(req: RunRequest) -> str:
    """A run's name when none is given: what tells it apart in a list of runs."""
    i = req.initial
    start = (f"v0 {_speed(req):g} m/s" if "omega0" not in i.model_fields_set
             else f"ω0 {i.omega0:g} rad/s")
    parts = [req.bicycle.name, req.model, start]
    if i.lean0:
        parts.append(f"lean0 {i.lean0:g} rad")
    rider = req.bicycle.rider
    if rider is not None:
        parts.append(f"rider {req.bicycle.rider_mass_properties().mass:g} kg")
    if req.controller.kind != "none":
        parts.append(req.controller.kind)
    return ", ".join(parts)


def build_controller(spec, model, speed: float):
    """The :class:`robi.control.Controller` a request's controller spec names, for ``model``."""
    from robi.control import make_controller

    return make_controller(spec.kind, model, speed, spec.design_speed, spec.kp, spec.kd,
                           spec.ki, spec.actuator, spec.limits, spec.speed_hold, spec.period,
                           spec.noise, spec.delay, spec.seed)


def _summary(data, wall: float) -> dict:
    a = data.attrs
    t = data["time"]
    lean = data["lean"]
    return {"status": int(a["status"]), "message": a["message"],
            "t_event": None if a["t_event"] != a["t_event"] else float(a["t_event"]),
            "samples": int(len(t)), "t_last": float(t[-1]) if len(t) else 0.0,
            "max_abs_lean": float(abs(lean).max()) if len(t) else 0.0,
            "nfev": int(a.get("nfev", 0)), "wall_s": wall}
