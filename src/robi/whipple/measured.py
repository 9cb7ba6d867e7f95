"""Measured bicycles as benchmark parameters.

Read from the data the ``bicycleparameters`` package ships (Moore's measurements: Browser,
Crescendo, Fisher, Pista, Rigid, Silver, Yellow, …). The benchmark bicycle itself comes from the
published exact values (:func:`robi.whipple.benchmark_parameters`), not from that package's rounded
Benchmark file.

Files hold lines ``name = value+/-uncertainty``; the nominal values are used and the
uncertainties are returned beside them.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from robi.whipple.linear import BenchmarkParameters, benchmark_parameters

__all__ = ["measured_bicycles", "measured_parameters"]


def _data_dir() -> Path | None:
    try:
        return Path(str(resources.files("bicycleparameters") / "app-data" / "bicycles"))
    except ModuleNotFoundError:
        return None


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
