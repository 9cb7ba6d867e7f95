"""Sweeps: many runs of any model over a grid of parameters, as one xarray Dataset.

The runs of one bicycle go through the compiled integrator in a parallel numba loop (threads,
no Python per run), and each run is reduced to a summary: status, time to fall, lean-rate sign
changes, largest |lean|, final wheel rate, function evaluations. Any registered model
(:mod:`robi.models`: ROBI, the Whipple bicycle, a plug-in) is swept through the model interface:
its start from :meth:`~robi.protocol.BicycleModel.initial_state`, its terminal events, its
sensed lean and wheel rate. Parameters that change the bicycle (the rider's mass, any field of
the description given by its dotted path) make one model per value. The result has one
dimension per swept parameter.

The grid is cut into chunks of runs. Without a scheduler they run here; with
``scheduler="local"`` on a Dask cluster started on this machine (loopback only), or with an
address on an existing Dask cluster (``dask scheduler`` / ``dask worker``). With a ``store``
folder every finished chunk is written at once (atomically), so an interrupted sweep keeps what
it finished and a rerun with the same arguments computes only what is missing; with
``keep_series=True`` each chunk also writes its full time series there (NaN after a fall), read
back lazily by :func:`open_series`, so memory stays bounded however many runs there are.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numba as nb
import numpy as np
import xarray as xr

from robi._files import write_atomic
from robi._jit import jit
from robi.bicycle import Bicycle
from robi.inputs import compile_inputs
from robi.integrate import rk
from robi.integrate.result import save_dataset
from robi.models import entry, model_of
from robi.protocol import BicycleModel
from robi.simulation import speed_of
from robi.study._tasks import dask_client

__all__ = ["INITIAL", "SPEEDS", "SUMMARY", "open_series", "run_batch", "sweep"]

#: the start's speed, either way: forward speed (m/s) or the sensed wheel's rate (rad/s)
SPEEDS = ("speed", "omega0")
#: the rest of the start a sweep can vary (rad, rad/s); the last three where the model has
#: that state (ROBI's wheel angle, a leaning rider's lean and its rate)
INITIAL = ("lean0", "steer0", "lean_rate0", "steer_rate0", "wheel_angle0", "rider_lean0",
           "rider_lean_rate0")
#: the per-run summary, with units
SUMMARY = {"status": "1", "time_to_fall": "s", "sign_changes": "1", "max_abs_lean": "rad",
           "final_wheel_rate": "rad/s", "nfev": "1"}


#: the most runs one sweep may ask for (its summaries alone fill memory beyond it)
MAX_RUNS = 1_000_000


@jit(parallel=True)
def _batch(Y0, t_end, times, rtol, atol, limits, indices, tableau, dynamics, prog, max_steps,
           watch, sign, out):  # pragma: no cover - compiled
    lean, lean_rate, wheel = watch[0], watch[1], watch[2]
    for i in nb.prange(Y0.shape[0]):
        status, t_out, Y_out, n_out, t_event, nfev, nacc, nrej = rk.integrate(
            Y0[i], 0.0, t_end, times, rtol, atol, np.inf, 0.0, limits, indices,
            tableau, dynamics, prog, max_steps)
        changes = 0
        last = 0.0
        biggest = 0.0
        for k in range(n_out):
            v = Y_out[k, lean_rate]
            if abs(v) > 1e-12:
                if last != 0.0 and (v > 0) != (last > 0):
                    changes += 1
                last = v
            biggest = max(biggest, abs(Y_out[k, lean]))
        out[i, 0] = status
        out[i, 1] = t_event
        out[i, 2] = changes
        out[i, 3] = biggest
        out[i, 4] = sign * Y_out[n_out - 1, wheel] if n_out > 0 else np.nan
        out[i, 5] = nfev


@jit(parallel=True)
def _batch_series(Y0, t_end, times, rtol, atol, limits, indices, tableau, dynamics, prog,
                  max_steps, series):  # pragma: no cover - compiled
    for i in nb.prange(Y0.shape[0]):
        status, t_out, Y_out, n_out, t_event, nfev, nacc, nrej = rk.integrate(
            Y0[i], 0.0, t_end, times, rtol, atol, np.inf, 0.0, limits, indices,
            tableau, dynamics, prog, max_steps)
        for k in range(times.shape[0]):
            for j in range(Y0.shape[1]):
                series[i, k, j] = Y_out[k, j] if k < n_out and t_out[k] == times[k] else np.nan


def run_batch(model: BicycleModel, initial: np.ndarray, t_end: float, method: str = "DOP853",
              rtol: float = 1e-9, atol: float = 1e-9, fall_angle: float | None = None,
              output_dt: float = 0.01, torques=None, max_steps: int = 10_000_000
              ) -> np.ndarray:
    """Summarise a run from each row of ``initial`` (columns as :data:`SUMMARY`).

    Rows are the model's integrated state (``model.state``, in ``model.state_units``), e.g.
    ROBI's (χ, ψ, θ, χ̇, ψ̇, θ̇) in rad and rad/s, as
    :meth:`~robi.protocol.BicycleModel.initial_state` gives them. A run stops at the model's
    terminal events, the fall at |lean| = ``fall_angle`` (rad; default the model's). Sign
    changes of the lean rate and the largest |lean| are read every ``output_dt`` (s); the
    final wheel rate (rad/s) is the sensed wheel's (:data:`robi.protocol.SENSED`), positive
    forward.
    """
    if method not in rk.COMPILED_METHODS:
        raise ValueError(f"method = {method!r}: allowed: {', '.join(rk.COMPILED_METHODS)}")
    Y0 = np.ascontiguousarray(initial, dtype=float)
    width = len(model.state)
    if Y0.ndim != 2 or Y0.shape[1] != width or not np.all(np.isfinite(Y0)):
        raise ValueError(f"initial: allowed: an (n, {width}) array of finite initial states")
    if not (math.isfinite(t_end) and t_end > 0 and output_dt > 0):
        raise ValueError(f"t_end = {t_end!r}, output_dt = {output_dt!r}: must be > 0 s")
    index, scale = model.sensors
    watch = np.array([index[0], index[2], index[4]], dtype=np.int64)  # lean, its rate, wheel
    out = np.zeros((Y0.shape[0], len(SUMMARY)))
    _batch(*_batch_args(model, Y0, t_end, method, rtol, atol, fall_angle, output_dt, torques,
                        max_steps), watch, 1.0 if scale >= 0 else -1.0, out)
    return out


def _times(t_end: float, output_dt: float) -> np.ndarray:
    return np.arange(0.0, t_end + 0.5 * output_dt, output_dt)


def _batch_args(model, Y0, t_end, method, rtol, atol, fall_angle, output_dt, torques, max_steps):
    prog = compile_inputs(torques, names=model.actuators)
    fall = model.default_fall_angle if fall_angle is None else float(fall_angle)
    limits, indices = model.events(fall)
    return (Y0, float(t_end), _times(t_end, output_dt), float(rtol), float(atol),
            np.ascontiguousarray(limits, dtype=float),
            np.ascontiguousarray(indices, dtype=np.int64), rk.TABLEAUX[method],
            model.dynamics, prog.arrays, max_steps)


def run_series(model: BicycleModel, initial: np.ndarray, t_end: float, method: str = "DOP853",
               rtol: float = 1e-9, atol: float = 1e-9, fall_angle: float | None = None,
               output_dt: float = 0.01, torques=None, max_steps: int = 10_000_000
               ) -> np.ndarray:
    """States (runs, times, len(state)) every ``output_dt`` s from 0 to t_end; NaN after a fall."""
    Y0 = np.ascontiguousarray(initial, dtype=float)
    series = np.zeros((Y0.shape[0], _times(t_end, output_dt).size, Y0.shape[1]))
    _batch_series(*_batch_args(model, Y0, t_end, method, rtol, atol, fall_angle, output_dt,
                               torques, max_steps), series)
    return series


def _with_field(bicycle: Bicycle, path: str, value: float) -> Bicycle:
    if path == "rider_mass":  # the rider keeps its other fields (its place, its hinge)
        if value == 0:
            return bicycle.without_rider()
        rider = bicycle.rider.model_dump(exclude_none=True) if bicycle.rider else {}
        return bicycle.with_rider(**{**rider, "mass": float(value)})
    data = bicycle.model_dump(mode="python", exclude_none=True)
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        if not isinstance(node, dict) or k not in node:
            raise ValueError(f"sweep: {path!r} is not a field of the bicycle description")
        node = node[k]
    if not isinstance(node, dict) or keys[-1] not in node:
        raise ValueError(f"sweep: {path!r} is not a field of the bicycle description")
    node[keys[-1]] = float(value)
    return Bicycle.from_dict(data, source=f"{bicycle.name} with {path} = {value}")


def _chunk_task(kind: str, bicycle_toml: str, Y0: np.ndarray, t_end: float, options: dict,
                series_path: str | None) -> np.ndarray:
    """Run one chunk of runs of one bicycle: their summaries, and series to ``series_path``.

    Runs on a Dask worker or here: the model is built there from its kind and bicycle file.
    """
    model = model_of(Bicycle.from_toml(bicycle_toml), kind)
    summary = run_batch(model, Y0, t_end, **options)
    if series_path is not None:
        series = run_series(model, Y0, t_end, **options)
        names, units = model.state, model.state_units
        times = _times(t_end, options.get("output_dt", 0.01))
        ds = xr.Dataset({n: (("run", "time"), series[:, :, j], {"units": u})
                         for j, (n, u) in enumerate(zip(names, units, strict=True))},
                        coords={"time": ("time", times, {"units": "s"}),
                                "initial_state": (("run", "state"), Y0)},
                        attrs={"model": kind})
        _write_atomic(ds, Path(series_path))
    return summary


class _Starts:
    """The integrated start of each combination of start parameters, for one model.

    The model's own :meth:`~robi.protocol.BicycleModel.initial_state` (constraints solved) at
    the speed, lean, steer and their rates; then the further states by name. ``omega0`` is the
    sensed wheel's rate (rad/s, positive forward), set exactly.
    """

    def __init__(self, model: BicycleModel, keys: Sequence[str]) -> None:
        self.model, self.keys = model, list(keys)
        index, self.scale = model.sensors
        self.wheel = int(index[4])
        for k in self.keys:
            if k in INITIAL[4:] and k[:-1] not in model.state:
                have = [n for n in INITIAL[4:] if n[:-1] in model.state]
                hint = " (give the rider a hip hinge: rider.hinge)" if "rider" in k else ""
                raise ValueError(f"grid[{k!r}]: this {model.kind} model has no {k[:-1]} state"
                                 f"{hint}; allowed: {', '.join([*SPEEDS, *INITIAL[:4], *have])}")
        self._made: dict[tuple, np.ndarray] = {}

    def __call__(self, given: Mapping[str, float], speed_default: tuple[str, float]
                 ) -> np.ndarray:
        name, value = next(((k, given[k]) for k in SPEEDS if k in given), speed_default)
        speed = value if name == "speed" else speed_of(self.model, value)
        base = (speed, *(float(given.get(k, 0.0)) for k in INITIAL[:4]))
        y0 = self._made.get(base)
        if y0 is None:
            try:
                y0 = self._made[base] = self.model.initial_state(*base)
            except ValueError as exc:
                shown = ", ".join(f"{k} = {v:g}" for k, v in given.items())
                raise ValueError(f"grid: no start at {shown}: {exc}") from None
        y0 = np.array(y0, dtype=float)
        if name == "omega0":
            y0[self.wheel] = value * (1.0 if self.scale >= 0 else -1.0)
        for k in INITIAL[4:]:
            if k in given:
                y0[self.model.state.index(k[:-1])] = given[k]
        return y0


def _write_atomic(ds: xr.Dataset, path: Path) -> None:
    save_dataset(ds, path)


def open_series(store: str | Path) -> xr.Dataset:
    """Return the full time series a ``keep_series`` sweep wrote, opened lazily (dask arrays)."""
    files = sorted(Path(store).glob("series-*.nc"))
    if not files:
        raise ValueError(f"store = {str(store)!r}: holds no series (run with keep_series=True)")
    return xr.open_mfdataset(files, engine="h5netcdf", combine="nested", concat_dim="run")


def sweep(bicycle: Bicycle, grid: Mapping[str, Sequence[float]], t_end: float = 10.0,
          scheduler: str | None = None, store: str | Path | None = None,
          chunk_size: int = 256, keep_series: bool = False, progress: bool = False,
          model: str = "robi", **options) -> xr.Dataset:
    """Run every combination of ``grid`` and return the summaries, one dimension per parameter.

    Parameters
    ----------
    bicycle : Bicycle
        The bicycle description.
    grid : mapping of str to sequence of float
        The swept parameters and their values. The start: ``speed`` (m/s) or ``omega0`` (the
        sensed wheel's rate, rad/s), default the model's start (:mod:`robi.models`; ROBI's
        ω0 = 40 rad/s, 5 m/s for the others); :data:`INITIAL` (rad, rad/s; 0 if not given).
        The bicycle: ``rider_mass`` (kg; 0 = no rider) or a dotted field of the description
        such as ``geometry.steer_axis_tilt``.
    t_end : float
        End time of each run (s).
    scheduler : str, optional
        None (here), "local" (a Dask cluster on this machine) or a Dask scheduler address.
    store : str or Path, optional
        A folder for finished chunks (resume) and, with ``keep_series``, the time series.
    chunk_size : int
        Runs per task.
    keep_series : bool
        Also stream each run's states to ``store`` (:func:`open_series`).
    progress : bool
        A progress bar on a terminal.
    model : str
        The model kind (:func:`robi.models.kinds`).
    **options
        For :func:`run_batch` (method, rtol, atol, fall_angle, output_dt, torques, max_steps).

    Returns
    -------
    xarray.Dataset
        :data:`SUMMARY`'s variables, with units, over one dimension per parameter.

    >>> from robi import load
    >>> ds = sweep(load("thesis-2006"), {"omega0": [10.0, 60.0]}, t_end=8.0)
    >>> ds.time_to_fall.round(2).values.tolist()
    [1.65, 6.5]
    """
    if not grid:
        raise ValueError("grid: allowed: at least one parameter with a list of values")
    if keep_series and store is None:
        raise ValueError("keep_series: needs a store folder to stream the series to")
    if not (isinstance(chunk_size, int) and chunk_size > 0):
        raise ValueError(f"chunk_size = {chunk_size!r}: allowed: a whole number > 0")
    start = entry(model).start  # refuses an unknown kind, naming those there are
    if sum(k in grid for k in SPEEDS) > 1:
        raise ValueError("grid: speed and omega0 are the same start, given two ways; allowed: "
                         "one of them")
    names = list(grid)
    values = {k: np.asarray(list(v), float) for k, v in grid.items()}
    for k, v in values.items():
        if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"grid[{k!r}]: allowed: a non-empty list of finite numbers")
    runs = math.prod(v.size for v in values.values())
    if runs > MAX_RUNS:
        raise ValueError(f"grid: {runs:,} runs; allowed: at most {MAX_RUNS:,} in one sweep")
    starting = (*SPEEDS, *INITIAL)
    model_keys = [k for k in names if k not in starting]
    ic_keys = [k for k in names if k in starting]
    ic_index = list(itertools.product(*(range(values[k].size) for k in ic_keys)))
    default = ("speed" if start.units == "m/s" else "omega0", start.default)
    tasks = []  # (bicycle toml, Y0, result indices)
    for combo in itertools.product(*(range(values[k].size) for k in model_keys)):
        bike = bicycle
        for k, j in zip(model_keys, combo, strict=True):
            bike = _with_field(bike, k, values[k][j])
        toml = bike.to_toml()
        starts = _Starts(model_of(bike, model), ic_keys)
        for first in range(0, len(ic_index), chunk_size):
            part = ic_index[first:first + chunk_size]
            rows, where = [], []
            for idx in part:
                given = {k: float(values[k][j]) for k, j in zip(ic_keys, idx, strict=True)}
                rows.append(starts(given, default))
                full = dict(zip(model_keys, combo, strict=True)) | dict(zip(ic_keys, idx,
                                                                            strict=True))
                where.append(tuple(full[k] for k in names))
            tasks.append((toml, np.array(rows), where))
    shape = tuple(values[k].size for k in names)
    result = np.full((*shape, len(SUMMARY)), np.nan)
    folder = Path(store) if store is not None else None
    done: dict[int, np.ndarray] = {}
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        key = hashlib.sha256(json.dumps(
            [model, bicycle.to_toml(), {k: v.tolist() for k, v in values.items()}, t_end,
             chunk_size, keep_series, sorted((k, repr(v)) for k, v in options.items())]
        ).encode()).hexdigest()
        meta = folder / "sweep.json"
        if meta.exists() and json.loads(meta.read_text(encoding="utf-8")).get("key") != key:
            raise ValueError(f"store = {str(folder)!r}: holds a different sweep; use a new "
                             "folder")
        write_atomic(meta, json.dumps({"key": key, "model": model, "grid": names,
                                       "chunks": len(tasks)}).encode("utf-8"))
        for i in range(len(tasks)):
            f = folder / f"chunk-{i:06d}.npy"
            if f.exists() and (not keep_series or (folder / f"series-{i:06d}.nc").exists()):
                done[i] = np.load(f)
                if done[i].shape != (len(tasks[i][2]), len(SUMMARY)):  # an older summary
                    del done[i]
    todo = [i for i in range(len(tasks)) if i not in done]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), initial=len(done), unit="chunk", desc="sweep",
                   disable=None)  # None: quiet unless the output is a terminal

    def finish(i: int, summary: np.ndarray) -> None:
        done[i] = summary
        if folder is not None:
            write_atomic(folder / f"chunk-{i:06d}.npy", lambda f: np.save(f, summary))
        if bar is not None:
            bar.update(1)

    def series_path(i: int) -> str | None:
        return str(folder / f"series-{i:06d}.nc") if keep_series else None

    if scheduler is None:
        for i in todo:
            finish(i, _chunk_task(model, tasks[i][0], tasks[i][1], t_end, options,
                                  series_path(i)))
    else:
        from distributed import as_completed

        client, cluster = dask_client(scheduler)
        try:
            futures = {client.submit(_chunk_task, model, tasks[i][0], tasks[i][1], t_end,
                                     options, series_path(i), pure=False): i for i in todo}
            for future in as_completed(futures):
                finish(futures[future], future.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if bar is not None:
        bar.close()
    for i, (_, _, where) in enumerate(tasks):
        for row, idx in enumerate(where):
            result[idx] = done[i][row]
    data = {}
    for c, (name, unit) in enumerate(SUMMARY.items()):
        arr = result[..., c]
        if name == "time_to_fall":
            arr = np.where(result[..., 0] == 1, arr, np.nan)
        data[name] = (names, arr, {"units": unit, "long_name": name.replace("_", " ")})
    return xr.Dataset(data, coords={k: (k, values[k], {"units": _unit(k)}) for k in names},
                      attrs={"model": model, "bicycle_name": bicycle.name,
                             "t_end_s": float(t_end), "chunks": len(tasks),
                             "chunks_computed": len(todo),
                             "chunks_reused": len(tasks) - len(todo)})


def _unit(key: str) -> str:
    """Give the unit of a swept parameter (a field of the description: as its schema says)."""
    if key == "speed":
        return "m/s"
    if key == "omega0" or key.endswith("_rate0"):
        return "rad/s"
    if key in INITIAL:
        return "rad"
    if key == "rider_mass":
        return "kg"
    from robi.bicycle.description import field_description, unit_of

    about = field_description(Bicycle, key.split("."))
    return (unit_of(about) or "") if about else ""
