"""Sweeps: many ROBI runs over a grid of parameters, as one xarray Dataset.

The runs of one bicycle go through the compiled integrator in a parallel numba loop (threads,
no Python per run), and each run is reduced to a summary: status, time to fall, lean-rate sign
changes, largest |lean|, final wheel rate, function evaluations. Parameters that change the
bicycle (the rider's mass, any field of the description given by its dotted path) make one model
per value. The result has one dimension per swept parameter.

Dask distribution over a cluster is not here yet (issue 4); this is the kernel it will call.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numba as nb
import numpy as np
import xarray as xr

from robi import integrator
from robi.bicycle import Bicycle
from robi.inputs import compile_inputs
from robi.robi_model import RobiModel

__all__ = ["INITIAL", "SUMMARY", "run_batch", "sweep"]

#: initial-condition parameters a sweep can vary (rad, rad/s)
INITIAL = ("lean0", "steer0", "wheel_angle0", "lean_rate0", "steer_rate0", "omega0")
#: the per-run summary, with units
SUMMARY = {"status": "1", "time_to_fall": "s", "sign_changes": "1", "max_abs_lean": "rad",
           "final_wheel_rate": "rad/s", "nfev": "1"}


@nb.njit(parallel=True, cache=True, nogil=True)
def _batch(Y0, t_end, times, rtol, atol, fall_angle, kind, n_stages, error_order, A, B, C, E,
           E3, P, dynamics, prog, max_steps, out):  # pragma: no cover - compiled
    for i in nb.prange(Y0.shape[0]):
        status, t_out, Y_out, n_out, t_event, nfev, nacc, nrej = integrator.integrate(
            Y0[i], 0.0, t_end, times, rtol, atol, np.inf, 0.0, fall_angle, 0, kind, n_stages,
            error_order, A, B, C, E, E3, P, dynamics, prog, max_steps)
        changes = 0
        last = 0.0
        biggest = 0.0
        for k in range(n_out):
            v = Y_out[k, 3]
            if abs(v) > 1e-12:
                if last != 0.0 and (v > 0) != (last > 0):
                    changes += 1
                last = v
            biggest = max(biggest, abs(Y_out[k, 0]))
        out[i, 0] = status
        out[i, 1] = t_event
        out[i, 2] = changes
        out[i, 3] = biggest
        out[i, 4] = Y_out[n_out - 1, 5] if n_out > 0 else np.nan
        out[i, 5] = nfev


def run_batch(model: RobiModel, initial: np.ndarray, t_end: float, method: str = "DOP853",
              rtol: float = 1e-9, atol: float = 1e-9, fall_angle: float = math.pi / 2,
              output_dt: float = 0.01, torques=None, max_steps: int = 10_000_000
              ) -> np.ndarray:
    """Summaries (columns as :data:`SUMMARY`) of runs from each row of ``initial`` =
    (χ, ψ, θ, χ̇, ψ̇, θ̇) (rad, rad/s); sign changes and |lean| are read every ``output_dt``."""
    if method not in integrator.COMPILED_METHODS:
        raise ValueError(f"method = {method!r}: allowed: {', '.join(integrator.COMPILED_METHODS)}")
    Y0 = np.ascontiguousarray(initial, dtype=float)
    if Y0.ndim != 2 or Y0.shape[1] != 6 or not np.all(np.isfinite(Y0)):
        raise ValueError("initial: allowed: an (n, 6) array of finite initial states")
    if not (math.isfinite(t_end) and t_end > 0 and output_dt > 0):
        raise ValueError(f"t_end = {t_end!r}, output_dt = {output_dt!r}: must be > 0 s")
    tab = integrator.TABLEAUX[method]
    prog = compile_inputs(torques)
    times = np.arange(0.0, t_end + 0.5 * output_dt, output_dt)
    out = np.zeros((Y0.shape[0], len(SUMMARY)))
    _batch(Y0, float(t_end), times, float(rtol), float(atol), float(fall_angle), tab.kind,
           tab.n_stages, tab.error_order, tab.A, tab.B, tab.C, tab.E, tab.E3, tab.P,
           model.kernel.dynamics, (prog.ops, prog.args, prog.starts, prog.pool), max_steps, out)
    return out


def _with_field(bicycle: Bicycle, path: str, value: float) -> Bicycle:
    if path == "rider_mass":
        return bicycle.without_rider() if value == 0 else bicycle.with_rider(mass=float(value))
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


def sweep(bicycle: Bicycle, grid: Mapping[str, Sequence[float]], t_end: float = 10.0,
          **options) -> xr.Dataset:
    """Run every combination of ``grid`` and return the summaries, one dimension per parameter.

    Keys are initial conditions (:data:`INITIAL`; ``omega0`` defaults to 40 rad/s, the others
    to 0), ``rider_mass`` (kg; 0 = no rider) or a dotted field of the description such as
    ``geometry.steer_axis_tilt``. ``options`` go to :func:`run_batch`.

    >>> from robi import load
    >>> ds = sweep(load("thesis-2006"), {"omega0": [10.0, 60.0]}, t_end=8.0)
    >>> ds.time_to_fall.round(2).values.tolist()
    [1.65, 6.5]
    """
    if not grid:
        raise ValueError("grid: allowed: at least one parameter with a list of values")
    names = list(grid)
    values = {k: np.asarray(list(v), float) for k, v in grid.items()}
    for k, v in values.items():
        if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"grid[{k!r}]: allowed: a non-empty list of finite numbers")
    model_keys = [k for k in names if k not in INITIAL]
    ic_keys = [k for k in names if k in INITIAL]
    shape = tuple(values[k].size for k in names)
    result = np.full((*shape, len(SUMMARY)), np.nan)
    for combo in itertools.product(*(range(values[k].size) for k in model_keys)):
        bike = bicycle
        for k, j in zip(model_keys, combo, strict=True):
            bike = _with_field(bike, k, values[k][j])
        model = RobiModel(bike)
        ic_index = list(itertools.product(*(range(values[k].size) for k in ic_keys)))
        Y0 = np.zeros((len(ic_index), 6))
        Y0[:, 5] = 40.0
        for row, idx in enumerate(ic_index):
            for k, j in zip(ic_keys, idx, strict=True):
                Y0[row, INITIAL.index(k)] = values[k][j]
        summary = run_batch(model, Y0, t_end, **options)
        for row, idx in enumerate(ic_index):
            full = dict(zip(model_keys, combo, strict=True)) | dict(zip(ic_keys, idx,
                                                                        strict=True))
            result[tuple(full[k] for k in names)] = summary[row]
    data = {}
    for c, (name, unit) in enumerate(SUMMARY.items()):
        arr = result[..., c]
        if name == "time_to_fall":
            arr = np.where(result[..., 0] == 1, arr, np.nan)
        data[name] = (names, arr, {"units": unit, "long_name": name.replace("_", " ")})
    return xr.Dataset(data, coords={k: (k, values[k]) for k in names},
                      attrs={"bicycle_name": bicycle.name, "t_end_s": float(t_end)})

