"""The web app: a FastAPI JSON API and the built front end at ``/``.

OpenAPI at ``/openapi.json``, docs at ``/docs``.

Every bad request is answered 422 with the field's location and message; a request body over
the size limit 413; a full run queue 429. Simulations run on a thread pool
(:mod:`robi.interfaces.web.jobs`); runs persist in the data folder
(:mod:`robi.interfaces.web.store`).
"""

from __future__ import annotations

import asyncio
import math
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from fastapi import FastAPI, HTTPException, Query, Request
from fastapi import Path as PathParam
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from pydantic import ValidationError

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
from robi.interfaces.web.store import RunStore

__all__ = ["STATIC", "create_app"]

STATIC = Path(__file__).with_name("static")
RunId = Annotated[str, PathParam(pattern=r"^[0-9a-f]{16}$", description="run id")]


class _BodyLimit:
    """ASGI middleware: refuse request bodies over ``limit`` bytes (413).

    Whether or not they announce their length.
    """

    def __init__(self, app, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        for name, value in scope.get("headers", []):
            if name == b"content-length" and value.isdigit() and int(value) > self.limit:
                return await _too_large(send, self.limit)
        seen = 0

        async def limited():
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:
                raise _TooLarge
            return message

        try:
            await self.app(scope, limited, send)
        except _TooLarge:
            await _too_large(send, self.limit)


class _TooLarge(Exception):
    pass


async def _too_large(send, limit: int) -> None:
    body = (f'{{"detail": "request body too large; allowed: at most {limit} bytes"}}').encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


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
    from robi.viz.scene import scene_parts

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
            "scene": scene_parts(bike),
            "units": {"mass": "kg", "com": "m (own DH frame)", "com_design": "m (design frame: "
                      "x forward, y left, z up)", "inertia": "kg m² about the COM, DH-frame axes"}}


def create_app(data_dir: str | Path, workers: int | None = None,
               warm_up: bool = False) -> FastAPI:
    """The app, keeping its runs in ``data_dir``; ``warm_up`` loads the compiled code at start."""
    store = RunStore(data_dir)
    jobs = Jobs(store, workers)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if warm_up:
            jobs.warm_up()
        yield
        jobs.stop_all()  # runs cut short are kept as cancelled, with what they had reached

    app = FastAPI(title="ROBI", version="0.1.0", lifespan=lifespan,
                  description="Bicycle dynamics: the thesis' ROBI model and the Whipple bicycle. "
                  "SI units and radians throughout.")
    app.state.store, app.state.jobs = store, jobs
    app.add_middleware(_BodyLimit, limit=LIMITS["body_bytes"])

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return JSONResponse(status_code=422, content={"detail": _clean(exc.errors())})

    # ------------------------------------------------------------------ bicycles ------------
    @app.get("/api/presets", tags=["bicycles"])
    def presets() -> list[dict]:
        """The bundled bicycles."""
        from robi.bicycle import list_presets, load

        return [{"name": n, "description": load(n).description} for n in list_presets()]

    @app.get("/api/presets/{name}", tags=["bicycles"])
    def preset(name: Annotated[str, PathParam(max_length=64)]) -> dict:
        """One preset as a bicycle description (JSON of the bicycle file)."""
        from robi.bicycle import list_presets, load

        if name not in list_presets():
            raise HTTPException(404, f"no preset {name!r}; presets: {', '.join(list_presets())}")
        return load(name).model_dump(mode="json", exclude_none=True)

    @app.get("/api/schema/bicycle", tags=["bicycles"])
    def bicycle_schema() -> dict:
        """The JSON Schema of a bicycle description (the editor's form follows it)."""
        return WebBicycle.model_json_schema()

    @app.post("/api/bicycle/properties", tags=["bicycles"])
    def properties(body: BicycleBody) -> dict:
        """Link masses, centres of mass and inertias, the parts and the 3D scene of a bicycle.

        Units kg, m, kg m²; 422 names what is wrong with the description.
        """
        return _bicycle_summary(body.bicycle)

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
    @app.post("/api/runs", status_code=202, tags=["runs"])
    def submit(request: RunRequest) -> dict:
        """Queue a simulation; poll ``GET /api/runs/{id}`` for progress."""
        try:
            run_id = jobs.submit(request)
        except QueueFull as exc:
            raise HTTPException(429, str(exc)) from None
        return {"id": run_id, "status": "queued"}

    @app.get("/api/runs", tags=["runs"])
    def runs() -> list[dict]:
        """Every stored run, newest first."""
        out = store.list()
        for row in out:
            _live(row)
        return out

    @app.get("/api/runs/{run_id}", tags=["runs"])
    async def run(run_id: RunId, wait: Annotated[float, Query(ge=0.0, le=2.0)] = 0.0) -> dict:
        """A run's status, progress (0–1), request and summary.

        With ``wait`` (s), answers as soon as the run finishes or after that long (long polling).
        """
        loop = asyncio.get_running_loop()
        deadline, pause = loop.time() + wait, 0.001
        while ((jobs.progress(run_id) or ("",))[0] in ("queued", "running")
               and loop.time() < deadline):
            await asyncio.sleep(pause)  # quick at first (short runs), then gentler on the loop
            pause = min(0.025, pause * 1.5)
        return _live(_row(run_id))

    @app.post("/api/runs/{run_id}/cancel", tags=["runs"])
    def cancel(run_id: RunId) -> dict:
        """Stop a queued or running run."""
        row = _row(run_id)
        return {"id": run_id, "cancelling": jobs.cancel(run_id), "status": row["status"]}

    @app.delete("/api/runs/{run_id}", tags=["runs"])
    def delete(run_id: RunId) -> dict:
        """Remove a finished run and its files."""
        row = _row(run_id)
        if row["status"] in ("queued", "running"):
            raise HTTPException(409, "the run is still going: cancel it first")
        for suffix in (".csv", ".png"):
            store.path(run_id).with_suffix(suffix).unlink(missing_ok=True)
        store.delete(run_id)
        return {"id": run_id, "deleted": True}

    @app.get("/api/runs/{run_id}/data", tags=["runs"])
    def data(run_id: RunId, max_points: Annotated[int, Query(ge=2, le=100_000)] = 5000) -> dict:
        """The run's outputs (every variable, with units), at most ``max_points`` samples."""
        run = _rundata(run_id)
        n = run.sizes["time"]
        idx = _subsample(n, max_points)
        variables = {}
        for name, (dims, values, attrs) in run.variables.items():
            variables[name] = {"dims": list(dims), "units": attrs.get("units", ""),
                               "long_name": attrs.get("long_name", name),
                               "values": _finite_list(np.asarray(values)[idx])}
        labels = {k: [str(v) for v in values] for k, (_, values, _) in run.coords.items()
                  if k != "time"}
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in run.attrs.items()
                 if k != "bicycle_toml"}
        attrs = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                 for k, v in attrs.items()}
        return {"id": run_id, "time": _finite_list(run["time"][idx]), "labels": labels,
                "variables": variables, "attrs": attrs, "samples": n}

    @app.get("/api/runs/{run_id}/scene", tags=["runs"])
    def scene(run_id: RunId, max_frames: Annotated[int, Query(ge=2, le=20_000)] = 2000) -> dict:
        """The bicycle's parts (design frame at rest) and, per frame, each link's 4×4 motion."""
        from robi.viz.scene import run_scene

        row = _row(run_id)
        bike = WebBicycle.model_validate(row["request"]["bicycle"])
        ds = _rundata(run_id)
        idx = _subsample(ds.sizes["time"], max_frames)
        t = ds["time"][idx]
        parts, motions = run_scene(bike, ds, idx)
        return {"time": t.tolist(), "parts": parts,
                "motions": np.round(motions.reshape(len(t), motions.shape[1], 16), 7).tolist()}

    @app.get("/api/runs/{run_id}/download/{fmt}", tags=["runs"])
    def download(run_id: RunId, fmt: Literal["nc", "csv", "png"]):
        """The run as NetCDF, CSV or a PNG figure."""
        row = _row(run_id)
        path = store.path(run_id)
        with jobs.file_lock(run_id):  # the file is written under this lock, before "done"
            exists = path.exists()
        if not exists:
            raise HTTPException(404, f"run {run_id} has no results ({row['status']})")
        stem = _safe_name(row["name"]) or run_id
        if fmt == "nc":
            return FileResponse(path, media_type="application/x-netcdf",
                                filename=f"{stem}.nc")
        out = path.with_suffix(f".{fmt}")
        if not out.exists():
            ds = _rundata(run_id)
            if fmt == "csv":
                ds.to_csv(out)
            else:
                from robi.viz.plots import plot_model_run

                tmp = out.with_name(out.stem + ".tmp.png")
                plot_model_run(ds, tmp, title=row["name"])
                tmp.replace(out)
        return FileResponse(out, media_type="text/csv" if fmt == "csv" else "image/png",
                            filename=f"{stem}.{fmt}")

    # ------------------------------------------------------------------ analysis -----------
    @app.post("/api/stability", tags=["analysis"])
    def stability(body: StabilityRequest) -> dict:
        """Eigenvalues (1/s) against forward speed (m/s).

        ROBI at ω = v/R and the linear Whipple model of the same bicycle, with the Whipple weave
        and capsize speeds.
        """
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
        if body.controller.kind != "none":
            from robi import control
            from robi.interfaces.web.jobs import build_controller
            from robi.models import model_of

            model = model_of(body.bicycle, body.model)
            design = body.controller.design_speed or body.speed_max / 2
            ctrl = build_controller(body.controller, model, design)
            cl = np.full((speeds.size, 5), np.nan, complex)
            for k, v in enumerate(speeds):
                ev = control.closed_loop_eigenvalues(model, ctrl, max(v, 1e-3))
                cl[k, :ev.size] = ev
            out["closed_loop_real"] = _finite_list(cl.real)
            out["closed_loop_model"] = body.model
            out["closed_loop_name"] = ctrl.name
        return out

    @app.post("/api/control/design", tags=["analysis"])
    def design(body: DesignRequest) -> dict:
        """A controller at a speed (m/s): its gains and eigenvalues.

        The gain matrix K (rows lean, steer, wheel torque; columns lean, steer, lean rate, steer
        rate, lean integral) and the closed-loop and open-loop eigenvalues (1/s) of the
        linearised bicycle.
        """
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
    def _row(run_id: str) -> dict:
        row = store.get(run_id)
        if row is None:
            raise HTTPException(404, f"no run {run_id}")
        return row

    def _live(row: dict) -> dict:
        live = jobs.progress(row["id"])
        if live is not None:
            row["status"], row["progress"] = live
        return row

    def _rundata(run_id: str):
        from robi.integrate.result import read_netcdf

        cached = jobs.results.get(run_id)
        if cached is not None:
            return cached
        row = _row(run_id)
        path = store.path(run_id)
        if not path.exists():
            raise HTTPException(409, f"run {run_id} has no results yet ({row['status']})")
        run = read_netcdf(path)
        jobs.remember(run_id, run)
        return run

    if (STATIC / "index.html").exists():
        app.mount("/", StaticFiles(directory=STATIC, html=True), name="front end")
    else:
        @app.get("/", response_class=HTMLResponse, include_in_schema=False)
        def no_front_end() -> str:
            return ("<h1>ROBI</h1><p>The front end is not built: run <code>make run</code> (or "
                    "<code>npm --prefix web run build</code>). The API is at "
                    "<a href='/docs'>/docs</a>.</p>")

    return app


def _subsample(n: int, m: int) -> np.ndarray:
    if n <= m:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, m)).astype(int))


def _safe_name(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)[:80].strip("._")


def _unprocessable(loc: list, msg: str) -> HTTPException:
    return HTTPException(422, [{"loc": loc, "msg": msg, "type": "value_error"}])


def _clean(errors) -> list[dict]:
    """Validation errors as JSON (pydantic's may carry exception objects in ``ctx``)."""
    out = []
    for e in errors:
        item = {"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")),
                "type": str(e.get("type", ""))}
        out.append(item)
    return out
