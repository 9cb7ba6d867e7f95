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

from importlib import import_module

from robi._version import __version__

#: where each public name lives: imported on first use, so ``import robi`` (and ``robi --help``)
#: loads nothing it does not need (numba alone takes 0.15 s)
_WHERE = {
    "DHChain": "robi.arm.chain", "RobiModel": "robi.arm.model", "simulate": "robi.arm.simulate",
    "Bicycle": "robi.bicycle", "BicycleError": "robi.bicycle",
    "bicycle_json_schema": "robi.bicycle", "list_presets": "robi.bicycle", "load": "robi.bicycle",
    "save": "robi.bicycle",
    **dict.fromkeys(("Constant", "Expression", "InputError", "PiecewiseLinear", "PulseTrain",
                     "Ramp", "Sine", "Step", "parse_input"), "robi.inputs"),
    "SimulationError": "robi.integrate.checks",
    **dict.fromkeys(("Run", "read_netcdf", "to_csv", "to_netcdf"), "robi.integrate.result"),
    **dict.fromkeys(("kinds", "model_of", "register_model"), "robi.models"),
    "BicycleModel": "robi.protocol",
}


def __getattr__(name: str):
    """Import a public name on first use (PEP 562)."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'robi' has no attribute {name!r}")
    value = getattr(import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names (and the rest of the module's)."""
    return sorted({*globals(), *__all__})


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
