"""The sampled-data loop, for any model, in compiled code.

A digital state feedback runs every period beside the integrator, with its torques held in
between (zero-order hold).

The controller's constants come packed (:attr:`robi.control.Controller.packed`); the model's
sensors are given as indices into its state (``sense``: lean, steer, lean rate, steer rate,
wheel rate, and a leaning rider's lean and lean rate) and the speed per unit wheel rate
(``speed_scale``, m/rad). The sizes follow the gains: na actuators, nx controller states
(3 and 5, or 4 and 7 with a leaning rider).
"""

from __future__ import annotations

import math

import numpy as np

from robi._jit import jit
from robi.integrate import rk

__all__ = ["OUTSIDE", "SETTLED", "closed_loop", "course_loop"]

#: the status of a run stopped once its lean band is decided kept (``forecast``): apart from
#: the events' 1, 2, …
SETTLED = 100
#: the status of a run stopped at the first sample with the lean outside its band (``band``)
OUTSIDE = 101


@jit
def closed_loop(y0, t_end, rtol, atol, max_step, event_limit, event_index, tableau, dyn_a, dyn_b,
                t_switch, prog, slots, sense, speed_scale, cf, gains, schedule, max_steps,
                monitor, band_from, band, forecast, forecast_dt):  # noqa: C901 - one loop
    """Integrate with the controller sampled every period.

    ``max_step`` (s) bounds the integrator's steps; a fixed-step tableau (RK4) takes as few
    equal steps of at most it as cover each period.

    A lean band (``band`` < inf, rad) from ``band_from`` (s) on: the run stops at the first
    sample from then on with |lean| > band (status :data:`OUTSIDE`). With a ``forecast`` (one
    row per time j·``forecast_dt`` s, one column per controller state: the lean that unit of
    the state gives then, as :func:`robi.control.design.lean_forecast` makes it; no rows:
    none) it also stops (status :data:`SETTLED`) at the first sample after the start where
    every controller state is within the band of its reference (rad, rad/s; the lean integral,
    rad s, where the gains use it: near upright, where the linearised loop holds) and from
    which the forecast keeps |lean| within band/2 to ``t_end``: the band is then kept. Either
    way t_event is the time it stopped.

    Returns (status, t_event, T, Y, U, n): the state and the controller's torques (N m) at
    every sample. ``monitor`` is shared with the caller: monitor[1] is set to the time reached
    (s), and monitor[0] ≠ 0 cancels the run (status −2) at the next sample.
    """
    ops, args, starts, pool = prog
    na, nx = gains.shape[1], gains.shape[2]
    ref, u0 = cf[0:nx], cf[nx:nx + na]
    lim, rate = cf[nx + na:nx + 2 * na], cf[nx + 2 * na:nx + 3 * na]
    o = 2 * nx + 3 * na
    sigma = cf[nx + 3 * na:o]
    period, v_ref, kp_v, ki_v = cf[o], cf[o + 1], cf[o + 2], cf[o + 3]
    delay, seed = int(cf[o + 4]), int(cf[o + 5])
    np.random.seed(seed)  # noqa: NPY002 - numba's own (per-thread) generator
    n_samples = int(math.ceil(t_end / period - 1e-9))
    N = y0.shape[0]
    T = np.zeros(n_samples + 2)
    Y = np.zeros((n_samples + 2, N))
    U = np.zeros((n_samples + 2, na))
    buf = np.zeros((delay + 1, nx))
    meas = np.zeros(nx)
    x = np.zeros(nx)
    u = np.zeros(na)
    u_prev = u0.copy()
    K = np.zeros((na, nx))
    t_eval = np.zeros(1)
    # the integrator's arrays, made once for the thousands of one-period pieces
    bufs_a = rk.buffers(N, 1, tableau, dyn_a, prog)
    bufs_b = rk.buffers(N, 1, tableau, dyn_b, prog)
    # the fixed-step path's arrays, taken out of their tuples once (see rk.fixed_steps_into)
    work_a, tau, stack, Kf, Ff, _, y_new, f, ytmp = bufs_a[:9]
    work_b = bufs_b[0]
    tA, tB, tC = tableau.A, tableau.B, tableau.C
    fixed = tableau.kind == 2
    first_step = min(period, max_step)
    n_forecast = forecast.shape[0]
    integral_used = False
    for j in range(n_forecast):
        integral_used = integral_used or forecast[j, 4] != 0.0
    y = y0.copy()
    integral = 0.0
    v_integral = 0.0
    status = 0
    t_event = np.nan
    steps = 0
    n = 0
    for k in range(n_samples + 1):
        t0 = k * period
        if t0 >= t_end - 1e-12 * t_end and k > 0:
            break
        monitor[1] = t0
        if monitor[0] != 0.0:  # read after every integrate call: another thread may set it
            status = -2
            T[n] = t0
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
        # measure
        for i in range(4):
            meas[i] = y[sense[i]] + (sigma[i] * np.random.randn()  # noqa: NPY002
                                     if sigma[i] > 0 else 0.0)
        meas[4] = speed_scale * y[sense[4]] + (sigma[4] * np.random.randn()  # noqa: NPY002
                                               if sigma[4] > 0 else 0.0)
        for i in range(5, nx):  # a leaning rider's lean and its rate
            meas[i] = y[sense[i]] + (sigma[i] * np.random.randn()  # noqa: NPY002
                                     if sigma[i] > 0 else 0.0)
        if k == 0:
            for j in range(delay + 1):
                buf[j, :] = meas
        else:
            for j in range(delay):
                buf[j, :] = buf[j + 1, :]
            buf[delay, :] = meas
        for i in range(nx):
            x[i] = buf[0, i]
        v = x[4]
        x[4] = integral
        # gains at the measured speed
        m = schedule.shape[0]
        if m == 1:
            K[:, :] = gains[0]
        else:
            j = 0
            while j < m - 2 and v > schedule[j + 1]:
                j += 1
            w = (v - schedule[j]) / (schedule[j + 1] - schedule[j])
            w = min(1.0, max(0.0, w))
            K[:, :] = (1.0 - w) * gains[j] + w * gains[j + 1]
        stop = 0
        if band < np.inf and t0 >= band_from - 1e-9 and abs(y[sense[0]]) > band:
            stop = OUTSIDE
        elif n_forecast > 0 and k > 0:
            # near upright (every state within the band: the linearised loop holds), the lean
            # it gives from here at every forecast time to the end
            kept = True
            for s in range(nx):
                if abs(x[s] - ref[s]) > band and (s != 4 or integral_used):
                    kept = False
                    break
            last = min(n_forecast - 1, int((t_end - t0) / forecast_dt) + 1) if kept else 0
            for j in range(1, last + 1):
                lean = 0.0
                for s in range(nx):
                    lean += forecast[j, s] * (x[s] - ref[s])
                if abs(lean) > 0.5 * band:
                    kept = False
                    break
            if kept:
                stop = SETTLED
        if stop:
            status = stop
            t_event = t0
            T[n] = t0
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
        for a in range(na):
            acc = u0[a]
            for s in range(nx):
                acc -= K[a, s] * (x[s] - ref[s])
            u[a] = acc
        if v_ref == v_ref:  # a speed hold
            u[2] += kp_v * (v_ref - v) + ki_v * v_integral
        saturated = False
        for a in range(na):
            if k > 0 and rate[a] < np.inf:
                step = rate[a] * period
                u[a] = min(u_prev[a] + step, max(u_prev[a] - step, u[a]))
            if u[a] > lim[a]:
                u[a] = lim[a]
                saturated = True
            elif u[a] < -lim[a]:
                u[a] = -lim[a]
                saturated = True
            u_prev[a] = u[a]
            args[slots[a]] = u[a]
        T[n] = t0
        Y[n, :] = y
        U[n, :] = u
        n += 1
        if not saturated:  # conditional integration: no wind-up while saturated
            integral += buf[0, 0] * period
            if v_ref == v_ref:
                v_integral += (v_ref - v) * period
        t1 = min(t_end, t0 + period)
        before = t0 < t_switch
        dyn = dyn_a if before else dyn_b
        if fixed:  # as few equal steps of at most first_step as cover the period
            n_fixed = max(1, int(math.ceil((t1 - t0) / first_step - 1e-9)))
            if steps + n_fixed > max_steps:
                st, t_out1, t_ev = -1, t0, np.nan
            else:
                st, t_out1, t_ev = rk.fixed_steps_into(
                    y, t0, t1, n_fixed, event_limit, event_index, tA, tB, tC, Kf, Ff, ytmp,
                    y_new, f, dyn, ops, args, starts, pool, work_a if before else work_b, tau,
                    stack)
                steps += n_fixed
        else:
            t_eval[0] = t1
            st, t_out, Y_out, n_out, t_ev, nfev, nacc, nrej = rk.integrate_into(
                y, t0, t1, t_eval, rtol, atol, max_step, first_step, event_limit,
                event_index, tableau, dyn, prog, max_steps - steps, bufs_a if before else bufs_b)
            steps += nacc + nrej
            if n_out > 0:
                for i in range(N):
                    y[i] = Y_out[n_out - 1, i]
            t_out1 = t_out[n_out - 1] if n_out > 0 else t0
        if st != 0:
            status = st
            t_event = t_ev
            T[n] = t_out1
            Y[n, :] = y
            U[n, :] = u
            n += 1
            break
        if k == n_samples or t1 >= t_end:
            T[n] = t1
            Y[n, :] = y
            U[n, :] = u
            n += 1
            if band < np.inf and t1 >= band_from - 1e-9 and abs(y[sense[0]]) > band:
                status = OUTSIDE  # the last sample is the band's too
                t_event = t1
            break
    return status, t_event, T, Y, U, n


@jit
def _nearest(ps, px, py, x, y, near, window):
    """Find the nearest point of a sampled path to (x, y), within ``window`` m of ``near``.

    As :meth:`robi.course.path.CoursePath.nearest` with ``near``: the nearest sample in the
    window, then the foot of the perpendicular on the segment either side of it. Returns
    (s, lateral): the arclength (m) and the signed distance (m, positive right of the path).
    """
    m = ps.shape[0]
    lo = max(int(np.searchsorted(ps, near - window)) - 1, 0)
    hi = min(int(np.searchsorted(ps, near + window)) + 1, m)
    k, best = lo, np.inf
    for i in range(lo, hi):
        d2 = (px[i] - x) ** 2 + (py[i] - y) ** 2
        if d2 < best:
            best, k = d2, i
    best_d, best_s, best_lat = np.inf, 0.0, 0.0
    for j in (-1, 0):  # the segments before and after the nearest sample
        a = min(max(k + j, 0), m - 2)
        ex, ey = px[a + 1] - px[a], py[a + 1] - py[a]
        seg = max(ex * ex + ey * ey, 1e-300)
        t = min(max(((x - px[a]) * ex + (y - py[a]) * ey) / seg, 0.0), 1.0)
        qx, qy = px[a] + t * ex, py[a] + t * ey
        d = math.hypot(x - qx, y - qy)
        if d < best_d:
            cross = ex * (y - py[a]) - ey * (x - px[a])  # > 0: to the right (y right of x)
            best_d, best_s = d, ps[a] + t * math.sqrt(seg)
            best_lat = d if cross > 0 else (-d if cross < 0 else 0.0)
    return best_s, best_lat


@jit
def course_loop(y0, t_max, period, rtol, atol, max_step, event_limit, event_index, tableau, dyn,
                prog, slots, at, ground, wheel, speed_scale, cols, wheel_col, K, ff_k, ff_z, ff_u,
                limits, v_ref, speed_gain, ps, px, py, pheading, pcurv, preview, window,
                max_steps, monitor):  # noqa: C901 - one loop
    """Ride a sampled path with a path-following state feedback sampled every ``period`` s.

    The controller's state z is the model's states ``at`` (indices into y), then the heading
    error e_ψ (rad) and the lateral error e_y (m, positive right) of the ground point
    ``ground`` = (x, y, yaw indices) from the path (arclength ``ps``, points ``px``, ``py``,
    heading ``pheading``, curvature ``pcurv``: 1/m). Its torques, on the model's actuators
    ``cols``, are u = u_ss(κ) − K (z − z_ss(κ)), κ the path's mean curvature over
    ``preview`` m ahead (nine points) and the steady turn (z_ss, u_ss) interpolated in the
    table ``ff_k`` (1/m, increasing), ``ff_z`` (κ, z), ``ff_u`` (κ, u), clipped to
    ±``limits`` (N m); the wheel actuator ``wheel_col`` holds the speed: ``speed_gain``
    (v_ref − v), v the wheel rate ``wheel`` times ``speed_scale``. The nearest point is
    looked for within ``window`` m of the arclength reached. The run ends at the path's end
    (5 cm before it), at ``t_max``, at an event or when ``monitor[0]`` ≠ 0 (status −2);
    monitor[1] is the time reached.

    Returns (status, finished, T, Y, U, E, n): samples of time, state, the torques on every
    actuator (N m) and (s, e_y, e_ψ) (m, m, rad), n of them.
    """
    ops, args, starts, pool = prog
    N = y0.shape[0]
    na_all = slots.shape[0]
    na, nz = K.shape[0], K.shape[1]
    nx = at.shape[0]
    n_samples = int(math.ceil(t_max / period - 1e-9))
    T = np.zeros(n_samples + 2)
    Y = np.zeros((n_samples + 2, N))
    U = np.zeros((n_samples + 2, na_all))
    E = np.zeros((n_samples + 2, 3))
    z = np.zeros(nz)
    u = np.zeros(na_all)
    bufs = rk.buffers(N, 1, tableau, dyn, prog)
    work, tau, stack, Kf, Ff, _, y_new, f, ytmp = bufs[:9]
    tA, tB, tC = tableau.A, tableau.B, tableau.C
    fixed = tableau.kind == 2
    first_step = min(period, max_step)
    t_eval = np.zeros(1)
    length = ps[ps.shape[0] - 1]
    y = y0.copy()
    status, finished, steps, n = 0, False, 0, 0
    progress = 0.0
    two_pi = 2.0 * math.pi
    for k in range(n_samples):
        t0 = k * period
        monitor[1] = t0
        if monitor[0] != 0.0:
            status = -2
            break
        s, lat = _nearest(ps, px, py, y[ground[0]], y[ground[1]], progress, window)
        progress = s
        heading = np.interp(s, ps, pheading)
        e = y[ground[2]] - heading
        e_psi = e - two_pi * math.floor(e / two_pi + 0.5)  # in [−π, π)
        kappa = 0.0
        if preview > 0:
            for i in range(9):
                q = min(max(s + preview * i / 8.0, 0.0), length)
                kappa += np.interp(q, ps, pcurv)
            kappa /= 9.0
        else:
            kappa = np.interp(min(max(s, 0.0), length), ps, pcurv)
        for i in range(nx):
            z[i] = y[at[i]]
        z[nx], z[nx + 1] = e_psi, lat
        for i in range(na_all):
            u[i] = 0.0
        # the steady turn of that curvature: its place in the table
        nk = ff_k.shape[0]
        j0 = min(max(int(np.searchsorted(ff_k, kappa)) - 1, 0), nk - 2)
        w = min(max((kappa - ff_k[j0]) / (ff_k[j0 + 1] - ff_k[j0]), 0.0), 1.0)
        for a in range(na):
            acc = (1.0 - w) * ff_u[j0, a] + w * ff_u[j0 + 1, a]
            for j in range(nz):
                acc -= K[a, j] * (z[j] - (1.0 - w) * ff_z[j0, j] - w * ff_z[j0 + 1, j])
            u[cols[a]] = min(max(acc, -limits[a]), limits[a])
        u[wheel_col] = speed_gain * (v_ref - speed_scale * y[wheel])
        for i in range(na_all):
            args[slots[i]] = u[i]
        T[n] = t0
        Y[n, :] = y
        U[n, :] = u
        E[n, 0], E[n, 1], E[n, 2] = s, lat, e_psi
        n += 1
        if s >= length - 0.05:
            finished = True
            break
        t1 = t0 + period
        if fixed:
            n_fixed = max(1, int(math.ceil(period / first_step - 1e-9)))
            if steps + n_fixed > max_steps:
                st, t_out1 = -1, t0
            else:
                st, t_out1, _ = rk.fixed_steps_into(
                    y, t0, t1, n_fixed, event_limit, event_index, tA, tB, tC, Kf, Ff, ytmp,
                    y_new, f, dyn, ops, args, starts, pool, work, tau, stack)
                steps += n_fixed
        else:
            t_eval[0] = t1
            st, t_out, Y_out, n_out, _, _, nacc, nrej = rk.integrate_into(
                y, t0, t1, t_eval, rtol, atol, max_step, first_step, event_limit,
                event_index, tableau, dyn, prog, max_steps - steps, bufs)
            steps += nacc + nrej
            if n_out > 0:
                for i in range(N):
                    y[i] = Y_out[n_out - 1, i]
            t_out1 = t_out[n_out - 1] if n_out > 0 else t0
        if st != 0 or k == n_samples - 1:  # an event, a failure or t_max: the last state
            status = st
            s, lat = _nearest(ps, px, py, y[ground[0]], y[ground[1]], progress, window)
            e = y[ground[2]] - np.interp(s, ps, pheading)
            T[n] = t_out1
            Y[n, :] = y
            U[n, :] = u
            E[n, 0], E[n, 1], E[n, 2] = s, lat, e - two_pi * math.floor(e / two_pi + 0.5)
            n += 1
            break
    return status, finished, T, Y, U, E, n
