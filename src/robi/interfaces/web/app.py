"""The web app: a FastAPI JSON API and the built front end at ``/``.

OpenAPI at ``/openapi.json``, docs at ``/docs``.

Every bad request is answered 422 with the field's location and message; a request body over
the size limit 413 (announced or chunked); a full run queue, or too many analyses at once, 429;
a request whose ``Host`` is not allowed (DNS rebinding against a loopback server) 400; a run
whose results file is damaged, or a full disk, 409. Nothing the server holds is answered 5xx.
Simulations run on a thread pool (:mod:`robi.interfaces.web.jobs`); runs persist in the data
folder (:mod:`robi.interfaces.web.store`).
"""

from __future__ import annotations

import asyncio
import base64
import functools
import json
import math
import os
import threading
from collections.abc import Iterator, Sequence
from contextlib import asynccontextmanager, contextmanager
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from fastapi import FastAPI, HTTPException, Query, Request
from fastapi import Path as PathParam
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from robi._files import SaveError, write_atomic
from robi.bicycle.description import bicycle_json_schema
from robi.interfaces.web.jobs import Jobs, QueueFull
from robi.interfaces.web.schemas import (
    LIMITS,
    BicycleBody,
    DesignRequest,
    RunRequest,
    StabilityRequest,
    TomlBody,
    WebBicycle,
)
from robi.interfaces.web.store import RunStore, StoreUnavailable

__all__ = ["LOOPBACK_HOSTS", "STATIC", "create_app"]

#: the names a loopback server answers to (any port); others are refused (DNS rebinding)
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")

STATIC = Path(__file__).with_name("static")
RunId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$", description="run id")]
#: OpenAPI links from a submitted run to what can be asked of it (clients and fuzzers follow)
_RUN_LINKS = {name: {"operationId": op, "parameters": {"run_id": "$response.body#/id"}}
              for name, op in (("status", "getRun"), ("cancel", "cancelRun"),
                               ("delete", "deleteRun"), ("data", "getRunData"),
                               ("scene", "getRunScene"), ("download", "downloadRun"))}


class _BodyLimit:
    """ASGI middleware: refuse request bodies over ``limit`` bytes (413).

    Whether or not they announce their length: a body sent in chunks is read (up to the limit)
    before the app sees it, so going past the limit is a 413, not an error inside the app.
    """

    def __init__(self, app, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", []):
            if name == b"content-length" and value.isdigit() and int(value) > self.limit:
                return await _json_error(send, 413, "request body too large; allowed: at most "
                                         f"{self.limit} bytes")
        if scope.get("method") not in ("POST", "PUT", "PATCH"):
            return await self.app(scope, receive, send)
        chunks, seen = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away
                return None
            chunk = message.get("body", b"")
            seen += len(chunk)
            if seen > self.limit:
                return await _json_error(send, 413, "request body too large; allowed: at most "
                                         f"{self.limit} bytes")
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body, replayed = b"".join(chunks), False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)


class _HostAllowList:
    """ASGI middleware: answer only requests whose ``Host`` is one of ``hosts`` (any port).

    A loopback server is safe from other machines but not from a web page that rebinds its
    own name to 127.0.0.1; such a page's requests carry its name as ``Host`` and are refused.
    """

    def __init__(self, app, hosts: Sequence[str]) -> None:
        self.app = app
        self.hosts = {h.lower().strip("[]") for h in hosts}

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket") or "*" in self.hosts:
            return await self.app(scope, receive, send)
        host = ""
        for name, value in scope.get("headers", []):
            if name == b"host":
                host = value.decode("latin-1")
                break
        name = _host_name(host)
        if name in self.hosts:
            return await self.app(scope, receive, send)
        if scope["type"] != "http":
            return await send({"type": "websocket.close", "code": 1008})
        shown = repr(host[:100])
        return await _json_error(send, 400, f"Host {shown} is not allowed; allowed: "
                                 f"{', '.join(sorted(self.hosts))} (robi serve --allow-host "
                                 "adds names)")


def _host_name(host: str) -> str:
    """The name in a Host header, without its port ("[::1]:8000" → "::1")."""
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:].split("]", 1)[0]
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


async def _json_error(send, status: int, detail: str) -> None:
    import json

    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class _Busy:
    """At most ``n`` expensive requests at once; past that, 429 at once (nothing queues)."""

    def __init__(self, n: int) -> None:
        self.n, self._sem = n, threading.BoundedSemaphore(n)

    @contextmanager
    def slot(self, what: str) -> Iterator[None]:
        if not self._sem.acquire(blocking=False):
            raise HTTPException(429, f"{self.n} analyses are running; allowed: at most {self.n} "
                                f"at once ({what}); try again shortly",
                                headers={"Retry-After": "1"})
        try:
            yield
        finally:
            self._sem.release()


class _FrontEnd(StaticFiles):
    """The built front end: its scripts kept by the browser, the page itself asked for anew.

    Vite names each file under ``assets/`` by a hash of its content, so a file of that name
    never changes: a reload of the page takes them from the browser's cache without asking.
    """

    def file_response(self, full_path, stat_result, scope, status_code: int = 200) -> Response:
        response = super().file_response(full_path, stat_result, scope, status_code)
        immutable = Path(full_path).parent.name == "assets"
        response.headers["Cache-Control"] = ("public, max-age=31536000, immutable" if immutable
                                             else "no-cache")
        return response


class _Compress(GZipMiddleware):
    """gzip, except for a run's packed data (``encoding=base64``).

    Packed float64 shrinks by only 40 % for 20-30 ms of the server's time, a loss on any link
    faster than about 50 Mbit/s (and on loopback, where the page usually is). Level 6, zlib's
    own default, rather than 9: the page's scripts come out 0.2 % larger (548 kB against
    547 kB) in 86 ms instead of 110 ms.
    """

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "http" and b"encoding=base64" in scope.get("query_string", b""):
            await self.app(scope, receive, send)
        else:
            await super().__call__(scope, receive, send)


def _json(content: dict) -> Response:
    """A large answer of plain lists, numbers and text, serialised by :mod:`json` directly.

    FastAPI's ``jsonable_encoder`` walks every element in Python first: 100-130 ms for a
    run's data or its 3D motion, where ``json.dumps`` takes a fifth of that.
    """
    body = json.dumps(content, separators=(",", ":"), allow_nan=False)
    return Response(body, media_type="application/json")


def _packed(a: np.ndarray) -> dict:
    """An array as little-endian float64 bytes in base64, with its shape (``encoding=base64``)."""
    a = np.ascontiguousarray(a, dtype="<f8")
    return {"dtype": "<f8", "shape": list(a.shape), "base64": base64.b64encode(a).decode()}


def _finite_list(a: np.ndarray) -> list:
    """JSON-safe nested list: NaN and ±inf become null."""
    a = np.asarray(a, dtype=float)
    if np.all(np.isfinite(a)):
        return a.tolist()
    obj = a.astype(object)
    obj[~np.isfinite(a)] = None
    return obj.tolist()


def _bicycle_summary(bike) -> dict:
    from robi.bicycle.geometry import dh_frames_at_rest
    from robi.viz.scene import scene_parts, scene_ties

    frames = dh_frames_at_rest(bike.geometry)
    links = []
    for i, (name, link) in enumerate(zip(("rear_part", "front_part", "front_wheel"), bike.links,
                                         strict=True)):
        props = link.mass_properties()
        origin, axes = frames[i]
        links.append({"name": name, "mass": props.mass, "com": props.com.tolist(),
                      "com_design": (origin + axes @ props.com).tolist(),
                      "inertia": props.inertia.tolist()})
    parts = [{"name": p.name, "link": p.link, "mass": p.properties.mass,
              "material": p.body.material.name if p.body.material else ""}
             for p in bike.parts()]
    rider = bike.rider_mass_properties()
    return {"name": bike.name, "links": links, "parts": parts,
            "total_mass": sum(link["mass"] for link in links),
            "rider_mass": None if rider is None else rider.mass,
            "scene": scene_parts(bike), "ties": scene_ties(bike),
            "units": {"mass": "kg", "com": "m (own DH frame)", "com_design": "m (design frame: "
                      "x forward, y left, z up)", "inertia": "kg m² about the COM, DH-frame axes"}}


def create_app(data_dir: str | Path, workers: int | None = None, warm_up: bool = False,
               allowed_hosts: Sequence[str] = LOOPBACK_HOSTS) -> FastAPI:
    """Make the app, keeping its runs in ``data_dir``.

    Parameters
    ----------
    data_dir : str or Path
        The data folder (:class:`robi.interfaces.web.store.RunStore`).
    workers : int, optional
        Simulation threads (default: one per core, at least 2).
    warm_up : bool
        Load the compiled code at start, so the first run is quick.
    allowed_hosts : sequence of str
        The ``Host`` names answered (any port); ``("*",)`` answers any. The default suits a
        server bound to loopback.
    """
    store = RunStore(data_dir)
    jobs = Jobs(store, workers)
    busy = _Busy(LIMITS["analyses_at_once"])

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if warm_up:
            jobs.warm_up()
        yield
        jobs.stop_all()  # runs cut short are kept as cancelled, with what they had reached
        store.checkpoint()

    from robi._version import __version__

    # /docs is served below from the package's own Swagger UI files (FastAPI's default page
    # loads them from a CDN: blank offline); no ReDoc (CDN only)
    app = FastAPI(title="ROBI", version=__version__, lifespan=lifespan, docs_url=None,
                  redoc_url=None,
                  description="Bicycle dynamics: the thesis' ROBI model and the Whipple bicycle. "
                  "SI units and radians throughout.")
    app.state.store, app.state.jobs = store, jobs
    app.add_middleware(_Compress, minimum_size=1024, compresslevel=6)
    app.add_middleware(_BodyLimit, limit=LIMITS["body_bytes"])
    app.add_middleware(_HostAllowList, hosts=tuple(allowed_hosts))

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return JSONResponse(status_code=422, content={"detail": _clean(exc.errors())})

    # ------------------------------------------------------------------ models --------------
    @app.get("/api/models", tags=["models"])
    async def models() -> list[dict]:
        """The registered models (robi.models), the GUI's model list.

        Each: kind, title, start field and units, what it can do, its figure layout and whether
        it has a 3D scene.
        """
        from robi.models import entries

        return [e.describe() for e in entries()]

    # ------------------------------------------------------------------ bicycles ------------
    @app.get("/api/presets", tags=["bicycles"])
    async def presets() -> list[dict]:
        """The bundled bicycles."""
        # on the event loop from a list made once: quick even while every thread is busy
        return _preset_list()

    @app.get("/api/presets/{name}", tags=["bicycles"])
    def preset(name: Annotated[str, PathParam(max_length=64)]) -> dict:
        """One preset as a bicycle description (JSON of the bicycle file).

        The bundled bicycles, and the measured bicycles of ``bicycleparameters`` (the benchmark
        bicycle first); 409 with the reason for a measured bicycle whose measured inertia is
        not a physical body's.
        """
        from robi.bicycle import list_presets, load
        from robi.whipple.measured import measured_bicycle

        listed = {p["name"]: p for p in _preset_list()}
        if name not in listed:
            raise HTTPException(404, f"no preset {name!r}; presets: {', '.join(listed)}")
        entry = listed[name]
        if not entry["available"]:
            raise HTTPException(409, entry["reason"])
        bike = load(name) if name in list_presets() else measured_bicycle(name)
        return bike.model_dump(mode="json", exclude_none=True)

    @app.get("/api/schema/bicycle", tags=["bicycles"])
    def bicycle_schema() -> Response:
        """The JSON Schema of a bicycle description (the editor's form follows it)."""
        return Response(_schema_bytes(), media_type="application/json")

    @app.post("/api/bicycle/properties", tags=["bicycles"])
    def properties(body: BicycleBody) -> dict:
        """Link masses, centres of mass and inertias, the parts and the 3D scene of a bicycle.

        Units kg, m, kg m²; 422 names what is wrong with the description.
        """
        return _bicycle_summary(body.bicycle)

    @app.post("/api/bicycle/drawing", tags=["bicycles"],
              responses={200: {"content": {"image/svg+xml": {}}}})
    def drawing(body: BicycleBody) -> Response:
        """Side and top views of the bicycle at rest, as SVG.

        Its parts, the steer axis, each link's centre of mass and ellipse of gyration (m).
        """
        from robi.viz.plots import bicycle_svg

        with busy.slot("a drawing"):
            return Response(bicycle_svg(body.bicycle), media_type="image/svg+xml")

    @app.post("/api/bicycle/toml", tags=["bicycles"])
    def to_toml(body: BicycleBody) -> dict:
        """The bicycle file (TOML) of a description."""
        return {"toml": body.bicycle.to_toml(), "filename": f"{body.bicycle.name}.toml"}

    @app.post("/api/bicycle/from-toml", tags=["bicycles"])
    def from_toml(body: TomlBody) -> dict:
        """A bicycle file (TOML text) read into a description; 422 with the reason."""
        from robi.bicycle import BicycleError

        try:
            bike = WebBicycle.from_toml(body.toml)
        except (BicycleError, ValidationError, ValueError) as exc:
            raise _unprocessable(["body", "toml"], str(exc)) from None
        return bike.model_dump(mode="json", exclude_none=True)

    # ------------------------------------------------------------------ runs ----------------
    @app.post("/api/runs", status_code=202, tags=["runs"], operation_id="submitRun",
              responses={202: {"description": "queued", "links": _RUN_LINKS}})
    def submit(request: RunRequest) -> dict:
        """Queue a simulation; poll ``GET /api/runs/{id}`` for progress."""
        try:
            run_id = jobs.submit(request)
        except QueueFull as exc:
            raise HTTPException(429, str(exc)) from None
        except StoreUnavailable as exc:
            raise HTTPException(409, str(exc)) from None
        return {"id": run_id, "status": "queued", "name": jobs.name_of(run_id)}

    @app.get("/api/runs", tags=["runs"])
    def runs(response: Response,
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
            _live(row)
        return out

    @app.get("/api/health", tags=["runs"])
    def health() -> dict:
        """Whether new runs can be saved (``problem``, in words) and what the start repaired."""
        return {"ok": store.problem is None, "problem": store.problem,
                "repairs": store.repairs, "runs": store.count(),
                "cached_bytes": jobs.cached_bytes}

    @app.get("/api/runs/{run_id}", tags=["runs"], operation_id="getRun")
    async def run(run_id: RunId, wait: Annotated[float, Query(ge=0.0, le=2.0)] = 0.0) -> dict:
        """A run's status, progress (0–1), request and summary.

        With ``wait`` (s), answers as soon as the run finishes or after that long (long polling).
        """
        if wait > 0:
            await _until(jobs.when_ended, run_id, wait)
        return _live(_row(run_id))

    @app.post("/api/runs/{run_id}/cancel", tags=["runs"], operation_id="cancelRun")
    def cancel(run_id: RunId) -> dict:
        """Stop a queued or running run."""
        row = _row(run_id)
        return {"id": run_id, "cancelling": jobs.cancel(run_id), "status": row["status"]}

    @app.delete("/api/runs/{run_id}", tags=["runs"], operation_id="deleteRun")
    def delete(run_id: RunId) -> dict:
        """Remove a finished run and its files."""
        row = _row(run_id)
        if row["status"] in ("queued", "running"):
            raise HTTPException(409, "the run is still going: cancel it first")
        with jobs.file_lock(run_id):  # no file of the run is being written meanwhile
            jobs.forget(run_id)
            try:
                store.delete(run_id)
            except StoreUnavailable as exc:
                raise HTTPException(409, str(exc)) from None
        return {"id": run_id, "deleted": True}

    @app.get("/api/runs/{run_id}/data", tags=["runs"], operation_id="getRunData")
    async def data(run_id: RunId, max_points: Annotated[int, Query(ge=2, le=100_000)] = 5000,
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
            await _until(jobs.when_computed, run_id, wait)
        return await run_in_threadpool(_data, run_id, max_points, encoding)

    def _data(run_id: str, max_points: int, encoding: str) -> Response:
        run = _rundata(run_id)
        n = run.sizes["time"]
        idx = _subsample(n, max_points)
        pack = _packed if encoding == "base64" else _finite_list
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
        return _json({"id": run_id, "time": pack(run["time"][idx]), "labels": labels,
                      "variables": variables, "attrs": attrs, "samples": n})

    @app.get("/api/runs/{run_id}/scene", tags=["runs"], operation_id="getRunScene")
    def scene(run_id: RunId, max_frames: Annotated[int, Query(ge=2, le=20_000)] = 2000) -> dict:
        """The bicycle's parts (design frame at rest) and, per frame, each link's 4×4 motion."""
        from robi.viz.scene import run_scene, scene_ties

        row = _row(run_id)
        bike = WebBicycle.model_validate(row["request"]["bicycle"])
        ds = _rundata(run_id)
        idx = _subsample(ds.sizes["time"], max_frames)
        t = ds["time"][idx]
        parts, motions = run_scene(bike, ds, idx)
        return _json({"time": t.tolist(), "parts": parts,
                      "ties": scene_ties(bike, str(ds.attrs.get("model", ""))),
                      "motions": np.round(motions.reshape(len(t), motions.shape[1], 16),
                                          7).tolist()})

    @app.get("/api/runs/{run_id}/download/{fmt}", tags=["runs"],
             operation_id="downloadRun")
    def download(run_id: RunId, fmt: Literal["nc", "csv", "png"]):
        """The run as NetCDF, CSV or a PNG figure."""
        row = _row(run_id)
        path = store.path(run_id)
        stem = _safe_name(row["name"]) or run_id
        out = path.with_suffix(f".{fmt}")
        # under the run's lock: its results are written (before "done") and deleted under it,
        # so a download sees the run whole or not at all, and leaves no file behind a delete
        with jobs.file_lock(run_id):
            if store.get(run_id) is None:
                raise HTTPException(404, f"no run {run_id}")
            if not path.exists():
                raise HTTPException(404, f"run {run_id} has no results ({row['status']})")
            ds = None if fmt == "nc" or out.exists() else _rundata(run_id)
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
        media = {"nc": "application/x-netcdf", "csv": "text/csv", "png": "image/png"}[fmt]
        size = os.fstat(handle.fileno()).st_size
        return StreamingResponse(_stream(handle), media_type=media, headers={
            "Content-Disposition": _attachment(f"{stem}.{fmt}"), "Content-Length": str(size)})

    # ------------------------------------------------------------------ analysis -----------
    @app.post("/api/stability", tags=["analysis"])
    def stability(body: StabilityRequest) -> dict:
        """Eigenvalues (1/s) against forward speed (m/s).

        ROBI at ω = v/R and the linear Whipple model of the same bicycle, with the Whipple weave
        and capsize speeds.
        """
        with busy.slot("eigenvalues against speed"):
            return _stability(body)

    def _stability(body: StabilityRequest) -> dict:
        from robi.study.compare import EXPLANATION, compare

        speeds = np.linspace(0.0, body.speed_max, body.points)
        res = compare(body.bicycle, speeds)
        out = {"speed": speeds.tolist(), "wheel_rate": (speeds / body.bicycle.geometry
                                                         .wheel_radius).tolist()}
        for key in ("robi_real", "robi_imag", "whipple_real", "whipple_imag"):
            out[key] = _finite_list(res[key].values)
        for key in ("weave_speed", "capsize_speed"):
            v = float(res.attrs[key])
            out[key] = v if math.isfinite(v) else None
        out["explanation"] = EXPLANATION
        out["whipple_modes"] = res.attrs["whipple_modes_at_top"].split(",")  # the last speed's
        if body.controller.kind != "none":
            from robi import control
            from robi.interfaces.web.jobs import build_controller
            from robi.models import model_of

            model = model_of(body.bicycle, body.model)
            # a blank design speed means what it means in a run: the speed it runs at, so each
            # speed's closed loop is a design at that speed; a given one, one design for all
            fixed = body.controller.design_speed
            ctrl = build_controller(body.controller, model, fixed) if fixed else None
            cl = np.full((speeds.size, 7), np.nan, complex)  # 7: a leaning rider's, integral
            for k, v in enumerate(speeds):
                v = max(v, 1e-3)
                here = ctrl or build_controller(body.controller, model, max(v, 0.1))
                ev = control.closed_loop_eigenvalues(model, here, v)
                cl[k, :ev.size] = ev
            out["closed_loop_real"] = _finite_list(cl.real)
            out["closed_loop_model"] = body.model
            out["closed_loop_name"] = (ctrl.name if ctrl is not None else
                                       f"{body.controller.kind} designed at each speed")
        return out

    @app.post("/api/control/design", tags=["analysis"])
    def design(body: DesignRequest) -> dict:
        """A controller at a speed (m/s): its gains and eigenvalues.

        The gain matrix K (rows lean, steer, wheel torque; columns lean, steer, lean rate, steer
        rate, lean integral) and the closed-loop and open-loop eigenvalues (1/s) of the
        linearised bicycle.
        """
        with busy.slot("a controller design"):
            return _design(body)

    def _design(body: DesignRequest) -> dict:
        from robi import control
        from robi.interfaces.web.jobs import build_controller
        from robi.models import model_of

        model = model_of(body.bicycle, body.model)
        ctrl = build_controller(body.controller, model, body.speed)
        if ctrl is None:
            raise _unprocessable(["body", "controller", "kind"], "kind = 'none' has no gains; "
                                 "allowed: lqr, scheduled, pid")
        ev = control.closed_loop_eigenvalues(model, ctrl, body.speed)
        A, _ = model.linearise(body.speed)
        ol = np.linalg.eigvals(A)
        return {"name": ctrl.name, "gains": _finite_list(ctrl.gain_at(body.speed)),
                "closed_loop": {"real": _finite_list(ev.real), "imag": _finite_list(ev.imag)},
                "open_loop": {"real": _finite_list(ol.real), "imag": _finite_list(ol.imag)},
                "stable": bool(np.all(ev.real < 0))}

    @app.get("/api/limits", tags=["analysis"])
    def limits() -> dict:
        """The server's request limits."""
        return LIMITS

    # ------------------------------------------------------------------ helpers ------------
    async def _until(when, run_id: str, wait: float) -> None:
        """Wait until ``when(run_id, wake)`` calls back (a run's end or results), or ``wait`` s.

        Woken by the event itself (not polled): the answer follows it within a millisecond.
        """
        loop = asyncio.get_running_loop()
        happened = loop.create_future()

        def wake() -> None:
            try:
                loop.call_soon_threadsafe(lambda: happened.done() or happened.set_result(None))
            except RuntimeError:  # the server stopped meanwhile: nobody waits any more
                pass

        if when(run_id, wake):
            try:
                await asyncio.wait_for(happened, wait)
            except TimeoutError:
                pass
            finally:
                jobs.forget_waiter(run_id, wake)

    def _row(run_id: str) -> dict:
        row = store.get(run_id)
        if row is None:
            raise HTTPException(404, f"no run {run_id}")
        return row

    def _live(row: dict) -> dict:
        unsaved = jobs.unsaved.get(row["id"])
        if unsaved is not None:  # the outcome the index could not be told (a full disk)
            row.update(unsaved)
        live = jobs.progress(row["id"])
        if live is not None:
            row["status"], row["progress"] = live
        return row

    def _rundata(run_id: str):
        from robi.integrate.result import DamagedFile, read_netcdf

        # in memory (a run just computed, its file perhaps still being written): the row read
        # after it, so a run deleted meanwhile (row, then memory, under the lock) is not served
        cached = jobs.results.get(run_id)
        if cached is not None and store.get(run_id) is not None:
            return cached
        with jobs.file_lock(run_id):  # a delete removes the file and the row under it
            row = _row(run_id)  # first: a deleted run is not served from memory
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

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        """The API's interactive docs, from the package's own Swagger UI (works offline)."""
        if not (STATIC / "swagger" / "swagger-ui-bundle.js").exists():
            return HTMLResponse("<h1>ROBI API</h1><p>The front end (with Swagger UI) is not "
                                "built: run <code>make run</code>. The API's description is "
                                "at <a href='/openapi.json'>/openapi.json</a>.</p>")
        return get_swagger_ui_html(openapi_url="/openapi.json", title="ROBI API",
                                   swagger_js_url="/swagger/swagger-ui-bundle.js",
                                   swagger_css_url="/swagger/swagger-ui.css",
                                   swagger_favicon_url="/swagger/favicon-32x32.png")

    if (STATIC / "index.html").exists():
        app.mount("/", _FrontEnd(directory=STATIC, html=True), name="front end")
    else:
        @app.get("/", response_class=HTMLResponse, include_in_schema=False)
        def no_front_end() -> str:
            return ("<h1>ROBI</h1><p>The front end is not built: run <code>make run</code> (or "
                    "<code>npm --prefix web run build</code>). The API is at "
                    "<a href='/docs'>/docs</a>.</p>")

    return app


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


_PRESETS: list[dict] = []


@functools.cache
def _schema_bytes() -> bytes:
    """The bicycle schema as JSON, made once (pydantic builds it in 90 ms; every page asks)."""
    return json.dumps(bicycle_json_schema(WebBicycle), separators=(",", ":")).encode()


def _preset_list() -> list[dict]:
    """The presets' names, descriptions and groups (read once).

    The bundled bicycles, then the measured ones of ``bicycleparameters``; a measured bicycle
    that cannot be a bicycle file is listed unavailable, with the reason.
    """
    if not _PRESETS:
        from robi.bicycle import list_presets, load
        from robi.whipple.measured import measured_bicycle, measured_bicycles

        out = [{"name": n, "description": load(n).description, "group": "bundled",
                "available": True} for n in list_presets()]
        for name in measured_bicycles():
            try:
                out.append({"name": name, "description": measured_bicycle(name).description,
                            "group": "measured", "available": True})
            except ValueError as exc:
                out.append({"name": name, "description": "", "group": "measured",
                            "available": False, "reason": str(exc)})
        _PRESETS.extend(out)
    return _PRESETS


def _subsample(n: int, m: int) -> np.ndarray:
    if n <= m:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, m)).astype(int))


def _safe_name(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:80].strip("._")


def _unprocessable(loc: list, msg: str) -> HTTPException:
    return HTTPException(422, [{"loc": loc, "msg": msg, "type": "value_error"}])


def _clean(errors) -> list[dict]:
    """Validation errors as JSON (pydantic's may carry exception objects in ``ctx``).

    A bound's message also names the value given and what the field is, with its unit.
    """
    from robi.bicycle.description import field_description, unit_of

    out = []
    for e in errors:
        loc = list(e.get("loc", ()))
        msg = str(e.get("msg", ""))
        if e.get("type") in _BOUNDS and loc[:1] == ["body"]:
            about = next((d for m in _REQUESTS if (d := field_description(m, loc[1:]))), None)
            given = e.get("input")
            shown = repr(given)[:80]
            if about and unit_of(about) == "rad" and _number(given):
                # the page shows angles in degrees: the bound and the value in both units
                limit = next((v for k, v in (e.get("ctx") or {}).items()
                              if k in ("gt", "ge", "lt", "le") and _number(v)), None)
                if limit is not None:
                    msg = msg.replace(str(limit), f"{limit:.6g} rad ({math.degrees(limit):.6g}°)")
                shown = f"{given!r} rad ({math.degrees(given):.6g}°)"
            msg = f"{msg} (got {shown}" + (f"; the field is {about})" if about else ")")
        out.append({"loc": loc, "msg": msg[:2000], "type": str(e.get("type", ""))})
    return out


def _number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


_BOUNDS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal",
           "string_too_long", "string_too_short", "too_long", "too_short"}
_REQUESTS = (RunRequest, StabilityRequest, DesignRequest, BicycleBody, TomlBody)
