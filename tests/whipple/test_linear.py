"""The linearised Whipple bicycle against Meijaard et al. (2007)'s published numbers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robi.whipple import BenchmarkParameters, LinearWhipple, benchmark_parameters, label_modes

# a copy of ../shared/reference/meijaard2007-benchmark.json (the published numbers)
DATA = Path(__file__).parents[1] / "data" / "meijaard2007-benchmark.json"
REF = json.loads(DATA.read_text(encoding="utf-8"))
SHARED = Path(__file__).parents[3] / "shared" / "reference" / "meijaard2007-benchmark.json"


@pytest.mark.skipif(not SHARED.exists(), reason="../shared/reference not beside the checkout")
def test_copy_of_the_reference_is_current():
    assert json.loads(SHARED.read_text(encoding="utf-8")) == REF


@pytest.fixture(scope="module")
def bike() -> LinearWhipple:
    return LinearWhipple(BenchmarkParameters(**REF["parameters"]))


def test_shipped_parameters_are_the_published_ones():
    assert benchmark_parameters().model_dump() == REF["parameters"]


@pytest.mark.parametrize("name", ["M", "C1", "K0", "K2"])
def test_matrices(bike, name):
    got = dict(zip(["M", "C1", "K0", "K2"], bike.matrices, strict=True))[name]
    np.testing.assert_allclose(got, REF[name], rtol=1e-12, atol=1e-12)


def test_weave_and_capsize_speeds(bike):
    assert bike.weave_speed == pytest.approx(REF["weave_speed"], rel=1e-12)
    assert bike.capsize_speed == pytest.approx(REF["capsize_speed"], rel=1e-12)


def test_eigenvalues_at_5_m_per_s(bike):
    want = np.array([complex(*e) for e in REF["eigenvalues_at_5_m_per_s"]])
    got = bike.eigenvalues(5.0)
    for w in want:
        assert np.min(np.abs(got - w)) < 1e-12 * max(1.0, abs(w))
    modes = label_modes(got)[0]
    assert modes["castering"] == pytest.approx(-14.07838969279822, abs=1e-12)
    assert modes["capsize"] == pytest.approx(-0.32286642900409, abs=1e-12)
    assert modes["weave"].imag == pytest.approx(4.46486771378823, abs=1e-12)


def test_vectorised_over_speed_equals_one_at_a_time(bike):
    v = np.linspace(0.0, 10.0, 101)
    batch = bike.eigenvalues(v)
    for k in (0, 37, 100):
        np.testing.assert_allclose(batch[k], bike.eigenvalues(v[k]), atol=1e-12)


def test_the_batched_grid_is_the_speed_by_speed_one(bike):
    """weave/capsize speeds bracket their crossing on a grid evaluated in one batch."""
    grid = np.linspace(0.01, 50, 400)
    for oscillating, one in ((True, bike._weave_real), (False, bike._capsize_real)):
        np.testing.assert_array_equal(bike._grid_reals(grid, oscillating),
                                      [one(v) for v in grid])


def test_self_stable_exactly_between_weave_and_capsize(bike):
    v = np.linspace(0.5, 9.0, 400)
    stable = (bike.eigenvalues(v).real < 0).all(axis=-1)
    inside = (v > bike.weave_speed) & (v < bike.capsize_speed)
    assert np.array_equal(stable, inside)


def test_bad_parameters_are_refused():
    data = dict(REF["parameters"], mB=-1.0)
    with pytest.raises(ValueError, match="mB"):
        BenchmarkParameters(**data)
