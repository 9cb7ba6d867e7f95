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

import logging
import math
from collections.abc import Sequence
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles

from robi.interfaces.web.jobs import Jobs
from robi.interfaces.web.optimisations import Optimisations
from robi.interfaces.web.routes import analysis, bicycles, models, optimal, runs, turns
from robi.interfaces.web.routes._common import Busy, Serving
from robi.interfaces.web.schemas import (
    LIMITS,
    BicycleBody,
    CourseRequest,
    DesignRequest,
    HandsFreeRequest,
    RunRequest,
    StabilityRequest,
    TomlBody,
    TurnRequest,
)
from robi.interfaces.web.store import RunStore

__all__ = ["LOOPBACK_HOSTS", "STATIC", "create_app"]

#: the names a loopback server answers to (any port); others are refused (DNS rebinding)
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")

STATIC = Path(__file__).with_name("static")

log = logging.getLogger("robi.web")


class _Contain:
    """ASGI middleware: an error inside the app is a 500 answer, and the connection lives on.

    Starlette's own handler answers 500 and then raises the error again to the server, which
    drops the connection: the next request on a kept-alive connection was reset. Here it is
    logged with its traceback and answered in words; only an error after the answer began
    (nothing left to say) goes on to the server.
    """

    def __init__(self, app) -> None:
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracked(message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracked)
        except Exception:
            if started:
                raise
            log.exception("%s %s failed", scope.get("method"), scope.get("path"))
            answer = JSONResponse(status_code=500, content={
                "detail": "the server failed on this request (a defect, logged on the "
                          "server's terminal); the server goes on"})
            await answer(scope, receive, send)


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


def create_app(data_dir: str | Path, workers: int | None = None, warm_up: bool = False,
               allowed_hosts: Sequence[str] = LOOPBACK_HOSTS,
               read_only: bool = False) -> FastAPI:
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
    read_only : bool
        Open the data folder to read only (:class:`~robi.interfaces.web.store.RunStore`):
        its runs are served, new runs and deletions refused (409, in words).
    """
    store = RunStore(data_dir, read_only=read_only)
    jobs = Jobs(store, workers)
    busy = Busy(LIMITS["analyses_at_once"])
    serving = Serving(LIMITS["answers_at_once"], LIMITS["waiters"])
    optimisations = Optimisations()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if warm_up:
            jobs.warm_up()
        yield
        jobs.stop_all()  # runs cut short are kept as cancelled, with what they had reached
        optimisations.stop_all()
        store.checkpoint()

    from robi._version import __version__

    # /docs is served below from the package's own Swagger UI files (FastAPI's default page
    # loads them from a CDN: blank offline); no ReDoc (CDN only)
    app = FastAPI(title="ROBI", version=__version__, lifespan=lifespan, docs_url=None,
                  redoc_url=None,
                  description="Bicycle dynamics: the thesis' ROBI model and the Whipple bicycle. "
                  "SI units and radians throughout.")
    app.state.store, app.state.jobs, app.state.busy = store, jobs, busy
    app.state.optimisations, app.state.serving = optimisations, serving
    app.add_middleware(_Compress, minimum_size=1024, compresslevel=6)
    app.add_middleware(_BodyLimit, limit=LIMITS["body_bytes"])
    app.add_middleware(_HostAllowList, hosts=tuple(allowed_hosts))
    app.add_middleware(_Contain)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return JSONResponse(status_code=422, content={"detail": _clean(exc.errors())})

    for router in (models.router, bicycles.router, runs.router, analysis.router, turns.router,
                   optimal.router):
        app.include_router(router)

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
_REQUESTS = (RunRequest, StabilityRequest, DesignRequest, TurnRequest, HandsFreeRequest,
             CourseRequest, BicycleBody, TomlBody)
