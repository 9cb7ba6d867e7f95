"""A compiled explicit Runge–Kutta integrator for any model (RK23, RK45, DOP853; RK4 fixed).

It does what :func:`scipy.integrate.solve_ivp` does for these methods — the same Butcher
tableaux (SciPy's, see ``TABLEAUX``), the same error norms, step-size control (safety 0.9,
factors 0.2–10), initial-step heuristic (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4) and
continuous extensions for output at ``t_eval`` — so ``rtol``/``atol`` mean the same thing, but the
whole loop and the right-hand side run in numba with no Python call per step.

Beside them, the classical fourth-order Runge–Kutta method in equal fixed steps (``RK4``,
:data:`FIXED_METHODS`): no error estimate and no step-size control, for the sampled control
loop, whose torques are held over each control period, so that an adaptive method's steps are
the period anyway; its continuous extension is the cubic Hermite interpolant.

It also locates terminal events: |y[event_index[e]]| reaching ``event_limit[e]`` (a fall: the
lean reaching the fall angle), found by bisection on the continuous extension.

The integrator knows no model. A model plugs in with :func:`register_dynamics`: its compiled
constants are a named tuple of its own class (its ``dynamics``), and the right-hand side
registered for that class is inlined when numba compiles the integrator for it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numba.core.errors import TypingError
from numba.extending import overload

from robi._jit import jit
from robi.inputs import STACK_SIZE, input_value
from robi.integrate import _tableaux

__all__ = ["COMPILED_METHODS", "FIXED_METHODS", "TABLEAUX", "Tableau", "buffers",
           "fixed_steps_into", "integrate", "integrate_into", "register_dynamics", "rhs_into",
           "run", "torques_batch", "workspace"]

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: a fall event on state 0 (the lean, for models whose state starts with it)
LEAN_EVENT = np.array([0], dtype=np.int64)


class Tableau(NamedTuple):
    """Coefficients of one embedded RK pair and its continuous extension (from SciPy).

    Passed to the compiled integrator as one object.
    """

    kind: int  # 0: RK23/RK45 polynomial P interpolant; 1: DOP853; 2: fixed steps (RK4)
    n_stages: int
    error_order: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray  # RK23/RK45 error weights (n_stages + 1); DOP853: E5
    E3: np.ndarray  # DOP853 only (else zeros)
    P: np.ndarray  # RK23/RK45 interpolant (n_stages + 1, order); DOP853: the D matrix


def _tableau(data: dict) -> Tableau:
    return Tableau(**{k: (np.array(v, dtype=float) if isinstance(v, list) else v)
                      for k, v in data.items()})


COMPILED_METHODS = ("RK23", "RK45", "DOP853")
#: SciPy's tableaux, copied into ``_tableaux.py`` by ``python -m robi._codegen`` so that a run does
#: not import scipy.integrate (a quarter of a second); a test holds the copy equal to SciPy's.
TABLEAUX = {m: _tableau(_tableaux.TABLEAUX[m]) for m in COMPILED_METHODS}
#: fixed-step methods: :func:`integrate` takes equal steps of at most ``first_step`` (s)
FIXED_METHODS = ("RK4",)
#: the classical Runge–Kutta method (Kutta 1901): no error weights, a Hermite extension
TABLEAUX["RK4"] = Tableau(
    kind=2, n_stages=4, error_order=4,
    A=np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 1.0]]),
    B=np.array([1.0, 2.0, 2.0, 1.0]) / 6.0, C=np.array([0.0, 0.5, 0.5, 1.0]),
    E=np.zeros(5), E3=np.zeros(5), P=np.zeros((5, 1)))

#: dynamics class -> (right-hand side, workspace), filled by the models' modules
_MODELS: dict[type, tuple[Callable, Callable]] = {}


def register_dynamics(cls: type, rhs: Callable, workspace: Callable) -> None:
    """Plug a model into the integrator.

    Parameters
    ----------
    cls : type
        The :func:`~collections.namedtuple` (or ``typing.NamedTuple``) class of the model's
        compiled constants; the integrator is compiled once per class.
    rhs : numba dispatcher
        ``rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack)`` writes
        y'(t, y) into ``out[row]``: t in s, y the model's state, ``(ops, args, starts, pool)``
        the torque programs (:func:`robi.inputs.input_value`, one per actuator, evaluated into
        ``tau`` in N m with ``stack`` as scratch), ``work`` its scratch memory. Compiled with
        ``jit(inline=True)``.
    workspace : numba dispatcher
        ``workspace(dynamics)`` returns ``work`` (compiled).
    """
    _MODELS[cls] = (rhs, workspace)


def _registered(dynamics) -> tuple[Callable, Callable]:
    entry = _MODELS.get(getattr(dynamics, "instance_class", None))
    if entry is None:
        raise TypingError(f"no model is registered for dynamics of type {dynamics}; see "
                          "robi.integrate.rk.register_dynamics")
    return entry


def workspace(dynamics):
    """Make the scratch memory of the right-hand side registered for ``dynamics``.

    For calling :func:`rhs_into` from Python, e.g. under :func:`scipy.integrate.solve_ivp`.
    """
    entry = _MODELS.get(type(dynamics))
    if entry is None:
        raise TypeError(f"no model is registered for dynamics of type {type(dynamics).__name__}")
    return entry[1](dynamics)


def _rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau,
         stack):  # pragma: no cover - overload
    """Evaluate the right-hand side registered for the class of ``dynamics``.

    Chosen when numba compiles.
    """
    raise NotImplementedError


@overload(_rhs, inline="always")
def _rhs_impl(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    rhs = _registered(dynamics)[0]

    def impl(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
        rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack)

    return impl


@jit(inline=True)
def rhs_into(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack):
    """out[row] = y'(t, y) for the model that registered the class of ``dynamics``.

    The hot path indexes rather than slices: every array view costs two atomic reference-count
    updates, which measured more than the arithmetic of a step here.
    """
    _rhs(t, y, out, row, dynamics, ops, args, starts, pool, work, tau, stack)


def _workspace(dynamics):  # pragma: no cover - overload
    """Scratch memory for one integration of the model that ``dynamics`` selects."""
    raise NotImplementedError


@overload(_workspace)
def _workspace_impl(dynamics):
    make = _registered(dynamics)[1]
    return lambda dynamics: make(dynamics)


@jit(inline=True)
def _combine(w, K, rows, out):
    """Out = Σ_{j<rows} w[j]·K[j] (stage-weighted sum), skipping zero weights."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for j in range(rows):
        a = w[j]
        if a != 0.0:
            for i in range(out.shape[0]):
                out[i] += a * K[j, i]


@jit(inline=True)
def _stage_state(W, s, K, rows, y, h, out):
    """Out = y + h·Σ_{j<rows} W[s, j]·K[j] (the state at which stage s is evaluated)."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for j in range(rows):
        a = W[s, j]
        if a != 0.0:
            for i in range(out.shape[0]):
                out[i] += a * K[j, i]
    for i in range(out.shape[0]):
        out[i] = y[i] + h * out[i]


@jit(inline=True)
def _stages(A, B, C, K, n_stages, t, y, h, f, ytmp, y_new, dynamics, ops, args, starts, pool,
            work, tau, stack):
    """Take the stages of one step from (t, y), f the slope there: y_new = y + h·Σ B_s K_s."""
    N = y.shape[0]
    for i in range(N):
        K[0, i] = f[i]
    for s in range(1, n_stages):
        _stage_state(A, s, K, s, y, h, ytmp)
        rhs_into(t + C[s] * h, ytmp, K, s, dynamics, ops, args, starts, pool, work, tau, stack)
    _combine(B, K, n_stages, y_new)
    for i in range(N):
        y_new[i] = y[i] + h * y_new[i]


@jit
def _rms(v, scale):
    s = 0.0
    for i in range(v.shape[0]):
        x = v[i] / scale[i]
        s += x * x
    return np.sqrt(s / v.shape[0])


@jit
def _dense(kind, x, h, y_old, K, P, F, out):
    """Continuous extension at fraction x of the last step into ``out``."""
    N = y_old.shape[0]
    if kind == 2:  # cubic Hermite: F[0] = y_new − y_old, K[0] and K[-1] the slopes at the ends
        last = K.shape[0] - 1
        for i in range(N):
            d, a, b = F[0, i], h * K[0, i], h * K[last, i]
            out[i] = y_old[i] + x * (a + x * (3.0 * d - 2.0 * a - b + x * (a + b - 2.0 * d)))
    elif kind == 0:
        ns, order = P.shape[0], P.shape[1]
        for i in range(N):
            acc = 0.0
            for s in range(ns):
                xp = x
                w = 0.0
                for j in range(order):
                    w += P[s, j] * xp
                    xp *= x
                acc += K[s, i] * w
            out[i] = y_old[i] + h * acc
    else:
        m = F.shape[0]
        for i in range(N):
            acc = 0.0
            for r in range(m):  # F rows taken in reverse, alternating x and (1 − x)
                acc += F[m - 1 - r, i]
                acc *= x if r % 2 == 0 else 1.0 - x
            out[i] = y_old[i] + acc


@jit
def _event_fraction(kind, k, limit, h, h_abs, t_old, y_old, K, P, F, out):
    """Find where in the last step |y[k]| reaches ``limit``: its fraction (upper end).

    By bisection on the step's continuous extension (:func:`_dense`; ``out`` scratch), to
    1e-14 of the time.
    """
    lo, up = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + up)
        _dense(kind, mid, h, y_old, K, P, F, out)
        if abs(out[k]) - limit >= 0.0:
            up = mid
        else:
            lo = mid
        if (up - lo) * h_abs < 1e-14 * max(1.0, abs(t_old)):
            break
    return up


@jit
def buffers(N, n_eval, tableau, dynamics, prog):
    """Allocate what :func:`integrate_into` works in: for a state of N, n_eval output times.

    A caller that integrates many short pieces (the sampled control loop) allocates them
    once.
    """
    ops, args, starts, pool = prog
    K_rows = tableau.n_stages + 1
    if tableau.kind == 1:
        K_rows = tableau.A.shape[0]
    return (_workspace(dynamics), np.zeros(starts.shape[0] - 1), np.zeros(STACK_SIZE),
            np.zeros((K_rows, N)), np.zeros((7 if tableau.kind == 1 else 1, N)), np.zeros(N),
            np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N),
            np.zeros(n_eval + 1), np.zeros((n_eval + 1, N)))


@jit
def integrate(
    y0, t0, t_end, t_eval, rtol, atol, max_step, first_step, event_limit, event_index, tableau,
    dynamics, prog, max_steps,
):
    """Integrate y' = f(t, y) from t0 to t_end.

    Returns (status, t_out, Y_out, n_out, t_event, nfev, naccept, nreject): samples at
    every t_eval ≤ the end, then (if a terminal event fired) the event time and state.
    status: 0 reached t_end, 1 + e terminal event e (|y[event_index[e]]| reached
    event_limit[e]), −1 step size too small or too many steps or non-finite state.
    A fixed-step tableau (RK4) takes equal steps of at most ``first_step`` (s; > 0), as few
    as cover the interval, and ignores ``rtol``, ``atol`` and ``max_step``.
    """
    bufs = buffers(y0.shape[0], t_eval.shape[0], tableau, dynamics, prog)
    return integrate_into(y0, t0, t_end, t_eval, rtol, atol, max_step, first_step, event_limit,
                          event_index, tableau, dynamics, prog, max_steps, bufs)


@jit
def integrate_into(  # noqa: C901
    y0, t0, t_end, t_eval, rtol, atol, max_step, first_step, event_limit, event_index, tableau,
    dynamics, prog, max_steps, bufs,
):
    """Do :func:`integrate` in the arrays of :func:`buffers` (t_out and Y_out are two of them).

    ``t_eval`` may have fewer times than the buffers were made for.
    """
    N = y0.shape[0]
    tab_kind, n_stages, error_order = tableau.kind, tableau.n_stages, tableau.error_order
    A, B, C, E, E3, P = tableau.A, tableau.B, tableau.C, tableau.E, tableau.E3, tableau.P
    ops, args, starts, pool = prog
    work, tau, stack, K, F, y, y_new, f, ytmp, err, err3, scale, t_out, Y_out = bufs
    n_ext = K_rows = n_stages + 1
    if tab_kind == 1:
        K_rows = A.shape[0]
    for i in range(N):
        y[i] = y0[i]
    n_eval = t_eval.shape[0]
    n_out = 0
    k_eval = 0
    nfev = 0
    t_event = np.nan
    status = 0

    t = t0
    rhs_into(t, y, K, 0, dynamics, ops, args, starts, pool, work, tau, stack)
    for i in range(N):
        f[i] = K[0, i]
    nfev += 1
    # samples at t0
    while k_eval < n_eval and t_eval[k_eval] <= t0:
        t_out[n_out] = t_eval[k_eval]
        Y_out[n_out, :] = y
        n_out += 1
        k_eval += 1
    exponent = -1.0 / (error_order + 1)
    # --- initial step
    interval = t_end - t0
    fixed = tab_kind == 2
    if fixed:  # equal steps, as few as keep each within first_step (none without one)
        h_abs = interval / max(1.0, np.ceil(interval / first_step - 1e-9)) if first_step > 0 \
            else 0.0
    elif first_step > 0:
        h_abs = first_step
    else:
        for i in range(N):
            scale[i] = atol + abs(y[i]) * rtol
        d0 = _rms(y, scale)
        d1 = _rms(f, scale)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, interval)
        for i in range(N):
            ytmp[i] = y[i] + h0 * f[i]
        rhs_into(t + h0, ytmp, K, 1, dynamics, ops, args, starts, pool, work, tau, stack)
        nfev += 1
        for i in range(N):
            err[i] = K[1, i] - f[i]
        d2 = _rms(err, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / (error_order + 1))
        h_abs = min(100 * h0, h1, interval, max_step)
    naccept = 0
    nreject = 0
    h = 0.0
    while t < t_end:
        if naccept + nreject >= max_steps:
            status = -1
            break
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if not fixed:
            h_abs = min(h_abs, max_step)
            if h_abs < min_step:
                h_abs = min_step
        step_rejected = False
        failed = not h_abs > 0.0  # a fixed step of 0 (or NaN) would never reach the end
        while fixed and not failed:  # one step, no error estimate: its end slope if needed
            t_new = t + h_abs
            if t_new > t_end or t_end - t_new < 0.5 * h_abs:  # no sliver of a last step
                t_new = t_end
            h = t_new - t
            _stages(A, B, C, K, n_stages, t, y, h, f, ytmp, y_new, dynamics, ops, args, starts,
                    pool, work, tau, stack)
            nfev += n_stages - 1
            for i in range(N):
                F[0, i] = y_new[i] - y[i]
                if not np.isfinite(y_new[i]):
                    failed = True
            if failed:
                break
            need_slope = t_new < t_end or (k_eval < n_eval and t_eval[k_eval] < t_new)
            for e in range(event_index.shape[0]):
                k = event_index[e]
                if abs(y[k]) - event_limit[e] < 0.0 and abs(y_new[k]) - event_limit[e] >= 0.0:
                    need_slope = True
            if need_slope:  # the next step's first stage, or the extension's end slope
                rhs_into(t_new, y_new, K, n_stages, dynamics, ops, args, starts, pool, work,
                         tau, stack)
                nfev += 1
            break
        while not fixed:
            if not h_abs >= min_step:  # also catches a NaN step size
                failed = True
                break
            h = h_abs
            t_new = t + h
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            _stages(A, B, C, K, n_stages, t, y, h, f, ytmp, y_new, dynamics, ops, args, starts,
                    pool, work, tau, stack)
            finite = True
            for i in range(N):
                if not np.isfinite(y_new[i]):
                    finite = False
            if finite:
                rhs_into(t + h, y_new, K, n_stages, dynamics, ops, args, starts, pool, work, tau,
                         stack)
                nfev += n_stages
                for i in range(N):
                    scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                _combine(E, K, n_ext, err)
                if tab_kind == 0:
                    for i in range(N):
                        err[i] *= h
                    error_norm = _rms(err, scale)
                else:
                    _combine(E3, K, n_ext, err3)
                    e5 = 0.0
                    e3 = 0.0
                    for i in range(N):
                        err[i] /= scale[i]
                        err3[i] /= scale[i]
                        e5 += err[i] * err[i]
                        e3 += err3[i] * err3[i]
                    if e5 == 0.0 and e3 == 0.0:
                        error_norm = 0.0
                    else:
                        error_norm = h_abs * e5 / np.sqrt((e5 + 0.01 * e3) * N)
                if not np.isfinite(error_norm):
                    finite = False
            if finite and error_norm < 1.0:
                if error_norm == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * error_norm**exponent)
                if step_rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            if finite:
                h_abs *= max(MIN_FACTOR, SAFETY * error_norm**exponent)
            else:
                h_abs *= 0.5
            step_rejected = True
            nreject += 1
        if failed:
            status = -1
            break
        naccept += 1
        t_old = t
        # DOP853's continuous extension costs three more stages: made only when this step
        # needs it (an event inside it, or an output time before its end)
        need_dense = False
        if tab_kind == 1:
            for e in range(event_index.shape[0]):
                k = event_index[e]
                if abs(y[k]) - event_limit[e] < 0.0 and abs(y_new[k]) - event_limit[e] >= 0.0:
                    need_dense = True
            if k_eval < n_eval and t_eval[k_eval] < t_new:
                need_dense = True
        if need_dense:
            for s in range(n_stages + 1, K_rows):
                _stage_state(A, s, K, s, y, h, ytmp)
                rhs_into(t_old + C[s] * h, ytmp, K, s, dynamics, ops, args, starts, pool, work,
                         tau, stack)
                nfev += 1
            for i in range(N):
                dy = y_new[i] - y[i]
                F[0, i] = dy
                F[1, i] = h * K[0, i] - dy
                F[2, i] = 2 * dy - h * (K[n_stages, i] + K[0, i])
                for r in range(P.shape[0]):
                    acc = 0.0
                    for j in range(K_rows):
                        acc += P[r, j] * K[j, i]
                    F[3 + r, i] = h * acc
        # terminal events: |y[event_index[e]]| reaches event_limit[e]; the earliest one wins
        fell = False
        hi = 1.0
        for e in range(event_index.shape[0]):
            k = event_index[e]
            limit = event_limit[e]
            if abs(y[k]) - limit < 0.0 and abs(y_new[k]) - limit >= 0.0:
                up = _event_fraction(tab_kind, k, limit, h, h_abs, t_old, y, K, P, F, ytmp)
                if not fell or up < hi:
                    hi = up
                    status = 1 + e
                fell = True
        if fell:
            t_event = t_old + hi * h
        t_stop = t_event if fell else t_new
        while k_eval < n_eval and t_eval[k_eval] <= t_stop:
            te = t_eval[k_eval]
            if te == t_new and not fell:
                for i in range(N):
                    ytmp[i] = y_new[i]
            else:
                _dense(tab_kind, (te - t_old) / h, h, y, K, P, F, ytmp)
            t_out[n_out] = te
            Y_out[n_out, :] = ytmp
            n_out += 1
            k_eval += 1
        if fell:
            _dense(tab_kind, hi, h, y, K, P, F, ytmp)
            if n_out == 0 or t_out[n_out - 1] < t_event:
                t_out[n_out] = t_event
                Y_out[n_out, :] = ytmp
                n_out += 1
            break
        t = t_new
        for i in range(N):
            y[i] = y_new[i]
            f[i] = K[n_stages, i]
    return status, t_out, Y_out, n_out, t_event, nfev, naccept, nreject


@jit(inline=True)
def fixed_steps_into(y, t0, t1, n_steps, event_limit, event_index, A, B, C, K, F, ytmp, y_new,
                     f, dynamics, ops, args, starts, pool, work, tau, stack):
    """Take ``n_steps`` equal fixed steps (RK4) from (t0, y) to t1, y updated in place.

    The fixed-step part of :func:`integrate_into` for callers that integrate thousands of
    short pieces (the sampled control loop): no output times, no sizes or tuples unpacked
    per piece (each array taken from a tuple costs two atomic reference-count updates, which
    measured a third of a period's time). The same steps, so the same numbers.

    Returns (status, t_reached, t_event): 0, or 1 + e at terminal event e (y then the state
    at the event, located on the cubic Hermite extension), or −1 at a non-finite state.
    """
    N = y.shape[0]
    n_stages = A.shape[0]
    h_abs = (t1 - t0) / n_steps
    t = t0
    for step in range(n_steps):
        t_new = t1 if step == n_steps - 1 else t + h_abs
        h = t_new - t
        rhs_into(t, y, K, 0, dynamics, ops, args, starts, pool, work, tau, stack)
        for i in range(N):
            f[i] = K[0, i]
        _stages(A, B, C, K, n_stages, t, y, h, f, ytmp, y_new, dynamics, ops, args, starts,
                pool, work, tau, stack)
        for i in range(N):
            if not np.isfinite(y_new[i]):
                return -1, t, np.nan
        fell = False
        hi = 1.0
        status = 0
        for e in range(event_index.shape[0]):
            k = event_index[e]
            limit = event_limit[e]
            if abs(y[k]) - limit < 0.0 and abs(y_new[k]) - limit >= 0.0:
                if not fell:  # the extension's end slope and difference, once
                    rhs_into(t_new, y_new, K, n_stages, dynamics, ops, args, starts, pool,
                             work, tau, stack)
                    for i in range(N):
                        F[0, i] = y_new[i] - y[i]
                up = _event_fraction(2, k, limit, h, h_abs, t, y, K, K, F, ytmp)
                if not fell or up < hi:
                    hi = up
                    status = 1 + e
                fell = True
        if fell:
            _dense(2, hi, h, y, K, K, F, ytmp)
            for i in range(N):
                y[i] = ytmp[i]
            t_event = t + hi * h
            return status, t_event, t_event
        for i in range(N):
            y[i] = y_new[i]
        t = t_new
    return 0, t1, np.nan


@jit
def torques_batch(T, Y, prog, out):
    """Evaluate each program (one per column of ``out``) at each sample (T[k], Y[k]).

    Y[k] is the inputs' view of the state, [q, q̇]; the torques (N m) go into ``out``.
    """
    ops, args, starts, pool = prog
    n = Y.shape[1] // 2
    stack = np.zeros(STACK_SIZE)
    for i in range(out.shape[1]):
        for k in range(T.shape[0]):
            out[k, i] = input_value(ops, args, starts[i], starts[i + 1], pool, T[k], Y[k], n,
                                    stack)


def run(y0, t_end, times, rtol, atol, max_step, event_limit, event_index, method, dynamics,
        prog, max_steps, progress=None, chunks: int = 20):
    """Integrate with :func:`integrate` from t = 0 (Python entry point).

    Returns (status, T, Y, t_event, stats). With ``progress`` (a callable taking the time
    reached, s, and returning False to cancel) the interval is integrated in ``chunks`` pieces,
    each restarting the step-size control from the state reached, and ``progress`` is called
    after each; a cancelled run ends with status −2 and the samples so far.
    """
    tableau = TABLEAUX[method]

    def piece(y, t0, t1, sample_times, steps_left):
        return integrate(y, t0, t1, sample_times, rtol, atol, max_step, 0.0, event_limit,
                         event_index, tableau, dynamics, prog, steps_left)

    if progress is None:
        status, t_out, Y_out, n_out, t_event, nfev, nacc, nrej = piece(y0, 0.0, t_end, times,
                                                                       max_steps)
        stats = {"nfev": int(nfev), "n_steps": int(nacc), "n_rejected": int(nrej)}
        return int(status), t_out[:n_out].copy(), Y_out[:n_out].copy(), float(t_event), stats
    edges = np.linspace(0.0, t_end, chunks + 1)
    Ts, Ys = [], []
    y = np.asarray(y0, dtype=float).copy()
    stats = {"nfev": 0, "n_steps": 0, "n_rejected": 0}
    status, t_event = 0, np.nan
    for k in range(chunks):
        t0, t1 = edges[k], edges[k + 1]
        lo = 0 if k == 0 else np.searchsorted(times, t0, side="right")
        hi = np.searchsorted(times, t1, side="right")
        # the piece's end state is always sampled (appended below if not an output time)
        sample = np.ascontiguousarray(np.append(times[lo:hi], t1) if (hi == 0 or times[hi - 1]
                                                                        < t1) else times[lo:hi])
        steps_left = max(1, max_steps - stats["n_steps"] - stats["n_rejected"])
        status, t_out, Y_out, n_out, t_event, nfev, nacc, nrej = piece(y, t0, t1, sample,
                                                                       steps_left)
        stats["nfev"] += int(nfev)
        stats["n_steps"] += int(nacc)
        stats["n_rejected"] += int(nrej)
        T, Y = t_out[:n_out], Y_out[:n_out]
        if n_out:
            y = Y[-1].copy()
        keep = np.isin(T, times)
        if status != 0 and n_out:  # the event (or failure) sample is kept as it is
            keep[-1] = True
        Ts.append(T[keep])
        Ys.append(Y[keep])
        if status != 0:
            break
        if progress(float(t1)) is False:
            status = -2
            break
    T = np.concatenate(Ts) if Ts else np.zeros(0)
    Y = np.concatenate(Ys) if Ys else np.zeros((0, len(y0)))
    return int(status), T, Y, float(t_event), stats
