"""ROBI: bicycle dynamics as a 3-link Lagrange–Euler robot arm (lean, steer, front-wheel spin).

Beside it the validated Whipple–Carvallo bicycle, under one model interface and one sign
convention.

Public API::

    bike = robi.load("thesis-2006")          # a preset name or a TOML path
    model = robi.RobiModel(bike)             # DH chain, L-E terms, fast path
    run = robi.simulate(model, t_end=10, omega0=40)   # a robi.Run of every output
    whipple = robi.model_of(bike, "whipple")          # any registered model (robi.models)
    run = robi.simulation.simulate(whipple, t_end=10, speed=4.0, lean0=0.05)
"""

from robi._version import __version__
from robi.arm.chain import DHChain
from robi.arm.model import RobiModel
from robi.arm.simulate import simulate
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
from robi.integrate._common import SimulationError
from robi.integrate.result import Run, read_netcdf, to_csv, to_netcdf
from robi.models import kinds, model_of, register_model
from robi.protocol import BicycleModel

__all__ = [
    "Bicycle",
    "BicycleError",
    "BicycleModel",
    "Constant",
    "DHChain",
    "Expression",
    "InputError",
    "PiecewiseLinear",
    "PulseTrain",
    "Ramp",
    "RobiModel",
    "Run",
    "SimulationError",
    "Sine",
    "Step",
    "__version__",
    "bicycle_json_schema",
    "kinds",
    "list_presets",
    "load",
    "model_of",
    "parse_input",
    "read_netcdf",
    "register_model",
    "save",
    "simulate",
    "to_csv",
    "to_netcdf",
]
