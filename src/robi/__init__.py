"""ROBI: bicycle dynamics as a 3-link Lagrange–Euler robot arm (lean, steer, front-wheel spin).

Public API::

    bike = robi.load("thesis-2006")          # a preset name or a TOML path
    model = robi.RobiModel(bike)             # DH chain, L-E terms, fast path
    ds = robi.simulate(model, t_end=10, omega0=40)   # xarray.Dataset of every output
"""

from robi.arm.chain import DHChain
from robi.arm.model import RobiModel
from robi.arm.simulate import SimulationError, __version__, simulate, to_csv, to_netcdf
from robi.bicycle import Bicycle, BicycleError, bicycle_json_schema, list_presets, load, save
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
