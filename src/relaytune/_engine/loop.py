"""The general sampled loop: relay, PID, external input and feed-through, exact between samples.

This module knows nothing of plants or relays as objects; it takes arrays and
numbers (deviation variables) and serves the open-loop response, the relay
experiment with a PID or a load step, and closed-loop PID validation.

The loop, per sample ``k`` (time ``t_k = k dt``):

1. measure ``y_k = y0 + C x_k + Dff u_p(t_k^-) + noise_k`` (quantised for the
   digital side);
2. update the controller: relay (``sample`` mode), PID with derivative filter
   and back-calculation anti-windup, plus an external feed-forward input; clip
   to the output limits; the result ``v_k`` enters the dead-time line;
3. propagate the plant to ``t_k+1`` exactly. The plant input ``u_p(t) = v(t-D)``
   is piecewise constant: grid samples (split exactly at the fractional dead
   time by ``G1``/``G2``) plus *events* at arbitrary instants (relay switches
   between samples in ``exact`` mode, load steps, external input edges). A step
   without events costs one matrix-vector product; a step with events goes
   through `relaytune._engine.events.event_step`.

In ``exact`` mode the relay compares the continuous signal (the true output
plus linearly interpolated noise) with its thresholds and switches at the
crossing instant. The loop state lives in ``ist``/``fst`` between calls
(`relaytune._engine.layout`), so `loop_chunk` advances a run in pieces.

Examples
--------
>>> from relaytune._engine import loop
>>> loop.loop_chunk.__name__
'loop_chunk'
"""

from __future__ import annotations

import math

import numpy as np

from relaytune._engine.events import event_step
from relaytune._engine.jit import entry
from relaytune._engine.layout import (
    BW,
    CW,
    D_TERM,
    DFF,
    DIVERGED,
    DT,
    EPS,
    EXACT,
    EXT_I,
    FIN,
    HIGH,
    HIGH_OUT,
    I_TERM,
    INIT_HIGH,
    KD,
    KI,
    KP,
    LEVEL,
    LOW_OUT,
    N_STEPS,
    N_SW,
    PA,
    PB,
    PID_ON,
    PREV,
    PW,
    Q_HEAD,
    Q_LEN,
    QUANT,
    R0,
    R_PREV,
    R_STEP,
    R_STEP_K,
    RELAY_ON,
    STATUS,
    TF,
    TT,
    U0,
    UMAX,
    UMIN,
    UNRESOLVED,
    WBASE,
    WORK,
    WORK_FREE,
    WORK_PER_STEP,
    Y0,
    Y_PREV,
    YT_NEXT,
    F,
    K,
)
from relaytune._engine.layout import M as M_SLOT
from relaytune._engine.propagate import lower_triangular


@entry(_nrt=False, nogil=True)
def init_loop_state(ipar, fpar, ist, fst):  # pragma: no cover - numba
    """The state of a general-loop run before its first sample."""
    L = ipar[M_SLOT] + 2
    ist[K] = 0
    ist[FIN] = 1 if ipar[N_STEPS] <= 0 else 0
    ist[HIGH] = ipar[INIT_HIGH]
    ist[PREV] = ipar[INIT_HIGH]
    # grid inputs v_j (deviation) in a ring of m + 2 slots; unwritten slots read as
    # v_j = 0 for j < 0. Slot pointers advance instead of `%`, which is slow in the hot loop.
    ist[PW] = 0  # slot of v_k
    ist[PB] = 1 % L  # slot of v_{k-m-1}
    ist[PA] = 2 % L  # slot of v_{k-m}
    fst[YT_NEXT] = fpar[Y0]  # true output at t_k^-, carried from the end of the previous step
    fst[I_TERM] = 0.0
    fst[D_TERM] = 0.0
    fst[Y_PREV] = 0.0
    fst[R_PREV] = fpar[R0]


@entry(_nrt=False, nogil=True)
def loop_chunk(mats, ipar, fpar, ist, fst, scratch, work, noise, ext, sig, sw_times,
               k_stop, max_work):  # pragma: no cover - numba
    """Advance a general-loop run from its state to sample `k_stop` (or its end).

    `mats`, `ipar`, `fpar`, `ist`, `fst`, `scratch`, `work` and `noise` as for
    `relaytune._engine.relay_loop.relay_chunk` (`scratch`'s ring holds ``m + 2``
    slots here). `ext` is ``(ext_u, ext_t, ext_d)``: a feed-forward input per sample
    (a window from ``ist[WBASE]``, or empty) and external steps of the plant input at
    times `ext_t` (s) of sizes `ext_d`. `sig` is ``(y, y_true, u)`` windows from
    ``ist[WBASE]`` (always stored). Stops early after the step in which `max_work`
    exact propagations were reached; the run is over when ``ist[FIN]`` is set.
    """
    _, _, C, Phi, G1, G2 = mats
    x, xe, ring, q_t, _, _, _ = scratch
    ext_u, ext_t, ext_d = ext
    y_out, ytrue_out, u_out = sig
    n = x.shape[0]
    n_steps = ipar[N_STEPS]
    m = ipar[M_SLOT]
    L = m + 2
    relay_on = ipar[RELAY_ON] != 0
    exact = ipar[EXACT] != 0
    pid_on = ipar[PID_ON] != 0
    r_step_k = ipar[R_STEP_K]
    Dff = fpar[DFF]
    dt = fpar[DT]
    high = fpar[HIGH_OUT]
    low = fpar[LOW_OUT]
    eps = fpar[EPS]
    kp = fpar[KP]
    ki = fpar[KI]
    kd = fpar[KD]
    tf = fpar[TF]
    bw = fpar[BW]
    cw = fpar[CW]
    tt = fpar[TT]
    umin = fpar[UMIN]
    umax = fpar[UMAX]
    u0 = fpar[U0]
    y0 = fpar[Y0]
    r0 = fpar[R0]
    r_step = fpar[R_STEP]
    quant = fpar[QUANT]
    D = (m + fpar[F]) * dt
    wb = ist[WBASE]
    n_ext = ext_t.shape[0]
    have_ext_u = ext_u.shape[0] > 0
    have_noise = noise.shape[0] > 0
    max_sw = sw_times.shape[0]
    i_term = fst[I_TERM]
    d_term = fst[D_TERM]
    y_prev = fst[Y_PREV]
    r_prev = fst[R_PREV]
    pw = ist[PW]
    pb = ist[PB]
    pa = ist[PA]
    prev_high = ist[PREV] != 0
    lower = lower_triangular(Phi)
    e0 = ist[WORK]
    k = ist[K]
    k_end = min(k_stop, n_steps)
    while ist[FIN] == 0 and k < k_end:
        tk = k * dt
        g_before = ring[pb]
        # 1. measurement at t_k^- (true output, noise, quantisation)
        yt = fst[YT_NEXT]
        nk = noise[k - wb] if have_noise else 0.0
        ym = yt + nk
        if quant > 0.0:
            ym = quant * math.floor(ym / quant + 0.5)
        rk = r0 + (r_step if k >= r_step_k else 0.0)
        # 2. controller
        state_high = ist[HIGH] != 0
        if relay_on:
            if exact:
                # analog comparator: a threshold already passed at t_k switches now
                ya = yt + nk
                if state_high and ya > rk + eps:
                    state_high = False
                elif (not state_high) and ya < rk - eps:
                    state_high = True
            else:
                e_k = rk - ym
                if state_high and e_k < -eps:
                    state_high = False
                elif (not state_high) and e_k > eps:
                    state_high = True
        rel = (high if state_high else low) if relay_on else 0.0
        upid = 0.0
        if pid_on:
            e_k = rk - ym
            if k == 0:
                y_prev = ym
                r_prev = rk
            # backward-Euler filtered derivative of (cw r - y): tf D' + D = kd d/dt(cw r - y)
            d_term = (tf * d_term + kd * (cw * (rk - r_prev) - (ym - y_prev))) / (tf + dt)
            upid = kp * (bw * rk - ym) + i_term + d_term
        uext = ext_u[k - wb] if have_ext_u else 0.0
        v_unsat = u0 + rel + upid + uext
        v_sat = min(max(v_unsat, umin), umax)
        if pid_on:
            i_term += ki * dt * (rk - ym)
            if tt > 0.0:
                i_term += dt / tt * (v_sat - v_unsat)
            y_prev = ym
            r_prev = rk
        ring[pw] = v_sat - u0
        y_out[k - wb] = ym
        ytrue_out[k - wb] = yt
        u_out[k - wb] = v_sat
        if relay_on and k > 0 and prev_high != state_high:
            # a switch decided at a sample (sample mode, or an analog switch at exactly t_k)
            if ist[N_SW] < max_sw:
                sw_times[ist[N_SW]] = tk
            ist[N_SW] += 1
        prev_high = state_high
        ist[HIGH] = 1 if state_high else 0
        if k == n_steps - 1:
            ist[FIN] = 1
            break
        # 3. propagate to t_{k+1}: one matrix-vector product unless something happens inside
        g_a = ring[pa]
        pw = pw + 1 if pw + 1 < L else 0
        pb = pb + 1 if pb + 1 < L else 0
        pa = pa + 1 if pa + 1 < L else 0
        t_next = tk + dt
        nk1 = noise[k + 1 - wb] if have_noise else 0.0
        level = fst[LEVEL]
        slow = (ist[Q_LEN] > 0 and q_t[ist[Q_HEAD]] < t_next) or (
            ist[EXT_I] < n_ext and ext_t[ist[EXT_I]] + D < t_next)
        yn = y0
        if not slow:
            for i in range(n):
                s = G1[i] * (g_before + level) + G2[i] * (g_a + level)
                for l in range(i + 1 if lower else n):
                    s += Phi[i, l] * x[l]
                xe[i] = s
            if Dff != 0.0:
                yn += Dff * (g_a + level)
            for i in range(n):
                yn += C[i] * xe[i]
            if relay_on and exact:
                thr = rk + eps if state_high else rk - eps
                sgn = 1.0 if state_high else -1.0
                slow = sgn * (nk1 + yn - thr) > 0.0
        evented = slow
        if slow:
            event_step(mats, ipar, fpar, scratch, work, (ext_t, ext_d), sw_times, ist, fst, tk,
                       g_before, g_a, rk, upid, uext, nk, nk1)
            yn = fst[YT_NEXT]
            prev_high = ist[HIGH] != 0
        else:
            for i in range(n):
                x[i] = xe[i]
            fst[YT_NEXT] = yn
        diverged = not abs(yn) < 1e12  # also catches NaN
        if (k & 1023) == 0 and not diverged:
            # an unobservable mode can grow without showing in y: check the state now and then
            for i in range(n):
                if not abs(x[i]) < 1e12:
                    diverged = True
        if diverged:
            ist[STATUS] = DIVERGED
            ist[FIN] = 1
            for kk in range(k + 1 - wb, y_out.shape[0]):
                y_out[kk] = np.nan
                ytrue_out[kk] = np.nan
                u_out[kk] = np.nan
            break
        k += 1
        if evented:
            if ist[STATUS] == UNRESOLVED or ist[WORK] > WORK_PER_STEP * k + WORK_FREE:
                ist[STATUS] = UNRESOLVED
                ist[FIN] = 1
                break
            if ist[WORK] - e0 >= max_work:
                break
    ist[K] = k
    ist[PW] = pw
    ist[PB] = pb
    ist[PA] = pa
    ist[PREV] = 1 if prev_high else 0
    fst[I_TERM] = i_term
    fst[D_TERM] = d_term
    fst[Y_PREV] = y_prev
    fst[R_PREV] = r_prev
