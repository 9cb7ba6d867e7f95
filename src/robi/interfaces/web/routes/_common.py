"""What the routers share: the app's state as dependencies, and the answers' helpers.

Every route asks FastAPI for what it uses (``store: StoreDep``, ``jobs: JobsDep``,
``busy: BusyDep``), which :func:`robi.interfaces.web.app.create_app` keeps in ``app.state``; a
router holds no state of its own.
"""

from __future__ import annotations

import asyncio
import base64
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated

import numpy as np
from fastapi import Depends, HTTPException, Request, Response
from fastapi import Path as PathParam

from robi.interfaces.web.jobs import Jobs
from robi.interfaces.web.store import RunStore

__all__ = ["Busy", "BusyDep", "JobsDep", "RunId", "Serving", "ServingDep", "StoreDep",
           "accepts_gzip", "finite_list", "json_answer", "live", "packed", "row_of", "rundata",
           "scene_answer", "subsample", "unprocessable", "until"]

RunId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$", description="run id")]


class Busy:
    """At most ``n`` expensive requests at once; past that, 429 at once (nothing queues)."""

    def __init__(self, n: int) -> None:
        self.n, self._sem = n, threading.BoundedSemaphore(n)

    @contextmanager
    def slot(self, what: str) -> Iterator[None]:
        """Hold one of the ``n`` places while ``what`` is computed, or answer 429."""
        if not self._sem.acquire(blocking=False):
            raise HTTPException(429, f"{self.n} analyses are running; allowed: at most {self.n} "
                                f"at once ({what}); try again shortly",
                                headers={"Retry-After": "1"})
        try:
            yield
        finally:
            self._sem.release()


class Serving:
    """What long polls and large answers may hold, so the quick routes never wait behind them.

    A run's data or 3D motion is made on a worker thread, at most ``heavy`` at once (the
    others wait on the event loop, holding no thread): the health, list and status routes
    always find a free thread. At most ``waiters`` long polls wait at once; past that a poll
    is answered at once, as if it had not asked to wait (its client simply asks again).
    """

    def __init__(self, heavy: int, waiters: int) -> None:
        self.heavy, self.waiters = heavy, waiters
        self._heavy = asyncio.Semaphore(heavy)
        self.waiting = 0  # long polls waiting now (changed on the event loop only)

    async def compute(self, fn, *args):
        """Return ``fn(*args)``, computed on a worker thread once one of ``heavy`` is free."""
        from starlette.concurrency import run_in_threadpool

        async with self._heavy:
            return await run_in_threadpool(fn, *args)


async def _store(request: Request) -> RunStore:
    return request.app.state.store


async def _jobs(request: Request) -> Jobs:
    return request.app.state.jobs


async def _busy(request: Request) -> Busy:
    return request.app.state.busy


async def _serving(request: Request) -> Serving:
    return request.app.state.serving


# async: FastAPI runs a plain function dependency on a worker thread, so every route needed a
# free thread before it began (the health route too, behind long polls)
#: the app's run store, its simulation jobs and its limit on analyses at once
StoreDep = Annotated[RunStore, Depends(_store)]
JobsDep = Annotated[Jobs, Depends(_jobs)]
BusyDep = Annotated[Busy, Depends(_busy)]
#: the bounds on long polls and large answers
ServingDep = Annotated[Serving, Depends(_serving)]


def json_answer(content: dict, gzip: bool = False) -> Response:
    """A large answer of plain lists, numbers and text, serialised by :mod:`json` directly.

    FastAPI's ``jsonable_encoder`` walks every element in Python first: 100-130 ms for a
    run's data or its 3D motion, where ``json.dumps`` takes a fifth of that. With ``gzip``
    (the client accepts it) compressed here, on the caller's worker thread: the app's gzip
    middleware would compress it on the event loop, where every other request waits.
    """
    body = json.dumps(content, separators=(",", ":"), allow_nan=False).encode()
    if gzip and len(body) >= 1024:
        import zlib

        packer = zlib.compressobj(6, zlib.DEFLATED, 31)  # wbits 31: the gzip format
        return Response(packer.compress(body) + packer.flush(), media_type="application/json",
                        headers={"Content-Encoding": "gzip", "Vary": "Accept-Encoding"})
    return Response(body, media_type="application/json")


def accepts_gzip(request: Request) -> bool:
    """Whether the request's ``Accept-Encoding`` names gzip."""
    return "gzip" in request.headers.get("accept-encoding", "").lower()


def packed(a: np.ndarray) -> dict:
    """An array as little-endian float64 bytes in base64, with its shape (``encoding=base64``)."""
    a = np.ascontiguousarray(a, dtype="<f8")
    return {"dtype": "<f8", "shape": list(a.shape), "base64": base64.b64encode(a).decode()}


def finite_list(a: np.ndarray) -> list:
    """JSON-safe nested list: NaN and ±inf become null."""
    a = np.asarray(a, dtype=float)
    if np.all(np.isfinite(a)):
        return a.tolist()
    obj = a.astype(object)
    obj[~np.isfinite(a)] = None
    return obj.tolist()


def subsample(n: int, m: int) -> np.ndarray:
    """At most ``m`` indices of ``n`` samples, evenly spread, the first and last kept."""
    if n <= m:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, m)).astype(int))


def scene_answer(bicycle, model: str, run, max_frames: int) -> dict:
    """A run's 3D motion as the page takes it (OpenAPI: Scene), at most ``max_frames`` frames.

    The bicycle's parts (design frame at rest), its ties (a leaning rider's arms) and, per
    frame, each body's 4×4 motion (m).
    """
    from robi.viz.scene import run_scene, scene_ties

    idx = subsample(len(run.time), max_frames)
    parts, motions = run_scene(bicycle, run, idx)
    return {"time": np.asarray(run.time)[idx].tolist(), "parts": parts,
            "ties": scene_ties(bicycle, model),
            "motions": np.round(motions.reshape(len(idx), motions.shape[1], 16), 7).tolist()}


def unprocessable(loc: list, msg: str) -> HTTPException:
    """A 422 naming the field at ``loc``, as the request validation words it."""
    return HTTPException(422, [{"loc": loc, "msg": msg, "type": "value_error"}])


def row_of(store: RunStore, run_id: str) -> dict:
    """The run's row, or 404."""
    row = store.get(run_id)
    if row is None:
        raise HTTPException(404, f"no run {run_id}")
    return row


def live(jobs: Jobs, row: dict) -> dict:
    """The row with what the jobs know and the index does not yet (progress, a full disk)."""
    unsaved = jobs.unsaved.get(row["id"])
    if unsaved is not None:  # the outcome the index could not be told (a full disk)
        row.update(unsaved)
    now = jobs.progress(row["id"])
    if now is not None:
        row["status"], row["progress"] = now
    return row


def rundata(store: RunStore, jobs: Jobs, run_id: str):
    """The run's results: in memory if just computed, else read from its file (409 if none)."""
    from robi.integrate.result import DamagedFile, read_netcdf

    # in memory (a run just computed, its file perhaps still being written): the row read
    # after it, so a run deleted meanwhile (row, then memory, under the lock) is not served
    cached = jobs.results.get(run_id)
    if cached is not None and store.get(run_id) is not None:
        return cached
    with jobs.file_lock(run_id):  # a delete removes the file and the row under it
        row = row_of(store, run_id)  # first: a deleted run is not served from memory
        cached = jobs.results.get(run_id)
        if cached is not None:
            return cached
        try:
            run = read_netcdf(store.path(run_id))
        except FileNotFoundError:
            raise HTTPException(409, f"run {run_id} has no results yet "
                                f"({row['status']})") from None
        except DamagedFile as exc:
            raise HTTPException(409, f"run {run_id}'s results cannot be read, so they are "
                                f"not served: {exc}") from None
        jobs.remember(run_id, run)
        return run


async def until(jobs: Jobs, serving: Serving, when, run_id: str, wait: float) -> None:
    """Wait until ``when(run_id, wake)`` calls back (a run's end or results), or ``wait`` s.

    Woken by the event itself (not polled): the answer follows it within a millisecond. With
    :attr:`Serving.waiters` polls waiting already, no wait (the answer is given now).
    """
    if serving.waiting >= serving.waiters:
        return
    loop = asyncio.get_running_loop()
    happened = loop.create_future()

    def wake() -> None:
        try:
            loop.call_soon_threadsafe(lambda: happened.done() or happened.set_result(None))
        except RuntimeError:  # the server stopped meanwhile: nobody waits any more
            pass

    if when(run_id, wake):
        serving.waiting += 1
        try:
            await asyncio.wait_for(happened, wait)
        except TimeoutError:
            pass
        finally:
            serving.waiting -= 1
            jobs.forget_waiter(run_id, wake)
