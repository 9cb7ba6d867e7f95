"""Simulations off the event loop: a thread pool, progress, cancellation and a wall-time limit.

The compiled integrator releases the GIL (numba ``nogil``), so runs on the pool's threads go on
in parallel while the server keeps answering. Each run reports the simulated time it has reached
(:func:`robi.simulate`'s ``progress``), can be cancelled between pieces, and is stopped once it
has run longer than the wall-time limit.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
import uuid
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from robi._files import SaveError
from robi.interfaces.web.schemas import LIMITS, RunRequest
from robi.interfaces.web.store import META_ATTR, RunStore, StoreUnavailable, row_attr

__all__ = ["Jobs", "QueueFull", "run_failure_words"]

log = logging.getLogger("robi.web")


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
    # when its integration began (its first progress): the wall-time limit counts from here,
    # so the compilation of a first run (or a design) never counts against it
    clock: float | None = None
    created: float = 0.0
    name: str = ""
    # called once the run has ended and its row says so (the long polls waiting on it)
    waiters: list = field(default_factory=list)
    # its results are in memory (served before the file is saved), and who waits for them
    computed: bool = False
    result_waiters: list = field(default_factory=list)


class Jobs:
    """Runs submitted to the web app."""

    def __init__(self, store: RunStore, workers: int | None = None) -> None:
        self.store = store
        self.pool = ThreadPoolExecutor(max_workers=workers or max(2, os.cpu_count() or 2),
                                       thread_name_prefix="robi-run")
        self.active: dict[str, _Job] = {}
        self.results: OrderedDict[str, object] = OrderedDict()  # recent runs (robi.Run)
        self._cached_bytes = 0
        self._sizes: dict[str, int] = {}  # each remembered run's bytes, as counted in
        # a run's final status when the index could not be written (a full disk)
        self.unsaved: dict[str, dict] = {}
        self._file_locks: dict[str, threading.RLock] = {}
        self._lock = threading.Lock()
        self.drawer = None  # the PNG figures' helper process, once warm_up has started it
        #: what warm_up compiles now, {done, total, what}, or None (nothing being compiled)
        self.warming: dict | None = None

    def file_lock(self, run_id: str) -> threading.RLock:
        """Give the lock held while a run's files are written, read or deleted (reentrant)."""
        with self._lock:
            return self._file_locks.setdefault(run_id, threading.RLock())

    def remember(self, run_id: str, data, keep: int | None = None,
                 max_bytes: int | None = None) -> None:
        """Keep a run's results in memory, the most recent first.

        At most ``keep`` runs and ``max_bytes`` bytes (:data:`LIMITS`' ``cache_runs`` and
        ``cache_bytes``); a run larger than that is read from its file each time.
        """
        keep = LIMITS["cache_runs"] if keep is None else keep
        max_bytes = LIMITS["cache_bytes"] if max_bytes is None else max_bytes
        size = _nbytes(data)
        with self._lock:
            if run_id in self.results:
                self.results.pop(run_id)
                self._cached_bytes -= self._sizes.pop(run_id, 0)
            if size > max_bytes:  # too big to keep: read from its file each time
                return
            self.results[run_id] = data
            # the size counted in is the one counted out: a run's costly outputs are
            # computed on first read, after it is remembered, and grow what it holds
            self._sizes[run_id] = size
            self._cached_bytes += size
            while len(self.results) > keep or self._cached_bytes > max_bytes:
                old, _ = self.results.popitem(last=False)
                self._cached_bytes -= self._sizes.pop(old, 0)

    @property
    def cached_bytes(self) -> int:
        """Bytes of results held in memory."""
        return self._cached_bytes

    def forget(self, run_id: str) -> None:
        """Drop a run from memory (it was deleted)."""
        with self._lock:
            self.results.pop(run_id, None)
            self._cached_bytes -= self._sizes.pop(run_id, 0)
            self.unsaved.pop(run_id, None)

    def submit(self, request: RunRequest) -> str:
        """Queue a run; its id.

        Raises :class:`QueueFull` beyond the queue limit, and
        :class:`~robi.interfaces.web.store.StoreUnavailable` where the disk is too full to
        save it.
        """
        full = self.store.disk_problem()
        if full:
            raise StoreUnavailable(full)
        with self._lock:
            if len(self.active) >= LIMITS["queued_runs"]:
                raise QueueFull(f"{len(self.active)} runs are queued or running; allowed: at "
                                f"most {LIMITS['queued_runs']}")
            run_id = uuid.uuid4().hex[:16]
            job = _Job(run_id, request)
            self.active[run_id] = job
        job.name = request.name or _default_name(request)
        try:
            job.created = self.store.add(run_id, job.name, request.model,
                                         request.model_dump(mode="json"))
        except BaseException:
            self._release(job)
            raise
        self.pool.submit(self._run, job)
        return run_id

    def name_of(self, run_id: str) -> str | None:
        """Give a run's name (the one given, or made from its request), None if unknown."""
        job = self.active.get(run_id)
        if job is not None:
            return job.name
        row = self.store.get(run_id)
        return None if row is None else row["name"]

    def warm_up(self) -> None:
        """Start the figure helper and load the compiled code and matplotlib on a pool thread.

        The helper (:class:`robi.viz.drawer.Drawer`, :attr:`drawer`) draws the PNG downloads
        in a process of its own; matplotlib is loaded here too, for the side drawing and for
        a figure the helper cannot draw.
        """
        from robi.viz.drawer import Drawer

        self.drawer = Drawer()
        self.drawer.start()

        def said(done: int, total: int, what: str) -> None:
            self.warming = {"done": done, "total": total, "what": what}

        def warm() -> None:
            from robi._cache import is_filled
            from robi.study.warm import warm as compile_all

            try:  # said only when it compiles (a filled cache loads in a fraction of a second)
                compile_all(None if is_filled() else said)
            except Exception:  # noqa: BLE001 - a run compiles what it needs itself
                log.exception("compiling ahead failed; each run compiles what it needs")
            finally:
                self.warming = None
            from robi.viz import plots  # noqa: F401 - matplotlib, for the drawings

        self.pool.submit(warm)

    def progress(self, run_id: str) -> tuple[str, float] | None:
        """(status, fraction done) of an active run, or None."""
        job = self.active.get(run_id)
        return None if job is None else (job.status, job.progress)

    def when_ended(self, run_id: str, callback) -> bool:
        """Call ``callback()`` (from a pool thread) once an active run has ended.

        False, and no call, if the run is not active: it has ended already or never was.
        """
        with self._lock:
            job = self.active.get(run_id)
            if job is None or job.status not in ("queued", "running"):
                return False
            job.waiters.append(callback)
            return True

    def forget_waiter(self, run_id: str, callback) -> None:
        """Drop a callback given to :meth:`when_ended` or :meth:`when_computed`."""
        with self._lock:
            job = self.active.get(run_id)
            for waiters in () if job is None else (job.waiters, job.result_waiters):
                if callback in waiters:
                    waiters.remove(callback)

    def when_computed(self, run_id: str, callback) -> bool:
        """Call ``callback()`` (from a pool thread) once an active run's results are in memory.

        That is before they are saved (the row says "done" after that). False, and no call, if
        the run is not active or its results are in memory already. A run that ends without
        results calls it too, when it ends.
        """
        with self._lock:
            job = self.active.get(run_id)
            if job is None or job.computed or job.status not in ("queued", "running"):
                return False
            job.result_waiters.append(callback)
            return True

    def _computed(self, job: _Job) -> None:
        with self._lock:
            job.computed = True
            waiters, job.result_waiters = job.result_waiters, []
        for wake in waiters:
            wake()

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
        if self.drawer is not None:  # started again by the next figure asked for
            self.drawer.close()

    # ------------------------------------------------------------------ the work ---------
    def _run(self, job: _Job) -> None:
        job.status, job.started = "running", time.perf_counter()
        try:
            self.store.update(job.id, status="running")
        except StoreUnavailable as exc:
            self._finish(job, "failed", f"The run could not start: {exc}.", {})
            return
        req = job.request
        if job.cancel.is_set():
            self._finish(job, "cancelled", "Cancelled before it started.", {})
            return

        def progress(t: float) -> bool:
            now = time.perf_counter()
            if job.clock is None:
                job.clock = now
            job.progress = t / req.solver.t_end
            if now - job.clock > LIMITS["run_wall_s"]:
                job.cancel.set()
            return not job.cancel.is_set()

        try:
            data = self._simulate(req, progress)
            wall = time.perf_counter() - job.started
            status = data.attrs["status"]
            ran = time.perf_counter() - (job.clock or job.started)  # integrating, not compiling
            timed_out = status == -2 and ran > LIMITS["run_wall_s"]
            message = (f"Stopped: ran longer than the {LIMITS['run_wall_s']:g} s wall-time "
                       "limit." if timed_out else data.attrs["message"])
            summary = _summary(data, wall)
            state = "cancelled" if status == -2 else "done"
            progress_done = 1.0 if state == "done" else job.progress
            # the file keeps its row, so the index can be rebuilt from the files
            data.attrs[META_ATTR] = row_attr({
                "id": job.id, "created": job.created, "name": job.name, "model": req.model,
                "status": state, "message": message, "progress": progress_done,
                "request": req.model_dump(mode="json"), "summary": summary})
            # served from memory at once (the page plots them while the file is written)
            self.remember(job.id, data)
            self._computed(job)
            # the file first (atomically, fsync-ed), then the row: a run shown done has its
            # results on the disk, whenever the server is stopped
            with self.file_lock(job.id):
                data.to_netcdf(self.store.path(job.id))
                self._finish(job, state, message, summary, release=False)
            self._release(job)
        except Exception as exc:  # noqa: BLE001 - any failure is reported on the run
            self.forget(job.id)  # results not saved are not served either
            self._finish(job, "failed", run_failure_words(exc), {})

    @staticmethod
    def _simulate(req: RunRequest, progress):
        """Run what a request asks for, on the model it names (:func:`robi.models.model_of`).

        With a controller its torque inputs are disturbances.
        """
        from robi.models import model_of
        from robi.simulation import simulate

        s, i = req.solver, req.initial
        model = model_of(req.bicycle, req.model)
        if s.steer_limit is not None:  # validated: the model has one
            model.steer_limit = s.steer_limit
        speed = _speed(req)
        controller = (build_controller(req.controller, model, speed)
                      if req.controller.kind != "none" else None)
        start = {"rider_lean": i.rider_lean0} if "rider_lean" in model.state else None
        data = simulate(model, s.t_end, speed, i.lean0, i.steer0, i.lean_rate0, i.steer_rate0,
                        torques=req.torques.as_inputs(model.actuators), controller=controller,
                        method=s.method, rtol=s.rtol, atol=s.atol, fall_angle=s.fall_angle,
                        output_dt=s.output_dt, max_steps=LIMITS["max_steps"], progress=progress,
                        start=start)
        data.attrs["bicycle_toml"] = req.bicycle.to_toml()  # every model's file names its bicycle
        data.attrs["bicycle_name"] = req.bicycle.name
        data.attrs.setdefault("omega0", i.omega0)
        return data

    def _finish(self, job: _Job, status: str, message: str, summary: dict,
                release: bool = True) -> None:
        progress = 1.0 if status == "done" else job.progress
        fields = {"status": status, "message": message, "progress": progress,
                  "summary": summary}
        try:
            self.store.update(job.id, **fields)
        except StoreUnavailable as exc:
            # the index cannot be written: the outcome is kept in memory (and in the results
            # file, if there is one, from which the next start indexes it)
            fields["message"] = f"{message} (not saved in the run index: {exc})"
            with self._lock:
                self.unsaved[job.id] = fields
        with self._lock:
            # only now does the run look ended: a status read before this said "running"
            # (before: "done" with the row's summary and message still unwritten)
            job.status, job.progress = status, progress
            waiters, job.waiters = job.waiters, []
            waiters += job.result_waiters  # a run that ended without results: they answer too
            job.result_waiters = []
        for wake in waiters:  # the row says how it ended: the long polls may answer now
            wake()
        if release:
            self._release(job)

    def _release(self, job: _Job) -> None:
        with self._lock:
            self.active.pop(job.id, None)


def run_failure_words(exc: BaseException) -> str:
    """Say in words why a run failed: our own messages as they are, anything else in general.

    No exception class names and no server paths reach the user; the server's log has them.
    """
    from robi.bicycle import BicycleError
    from robi.inputs import InputError
    from robi.integrate.checks import SimulationError

    if isinstance(exc, SaveError):
        return f"The results could not be saved: {exc.reason}."
    if isinstance(exc, SimulationError | InputError | BicycleError):
        return f"The run could not be done: {exc}"
    if isinstance(exc, MemoryError):
        return "The run needed more memory than the server has."
    log.error("run failed", exc_info=exc)
    return "The run failed unexpectedly; the server's log has the details."


def _nbytes(data) -> int:
    size = getattr(data, "nbytes", None)
    return int(size) if size is not None else 0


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
    if i.lean0:  # in degrees, as the page shows angles
        parts.append(f"lean0 {math.degrees(i.lean0):.4g}°")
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
                           spec.noise, spec.delay, spec.seed, actuators=spec.actuators)


def _summary(data, wall: float) -> dict:
    a = data.attrs
    t = data["time"]
    lean = data["lean"]
    return {"status": int(a["status"]), "message": a["message"],
            "t_event": None if a["t_event"] != a["t_event"] else float(a["t_event"]),
            "samples": int(len(t)), "t_last": float(t[-1]) if len(t) else 0.0,
            "max_abs_lean": float(abs(lean).max()) if len(t) else 0.0,
            "nfev": int(a.get("nfev", 0)), "wall_s": wall}
