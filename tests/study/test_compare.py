"""Every model linearised through the model interface: eigenvalues against speed, where each is
self-stable (ends refined to round-off) and which mode crosses there."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import robi
from robi.arm.linearise import lean_steer_eigenvalues
from robi.models import model_of
from robi.study.compare import (
    compare,
    comparison_lines,
    crossing_modes,
    eigenvalues,
    self_stable,
)
from robi.whipple.measured import measured_bicycle

# a copy of ../shared/reference/meijaard2007-benchmark.json (the published numbers)
REF = json.loads((Path(__file__).parents[1] / "data" / "meijaard2007-benchmark.json")
                 .read_text(encoding="utf-8"))


class Damped:
    """ẍ + c(v) ẋ + x = 0 with c(v) = (v − 1)(v − 2)(v − 4)(v − 6): stable where c > 0."""

    def linearise(self, speed):
        c = (speed - 1) * (speed - 2) * (speed - 4) * (speed - 6)
        return np.array([[0.0, 1.0], [-1.0, -c]]), np.zeros((2, 1))


def test_the_ranges_are_where_every_real_part_is_negative_ends_to_round_off():
    """On a grid that misses every root, the ranges' ends are the roots of c(v) (Brent's
    method), and an end at the grid's edge is that edge; no modes named, none crossing."""
    speeds = np.linspace(0.0, 8.0, 37)
    got = self_stable(Damped(), speeds)
    want = [(0.0, 1.0), (2.0, 4.0), (6.0, 8.0)]
    assert len(got) == 3
    for (a, b), (c, d) in zip(got, want, strict=True):
        assert a == pytest.approx(c, abs=1e-12) and b == pytest.approx(d, abs=1e-12)
    assert self_stable(Damped(), np.linspace(2.5, 3.5, 5)) == [(2.5, 3.5)]
    assert self_stable(Damped(), np.linspace(1.2, 1.8, 5)) == []
    assert crossing_modes(Damped(), speeds, got) == [("", "")] * 3
    ev = eigenvalues(Damped(), [3.0])
    c = 2.0 * 1.0 * 1.0 * 3.0  # (3−1)(3−2)(3−4)(3−6)
    root = np.sqrt(c * c - 4.0)  # overdamped: λ² + c λ + 1 = 0, sorted by real part
    np.testing.assert_allclose(ev[0], [(-c - root) / 2, (-c + root) / 2], atol=1e-12)


def test_the_benchmark_is_self_stable_between_the_published_speeds():
    """The benchmark bicycle (BicycleParameters' measured one, through the model interface):
    weave and capsize speeds as Meijaard et al. (2007) publish them, named by the mode that
    crosses; the same as the linear model's own root finders on the weave and capsize roots."""
    bike = measured_bicycle("Benchmark")
    whipple = model_of(bike, "whipple")
    speeds = np.linspace(0.0, 10.0, 101)
    ((lo, hi),) = self_stable(whipple, speeds)
    assert lo == pytest.approx(REF["weave_speed"], abs=1e-9)
    assert hi == pytest.approx(REF["capsize_speed"], abs=1e-9)
    assert (lo, hi) == pytest.approx((whipple.linear.weave_speed, whipple.linear.capsize_speed),
                                     abs=1e-10)
    assert crossing_modes(whipple, speeds, [(lo, hi)]) == [("weave", "capsize")]
    ds = compare(bike, speeds)
    assert ds.attrs["whipple_stable_modes"] == "weave,capsize"
    assert ds.attrs["whipple_modes_at_top"].split(",") == whipple.mode_names(10.0)


def test_a_leaning_rider_and_robi():
    """With a leaning rider the range is the linear model's (every mode, the rider's too); ROBI,
    through its linearise, is its chain's linearisation at ω = v/R and never self-stable
    (det K < 0: Kelvin–Tait–Chetaev)."""
    bike = robi.load("thesis-2006").with_rider(mass=70.0, hinge={"stiffness": 400.0,
                                                                 "damping": 20.0})
    speeds = np.linspace(0.0, 10.0, 201)
    ds = compare(bike, speeds)
    whipple = model_of(bike, "whipple")
    assert (ds.attrs["whipple_stable_from"], ds.attrs["whipple_stable_to"]) == pytest.approx(
        whipple.linear.stable_speed_range, abs=1e-9)
    rigid = robi.load("robi-components")
    chain = lean_steer_eigenvalues(robi.RobiModel(rigid), speeds / rigid.geometry.wheel_radius)
    got = eigenvalues(model_of(rigid, "robi"), speeds)
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(chain), atol=1e-12)
    assert self_stable(model_of(rigid, "robi"), speeds) == []
    lines = comparison_lines(compare(rigid, speeds))
    assert lines[0].startswith("ROBI (thesis): not self-stable from 0 to 10 m/s")
    assert lines[1].startswith("Whipple (rolling): self-stable from 3.5503 to 4.8706 m/s")
    assert "rear wheel: components" in lines[1]
