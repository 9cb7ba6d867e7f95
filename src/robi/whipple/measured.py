"""Measured bicycles as benchmark parameters.

Read from the data the ``bicycleparameters`` package ships (Moore's measurements: Browser,
Crescendo, Fisher, Pista, Rigid, Silver, Yellow, …). The benchmark bicycle itself comes from the
published exact values (:func:`robi.whipple.benchmark_parameters`), not from that package's rounded
Benchmark file.

Files hold lines ``name = value+/-uncertainty``; the nominal values are used and the
uncertainties are returned beside them.
"""

from __future__ import annotations

from importlib.util import find_spec
from pathlib import Path

from robi.bicycle import Bicycle
from robi.whipple.linear import BenchmarkParameters, benchmark_parameters

__all__ = ["measured_bicycle", "measured_bicycles", "measured_parameters"]


def _data_dir() -> Path | None:
    # found, not imported: bicycleparameters' own import (uncertainties, its plotting) is slow
    # and nothing of it but its data is needed
    spec = find_spec("bicycleparameters")
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(list(spec.submodule_search_locations)[0]) / "app-data" / "bicycles"
    return folder if folder.is_dir() else None


def measured_bicycles() -> list[str]:
    """Names of the bicycles available (the benchmark first)."""
    folder = _data_dir()
    names = [] if folder is None else sorted(
        p.name for p in folder.iterdir() if (p / "Parameters" / f"{p.name}Benchmark.txt")
        .is_file() and p.name != "Benchmark")
    return ["Benchmark", *names]


def measured_parameters(name: str) -> tuple[BenchmarkParameters, dict[str, float]]:
    """(parameters, uncertainties) of a measured bicycle.

    "Benchmark" is the published set (no uncertainties).
    """
    if name == "Benchmark":
        return benchmark_parameters(), {}
    folder = _data_dir()
    path = None if folder is None else folder / name / "Parameters" / f"{name}Benchmark.txt"
    if path is None or not path.is_file():
        raise ValueError(f"bicycle = {name!r}: allowed: {', '.join(measured_bicycles())}")
    values, sigma = {}, {}
    for line in path.read_text(encoding="utf-8").splitlines():
        if "=" not in line:
            continue
        key, _, text = (part.strip() for part in line.partition("="))
        nominal, _, unc = text.partition("+/-")
        values[key] = float(nominal)
        if unc:
            sigma[key] = float(unc)
    fields = set(BenchmarkParameters.model_fields)
    return BenchmarkParameters(**{k: v for k, v in values.items() if k in fields}), sigma


def measured_bicycle(name: str) -> Bicycle:
    """Give a measured bicycle as a links-only ROBI bicycle description.

    Its rear wheel is given apart (``rear_wheel``), so that the Whipple model gets back exactly
    the measured parameters and ROBI's arm the same bodies. ValueError, saying which body and
    why, where a measured inertia is not a physical body's (principal moments that violate the
    triangle inequality): a ROBI bicycle file refuses such a body; the Whipple model runs it from
    its parameters (``robi whipple -b NAME``).
    """
    from robi.bicycle.rider import physical_inertia_problem
    from robi.whipple.convert import bicycle_from_benchmark

    p, _ = measured_parameters(name)
    for body, label in (("B", "rear frame"), ("H", "front frame")):
        inertia = [[getattr(p, f"I{body}xx"), 0.0, getattr(p, f"I{body}xz")],
                   [0.0, getattr(p, f"I{body}yy"), 0.0],
                   [getattr(p, f"I{body}xz"), 0.0, getattr(p, f"I{body}zz")]]
        problem = physical_inertia_problem(inertia)
        if problem is not None:
            raise ValueError(f"{name}: the measured {label} ({body}) is not a physical body: "
                             f"{problem}; a bicycle file refuses it (the Whipple model runs "
                             f"its parameters: robi whipple -b {name})")
    description = ("Meijaard et al. (2007), the benchmark bicycle (published values)"
                   if name == "Benchmark" else
                   f"{name}, measured by Moore (2012), from BicycleParameters' data")
    return bicycle_from_benchmark(p, name).model_copy(update={"description": description})
