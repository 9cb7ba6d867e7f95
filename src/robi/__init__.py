"""ROBI: bicycle dynamics as a 3-link Lagrange–Euler robot arm (lean, steer, front-wheel spin).

Public API::

    bike = robi.load("thesis-2006")          # a preset name or a TOML path
    model = robi.RobiModel(bike)             # DH chain, L-E terms, fast path
    ds = robi.simulate(model, t_end=10, omega0=40)   # xarray.Dataset of every output
"""

import hashlib as _hashlib
import os as _os
from pathlib import Path as _Path

import numba as _numba


def _numba_cache_dir() -> str:
    """A numba cache folder keyed by the package's sources.

    numba re-validates a cached function against its own file only; a function that calls into
    another module (the integrator into the generated kernel) would otherwise keep stale machine
    code after that module changes.
    """
    digest = _hashlib.sha1()
    for path in sorted(_Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    base = _Path(_os.environ.get("XDG_CACHE_HOME") or _Path.home() / ".cache")
    return str(base / "robi" / "numba" / digest.hexdigest()[:16])


_previous_cache_dir = _numba.config.CACHE_DIR
if not _os.environ.get("NUMBA_CACHE_DIR"):
    # read when each function is decorated, so it applies to ROBI's kernels only
    _numba.config.CACHE_DIR = _numba_cache_dir()

from robi.bicycle import Bicycle, BicycleError, bicycle_json_schema, list_presets, load, save
from robi.chain import DHChain
from robi.inputs import (
    Constant,
    Expression,
    InputError,
    PiecewiseLinear,
    PulseTrain,
    Ramp,
    Sine,
    Step,
    parse_input,
)
from robi.robi_model import RobiModel
from robi.simulate import SimulationError, __version__, simulate, to_csv, to_netcdf

_numba.config.CACHE_DIR = _previous_cache_dir

__all__ = [
    "Bicycle",
    "BicycleError",
    "Constant",
    "DHChain",
    "Expression",
    "InputError",
    "PiecewiseLinear",
    "PulseTrain",
    "Ramp",
    "RobiModel",
    "SimulationError",
    "Sine",
    "Step",
    "__version__",
    "bicycle_json_schema",
    "list_presets",
    "load",
    "parse_input",
    "save",
    "simulate",
    "to_csv",
    "to_netcdf",
]
