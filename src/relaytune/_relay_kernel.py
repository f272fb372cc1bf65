"""Fast kernel for the commonest experiment: a relay alone on a strictly proper plant.

Same loop and same floating-point operations as `_kernel.run_loop` (steps with
something inside them go through the very same `_kernel._event_step`), but
every piece of state lives in local variables and the plant update has a
scalar path for first-order plants, which is what makes batches of thousands
of experiments cheap. `_lane_kernel.run_relay_batch` runs it over experiments in
parallel threads; each experiment is computed exactly as a single run would be.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from relaytune._kernel import (
    DIVERGED,
    EXT_I,
    HIGH,
    LEVEL,
    MAX_STEP_EVENTS,
    N_FST,
    N_IST,
    N_SW,
    Q_HEAD,
    Q_LEN,
    STATUS,
    YT_NEXT,
    _event_step,
    lower_triangular,
    queue_capacity,
)
from relaytune._lean_kernels import MAX_N as LEAN_MAX_N
from relaytune._lean_kernels import lean


@njit(cache=True)
def _first_step_after(t_ev, dt, n_steps):  # pragma: no cover - numba
    """Smallest k with ``t_ev < k dt + dt`` (the float test run_loop makes every step)."""
    if not t_ev < np.inf:
        return n_steps
    k = max(int(t_ev / dt) - 1, 0)
    while k > 0 and t_ev < (k - 1) * dt + dt:
        k -= 1
    while not t_ev < k * dt + dt:
        k += 1
    return k


@njit(cache=True)
def run_relay(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
    exact, high, low, eps, init_high, umin, umax, u0, y0, r0,
    noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo,
):
    """Relay-only loop (no PID, no external input, no feed-through).

    Returns ``(status, n_switches, high_at_end)``; the last is the relay state after
    the final sample, from which the direction of every stored switch follows.

    Empty `y_out`, `ytrue_out`, `u_out` store no signals. Non-empty `ext_hi`, `ext_lo`
    receive, for switch ``j``, the max and min of the true output over the samples
    from switch ``j`` up to switch ``j + 1`` (+-inf when none fall in between), so a
    batch can summarise limit cycles without the memory traffic of whole signals.
    """
    n = A.shape[0]
    # power-of-two ring: slot of v_j is j & mask, and for j < 0 that slot is one not yet
    # written (size > m + 1), so v_j = 0 before the start needs no branch
    size = 1
    while size < m + 2:
        size *= 2
    qcap = queue_capacity(m)
    return _relay_loop(
        A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
        exact, high, low, eps, init_high, umin, umax, u0, y0, r0,
        noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo,
        np.zeros(n), np.zeros(n), np.zeros(size), size - 1, np.empty(qcap), np.empty(qcap),
        np.empty(MAX_STEP_EVENTS), np.empty(MAX_STEP_EVENTS), np.zeros(N_IST, dtype=np.int64),
        np.zeros(N_FST), np.empty((4, n)), np.zeros(0))


@njit(cache=True, _nrt=False)
def _relay_loop(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
    exact, high, low, eps, init_high, umin, umax, u0, y0, r0,
    noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo,
    x, xe, ring, mask, q_t, q_d, ev_off, ev_d, ist, fst, work, empty,
):
    """The body of `run_relay` on its scratch arrays, without reference counting.

    Numba updates an array's reference count atomically whenever it is passed to a
    function; this loop passes some thirty arrays per relay event, so it runs without
    the runtime (it allocates nothing).
    """
    lower = lower_triangular(Phi)
    k = 0
    x0 = 0.0
    yt_next = y0
    state_high = init_high
    prev_high = init_high
    n_sw = 0
    level = 0.0
    k_ev = n_steps  # first step whose interval holds the next queued edge
    nk1 = noise[0] if noise.shape[0] > 0 else 0.0
    run_hi = -np.inf
    run_lo = np.inf
    status = 0
    while k < n_steps:
        (k, finished, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi, run_lo,
         status) = _pass(
            A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps, exact, high, low, eps, umin, umax,
            u0, y0, r0, noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo,
            x, xe, ring, mask, q_t, q_d, ev_off, ev_d, ist, fst, work, empty, lower,
            k, n_steps, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi, run_lo,
            status)
        if finished:
            break
    return status, n_sw, state_high


@njit(cache=True, _nrt=False)
def relay_outputs(high, low, u0, umin, umax):  # pragma: no cover - numba
    """The relay's two plant inputs ``(u_hi, u_lo)``, saturated, and their offsets from `u0`.

    The same expression as run_loop's (no PID, no external input), so every path agrees
    bit for bit.
    """
    u_hi = min(max(u0 + high + 0.0 + 0.0, umin), umax)
    u_lo = min(max(u0 + low + 0.0 + 0.0, umin), umax)
    return u_hi, u_lo, u_hi - u0, u_lo - u0


@njit(cache=True, _nrt=False)
def _pass(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps, exact, high, low, eps, umin, umax,
    u0, y0, r0, noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo,
    x, xe, ring, mask, q_t, q_d, ev_off, ev_d, ist, fst, work, empty, lower,
    k, k_lean_end, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi, run_lo,
    status,
):
    """One pass of the relay loop: the regular steps from `k`, then the step that needs the
    exact event path (if any), after which the loop state is returned for step ``k + 1``.

    The lean loop runs no further than `k_lean_end`. Returns the loop state and
    ``finished`` (the record ended or diverged).
    """
    n = A.shape[0]
    have_noise = noise.shape[0] > 0
    store = y_out.shape[0] > 0
    n_ext = ext_hi.shape[0]
    D = (m + f) * dt
    fdt = f * dt
    scalar = n == 1
    thr_hi = r0 + eps
    thr_lo = r0 - eps
    u_hi, u_lo, v_hi, v_lo = relay_outputs(high, low, u0, umin, umax)
    # regular steps run in a call-free loop (the compiler keeps its state in registers)
    (k, done, x0, yt_next, state_high, prev_high, n_sw, nk, nk1, g_before, g_a,
     diverged, run_hi, run_lo) = _segment(
        k, n_steps, scalar, x0, x, xe, Phi, G1, G2, C, lower, Phi[0, 0], G1[0], G2[0], C[0],
        ring, mask, m, yt_next, state_high, prev_high, n_sw, level, min(k_ev, k_lean_end), nk1,
        k_ev, have_noise, noise, quant, exact, thr_hi, thr_lo, r0, eps, u_hi, u_lo, v_hi, v_lo, y0,
        dt, store, y_out, ytrue_out, u_out, sw_times, sw_times.shape[0], ext_hi, ext_lo, n_ext,
        run_hi, run_lo)
    if diverged:
        _fill_nan(y_out, ytrue_out, u_out, k + 1, store)
        return (k, True, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi,
                run_lo, DIVERGED)
    if done:
        return (k, True, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi,
                run_lo, status)
    # step k holds an edge reaching the plant or a comparator crossing: exact event path
    if scalar:
        x[0] = x0
    ist[HIGH] = 1 if state_high else 0
    ist[N_SW] = n_sw
    ist[EXT_I] = 0
    fst[LEVEL] = level
    _event_step(A, B, C, 0.0, Phi, G1, G2, dt, fdt, D, norm_a, x, xe, k * dt, g_before, g_a,
                True, exact, high, low, eps, r0, 0.0, 0.0, umin, umax, u0, y0, nk, nk1,
                empty, empty, q_t, q_d, ev_off, ev_d, sw_times, ist, fst, work)
    state_high = ist[HIGH] != 0
    prev_high = state_high
    if n_ext > 0:
        # switches inside the step close the interval of the samples so far
        for j in range(n_sw, ist[N_SW]):
            if 1 <= j <= n_ext:
                ext_hi[j - 1] = run_hi
                ext_lo[j - 1] = run_lo
            run_hi = -np.inf
            run_lo = np.inf
    n_sw = ist[N_SW]
    level = fst[LEVEL]
    yt_next = fst[YT_NEXT]
    next_ev = q_t[ist[Q_HEAD]] if ist[Q_LEN] > 0 else np.inf
    k_ev = _first_step_after(next_ev, dt, n_steps)
    if ist[STATUS] != 0:
        status = ist[STATUS]
    x0 = x[0]
    bad = not abs(yt_next) < 1e12
    for i in range(n):
        if not abs(x[i]) < 1e12:
            bad = True
    if bad:
        _fill_nan(y_out, ytrue_out, u_out, k + 1, store)
        return (k, True, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi,
                run_lo, DIVERGED)
    return (k + 1, False, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi,
            run_lo, status)


@njit(cache=True)
def _fill_nan(y_out, ytrue_out, u_out, k0, store):  # pragma: no cover - numba
    """Blank the signals after a divergence."""
    if store:
        for kk in range(k0, y_out.shape[0]):
            y_out[kk] = np.nan
            ytrue_out[kk] = np.nan
            u_out[kk] = np.nan


@njit(cache=True, _nrt=False)
def _segment(  # pragma: no cover - numba
    k, n_steps, scalar, x0, x, xe, Phi, G1, G2, C, lower, phi0, g10, g20, c0,
    ring, mask, m, yt_next, state_high, prev_high, n_sw, level, k_lean, nk1, k_ev, have_noise,
    noise, quant, exact, thr_hi, thr_lo, r0, eps, u_hi, u_lo, v_hi, v_lo, y0, dt,
    store, y_out, ytrue_out, u_out, sw_times, max_sw, ext_hi, ext_lo, n_ext, run_hi, run_lo,
):
    """Advance regular steps from `k`; stop at the end or at a step that needs the event path.

    The lean loops (no store, no noise) stop by step `k_lean` (at most `k_ev`, the step of
    the next queued edge); the general loop then goes on to the next event.

    Returns the state and, for a stop at step k, the step's inputs, so the caller can
    replay step k exactly through `_event_step` (its measurement part is already done).
    """
    n = x.shape[0]
    # the mask with its sign bit visibly clear: the compiler then knows every ring index
    # is non-negative and drops numba's negative-index wrap-around (1 ns a step)
    mask = mask & 0x3FFFFFFFFFFFFFFF
    g_before = 0.0
    g_a = 0.0
    nk = 0.0
    lean_ok = exact and not store and not have_noise and quant == 0.0 and prev_high == state_high
    if lean_ok and not scalar and lower and n <= LEAN_MAX_N:
        # cascades: the unrolled regular steps of _lean_kernels (same operations)
        k, yt_next, run_hi, run_lo = lean(
            k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level,
            v_hi if state_high else v_lo, thr_hi if state_high else thr_lo,
            1.0 if state_high else -1.0, y0, yt_next, k_lean, run_hi, run_lo)
    if lean_ok and scalar:
        # lean loop of the commonest sweep (first-order plant, analog relay, no noise, no
        # signals kept): the same operations as the general loop below for a step in which
        # nothing happens; any other step is left to the general loop, which redoes it
        # from the unchanged state
        v = v_hi if state_high else v_lo
        thr = thr_hi if state_high else thr_lo
        sgn = 1.0 if state_high else -1.0
        k_stop = min(n_steps - 1, k_lean)  # the last sample, or an edge reaching the plant
        while True:
            yt = yt_next
            if sgn * ((yt + 0.0) - thr) > 0.0 or k >= k_stop:
                break  # a switch at this sample, or a step the general loop must do
            ring[k & mask] = v
            run_hi = max(run_hi, yt)
            run_lo = min(run_lo, yt)
            gb = ring[(k - m - 1) & mask]
            ga = ring[(k - m) & mask]
            xn = g10 * (gb + level) + g20 * (ga + level)
            xn += phi0 * x0
            yn = y0 + c0 * xn
            if sgn * ((0.0 + yn) - thr) > 0.0:
                break  # a crossing inside the step
            if (k & 255) == 0 and not abs(yn) < 1e12:
                break  # divergence: the general loop's check, at the same steps
            x0 = xn
            yt_next = yn
            k += 1
    while True:
        g_before = ring[(k - m - 1) & mask]
        yt = yt_next
        nk = nk1
        ym = yt + nk
        if quant > 0.0:
            ym = quant * math.floor(ym / quant + 0.5)
        if exact:
            ya = yt + nk
            if state_high and ya > thr_hi:
                state_high = False
            elif (not state_high) and ya < thr_lo:
                state_high = True
        else:
            e_k = r0 - ym
            if state_high and e_k < -eps:
                state_high = False
            elif (not state_high) and e_k > eps:
                state_high = True
        ring[k & mask] = v_hi if state_high else v_lo
        if store:
            y_out[k] = ym
            ytrue_out[k] = yt
            u_out[k] = u_hi if state_high else u_lo
        if k > 0 and prev_high != state_high:
            if n_sw < max_sw:
                sw_times[n_sw] = k * dt
            if 1 <= n_sw <= n_ext:
                ext_hi[n_sw - 1] = run_hi
                ext_lo[n_sw - 1] = run_lo
            # sample k is the first of the new interval
            run_hi = yt
            run_lo = yt
            n_sw += 1
        else:
            run_hi = max(run_hi, yt)
            run_lo = min(run_lo, yt)
        prev_high = state_high
        if k == n_steps - 1:
            return (k, True, x0, yt_next, state_high, prev_high, n_sw, nk, nk1, g_before, g_a,
                    False, run_hi, run_lo)
        g_a = ring[(k - m) & mask]
        nk1 = noise[k + 1] if have_noise else 0.0
        slow = k >= k_ev
        if scalar:
            xn = g10 * (g_before + level) + g20 * (g_a + level)
            xn += phi0 * x0
            yn = y0 + c0 * xn
        else:
            # four rows at a time in registers: each row sums its terms in the order of
            # run_loop's row sum (identical rounding; the zeros a triangular Phi adds
            # within a block change no sum), but four independent chains instead of one
            wb = g_before + level
            wa = g_a + level
            i = 0
            while i + 4 <= n:
                s0 = G1[i] * wb + G2[i] * wa
                s1 = G1[i + 1] * wb + G2[i + 1] * wa
                s2 = G1[i + 2] * wb + G2[i + 2] * wa
                s3 = G1[i + 3] * wb + G2[i + 3] * wa
                for l in range(i + 4 if lower else n):
                    xl = x[l]
                    s0 += Phi[i, l] * xl
                    s1 += Phi[i + 1, l] * xl
                    s2 += Phi[i + 2, l] * xl
                    s3 += Phi[i + 3, l] * xl
                xe[i] = s0
                xe[i + 1] = s1
                xe[i + 2] = s2
                xe[i + 3] = s3
                i += 4
            while i < n:
                s = G1[i] * wb + G2[i] * wa
                for l in range(i + 1 if lower else n):
                    s += Phi[i, l] * x[l]
                xe[i] = s
                i += 1
            yn = y0
            for i in range(n):
                yn += C[i] * xe[i]
            xn = 0.0
        if exact and not slow:
            if state_high:
                slow = nk1 + yn - thr_hi > 0.0
            else:
                slow = -(nk1 + yn - thr_lo) > 0.0
        if slow:
            return (k, False, x0, yt_next, state_high, prev_high, n_sw, nk, nk1, g_before, g_a,
                    False, run_hi, run_lo)
        if scalar:
            x0 = xn
        else:
            for i in range(n):
                x[i] = xe[i]
        yt_next = yn
        if (k & 255) == 0:
            # divergence check now and then (an unstable loop grows over many steps)
            bad = not abs(yn) < 1e12
            if not scalar:
                for i in range(n):
                    if not abs(x[i]) < 1e12:
                        bad = True
            if bad:
                return (k, True, x0, yt_next, state_high, prev_high, n_sw, nk, nk1, g_before,
                        g_a, True, run_hi, run_lo)
        k += 1
