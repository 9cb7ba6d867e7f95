"""The runs: submit, list, poll, cancel, delete, and a run's data, 3D motion and files."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, HTTPException, Query, Request, Response
from fastapi.responses import StreamingResponse

from robi._files import SaveError, write_atomic
from robi.interfaces.web.answers import RunData, RunRow, Scene
from robi.interfaces.web.jobs import QueueFull
from robi.interfaces.web.routes._common import (
    JobsDep,
    RunId,
    ServingDep,
    StoreDep,
    accepts_gzip,
    finite_list,
    json_answer,
    live,
    packed,
    row_of,
    rundata,
    scene_answer,
    subsample,
    until,
)
from robi.interfaces.web.schemas import RunRequest, WebBicycle
from robi.interfaces.web.store import StoreUnavailable

__all__ = ["router"]

router = APIRouter(tags=["runs"])

#: OpenAPI links from a submitted run to what can be asked of it (clients and fuzzers follow)
_RUN_LINKS = {name: {"operationId": op, "parameters": {"run_id": "$response.body#/id"}}
              for name, op in (("status", "getRun"), ("cancel", "cancelRun"),
                               ("delete", "deleteRun"), ("data", "getRunData"),
                               ("scene", "getRunScene"), ("download", "downloadRun"))}


@router.post("/api/runs", status_code=202, operation_id="submitRun",
             responses={202: {"description": "queued", "links": _RUN_LINKS}})
def submit(request: RunRequest, jobs: JobsDep) -> dict:
    """Queue a simulation; poll ``GET /api/runs/{id}`` for progress."""
    try:
        run_id = jobs.submit(request)
    except QueueFull as exc:
        raise HTTPException(429, str(exc)) from None
    except StoreUnavailable as exc:
        raise HTTPException(409, str(exc)) from None
    return {"id": run_id, "status": "queued", "name": jobs.name_of(run_id)}


@router.get("/api/runs", response_model=list[RunRow], response_model_exclude_unset=True)
def runs(response: Response, store: StoreDep, jobs: JobsDep,
         limit: Annotated[int, Query(ge=1, le=500, description="runs per page")] = 500,
         offset: Annotated[int, Query(ge=0, le=10**9, description="runs to skip")] = 0,
         ) -> list[dict]:
    """Stored runs, newest first, a page at a time.

    The ``X-Total-Count`` header says how many there are, and a ``Link`` header with
    ``rel="next"`` gives the next page while there is one.
    """
    out = store.list(limit, offset)
    total = store.count()
    response.headers["X-Total-Count"] = str(total)
    if offset + len(out) < total:
        response.headers["Link"] = (f'</api/runs?limit={limit}&offset={offset + limit}>; '
                                    'rel="next"')
    for row in out:
        live(jobs, row)
    return out


@router.get("/api/health")
async def health(store: StoreDep, jobs: JobsDep) -> dict:
    """Whether new runs can be saved (``problem``, in words) and what the start repaired."""
    # on the event loop (a statvfs and a count): answered even while every thread is busy
    problem = store.disk_problem() or store.problem  # the disk as it is now
    return {"ok": problem is None, "problem": problem,
            "repairs": store.repairs, "runs": store.count(),
            "cached_bytes": jobs.cached_bytes, "compiling": jobs.warming}


@router.get("/api/runs/{run_id}", operation_id="getRun", response_model=RunRow,
            response_model_exclude_unset=True)
async def run(run_id: RunId, store: StoreDep, jobs: JobsDep, serving: ServingDep,
              wait: Annotated[float, Query(ge=0.0, le=2.0)] = 0.0) -> dict:
    """A run's status, progress (0–1), request and summary.

    With ``wait`` (s), answers as soon as the run finishes or after that long (long polling).
    """
    if wait > 0:
        await until(jobs, serving, jobs.when_ended, run_id, wait)
    return live(jobs, row_of(store, run_id))


@router.post("/api/runs/{run_id}/cancel", operation_id="cancelRun")
def cancel(run_id: RunId, store: StoreDep, jobs: JobsDep) -> dict:
    """Stop a queued or running run."""
    row = row_of(store, run_id)
    return {"id": run_id, "cancelling": jobs.cancel(run_id), "status": row["status"]}


@router.delete("/api/runs/{run_id}", operation_id="deleteRun")
def delete(run_id: RunId, store: StoreDep, jobs: JobsDep) -> dict:
    """Remove a finished run and its files."""
    row = row_of(store, run_id)
    if row["status"] in ("queued", "running"):
        raise HTTPException(409, "the run is still going: cancel it first")
    with jobs.file_lock(run_id):  # no file of the run is being written meanwhile
        jobs.forget(run_id)
        try:
            store.delete(run_id)
        except StoreUnavailable as exc:
            raise HTTPException(409, str(exc)) from None
    return {"id": run_id, "deleted": True}


@router.get("/api/runs/{run_id}/data", operation_id="getRunData",
            responses={200: {"model": RunData}})
async def data(run_id: RunId, request: Request, store: StoreDep, jobs: JobsDep,
               serving: ServingDep, max_points: Annotated[int, Query(ge=2, le=100_000)] = 5000,
               encoding: Literal["json", "base64"] = "json",
               wait: Annotated[float, Query(ge=0.0, le=2.0)] = 0.0) -> Response:
    """The run's outputs (every variable, with units), at most ``max_points`` samples.

    ``encoding=json``: ``time`` and each variable's ``values`` as (nested) lists, NaN and
    ±inf as null. ``encoding=base64``: each of them as ``{"dtype": "<f8", "shape": […],
    "base64": …}``, the little-endian float64 array in C order, exactly as computed (NaN
    kept): a third of the bytes and none of the number printing (what the page asks for).

    With ``wait`` (s), a run still going is waited for until its results are computed,
    or that long (long polling; 409 if they are not there by then). They are served then,
    while they are saved: the run's row says "done" once its file is on the disk.
    """
    if wait > 0:
        await until(jobs, serving, jobs.when_computed, run_id, wait)
    return await serving.compute(_data, store, jobs, run_id, max_points, encoding,
                                 encoding == "json" and accepts_gzip(request))


def _data(store, jobs, run_id: str, max_points: int, encoding: str, gzip: bool) -> Response:
    run = rundata(store, jobs, run_id)
    n = run.sizes["time"]
    idx = subsample(n, max_points)
    pack = packed if encoding == "base64" else finite_list
    variables = {}
    for name, (dims, values, attrs) in run.variables.items():
        variables[name] = {"dims": list(dims), "units": attrs.get("units", ""),
                           "long_name": attrs.get("long_name", name),
                           "values": pack(np.asarray(values)[idx])}
    labels = {k: [str(v) for v in values] for k, (_, values, _) in run.coords.items()
              if k != "time"}
    attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in run.attrs.items()
             if k != "bicycle_toml"}
    attrs = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in attrs.items()}
    return json_answer({"id": run_id, "time": pack(run["time"][idx]), "labels": labels,
                        "variables": variables, "attrs": attrs, "samples": n}, gzip)


@router.get("/api/runs/{run_id}/scene", operation_id="getRunScene",
            responses={200: {"model": Scene}})
async def scene(run_id: RunId, request: Request, store: StoreDep, jobs: JobsDep,
                serving: ServingDep,
                max_frames: Annotated[int, Query(ge=2, le=20_000)] = 2000) -> Response:
    """The bicycle's parts (design frame at rest) and, per frame, each link's 4×4 motion."""
    return await serving.compute(_scene, store, jobs, run_id, max_frames, accepts_gzip(request))


def _scene(store, jobs, run_id: str, max_frames: int, gzip: bool) -> Response:
    row = row_of(store, run_id)
    bike = WebBicycle.model_validate(row["request"]["bicycle"])
    ds = rundata(store, jobs, run_id)
    return json_answer(scene_answer(bike, str(ds.attrs.get("model", "")), ds, max_frames), gzip)


@router.get("/api/runs/{run_id}/download/{fmt}", operation_id="downloadRun")
def download(run_id: RunId, fmt: Literal["nc", "csv", "png"], store: StoreDep, jobs: JobsDep):
    """The run as NetCDF, CSV or a PNG figure."""
    row = row_of(store, run_id)
    path = store.path(run_id)
    stem = _safe_name(row["name"]) or run_id
    out = path.with_suffix(f".{fmt}")
    scratch = None
    if store.read_only and fmt != "nc" and not out.exists():
        # a read-only server writes nothing in the folder: the file is made aside, served,
        # and gone when the answer has been read
        import tempfile

        scratch = tempfile.TemporaryDirectory(prefix="robi-download-")
        out = Path(scratch.name) / out.name
    # under the run's lock: its results are written (before "done") and deleted under it,
    # so a download sees the run whole or not at all, and leaves no file behind a delete
    with jobs.file_lock(run_id):
        if store.get(run_id) is None:
            raise HTTPException(404, f"no run {run_id}")
        if not path.exists():
            raise HTTPException(404, f"run {run_id} has no results ({row['status']})")
        ds = None if fmt == "nc" or out.exists() else rundata(store, jobs, run_id)
        try:
            if ds is not None and fmt == "csv":
                ds.to_csv(out)
            elif ds is not None:
                # drawn by the helper process where it can (in two processes, off this
                # one's GIL), else here
                png = None if jobs.drawer is None else jobs.drawer.png(ds, row["name"])
                if png is not None:
                    write_atomic(out, png)
                else:
                    from robi.viz import plots

                    plots.plot_model_run(ds, out, title=row["name"])
        except SaveError as exc:
            raise HTTPException(409, f"the {fmt.upper()} file could not be made: "
                                f"{exc.reason}") from None
        handle = out.open("rb")  # open now: a delete after this leaves the stream whole
    if scratch is not None:
        scratch.cleanup()  # the open handle keeps the bytes until it is read
    media = {"nc": "application/x-netcdf", "csv": "text/csv", "png": "image/png"}[fmt]
    size = os.fstat(handle.fileno()).st_size
    return StreamingResponse(_stream(handle), media_type=media, headers={
        "Content-Disposition": _attachment(f"{stem}.{fmt}"), "Content-Length": str(size)})


def _safe_name(name: str) -> str:
    """A run's name as a file name: letters, digits, '-', '_' and '.', at most 80."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:80].strip("._")


def _attachment(filename: str) -> str:
    """A Content-Disposition for a download (RFC 6266: an ASCII name and the UTF-8 one)."""
    from urllib.parse import quote

    ascii_name = filename.encode("ascii", "replace").decode().replace("?", "_")
    return f"attachment; filename=\"{ascii_name}\"; filename*=UTF-8''{quote(filename)}"


def _stream(handle, size: int = 1 << 16) -> Iterator[bytes]:
    """Read an open file in pieces, then close it."""
    with handle:
        while chunk := handle.read(size):
            yield chunk
