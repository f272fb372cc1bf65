"""The exact event step shared by every loop: queued relay edges, external steps, crossings.

A sample interval in which something happens (a relay edge reaching the plant
after the dead time, an external input step, an analog-comparator crossing) is
advanced here instead of by the one matrix-vector product of a regular step: the
input is piecewise constant on the interval, so the state is chained exactly through
its breakpoints, and a crossing is located by Illinois regula falsi on the exact
state. The general loop (`relaytune._engine.loop`), the relay loop
(`relaytune._engine.relay_loop`) and the lane pool (`relaytune._engine.lanes`) all
call this one function, which is why their results agree bit for bit.

Examples
--------
>>> from relaytune._engine.events import queue_capacity
>>> queue_capacity.py_func(10)   # edge slots for a dead time of 10 samples (Python source)
480
"""

from __future__ import annotations

from relaytune._engine.jit import inner
from relaytune._engine.layout import (
    CHATTER_CAP,
    DFF,
    DT,
    EPS,
    EXACT,
    EXT_I,
    HIGH,
    HIGH_OUT,
    LEVEL,
    LOW_OUT,
    MAX_QUEUE,
    MAX_STEP_EVENTS,
    MAX_STEP_WORK,
    MAX_SWITCH_PER_STEP,
    N_SW,
    NORM_A,
    Q_HEAD,
    Q_LEN,
    RELAY_ON,
    STATUS,
    U0,
    UMAX,
    UMIN,
    UNRESOLVED,
    WORK,
    Y0,
    YT_NEXT,
    F,
    M,
)
from relaytune._engine.propagate import input_at, state_at, state_at1


@inner()
def queue_capacity(m):  # pragma: no cover - numba
    """Capacity of the event queue for a dead time of ``m`` whole samples.

    Up to two edges per relay switch are in flight within one dead time; a long dead
    time holds at most `MAX_QUEUE` (a queue that fills stops the run as UNRESOLVED:
    no oscillation the samples can show switches that often).
    """
    return min(32 * (m + 3) + 64, MAX_QUEUE)


@inner(_nrt=False)
def event_step(  # pragma: no cover - numba
    mats, ipar, fpar, scratch, work, ext, sw_times, ist, fst, tk, g_b, g_a, rk, upid, uext, nk, nk1,
):
    """Advance one step that has input events or a relay crossing inside it.

    Collects the step's events (queued relay edges reaching the plant after the
    dead time, external steps), propagates exactly through them, finds and
    applies analog-comparator crossings, then stores ``x(t_k+1)`` in `x` and the
    true output at ``t_k+1^-`` in ``fst[YT_NEXT]``.

    `mats` is ``(A, B, C, Phi, G1, G2)``, `scratch` ``(x, xe, ring, q_t, q_d, ev_off,
    ev_d)``; `work` is the propagators' scratch (`propagate.work_rows`), or None for a first-order plant
    (whose code is then all that is compiled); `ext` is ``(ext_t, ext_d)`` of external
    input steps, or None for none. The pieces of input propagated are counted in
    ``ist[WORK]`` (the work budget); a step that needs more than `MAX_STEP_WORK` stops
    the run as UNRESOLVED.
    """
    A, B, C, Phi, G1, G2 = mats
    x, xe, _ring, q_t, q_d, ev_off, ev_d = scratch
    Dff = fpar[DFF]
    dt = fpar[DT]
    fdt = fpar[F] * dt
    D = (ipar[M] + fpar[F]) * dt
    norm_a = fpar[NORM_A]
    relay_on = ipar[RELAY_ON] != 0
    exact = ipar[EXACT] != 0
    high = fpar[HIGH_OUT]
    low = fpar[LOW_OUT]
    eps = fpar[EPS]
    umin = fpar[UMIN]
    umax = fpar[UMAX]
    u0 = fpar[U0]
    y0 = fpar[Y0]
    work_done = 0  # pieces of piecewise-constant input propagated (the cost of the step)
    full = False
    n = x.shape[0]
    qcap = q_t.shape[0]
    max_sw = sw_times.shape[0]
    level = fst[LEVEL]
    t_next = tk + dt
    n_ev = 0
    q_head = ist[Q_HEAD]
    q_len = ist[Q_LEN]
    while q_len > 0 and q_t[q_head] < t_next:
        if n_ev < MAX_STEP_EVENTS:
            ev_off[n_ev] = max(q_t[q_head] - tk, 0.0)
            ev_d[n_ev] = q_d[q_head]
            n_ev += 1
        else:
            level += q_d[q_head]
        q_head = (q_head + 1) % qcap
        q_len -= 1
    if ext is not None:
        ext_t, ext_d = ext
        ext_i = ist[EXT_I]
        n_ext = ext_t.shape[0]
        while ext_i < n_ext and ext_t[ext_i] + D < t_next:
            if n_ev < MAX_STEP_EVENTS:
                ev_off[n_ev] = max(ext_t[ext_i] + D - tk, 0.0)
                ev_d[n_ev] = ext_d[ext_i]
                n_ev += 1
            ext_i += 1
        ist[EXT_I] = ext_i
    # keep the step's events sorted (queue and external streams interleave)
    for a in range(1, max(1, n_ev)):
        j = a
        while j > 0 and ev_off[j - 1] > ev_off[j]:
            to = ev_off[j]
            ev_off[j] = ev_off[j - 1]
            ev_off[j - 1] = to
            td = ev_d[j]
            ev_d[j] = ev_d[j - 1]
            ev_d[j - 1] = td
            j -= 1
    if n_ev == 0:
        for i in range(n):
            s = G1[i] * (g_b + level) + G2[i] * (g_a + level)
            for l in range(n):
                s += Phi[i, l] * x[l]
            xe[i] = s
    else:
        if work is None:
            xe[0] = state_at1(A[0, 0], B[0], x[0], dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
        else:
            state_at(A, B, norm_a, x, dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
        work_done += 1 + n_ev
    state_high = ist[HIGH] != 0
    n_sw = ist[N_SW]
    # analog comparator: switch at the exact crossing inside the step
    if relay_on and exact:
        n_here = 0
        tau_lo = 0.0
        pending_end = 0.0
        while n_here < MAX_SWITCH_PER_STEP:
            if work_done > MAX_STEP_WORK:
                # chatter inside one sample that no record could show: stop (the run ends)
                full = True
                break
            thr = rk + eps if state_high else rk - eps
            sgn = 1.0 if state_high else -1.0  # crossing when sgn*(y - thr) > 0
            y_end = nk1 + y0
            if Dff != 0.0:
                y_end += Dff * input_at(dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            for i in range(n):
                y_end += C[i] * xe[i]
            g_hi = sgn * (y_end - thr)
            if g_hi <= 0.0:
                break
            # value at the lower bracket
            if work is None:
                xe[0] = state_at1(A[0, 0], B[0], x[0], tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            else:
                state_at(A, B, norm_a, x, tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
            work_done += 1 + n_ev
            y_lo = y0 + Dff * input_at(tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            y_lo += nk + (nk1 - nk) * tau_lo / dt
            for i in range(n):
                y_lo += C[i] * xe[i]
            g_lo = sgn * (y_lo - thr)
            a_t = tau_lo
            b_t = dt
            # a signal already on (or past) the threshold at the bracket start switches there;
            # this places the first switch of a plant resting exactly on the threshold at the
            # start of the interval in which it leaves it, as sampled data (linear
            # interpolation of the crossing) would locate it
            if g_lo >= 0.0:
                ts = tau_lo
            else:
                # Illinois regula falsi on the exact state
                fa = g_lo
                fb = g_hi
                side = 0
                ts = b_t
                for _ in range(100):
                    ts = (a_t * fb - b_t * fa) / (fb - fa)
                    if not (a_t < ts < b_t):
                        ts = 0.5 * (a_t + b_t)
                    if work is None:
                        xe[0] = state_at1(A[0, 0], B[0], x[0], ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
                    else:
                        state_at(A, B, norm_a, x, ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
                    work_done += 1 + n_ev
                    ym_t = y0 + Dff * input_at(ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
                    ym_t += nk + (nk1 - nk) * ts / dt
                    for i in range(n):
                        ym_t += C[i] * xe[i]
                    fts = sgn * (ym_t - thr)
                    if abs(fts) <= 1e-15 * (abs(thr) + abs(ym_t)):
                        # on the threshold within the rounding of y: more iterations would
                        # only chase rounding noise (they used to run to the cap)
                        b_t = ts
                        break
                    if fts > 0.0:
                        b_t = ts
                        fb = fts
                        if side == 1:
                            fa *= 0.5
                        side = 1
                    else:
                        a_t = ts
                        fa = fts
                        if side == -1:
                            fb *= 0.5
                        side = -1
                    if b_t - a_t <= 1e-13 * dt:
                        break
                ts = b_t
            # switch at t_k + ts
            old = high if state_high else low
            state_high = not state_high
            new = high if state_high else low
            v_old = min(max(u0 + old + upid + uext, umin), umax)
            v_new = min(max(u0 + new + upid + uext, umin), umax)
            delta = v_new - v_old
            if n_sw < max_sw:
                sw_times[n_sw] = tk + ts
            n_sw += 1
            n_here += 1
            pending_end += delta
            t_on = tk + ts + D
            if t_on < t_next:
                # the switch reaches the plant within this step (short dead time)
                pos = n_ev
                if n_ev < MAX_STEP_EVENTS:
                    while pos > 0 and ev_off[pos - 1] > t_on - tk:
                        ev_off[pos] = ev_off[pos - 1]
                        ev_d[pos] = ev_d[pos - 1]
                        pos -= 1
                    ev_off[pos] = t_on - tk
                    ev_d[pos] = delta
                    n_ev += 1
            elif q_len < qcap:
                q_t[(q_head + q_len) % qcap] = t_on
                q_d[(q_head + q_len) % qcap] = delta
                q_len += 1
            else:
                full = True
            if work is None:
                xe[0] = state_at1(A[0, 0], B[0], x[0], dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            else:
                state_at(A, B, norm_a, x, dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
            work_done += 1 + n_ev
            tau_lo = ts
            # guard: the new threshold must be checked strictly after the switch
            if tau_lo >= dt:
                break
        if n_here >= MAX_SWITCH_PER_STEP:
            ist[STATUS] = CHATTER_CAP
        if pending_end != 0.0:
            # the pulse ends when the next grid sample (which carries the new state) arrives
            if q_len < qcap:
                q_t[(q_head + q_len) % qcap] = t_next + D
                q_d[(q_head + q_len) % qcap] = -pending_end
                q_len += 1
            else:
                full = True
        if full:
            # more edges in flight within one dead time than the queue holds, or a step that
            # switched without end: the relay chatters far faster than the samples show; the
            # caller stops the run
            ist[STATUS] = UNRESOLVED
    for e in range(n_ev):
        level += ev_d[e]
    yt_next = y0 + Dff * (g_a + level) if Dff != 0.0 else y0
    for i in range(n):
        x[i] = xe[i]
        yt_next += C[i] * xe[i]
    ist[Q_HEAD] = q_head
    ist[Q_LEN] = q_len
    ist[N_SW] = n_sw
    ist[HIGH] = 1 if state_high else 0
    ist[WORK] += work_done
    fst[LEVEL] = level
    fst[YT_NEXT] = yt_next
