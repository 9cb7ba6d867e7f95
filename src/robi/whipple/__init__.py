"""The Whipple–Carvallo bicycle of Meijaard et al. (2007): the validated benchmark beside ROBI."""

from robi.whipple.linear import (
    BenchmarkParameters,
    LinearWhipple,
    benchmark_parameters,
    eigenvalues,
    label_modes,
)

__all__ = ["BenchmarkParameters", "LinearWhipple", "benchmark_parameters", "eigenvalues",
           "label_modes"]
