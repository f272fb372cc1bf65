"""The relay-only loop: a relay alone on a strictly proper plant, the commonest experiment.

Same loop and same floating-point operations as the general loop
(`relaytune._engine.loop`; steps with something inside them go through the very
same `relaytune._engine.events.event_step`), but the state lives in local
variables between events and the plant update has a scalar path for first-order
plants, which is what makes batches of thousands of experiments cheap.

A run is a sequence of passes (`relay_chunk`): the regular steps from the current
sample, then the one step that needs the exact event path. Its state is kept in the
``ist``/``fst`` arrays between calls (`relaytune._engine.layout`), so `relay_chunk`
can stop at any sample and a later call resumes exactly there.

Compiled variants are chosen by argument *types*, not values, so a command compiles
only what it runs. ``work`` None (a first-order plant) prunes every ``if work is not
None`` branch (matrix propagators, four-row steps) before numba compiles anything;
``sig`` None (no signals stored) prunes the stores; and the lean loops of
limit-cycle sweeps are numba overloads (`lean_cascade`, `lean_scalar`) that exist only
in the signal-free variants. (numba prunes ``arg is None`` tests only when the argument
*is* None, so the code a variant must not contain is always behind such a test or an
overload.)

Examples
--------
An ideal relay on ``e^{-s}/(s + 1)``, advanced in two calls (the state carries over):

>>> import numpy as np
>>> from relaytune._engine import layout, runs
>>> A, B, C = np.array([[[-1.0]]]), np.array([[1.0]]), np.array([[1.0]])
>>> Phi, G1, G2 = runs.zoh(A, B, np.array([1.0]), np.array([0.01]), np.array([0.0]))
>>> ipar, fpar = runs.loop_params(m=100, f=0.0, dt=0.01, norm_a=1.0, n_steps=3001,
...                               relay_on=True, exact=True, high=1.0, low=-1.0)
>>> run = runs.Run((A[0], B[0], C[0], Phi[0], G1[0], G2[0]), ipar, fpar, general=False,
...                max_switches=100)
>>> y, yt, u = np.empty(3001), np.empty(3001), np.empty(3001)
>>> run.advance(1500, noise=np.zeros(0), sig=(y, yt, u))
>>> run.advance(3001, noise=np.zeros(0), sig=(y, yt, u))
>>> p = 2 * np.diff(run.switch_times()[-5:]).mean()   # exact: 2 T ln(2 e^{D/T} - 1)
>>> bool(abs(p - 2 * np.log(2 * np.e - 1)) < 1e-9)
True
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.extending import overload

from relaytune._engine._lean import MAX_N as LEAN_MAX_N
from relaytune._engine._lean import lean
from relaytune._engine.events import event_step
from relaytune._engine.jit import entry, inner
from relaytune._engine.layout import (
    DIVERGED,
    DT,
    EPS,
    EXACT,
    EXT_I,
    FIN,
    HIGH,
    HIGH_OUT,
    INIT_HIGH,
    K_EV,
    LEVEL,
    LOW_OUT,
    N_STEPS,
    N_SW,
    NK1,
    PREV,
    Q_HEAD,
    Q_LEN,
    QUANT,
    R0,
    RUN_HI,
    RUN_LO,
    STATUS,
    U0,
    UMAX,
    UMIN,
    UNRESOLVED,
    WBASE,
    WORK,
    WORK_FREE,
    WORK_PER_STEP,
    X0,
    Y0,
    YT_NEXT,
    K,
)
from relaytune._engine.layout import M as M_SLOT
from relaytune._engine.propagate import lower_triangular


@inner()
def first_step_after(t_ev, dt, n_steps):  # pragma: no cover - numba
    """Smallest k with ``t_ev < k dt + dt`` (the float test the general loop makes every step)."""
    if not t_ev < np.inf:
        return n_steps
    k = max(int(t_ev / dt) - 1, 0)
    while k > 0 and t_ev < (k - 1) * dt + dt:
        k -= 1
    while not t_ev < k * dt + dt:
        k += 1
    return k


@inner(_nrt=False)
def relay_outputs(high, low, u0, umin, umax):  # pragma: no cover - numba
    """The relay's two plant inputs ``(u_hi, u_lo)``, saturated, and their offsets from `u0`.

    The same expression as the general loop's (no PID, no external input), so every path
    agrees bit for bit.
    """
    u_hi = min(max(u0 + high + 0.0 + 0.0, umin), umax)
    u_lo = min(max(u0 + low + 0.0 + 0.0, umin), umax)
    return u_hi, u_lo, u_hi - u0, u_lo - u0


@entry(_nrt=False, nogil=True)
def init_relay_state(ipar, fpar, ist, fst, noise):  # pragma: no cover - numba
    """The state of a relay run before its first sample."""
    ist[K] = 0
    ist[FIN] = 1 if ipar[N_STEPS] <= 0 else 0
    ist[HIGH] = ipar[INIT_HIGH]
    ist[PREV] = ipar[INIT_HIGH]
    ist[K_EV] = ipar[N_STEPS]  # first step whose interval holds the next queued edge
    fst[YT_NEXT] = fpar[Y0]
    fst[NK1] = noise[0] if noise.shape[0] > 0 else 0.0
    fst[RUN_HI] = -np.inf
    fst[RUN_LO] = np.inf


@entry(_nrt=False, nogil=True)
def relay_chunk(mats, ipar, fpar, ist, fst, scratch, work, noise, sig, sw, k_stop, max_work,
                k_lean_end, max_passes):  # pragma: no cover - numba
    """Advance a relay run from its state to sample `k_stop` (or its end, or a budget stop).

    A run is a sequence of passes: the regular steps from the current sample, then the
    step that needs the exact event path (if any).

    Parameters (numba types choose the compiled variant)
    ----------------------------------------------------
    mats : ``(A, B, C, Phi, G1, G2)`` of the plant (`relaytune._engine.propagate`).
    ipar, fpar : the experiment's constants; ist, fst : its state (`layout`).
    scratch : ``(x, xe, ring, q_t, q_d, ev_off, ev_d)``; `ring` has a power-of-two size
        above ``m + 1``, the queue `relaytune._engine.events.queue_capacity(m)` slots.
    work : the propagators' scratch (`relaytune._engine.propagate.work_rows` rows, n + 1
        columns), or None for a first-order plant.
    noise : the measurement noise from sample ``ist[WBASE]`` on (one sample beyond the
        chunk), or empty.
    sig : ``(y, y_true, u)`` windows from sample ``ist[WBASE]``, or None to store nothing.
    sw : ``(switch_times, ext_hi, ext_lo)``; non-empty `ext_hi`, `ext_lo` receive the
        extremes of the true output between consecutive switches.
    k_stop : stop before computing this sample.
    max_work : stop after the pass in which this much event-step work (`layout.WORK`) was done.
    k_lean_end : the lean loops run no further than this sample (the number of samples,
        but for the lane pool's single passes).
    max_passes : stop after this many passes.

    The run is over when ``ist[FIN]`` is set; its outcome is ``ist[STATUS]``. (One function,
    not a loop calling a pass: numba re-optimises everything a function calls at every
    level, so a level less is a second less to compile.)
    """
    lower = lower_triangular(mats[3])
    k_stop = min(k_stop, ipar[N_STEPS])
    e0 = ist[WORK]
    _, _, C, Phi, G1, G2 = mats
    x, xe, ring, q_t, _, _, _ = scratch
    n = x.shape[0]
    n_steps = ipar[N_STEPS]
    m = ipar[M_SLOT]
    dt = fpar[DT]
    exact = ipar[EXACT] != 0
    eps = fpar[EPS]
    r0 = fpar[R0]
    y0 = fpar[Y0]
    k = ist[K]
    x0 = fst[X0]
    yt_next = fst[YT_NEXT]
    state_high = ist[HIGH] != 0
    prev_high = ist[PREV] != 0
    n_sw = ist[N_SW]
    level = fst[LEVEL]
    k_ev = ist[K_EV]
    nk1 = fst[NK1]
    run_hi = fst[RUN_HI]
    run_lo = fst[RUN_LO]
    thr_hi = r0 + eps
    thr_lo = r0 - eps
    u_hi, u_lo, v_hi, v_lo = relay_outputs(fpar[HIGH_OUT], fpar[LOW_OUT], fpar[U0],
                                           fpar[UMIN], fpar[UMAX])
    status = ist[STATUS]
    finished = ist[FIN] != 0
    passes = 0
    while not finished and k < k_stop and ist[WORK] - e0 < max_work and passes < max_passes:
        passes += 1
        # regular steps run in a call-free loop (the compiler keeps its state in registers)
        (k, done, paused, x0, yt_next, state_high, prev_high, n_sw, nk, nk1, g_before, g_a,
         diverged, run_hi, run_lo) = segment(
            k, n_steps, x0, x, xe, Phi, G1, G2, C, lower, work, ring, m, yt_next, state_high,
            prev_high, n_sw, level, min(k_ev, k_lean_end, k_stop), nk1, k_ev, k_stop, noise,
            ist[WBASE], fpar[QUANT], exact, thr_hi, thr_lo, r0, eps, u_hi, u_lo, v_hi, v_lo, y0,
            dt, sig, sw, run_hi, run_lo)
        finished = done
        if diverged:
            _fill_nan(sig, k + 1 - ist[WBASE])
            status = DIVERGED
            finished = True
        elif not done and not paused:
            # step k holds an edge reaching the plant or a crossing: the exact event path
            if work is None:
                x[0] = x0
            ist[HIGH] = 1 if state_high else 0
            ist[N_SW] = n_sw
            ist[EXT_I] = 0
            fst[LEVEL] = level
            event_step(mats, ipar, fpar, scratch, work, None, sw[0], ist, fst, k * dt, g_before,
                       g_a, r0, 0.0, 0.0, nk, nk1)
            state_high = ist[HIGH] != 0
            prev_high = state_high
            ext_hi, ext_lo = sw[1], sw[2]
            n_ext = ext_hi.shape[0]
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
            k_ev = first_step_after(next_ev, dt, n_steps)
            if ist[STATUS] != 0:
                status = ist[STATUS]
            x0 = x[0]
            bad = not abs(yt_next) < 1e12
            for i in range(n):
                if not abs(x[i]) < 1e12:
                    bad = True
            if bad:
                _fill_nan(sig, k + 1 - ist[WBASE])
                status = DIVERGED
                finished = True
            elif status == UNRESOLVED or ist[WORK] > WORK_PER_STEP * (k + 1) + WORK_FREE:
                # far more switching than the samples can show: stop (the caller says why)
                status = UNRESOLVED
                finished = True
            else:
                k += 1
    ist[K] = k
    ist[FIN] = 1 if finished else 0
    ist[HIGH] = 1 if state_high else 0
    ist[PREV] = 1 if prev_high else 0
    ist[N_SW] = n_sw
    ist[K_EV] = k_ev
    ist[STATUS] = status
    fst[X0] = x0
    fst[YT_NEXT] = yt_next
    fst[LEVEL] = level
    fst[NK1] = nk1
    fst[RUN_HI] = run_hi
    fst[RUN_LO] = run_lo


@inner(_nrt=False)
def _fill_nan(sig, k0):  # pragma: no cover - numba
    """Blank the stored signals from window index `k0` on (after a divergence)."""
    if sig is not None:
        y_out, ytrue_out, u_out = sig
        for kk in range(max(k0, 0), y_out.shape[0]):
            y_out[kk] = np.nan
            ytrue_out[kk] = np.nan
            u_out[kk] = np.nan


def lean_cascade(sig, work, lean_ok, k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level, v,
                 thr, sgn, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
    """The unrolled regular steps of a cascade (`relaytune._engine._lean`), when `lean_ok`.

    A numba overload chosen by the argument *types*: it exists for signal-free runs of
    plants with 2 or more states (``sig`` None, ``work`` an array) and is a no-op
    returning ``(k, yt_next, run_hi, run_lo)`` for every other variant, which therefore
    compiles none of the eight unrolled loops.
    """
    raise NotImplementedError("a numba overload: call it from compiled code")


# numba's type stubs list only its public jit options; `_nrt` (no reference counting, as
# `inner(_nrt=False)`) is internal, hence the ignores
@overload(lean_cascade, jit_options={"_nrt": False})  # type: ignore[typeddict-unknown-key]
def _lean_cascade(sig, work, lean_ok, k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level, v,
                  thr, sgn, y0, yt_next, k_lean, run_hi, run_lo):
    if isinstance(sig, types.NoneType) and not isinstance(work, types.NoneType):
        def impl(sig, work, lean_ok, k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level, v,
                 thr, sgn, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
            if lean_ok:
                return lean(k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level, v, thr, sgn, y0,
                            yt_next, k_lean, run_hi, run_lo)
            return k, yt_next, run_hi, run_lo
        return impl

    def noop(sig, work, lean_ok, k, n_steps, x, Phi, G1, G2, C, ring, mask, m, level, v, thr,
             sgn, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
        return k, yt_next, run_hi, run_lo
    return noop


def lean_scalar(sig, work, lean_ok, k, n_steps, x0, ring, mask, m, level, v, thr, sgn, g10,
                g20, phi0, c0, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
    """The lean loop of the commonest sweep (first-order plant, analog relay, no noise, no
    signals kept), when `lean_ok`; returns ``(k, x0, yt_next, run_hi, run_lo)``.

    The same operations as `segment`'s general loop for a step in which nothing happens;
    any other step is left to the general loop, which redoes it from the unchanged state.
    A numba overload: a no-op in every variant but the signal-free first-order one.
    """
    raise NotImplementedError("a numba overload: call it from compiled code")


@overload(lean_scalar, jit_options={"_nrt": False})  # type: ignore[typeddict-unknown-key]
def _lean_scalar(sig, work, lean_ok, k, n_steps, x0, ring, mask, m, level, v, thr, sgn, g10, g20,
                 phi0, c0, y0, yt_next, k_lean, run_hi, run_lo):
    if isinstance(sig, types.NoneType) and isinstance(work, types.NoneType):
        def impl(sig, work, lean_ok, k, n_steps, x0, ring, mask, m, level, v, thr, sgn, g10, g20,
                 phi0, c0, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
            if not lean_ok:
                return k, x0, yt_next, run_hi, run_lo
            k_stop_lean = min(n_steps - 1, k_lean)  # the last sample, or an edge arriving
            while True:
                yt = yt_next
                if sgn * ((yt + 0.0) - thr) > 0.0 or k >= k_stop_lean:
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
            return k, x0, yt_next, run_hi, run_lo
        return impl

    def noop(sig, work, lean_ok, k, n_steps, x0, ring, mask, m, level, v, thr, sgn, g10, g20,
             phi0, c0, y0, yt_next, k_lean, run_hi, run_lo):  # pragma: no cover - numba
        return k, x0, yt_next, run_hi, run_lo
    return noop


@inner(_nrt=False)
def segment(  # pragma: no cover - numba
    k, n_steps, x0, x, xe, Phi, G1, G2, C, lower, work, ring, m, yt_next, state_high,
    prev_high, n_sw, level, k_lean, nk1, k_ev, k_stop, noise, wb, quant, exact, thr_hi, thr_lo,
    r0, eps, u_hi, u_lo, v_hi, v_lo, y0, dt, sig, sw, run_hi, run_lo,
):
    """Advance regular steps from `k`; stop at the end, before `k_stop`, or at a step that
    needs the event path.

    The lean loops (no store, no noise) stop by step `k_lean` (at most `k_ev`, the step of
    the next queued edge); the general loop then goes on to the next event.

    Returns the state and, for a stop at step k, the step's inputs, so the caller can
    replay step k exactly through `event_step` (its measurement part is already done);
    ``paused`` is a stop before step ``k == k_stop`` (nothing of it done).
    """
    n = x.shape[0]
    phi0 = Phi[0, 0]
    g10 = G1[0]
    g20 = G2[0]
    c0 = C[0]
    sw_times, ext_hi, ext_lo = sw
    max_sw = sw_times.shape[0]
    n_ext = ext_hi.shape[0]
    have_noise = noise.shape[0] > 0
    # the mask with its sign bit visibly clear: the compiler then knows every ring index
    # is non-negative and drops numba's negative-index wrap-around (1 ns a step)
    mask = (ring.shape[0] - 1) & 0x3FFFFFFFFFFFFFFF
    g_before = 0.0
    g_a = 0.0
    nk = 0.0
    # the lean loops exist in the signal-free variant only (see `lean_cascade`, `lean_scalar`)
    lean_ok = exact and not have_noise and quant == 0.0 and prev_high == state_high
    v = v_hi if state_high else v_lo
    thr = thr_hi if state_high else thr_lo
    sgn = 1.0 if state_high else -1.0
    k, yt_next, run_hi, run_lo = lean_cascade(
        sig, work, lean_ok and lower and n <= LEAN_MAX_N, k, n_steps, x, Phi, G1, G2, C, ring,
        mask, m, level, v, thr, sgn, y0, yt_next, k_lean, run_hi, run_lo)
    k, x0, yt_next, run_hi, run_lo = lean_scalar(
        sig, work, lean_ok, k, n_steps, x0, ring, mask, m, level, v, thr, sgn, g10, g20, phi0,
        c0, y0, yt_next, k_lean, run_hi, run_lo)
    while True:
        if k >= k_stop:
            return (k, False, True, x0, yt_next, state_high, prev_high, n_sw, nk, nk1,
                    g_before, g_a, False, run_hi, run_lo)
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
        if sig is not None:
            sig[0][k - wb] = ym
            sig[1][k - wb] = yt
            sig[2][k - wb] = u_hi if state_high else u_lo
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
            return (k, True, False, x0, yt_next, state_high, prev_high, n_sw, nk, nk1,
                    g_before, g_a, False, run_hi, run_lo)
        g_a = ring[(k - m) & mask]
        nk1 = noise[k + 1 - wb] if have_noise else 0.0
        slow = k >= k_ev
        if work is None:
            xn = g10 * (g_before + level) + g20 * (g_a + level)
            xn += phi0 * x0
            yn = y0 + c0 * xn
        else:
            # four rows at a time in registers: each row sums its terms in the order of the
            # general loop's row sum (identical rounding; the zeros a triangular Phi adds
            # within a block change no sum), but four independent chains instead of one
            wbv = g_before + level
            wav = g_a + level
            i = 0
            while i + 4 <= n:
                s0 = G1[i] * wbv + G2[i] * wav
                s1 = G1[i + 1] * wbv + G2[i + 1] * wav
                s2 = G1[i + 2] * wbv + G2[i + 2] * wav
                s3 = G1[i + 3] * wbv + G2[i + 3] * wav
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
                s = G1[i] * wbv + G2[i] * wav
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
            return (k, False, False, x0, yt_next, state_high, prev_high, n_sw, nk, nk1,
                    g_before, g_a, False, run_hi, run_lo)
        if work is None:
            x0 = xn
        else:
            for i in range(n):
                x[i] = xe[i]
        yt_next = yn
        if (k & 255) == 0:
            # divergence check now and then (an unstable loop grows over many steps)
            bad = not abs(yn) < 1e12
            if work is not None:
                for i in range(n):
                    if not abs(x[i]) < 1e12:
                        bad = True
            if bad:
                return (k, True, False, x0, yt_next, state_high, prev_high, n_sw, nk, nk1,
                        g_before, g_a, True, run_hi, run_lo)
        k += 1
