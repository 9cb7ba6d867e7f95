"""Optimisations as jobs: queued, solved one at a time on a thread, watched, cancellable.

An optimal manoeuvre takes seconds (IPOPT's iterations); a request queues it and answers at
once, and the page polls it: the iteration, the cost and the constraint violation so far, then
the result. Nothing is saved to the disk (an optimum is recomputed in seconds); the few most
recent are kept in memory.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

__all__ = ["Optimisations", "TooMany"]


class TooMany(RuntimeError):
    """Too many optimisations queued."""


@dataclass
class _Job:
    id: str
    status: str = "queued"  # running, done, failed, cancelled
    iteration: int = 0
    cost: float | None = None
    violation: float | None = None
    history: list = field(default_factory=list)
    message: str = ""
    result: dict | None = None
    cancel: bool = False
    started: float = 0.0


class Optimisations:
    """At most ``queued`` waiting or running, one solved at a time; ``keep`` remembered.

    ``work(progress)`` does one optimisation: it calls ``progress(iteration, cost, violation)``
    each iteration (False back: stop) and returns the result (a dict) or raises ValueError
    (said as the job's message).
    """

    HISTORY = 2000  # iterations remembered per job

    def __init__(self, queued: int = 4, keep: int = 16) -> None:
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="robi-optimal")
        self._jobs: OrderedDict[str, _Job] = OrderedDict()
        self._lock = threading.Lock()
        self.queued, self.keep = queued, keep

    def submit(self, work: Callable) -> str:
        """Queue ``work``; its id. TooMany where ``queued`` are waiting or running."""
        with self._lock:
            busy = sum(j.status in ("queued", "running") for j in self._jobs.values())
            if busy >= self.queued:
                raise TooMany(f"{busy} optimisations are queued or running; allowed: at most "
                              f"{self.queued}; try again when one has ended")
            job = _Job(secrets.token_hex(8))
            self._jobs[job.id] = job
            while len(self._jobs) > self.keep:  # the oldest ended ones are forgotten
                old = next((k for k, j in self._jobs.items()
                            if j.status not in ("queued", "running")), None)
                if old is None:
                    break
                del self._jobs[old]
        self._pool.submit(self._run, job, work)
        return job.id

    def _run(self, job: _Job, work: Callable) -> None:
        if job.cancel:
            job.status, job.message = "cancelled", "cancelled before it started"
            return
        job.status, job.started = "running", time.monotonic()

        def progress(iteration: int, cost: float, violation: float) -> bool:
            job.iteration, job.cost, job.violation = iteration, cost, violation
            if len(job.history) < self.HISTORY:
                job.history.append((iteration, cost, violation))
            return not job.cancel

        try:
            job.result = work(progress)
        except (ValueError, ImportError) as exc:  # said in words: the field and the value
            job.status, job.message = "failed", str(exc)[:2000]
            return
        except Exception as exc:  # noqa: BLE001 - a job's failure is its answer, not a crash
            job.status, job.message = "failed", f"the optimisation failed: {type(exc).__name__}"
            return
        if job.cancel:
            job.status, job.message = "cancelled", "cancelled: the result so far is kept"
        else:
            job.status = "done"
            job.message = str(job.result.get("message", "")) if job.result else ""

    def get(self, job_id: str) -> _Job | None:
        """The job, or None where there is none (or it was forgotten)."""
        return self._jobs.get(job_id)

    def cancel(self, job_id: str) -> bool:
        """Ask the job to stop at its next iteration; False where there is none."""
        job = self._jobs.get(job_id)
        if job is None:
            return False
        job.cancel = True
        return True

    def stop_all(self) -> None:
        """Cancel every job (at the server's end)."""
        for job in list(self._jobs.values()):
            job.cancel = True
        self._pool.shutdown(wait=False, cancel_futures=True)
