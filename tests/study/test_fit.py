"""The thesis' simplified model: its published coefficients, and fitting it."""

from __future__ import annotations

import numpy as np
import pytest

import robi
from robi.arm.linearise import growth_rate_and_frequency, lean_steer_eigenvalues
from robi.study.fit import (
    THESIS_2006,
    CoefficientFunction,
    _columns,
    _projected,
    _separable,
    fit_coefficient,
    fit_run,
    simplified_form,
)

V0 = 0.355 * np.arange(10, 101, 10)
# spec §10: b and ω implied by the thesis' own fits, lean and steer
LEAN = ([2.842, 1.616, 1.019, 0.713, 0.545, 0.442, 0.373, 0.322, 0.281, 0.246],
        [1.03, 2.90, 4.77, 6.64, 8.51, 10.38, 12.26, 14.13, 16.00, 17.87])
STEER = ([3.063, 1.789, 1.075, 0.677, 0.459, 0.341, 0.282, 0.255, 0.247, 0.251],
         [-0.47, 1.58, 3.62, 5.67, 7.72, 9.77, 11.82, 13.86, 15.91, 17.96])


@pytest.mark.parametrize(("angle", "table"), [("lean", LEAN), ("steer", STEER)])
def test_thesis_coefficients_give_the_spec_table(angle, table):
    got = [THESIS_2006.coefficients(angle, v) for v in V0]
    np.testing.assert_allclose([c["b"] for c in got], table[0], atol=6e-4)
    np.testing.assert_allclose([c["omega"] for c in got], table[1], atol=6e-3)


def test_the_model_starts_from_upright_and_evaluates_both_angles():
    t = np.linspace(0, 3, 31)
    lean, steer = THESIS_2006.evaluate(21.3, t)
    assert lean[0] == 0.0 and steer[0] == 0.0 and lean.shape == steer.shape == t.shape
    c = THESIS_2006.coefficients("lean", 21.3)
    np.testing.assert_allclose(lean, c["A"] * np.sin(c["omega"] * t) + c["a"] * (
        np.exp(c["b"] * t) - 1))


def test_fit_run_recovers_known_parameters():
    t = np.linspace(0, 6, 600)
    x = simplified_form(t, 0.01, 6.0, 0.002, 0.7)
    f = fit_run(t, x, b0=0.5, omega0=5.5)
    for k, v in {"A": 0.01, "omega": 6.0, "a": 0.002, "b": 0.7}.items():
        assert f[k] == pytest.approx(v, rel=1e-5), k
    assert f["rmse"] < 1e-9


@pytest.mark.parametrize("t", [np.arange(900) * 0.01, np.arange(2063) * 0.005 + 0.37,
                               np.arange(7) * 0.5, np.array([0.0, 1.0]),
                               np.sort(np.random.default_rng(3).uniform(0, 9, 500))],
                         ids=["even", "even-offset", "short", "two", "uneven"])
@pytest.mark.parametrize(("omega", "b"), [(0.7, 0.3), (12.0, -0.5), (0.07, 3.0), (30.0, 0.01)])
def test_fit_columns_are_sine_and_expm1(t, omega, b):
    # the compiled columns (stepped on between fresh values on an even grid) against sin and
    # expm1 in long double; numpy's own double values are within 6e-14 of the same
    s, e = np.empty_like(t), np.empty_like(t)
    _columns(t, omega, b, s, e)
    tl = t.astype(np.longdouble)
    sin, expm1 = np.sin(np.longdouble(omega) * tl), np.expm1(np.longdouble(b) * tl)
    assert np.max(np.abs(s - sin)) < 3e-13
    assert np.max(np.abs(e - expm1) / np.maximum(1.0, np.abs(expm1))) < 3e-13


def test_projected_amplitudes_are_the_least_squares_ones():
    t = np.linspace(0, 8, 801)
    x = 0.02 * np.sin(3.0 * t) + 0.001 * np.expm1(0.4 * t) + 1e-4 * np.cos(7 * t)
    B = np.column_stack([np.sin(3.1 * t), np.expm1(0.38 * t)])
    c, r = _projected(t, x, 3.1, 0.38)
    np.testing.assert_allclose(c, np.linalg.lstsq(B, x, rcond=None)[0], rtol=1e-10)
    np.testing.assert_allclose(r, x - B @ c, atol=1e-15)
    # columns nearly parallel (ω t and b t): the compiled solve declines, the minimum-norm
    # solution is taken, and it fits as well as any
    s, e = np.empty_like(t), np.empty_like(t)
    assert not _separable(t, x, 1e-9, 1e-9, s, e, np.empty_like(t))[0]
    c, r = _projected(t, x, 1e-9, 1e-9)
    B = np.column_stack([np.sin(1e-9 * t), np.expm1(1e-9 * t)])
    best = x - B @ np.linalg.lstsq(B, x, rcond=None)[0]
    assert np.all(np.isfinite(c)) and np.linalg.norm(r) <= np.linalg.norm(best) * (1 + 1e-9)
    np.testing.assert_allclose(r, x - c[0] * s - c[1] * e, atol=1e-15)


@pytest.mark.parametrize(
    ("kind", "params"),
    [("exp2", (4.594, -0.2206, 0.8408, -0.0348)), ("poly1", (0.527, -0.8403)),
     ("gauss3", (0.074, 9.58, 0.88, 0.0079, 23.9, 13.5, 0.011, 14.6, 3.7))],
)
def test_fit_coefficient_recovers_each_form(kind, params):
    v = np.linspace(3.55, 35.5, 60)
    truth = CoefficientFunction(kind, params)
    fitted = fit_coefficient(kind, v, truth(v), p0=None if kind != "gauss3" else tuple(
        p * 1.05 for p in params))
    np.testing.assert_allclose(fitted(v), truth(v), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(("kind", "params"), [
    ("exp2", (4.594, -0.2206, 0.8408, -0.0348)),
    ("gauss3", (0.074, 9.58, 0.88, 0.0079, 23.9, 13.5, 0.011, 14.6, 3.7))])
def test_coefficient_fits_use_the_analytic_jacobian(kind, params, monkeypatch):
    """∂form/∂p against central differences, and the fit evaluating the form once a step
    (before: forward differences, 62 evaluations of gauss3 where 8 now do)."""
    from robi.study import fit

    v = np.linspace(3.55, 35.5, 60)
    p = np.asarray(params)
    J = fit._jacobian(kind, p, v)
    assert J.shape == (v.size, p.size)
    for k in range(p.size):
        h = 1e-6 * max(abs(p[k]), 1e-3)
        up, down = p.copy(), p.copy()
        up[k] += h
        down[k] -= h
        numeric = (fit._evaluate(kind, up, v) - fit._evaluate(kind, down, v)) / (2 * h)
        np.testing.assert_allclose(J[:, k], numeric, rtol=1e-6, atol=1e-9 * np.abs(J).max())
    calls = []
    evaluate = fit._evaluate
    monkeypatch.setattr(fit, "_evaluate", lambda *a: calls.append(1) or evaluate(*a))
    truth = CoefficientFunction(kind, params)
    fitted = fit_coefficient(kind, v, truth(v), p0=tuple(x * 1.05 for x in params))
    np.testing.assert_allclose(fitted(v), truth(v), rtol=1e-6, atol=1e-9)
    assert len(calls) < 3 * p.size, len(calls)


def test_a_coefficient_fit_the_analytic_path_misses_is_fitted_by_differences(monkeypatch):
    """exp2 through a per-run amplitude falling over four decades (7 speeds of the thesis
    bicycle): MINPACK's lmder with the analytic Jacobian runs out of evaluations where the
    forward differences of lmdif converge; the fit then takes that path (before the
    fallback: RuntimeError, and the study had no coefficient model at all)."""
    import scipy.optimize

    from robi.study import fit

    v = np.array([3.55, 7.1, 10.65, 14.2, 17.75, 21.3, 24.85])
    a = np.array([5.60310850e-03, 3.94896819e-03, 1.41114768e-04, 7.41210138e-05,
                  8.47304317e-06, 2.27664163e-06, 8.00497912e-07])
    paths = []
    curve_fit = scipy.optimize.curve_fit

    def spy(*args, **kw):
        paths.append("jacobian" if "jac" in kw else "differences")
        return curve_fit(*args, **kw)

    monkeypatch.setattr(scipy.optimize, "curve_fit", spy)
    fitted = fit.fit_coefficient("exp2", v, a)
    assert paths == ["jacobian", "differences"]
    sigma = np.abs(a) + 1e-3 * a.max()
    assert np.sqrt(np.mean(((fitted(v) - a) / sigma) ** 2)) < 0.5  # as the old fit: 0.36


@pytest.mark.parametrize("omega0", [60.0, 100.0])
def test_fitting_a_full_run(model, omega0):
    ds = robi.simulate(model, 30.0, omega0, method="DOP853", rtol=1e-10, atol=1e-12,
                       output_dt=0.005)
    keep = np.abs(ds.lean) < 0.2
    b, w = growth_rate_and_frequency(lean_steer_eigenvalues(model, omega0))
    f = fit_run(ds.time[keep], ds.lean[keep], b0=b[0], omega0=w[0])
    assert f["omega"] == pytest.approx(w[0], rel=0.02)  # the oscillation is the linear one
    assert f["rmse"] < 0.05 * np.max(np.abs(ds.lean[keep]))


def test_bad_coefficient_functions_are_refused():
    with pytest.raises(ValueError, match="kind = 'exp3'"):
        CoefficientFunction("exp3", (1.0,))
    with pytest.raises(ValueError, match="exp2 takes 4 numbers"):
        CoefficientFunction("exp2", (1.0, 2.0))
