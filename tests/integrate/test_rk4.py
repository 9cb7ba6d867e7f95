"""The fixed-step RK4 of the compiled integrator on y' = −k·y, whose RK4 solution is known in
closed form: each step multiplies y by R(h) = 1 − kh + (kh)²/2 − (kh)³/6 + (kh)⁴/24."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest

from robi._jit import jit
from robi.inputs import compile_inputs
from robi.integrate import rk

# the whole file: its test model's integrator is compiled afresh in every process (numba
# caches only the package's own), half a minute: `make check` leaves it out
pytestmark = pytest.mark.slow

class _Decay(NamedTuple):
    k: np.ndarray


@jit(inline=True)
def _rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    out[row, 0] = -dynamics.k[0] * y[0]


@jit
def _workspace(dynamics):
    return np.zeros(1)


rk.register_dynamics(_Decay, _rhs, _workspace)
K = 2.0


def _rk4(first_step: float, t_eval: np.ndarray, fall: float = 10.0, y0: float = 1.0):
    return rk.integrate(np.array([y0]), 0.0, 1.0, t_eval, 1e-9, 1e-9, np.inf, first_step,
                        np.array([fall]), rk.LEAN_EVENT, rk.TABLEAUX["RK4"],
                        _Decay(np.array([K])), compile_inputs(None, n=1).arrays, 1000)


def _factor(h: float) -> float:
    z = -K * h
    return 1 + z + z * z / 2 + z**3 / 6 + z**4 / 24


def test_equal_steps_give_the_closed_form_rk4_solution():
    # 0.3 s asked for: four equal steps of 0.25 s cover the second
    status, t_out, Y, n, _, nfev, steps, rejected = _rk4(0.3, np.array([0.5, 1.0]))
    assert (status, n, steps, rejected) == (0, 2, 4, 0)
    assert abs(Y[0, 0] - _factor(0.25) ** 2) < 1e-15  # an output time at a step's end
    assert abs(Y[1, 0] - _factor(0.25) ** 4) < 1e-15
    assert nfev == 4 * 4  # four stages a step: the last step's end slope is not needed
    # order 4: the error against exp(−2) falls 16-fold when the step halves
    e1 = abs(_rk4(0.05, np.array([1.0]))[2][0, 0] - math.exp(-K))
    e2 = abs(_rk4(0.025, np.array([1.0]))[2][0, 0] - math.exp(-K))
    assert 15 < e1 / e2 < 17
    # an output inside a step: the cubic Hermite between the step's ends and end slopes
    y = _rk4(0.25, np.array([0.6]))[2][0, 0]
    a, b = _factor(0.25) ** 2, _factor(0.25) ** 3  # the state at 0.5 and 0.75 s
    x, h = 0.4, 0.25
    d, sa, sb = b - a, -K * a * h, -K * b * h
    assert abs(y - (a + x * (sa + x * (3 * d - 2 * sa - sb + x * (sa + sb - 2 * d))))) < 1e-15


def test_an_event_inside_a_step_is_found_on_the_hermite_extension():
    # y' = +2 y from 0.1: |y| reaches the limit 0.5 at t = ln 5 / 2 = 0.805 s, inside a step
    status, t_out, Y, n, t_event, *_ = rk.integrate(
        np.array([0.1]), 0.0, 1.0, np.array([1.0]), 1e-9, 1e-9, np.inf, 0.05,
        np.array([0.5]), rk.LEAN_EVENT, rk.TABLEAUX["RK4"], _Decay(np.array([-K])),
        compile_inputs(None, n=1).arrays, 1000)
    want = math.log(5.0) / K  # 0.1·e^{2t} = 0.5
    assert status == 1 and abs(t_event - want) < 1e-6
    assert abs(Y[n - 1, 0] - 0.5) < 1e-12  # the state at the event is on the limit


def test_no_step_size_is_refused_not_looped_on():
    status, _, _, _, _, nfev, steps, _ = _rk4(0.0, np.array([1.0]))
    assert (status, steps, nfev) == (-1, 0, 1)  # before: steps of 0 s until max_steps
