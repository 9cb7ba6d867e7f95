"""The thesis' simplified lean and steer model (its §4.2; spec §10), and fitting it to runs.

    χ(v0, t) = A(v0)·sin(ω(v0)·t) + a(v0)·(e^{b(v0)·t} − 1)        (rad; the same form for ψ)

with v0 the initial *linear* speed (m/s, spec §10), t in s, ω and b in 1/s. The coefficient
functions of v0 take MATLAB cftool's forms: ``exp2`` (p0·e^{p1 v} + p2·e^{p3 v}), ``poly1``
(p0·v + p1) and ``gauss3`` (Σ p_{3k}·exp(−((v − p_{3k+1})/p_{3k+2})²)).
:data:`THESIS_2006` holds the thesis' published coefficients as decoded in the spec.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from robi._jit import jit

__all__ = ["THESIS_2006", "CoefficientFunction", "SimplifiedModel", "fit_coefficient",
           "fit_run", "simplified_form"]

KINDS = {"exp2": 4, "poly1": 2, "gauss3": 9}


def _evaluate(kind: str, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    if kind == "exp2":
        return p[0] * np.exp(p[1] * v) + p[2] * np.exp(p[3] * v)
    if kind == "poly1":
        return p[0] * v + p[1]
    return sum(p[3 * k] * np.exp(-(((v - p[3 * k + 1]) / p[3 * k + 2]) ** 2)) for k in range(3))


def _jacobian(kind: str, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """∂ :func:`_evaluate` / ∂p at each v: shape (len(v), len(p)) (exp2 and gauss3)."""
    if kind == "exp2":
        e1, e2 = np.exp(p[1] * v), np.exp(p[3] * v)
        return np.column_stack([e1, p[0] * v * e1, e2, p[2] * v * e2])
    columns = []
    for k in range(3):
        a, b, c = p[3 * k:3 * k + 3]
        z = (v - b) / c
        g = np.exp(-z * z)
        columns += [g, a * g * 2 * z / c, a * g * 2 * z * z / c]
    return np.column_stack(columns)


@dataclass(frozen=True)
class CoefficientFunction:
    """One coefficient as a function of the initial linear speed v0 (m/s)."""

    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        """Check the form and its number of parameters."""
        if self.kind not in KINDS:
            raise ValueError(f"kind = {self.kind!r}: allowed: {', '.join(KINDS)}")
        if len(self.params) != KINDS[self.kind]:
            raise ValueError(f"params: {self.kind} takes {KINDS[self.kind]} numbers, "
                             f"got {len(self.params)}")

    def __call__(self, v0: np.ndarray | float) -> np.ndarray:
        """Evaluate the coefficient at initial speeds v0 (m/s)."""
        return _evaluate(self.kind, np.asarray(self.params, float), np.asarray(v0, float))


def simplified_form(t: np.ndarray, A: float, omega: float, a: float, b: float) -> np.ndarray:
    """A·sin(ω t) + a·(e^{b t} − 1) (rad) at times t (s)."""
    return A * np.sin(omega * t) + a * np.expm1(b * t)


@dataclass(frozen=True)
class SimplifiedModel:
    """Lean and steer, each with coefficient functions A, omega, a, b of v0 (m/s)."""

    lean: dict[str, CoefficientFunction]
    steer: dict[str, CoefficientFunction]

    def coefficients(self, angle: str, v0: float) -> dict[str, float]:
        """Give A (rad), omega (rad/s), a (rad) and b (1/s) of ``angle`` at v0 (m/s).

        ``angle`` is "lean" or "steer".
        """
        if angle not in ("lean", "steer"):
            raise ValueError(f"angle = {angle!r}: allowed: lean, steer")
        return {k: float(f(v0)) for k, f in getattr(self, angle).items()}

    def evaluate(self, v0: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lean, steer) in rad at times t (s), for initial linear speed v0 (m/s).

        >>> lean, steer = THESIS_2006.evaluate(14.2, np.array([0.0, 1.0]))
        >>> float(lean[0]), float(steer[0])
        (0.0, 0.0)
        """
        t = np.asarray(t, float)
        return tuple(simplified_form(t, **self.coefficients(angle, v0))
                     for angle in ("lean", "steer"))


def _cf(kind: str, *params: float) -> CoefficientFunction:
    return CoefficientFunction(kind, tuple(params))


#: The thesis' published coefficients (spec §10; v0 in m/s).
THESIS_2006 = SimplifiedModel(
    lean={
        "A": _cf("exp2", 0.00445, -0.1719, 0.001828, -0.0365),
        "omega": _cf("poly1", 0.5270, -0.8403),
        "a": _cf("exp2", -4.928e-5, 0.0331, 0.002616, -0.2865),
        "b": _cf("exp2", 4.594, -0.2206, 0.8408, -0.0348),
    },
    steer={
        "A": _cf("gauss3", 0.074, 9.5779, 0.8804, 0.007863, 23.8951, 13.4723, 0.01106, 14.6402,
                 3.7097),
        "omega": _cf("poly1", 0.5769, -2.52),
        "a": _cf("exp2", -0.002464, 0.0321, 0.3815, -0.3730),
        "b": _cf("exp2", 5.218, -0.1612, 0.1096, 0.0214),
    },
)


#: on an evenly spaced grid the columns are stepped on by a rotation and a product, their
#: values taken afresh every this many samples (so errors cannot grow beyond 32 steps' worth)
_RESTART = 32


@jit
def _columns(t, omega, b, s, e):  # pragma: no cover - compiled
    """Fill s = sin(ω t) and e = e^{b t} − 1 (ω in rad/s, b in 1/s, t in s).

    On an evenly spaced ``t`` (to 1e-9 of its step), 31 of every 32 samples come from the one
    before: sin and cos by the rotation through ω·dt, and e_{i} = e_{i−1}·e^{b dt} + (e^{b dt}
    − 1), which keeps expm1's accuracy near 0. Within 1.1e-13 of sin and expm1 taken in long
    double (numpy's own: 5.7e-14; the rest is the sample times' rounding, which the even grid
    smooths; tested to 3e-13). numpy's sine alone was 40 of the 60 µs of a residual on the
    study's median run of 900 samples; the whole residual now takes 17 µs.
    """
    n = t.shape[0]
    even = n > 2
    dt = (t[n - 1] - t[0]) / (n - 1) if n > 1 else 0.0
    for i in range(1, n):
        if not abs(t[i] - t[i - 1] - dt) <= 1e-9 * abs(dt):
            even = False
            break
    if not even:
        for i in range(n):
            s[i], e[i] = math.sin(omega * t[i]), math.expm1(b * t[i])
        return
    cd, sd = math.cos(omega * dt), math.sin(omega * dt)
    q1 = math.expm1(b * dt)
    q = q1 + 1.0
    c = 0.0
    for i in range(n):
        if i % _RESTART == 0:
            s[i], c, e[i] = math.sin(omega * t[i]), math.cos(omega * t[i]), math.expm1(b * t[i])
        else:
            si = s[i - 1]
            s[i] = si * cd + c * sd
            c = c * cd - si * sd
            e[i] = e[i - 1] * q + q1


@jit
def _separable(t, x, omega, b, s, e, r):  # pragma: no cover - compiled
    """Give (ok, A, a): the amplitudes for fixed ω and b, with the residual into ``r``.

    ok is False where the two columns are nearly parallel (then nothing is solved). The
    columns sin(ω t) and e^{b t} − 1 go into ``s`` and ``e`` (:func:`_columns`); the 2×2
    normal equations are solved on the columns scaled to unit length.
    """
    _columns(t, omega, b, s, e)
    ss = ee = se = sx = ex = 0.0
    for i in range(t.shape[0]):
        si, ei = s[i], e[i]
        ss += si * si
        ee += ei * ei
        se += si * ei
        sx += si * x[i]
        ex += ei * x[i]
    ns, ne = math.sqrt(ss), math.sqrt(ee)
    ns, ne = ns if ns > 0.0 else 1.0, ne if ne > 0.0 else 1.0
    se, sx, ex = se / (ns * ne), sx / ns, ex / ne
    det = 1.0 - se * se
    if not det > 1e-12:
        return False, 0.0, 0.0
    A, a = (sx - se * ex) / det / ns, (ex - se * sx) / det / ne
    for i in range(t.shape[0]):
        r[i] = x[i] - A * s[i] - a * e[i]
    return True, A, a


def _projected(t: np.ndarray, x: np.ndarray, omega: float, b: float,
               scratch: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """For fixed ω and b, the best (A, a) by linear least squares, and the residual.

    The form is linear in A and a (variable projection): only ω and b are searched. The 2×2
    normal equations are solved on columns scaled to unit length (well conditioned unless
    the two columns are nearly parallel, where the minimum-norm solution is taken). Compiled
    (:func:`_separable`).
    """
    s, e = scratch if scratch is not None else (np.empty_like(t), np.empty_like(t))
    r = np.empty_like(t)
    ok, A, a = _separable(t, x, omega, b, s, e, r)
    if ok:
        return np.array([A, a]), r
    ns, ne = float(np.linalg.norm(s)) or 1.0, float(np.linalg.norm(e)) or 1.0
    B = np.column_stack([s / ns, e / ne])
    c = np.linalg.lstsq(B, x, rcond=None)[0] / np.array([ns, ne])
    return c, x - c[0] * s - c[1] * e


def fit_run(t: np.ndarray, x: np.ndarray, b0: float = 1.0, omega0: float = 1.0
            ) -> dict[str, float]:
    """Fit A·sin(ω t) + a·(e^{b t} − 1) to one angle's time series (t s, x rad).

    ``b0`` and ``omega0`` are starting guesses (1/s), e.g. the linearised model's growth rate
    and frequency. The fit is separable: for each (ω, b) the amplitudes A and a are a linear
    least-squares solution, so only ω and b are searched (MINPACK's Levenberg–Marquardt,
    ``lmdif``, from four starts near the guesses, the best kept; ω ≥ 0.1·omega0). Returns A,
    omega, a, b and the fit's rmse (rad).
    """
    # leastsq calls lmdif, whose forward differences are taken in Fortran: least_squares'
    # Jacobians in Python cost as much again as the residuals (2.4 s against 1.1 s for the
    # study's 44 fits, the same minima)
    from scipy.optimize import leastsq

    t, x = np.asarray(t, float), np.asarray(x, float)
    if t.shape != x.shape or t.ndim != 1 or t.size < 6:
        raise ValueError("t and x: allowed: two 1-D arrays of the same length, at least 6")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise ValueError("t and x: allowed: finite numbers")
    span = max(float(t[-1] - t[0]), 1e-12)
    # keep e^{b t} finite over the window: |b| below ~700 / span
    b_cap = 600.0 / span
    # ω stays above a tenth of the guess (as ω → 0, A·sin(ω t) → A·ω·t and A runs off to
    # infinity along a valley of equal fits) and |b| below b_cap: searched as ω = ω_min + p²,
    # b = b_cap·tanh(q / b_cap), so MINPACK's Levenberg–Marquardt (no bounds) can search them
    omega_min = 0.1 * abs(omega0)

    def unpack(z: np.ndarray) -> tuple[float, float]:
        return omega_min + z[0] * z[0], b_cap * math.tanh(z[1] / b_cap)

    scratch = (np.empty_like(t), np.empty_like(t))

    def residual(z: np.ndarray) -> np.ndarray:
        return _projected(t, x, *unpack(z), scratch)[1]

    best = None
    for omega_start, b_start in ((omega0, b0), (omega0, 0.5 * b0), (1.1 * omega0, b0),
                                 (0.9 * omega0, b0)):
        w = max(abs(omega_start) - omega_min, 1e-6)
        bs = float(np.clip(b_start, -0.99 * b_cap, 0.99 * b_cap))
        start = np.array([math.sqrt(w), b_cap * math.atanh(bs / b_cap)])
        with np.errstate(over="ignore", invalid="ignore"):
            z, _, info, _, _ = leastsq(residual, start, full_output=True, xtol=1e-14,
                                       ftol=1e-14, gtol=1e-14, maxfev=4000)
        if not np.all(np.isfinite(info["fvec"])):
            continue
        r = float(np.sqrt(np.mean(info["fvec"] ** 2)))
        if best is None or r < best[1]:
            best = (unpack(z), r)
    if best is None:
        raise ValueError("fit_run: the fit did not converge")
    (omega, b), rmse = best
    (A, a), _ = _projected(t, x, omega, b)
    return {"A": float(A), "omega": float(omega), "a": float(a), "b": float(b), "rmse": rmse}


def fit_coefficient(kind: str, v0: np.ndarray, values: np.ndarray,
                    p0: tuple[float, ...] | None = None) -> CoefficientFunction:
    """Fit a coefficient function of ``kind`` (exp2, poly1, gauss3) to values against v0."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: allowed: {', '.join(KINDS)}")
    v0, values = np.asarray(v0, float), np.asarray(values, float)
    if kind == "poly1":
        slope, intercept = np.polyfit(v0, values, 1)
        return CoefficientFunction(kind, (float(slope), float(intercept)))
    if p0 is None:
        if kind == "exp2":
            p0 = (values[0], -0.1, values[-1], -0.01)
        else:
            order = np.argsort(values)[::-1]
            span = float(np.ptp(v0)) or 1.0
            p0 = tuple(x for k in order[:3] for x in (values[k], v0[k], span / 4))
    # relative weights: coefficients span orders of magnitude across speeds
    sigma = np.abs(values) + 1e-3 * float(np.max(np.abs(values)))
    from scipy.optimize import OptimizeWarning, curve_fit

    with np.errstate(over="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        def form(v, *q):
            return _evaluate(kind, np.asarray(q), v)

        try:  # analytic Jacobians: Levenberg–Marquardt then evaluates the form once a step,
            # not once per parameter more (9 for gauss3) by forward differences
            p, _ = curve_fit(form, v0, values, p0=p0, sigma=sigma, maxfev=2000,
                             jac=lambda v, *q: _jacobian(kind, np.asarray(q), v))
        except RuntimeError:  # lmder's path wandered off where lmdif's converges (seen once
            # for exp2 through values over four decades): the forward-difference fit
            p, _ = curve_fit(form, v0, values, p0=p0, sigma=sigma, maxfev=50000)
    return CoefficientFunction(kind, tuple(float(x) for x in p))
