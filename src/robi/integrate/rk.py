"""A compiled explicit Runge–Kutta integrator for chain dynamics (RK23, RK45, DOP853).

It does what :func:`scipy.integrate.solve_ivp` does for these methods — the same Butcher
tableaux (SciPy's, see ``TABLEAUX``), the same error norms, step-size control (safety 0.9,
factors 0.2–10), initial-step heuristic (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4) and
continuous extensions for output at ``t_eval`` — so ``rtol``/``atol`` mean the same thing, but the
whole loop and the right-hand side run in numba with no Python call per step.

It also locates terminal events: |y[event_index[e]]| reaching ``event_limit[e]`` (a fall: the
lean reaching the fall angle), found by bisection on the continuous extension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import types
from numba.extending import overload

from robi._jit import jit
from robi.arm._kernel import robi_forward_dynamics
from robi.arm.kernels import forward_dynamics_into, make_work
from robi.inputs import STACK_SIZE, eval_program
from robi.integrate import _tableaux
from robi.whipple.nonlinear import make_workspace as whipple_workspace
from robi.whipple.nonlinear import whipple_rhs_into

__all__ = ["COMPILED_METHODS", "Tableau", "integrate", "rhs_into"]

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
#: a DH chain's fall event watches state 0, the lean
LEAN_EVENT = np.array([0], dtype=np.int64)


@dataclass(frozen=True)
class Tableau:
    """Coefficients of one embedded RK pair and its continuous extension (from SciPy)."""

    kind: int  # 0: RK23/RK45 polynomial P interpolant; 1: DOP853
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


def _accelerations(dynamics, y, tau, work, zeros, out, row):  # pragma: no cover - overload
    """q̈ into out[row, n:], by the kernel that ``dynamics`` (ChainKernel.dynamics) selects."""
    raise NotImplementedError


@overload(_accelerations, inline="always")
def _accelerations_impl(dynamics, y, tau, work, zeros, out, row):
    # Chosen when numba compiles, from the argument's type, so the unused kernel is not even in
    # the code: an array P is the generated closed-form ROBI kernel's parameter vector, a tuple
    # (dh, mass, com, inertia, gravity) the RNEA/CRBA kernels' constants for any chain.
    if isinstance(dynamics, types.Array):
        def closed_form(dynamics, y, tau, work, zeros, out, row):
            robi_forward_dynamics(y, tau, dynamics, out, row)

        return closed_form

    def generic(dynamics, y, tau, work, zeros, out, row):
        dh, mass, com, inertia, gravity = dynamics
        n = mass.shape[0]
        forward_dynamics_into(y[:n], y[n:], tau, dh, mass, com, inertia, gravity, work, zeros,
                              out[row, n:])

    return generic


def _chain_rhs(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack):
    """out[row] = [q̇, q̈(t, q, q̇, τ(t, q, q̇))] for y = [q, q̇] (a DH chain)."""
    n = tau.shape[0]
    for i in range(n):
        a = starts[i]
        if starts[i + 1] == a + 1 and ops[a] == 0:  # a constant: skip the stack machine
            tau[i] = args[a]
        else:
            tau[i] = eval_program(ops, args, a, starts[i + 1], pool, t, y, n, stack)
    for i in range(n):
        out[row, i] = y[n + i]
    _accelerations(chain, y, tau, work, zeros, out, row)


def _is_whipple(dynamics) -> bool:
    """The Whipple model's dynamics: (P, nominal pitch); a chain's are an array or a 5-tuple."""
    return isinstance(dynamics, types.BaseTuple) and len(dynamics) == 2


def _rhs(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau,
         stack):  # pragma: no cover - overload
    """The right-hand side that the type of ``chain`` selects, when numba compiles."""
    raise NotImplementedError


@overload(_rhs, inline="always")
def _rhs_into_impl(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack):
    if _is_whipple(chain):
        def whipple(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack):
            whipple_rhs_into(t, y, out, row, chain, ops, args, starts, pool, work, tau, stack)

        return whipple

    def dh_chain(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack):
        _chain_rhs(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack)

    return dh_chain


_chain_rhs = jit(inline=True)(_chain_rhs)


@jit(inline=True)
def rhs_into(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack):
    """out[row] = y'(t, y) for the model that ``chain`` selects (a DH chain's
    ChainKernel.dynamics, or the Whipple bicycle's (P, nominal pitch)).

    The hot path indexes rather than slices: every array view costs two atomic reference-count
    updates, which measured more than the arithmetic of a step here.
    """
    _rhs(t, y, out, row, chain, ops, args, starts, pool, work, zeros, tau, stack)


def _workspace(chain, n):  # pragma: no cover - overload
    """Scratch memory for one integration of the model that ``chain`` selects."""
    raise NotImplementedError


@overload(_workspace)
def _workspace_impl(chain, n):
    if _is_whipple(chain):
        return lambda chain, n: whipple_workspace()
    return lambda chain, n: make_work(n)


@jit(inline=True)
def _combine(w, K, rows, out):
    """out = Σ_{j<rows} w[j]·K[j] (stage-weighted sum), skipping zero weights."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for j in range(rows):
        a = w[j]
        if a != 0.0:
            for i in range(out.shape[0]):
                out[i] += a * K[j, i]


@jit(inline=True)
def _stage_state(W, s, K, rows, y, h, out):
    """out = y + h·Σ_{j<rows} W[s, j]·K[j] (the state at which stage s is evaluated)."""
    for i in range(out.shape[0]):
        out[i] = 0.0
    for j in range(rows):
        a = W[s, j]
        if a != 0.0:
            for i in range(out.shape[0]):
                out[i] += a * K[j, i]
    for i in range(out.shape[0]):
        out[i] = y[i] + h * out[i]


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
    if kind == 0:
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
def integrate(  # noqa: C901
    y0, t0, t_end, t_eval, rtol, atol, max_step, first_step, event_limit, event_index,
    tab_kind, n_stages, error_order, A, B, C, E, E3, P, chain, prog, max_steps,
):
    """Integrate y' = f(t, y) from t0 to t_end.

    Returns (status, t_out, Y_out, n_out, t_event, nfev, naccept, nreject): samples at
    every t_eval ≤ the end, then (if a terminal event fired) the event time and state.
    status: 0 reached t_end, 1 + e terminal event e (|y[event_index[e]]| reached
    event_limit[e]), −1 step size too small or too many steps or non-finite state.
    """
    N = y0.shape[0]
    n = N // 2
    ops, args, starts, pool = prog
    work = _workspace(chain, n)
    zeros = np.zeros(n)
    tau = np.zeros(starts.shape[0] - 1)
    stack = np.zeros(STACK_SIZE)
    n_ext = K_rows = n_stages + 1
    if tab_kind == 1:
        K_rows = A.shape[0]
    K = np.zeros((K_rows, N))
    F = np.zeros((7 if tab_kind == 1 else 1, N))
    y = y0.copy()
    y_new = np.zeros(N)
    f = np.zeros(N)
    ytmp = np.zeros(N)
    err = np.zeros(N)
    err3 = np.zeros(N)
    scale = np.zeros(N)
    n_eval = t_eval.shape[0]
    t_out = np.zeros(n_eval + 1)
    Y_out = np.zeros((n_eval + 1, N))
    n_out = 0
    k_eval = 0
    nfev = 0
    t_event = np.nan
    status = 0

    t = t0
    rhs_into(t, y, K, 0, chain, ops, args, starts, pool, work, zeros, tau, stack)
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
    if first_step > 0:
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
        rhs_into(t + h0, ytmp, K, 1, chain, ops, args, starts, pool, work, zeros, tau, stack)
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
        h_abs = min(h_abs, max_step)
        if h_abs < min_step:
            h_abs = min_step
        step_rejected = False
        failed = False
        while True:
            if not h_abs >= min_step:  # also catches a NaN step size
                failed = True
                break
            h = h_abs
            t_new = t + h
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            # stages
            for i in range(N):
                K[0, i] = f[i]
            for s in range(1, n_stages):
                _stage_state(A, s, K, s, y, h, ytmp)
                rhs_into(t + C[s] * h, ytmp, K, s, chain,
                    ops, args, starts, pool, work, zeros, tau, stack)
            _combine(B, K, n_stages, y_new)
            for i in range(N):
                y_new[i] = y[i] + h * y_new[i]
            finite = True
            for i in range(N):
                if not np.isfinite(y_new[i]):
                    finite = False
            if finite:
                rhs_into(t + h, y_new, K, n_stages, chain,
                    ops, args, starts, pool, work, zeros, tau, stack)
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
        # continuous extension for this step
        if tab_kind == 1:
            for s in range(n_stages + 1, K_rows):
                _stage_state(A, s, K, s, y, h, ytmp)
                rhs_into(t_old + C[s] * h, ytmp, K, s, chain,
                    ops, args, starts, pool, work, zeros, tau, stack)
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
                lo, up = 0.0, 1.0
                for _ in range(60):
                    mid = 0.5 * (lo + up)
                    _dense(tab_kind, mid, h, y, K, P, F, ytmp)
                    if abs(ytmp[k]) - limit >= 0.0:
                        up = mid
                    else:
                        lo = mid
                    if (up - lo) * h_abs < 1e-14 * max(1.0, abs(t_old)):
                        break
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


@jit
def torques_batch(T, Y, prog, out):
    """τ at each sample (T[k], Y[k] = [q, q̇]) into out (N m)."""
    ops, args, starts, pool = prog
    n = Y.shape[1] // 2
    stack = np.zeros(STACK_SIZE)
    for k in range(T.shape[0]):
        for i in range(n):
            out[k, i] = eval_program(ops, args, starts[i], starts[i + 1], pool, T[k], Y[k], n,
                                     stack)


def run(y0, t_end, times, rtol, atol, max_step, event_limit, event_index, method, dynamics,
        prog, max_steps, progress=None, chunks: int = 20):
    """Integrate with :func:`integrate` from t = 0 (Python entry point).

    Returns (status, T, Y, t_event, stats). With ``progress`` (a callable taking the time
    reached, s, and returning False to cancel) the interval is integrated in ``chunks`` pieces,
    each restarting the step-size control from the state reached, and ``progress`` is called
    after each; a cancelled run ends with status −2 and the samples so far.
    """
    tab = TABLEAUX[method]

    def piece(y, t0, t1, sample_times, steps_left):
        return integrate(y, t0, t1, sample_times, rtol, atol, max_step, 0.0, event_limit,
                         event_index, tab.kind, tab.n_stages, tab.error_order, tab.A, tab.B,
                         tab.C, tab.E, tab.E3, tab.P, dynamics, prog, steps_left)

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
