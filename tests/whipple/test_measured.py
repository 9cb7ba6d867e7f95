"""Measured bicycles (bicycleparameters' data) through our linear model and through theirs."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.whipple import LinearWhipple, benchmark_parameters
from robi.whipple.convert import benchmark_from_bicycle
from robi.whipple.measured import measured_bicycle, measured_bicycles, measured_parameters

bp = pytest.importorskip("bicycleparameters.bicycle")

NAMES = [n for n in measured_bicycles() if n != "Benchmark"]


def test_the_measured_bicycles_are_there():
    for name in ("Browser", "Crescendo", "Fisher", "Pista", "Rigid", "Silver", "Yellow"):
        assert name in NAMES
    assert measured_parameters("Benchmark")[0] == benchmark_parameters()  # published, exact


@pytest.mark.parametrize("name", NAMES)
def test_matrices_and_eigenvalues_match_bicycleparameters(name):
    p, sigma = measured_parameters(name)
    assert len(sigma) >= 20 and all(s >= 0 for s in sigma.values())  # uncertainties too
    ours = LinearWhipple(p)
    theirs = bp.benchmark_par_to_canonical(p.model_dump())
    for a, b in zip(ours.matrices, theirs, strict=True):
        np.testing.assert_allclose(a, np.asarray(b, float), rtol=1e-12, atol=1e-12)
    for v in (1.0, 4.0, 7.5):
        A, _ = bp.ab_matrix(*theirs, v, p.g)
        want = np.sort_complex(np.linalg.eigvals(A))
        got = np.sort_complex(ours.eigenvalues(v))
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_unknown_bicycle_is_refused():
    with pytest.raises(ValueError, match="allowed: Benchmark, Browser"):
        measured_parameters("Penny-farthing")


#: measured inertias that are not a body's (a principal moment above the sum of the other two)
NOT_BODIES = {"Browser": "rear frame", "Yellow": "front frame", "Yellowrev": "front frame"}


@pytest.mark.parametrize("name", measured_bicycles())
def test_a_measured_bicycle_as_a_bicycle_file_gives_back_its_parameters(name):
    """The GUI's measured presets: bicycle file -> Whipple parameters, as measured, and their
    eigenvalues as BicycleParameters computes them from its own data."""
    if name in NOT_BODIES:
        with pytest.raises(ValueError, match=f"{NOT_BODIES[name]} .* is not a physical body"):
            measured_bicycle(name)
        return
    p, _ = measured_parameters(name)
    bike = robi.Bicycle.from_toml(measured_bicycle(name).to_toml())
    got = benchmark_from_bicycle(bike).parameters
    for k, v in p.model_dump().items():
        assert getattr(got, k) == pytest.approx(v, rel=1e-12, abs=1e-14), (name, k)
    theirs = bp.benchmark_par_to_canonical(p.model_dump())
    A, _ = bp.ab_matrix(*theirs, 5.0, p.g)
    np.testing.assert_allclose(np.sort_complex(LinearWhipple(got).eigenvalues(5.0)),
                               np.sort_complex(np.linalg.eigvals(A)), rtol=1e-9, atol=1e-9)
    robi.RobiModel(bike)  # and ROBI's arm builds from it (front wheel radius rF)
