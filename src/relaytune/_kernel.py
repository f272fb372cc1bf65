"""The simulation engine: a numba kernel for one sampled loop, exact between samples.

This private module knows nothing of plants or relays as objects; it takes
arrays and numbers (deviation variables) and is shared by the open-loop
response (`relaytune.plants.response`), the relay experiment
(`relaytune.relay.experiment`) and closed-loop PID validation.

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
   without events costs one matrix-vector product; a step with events is
   chained through its sub-intervals with a Taylor propagator of the
   augmented system ``[A B; 0 0]``, accurate to rounding.

In ``exact`` mode the relay compares the continuous signal (the true output
plus linearly interpolated noise) with its thresholds and switches at the
crossing instant, found by Illinois regula falsi on the exact state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# status codes returned by run_loop
OK = 0
DIVERGED = 1
CHATTER_CAP = 2  # more than MAX_SWITCH_PER_STEP switches in one sample

MAX_SWITCH_PER_STEP = 16
MAX_STEP_EVENTS = 64


@njit(cache=True)
def _propagate_stiff(A, B, x, u, tau, nsub, out):  # pragma: no cover - numba
    """``out = e^{A tau} x + Gamma(tau) u`` by scaling and squaring of the augmented matrix.

    Used when ``||A|| tau`` is large: a Taylor series of ``[A B; 0 0] tau / 2^s`` (norm
    <= 0.5) squared ``s`` times costs O(n^3 log(nsub)) instead of O(n^2 nsub).
    """
    n = x.shape[0]
    N = n + 1
    sq = int(math.ceil(math.log2(nsub)))
    h = tau / 2.0**sq
    M = np.zeros((N, N))
    for i in range(n):
        for l in range(n):
            M[i, l] = A[i, l] * h
        M[i, n] = B[i] * h
    E = np.eye(N)
    term = np.eye(N)
    tmp = np.empty((N, N))
    for j in range(1, 30):
        # term <- term M / j
        for i in range(N):
            for l in range(N):
                acc = 0.0
                for q in range(N):
                    acc += term[i, q] * M[q, l]
                tmp[i, l] = acc / j
        big = 0.0
        for i in range(N):
            for l in range(N):
                term[i, l] = tmp[i, l]
                E[i, l] += tmp[i, l]
                big = max(big, abs(tmp[i, l]))
        if big < 1e-18:
            break
    for _ in range(sq):
        for i in range(N):
            for l in range(N):
                acc = 0.0
                for q in range(N):
                    acc += E[i, q] * E[q, l]
                tmp[i, l] = acc
        for i in range(N):
            for l in range(N):
                E[i, l] = tmp[i, l]
    res = np.empty(n)  # `out` may be `x` (in-place propagation)
    for i in range(n):
        acc = E[i, n] * u
        for l in range(n):
            acc += E[i, l] * x[l]
        res[i] = acc
    for i in range(n):
        out[i] = res[i]


@njit(cache=True)
def _propagate(A, B, norm_a, x, u, tau, out, work):  # pragma: no cover - numba
    """``out = e^{A tau} x + Gamma(tau) u`` by sub-stepped Taylor series of [A B; 0 0].

    `work` is a (3, n) scratch array (no allocation in the event path). A first-order
    plant takes its closed form instead. `out` may be `x`.
    """
    n = x.shape[0]
    if tau <= 0.0:
        for i in range(n):
            out[i] = x[i]
        return
    if n == 1:
        at = A[0, 0] * tau
        if at != 0.0:
            out[0] = x[0] * math.exp(at) + B[0] * u * (math.expm1(at) / A[0, 0])
        else:
            out[0] = x[0] + B[0] * u * tau
        return
    nsub = 1
    if norm_a * tau > 0.5:
        nsub = int(math.ceil(norm_a * tau / 0.5))
    if nsub > 32:
        # stiff (widely spread time constants): scaling and squaring instead of nsub steps
        _propagate_stiff(A, B, x, u, tau, nsub, out)
        return
    h = tau / nsub
    # rows of `work` indexed in place: a row view would cost two atomic refcount
    # operations per call, which dominated the event path
    for i in range(n):
        work[0, i] = x[i]
    for _ in range(nsub):
        # term_0 = z = [cur, u]; term_{j+1} = (A term_j + B u_j) h/(j+1) with u_j = u for j = 0, else 0
        acc_norm = 0.0
        for i in range(n):
            work[1, i] = work[0, i]
            out[i] = work[0, i]
            acc_norm += abs(work[0, i])
        first = True
        for j in range(40):
            tn = 0.0
            for i in range(n):
                s = 0.0
                for l in range(n):
                    s += A[i, l] * work[1, l]
                if first:
                    s += B[i] * u
                work[2, i] = s * h / (j + 1)
                tn += abs(work[2, i])
            first = False
            for i in range(n):
                work[1, i] = work[2, i]
                out[i] += work[2, i]
            scale = acc_norm + abs(u) * h
            if tn <= 1e-18 * (scale + 1e-300):
                break
        for i in range(n):
            work[0, i] = out[i]


@njit(cache=True, _nrt=False)
def _state_at(A, B, norm_a, x0, tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev, out, work):  # pragma: no cover
    """State at ``t_k + tau`` from ``x0`` at ``t_k``: chain the piecewise-constant input.

    Input on the step: grid value ``g_before`` until ``fdt`` then ``g_after``, plus the
    running event ``level``, plus the step's events (offsets ``ev_off`` sorted, jumps ``ev_d``).
    """
    n = x0.shape[0]
    # propagate `out` in place piece by piece (a row view of `work` as the running
    # state would cost two atomic refcount operations per call)
    for i in range(n):
        out[i] = x0[i]
    t0 = 0.0
    lev = level
    e = 0
    grid_switched = fdt <= 0.0
    while t0 < tau:
        # next breakpoint
        nb = tau
        if not grid_switched and fdt < nb:
            nb = fdt
        if e < n_ev and ev_off[e] < nb:
            nb = ev_off[e]
        u = (g_after if grid_switched else g_before) + lev
        if nb > t0:
            _propagate(A, B, norm_a, out, u, nb - t0, out, work)
        t0 = nb
        if not grid_switched and fdt <= t0:
            grid_switched = True
        while e < n_ev and ev_off[e] <= t0:
            lev += ev_d[e]
            e += 1
        if t0 >= tau:
            break


@njit(cache=True, _nrt=False)
def _state_at1(a, b, x0, tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev):  # pragma: no cover
    """`_state_at` of a first-order plant (``A = [[a]]``, ``B = [b]``), same operations.

    The event path of a scalar plant calls this in its root finding; the array
    version costs two atomic reference-count updates per array argument per call,
    which made each relay switch cost microseconds.
    """
    cur = x0
    t0 = 0.0
    lev = level
    e = 0
    grid_switched = fdt <= 0.0
    while t0 < tau:
        nb = tau
        if not grid_switched and fdt < nb:
            nb = fdt
        if e < n_ev and ev_off[e] < nb:
            nb = ev_off[e]
        u = (g_after if grid_switched else g_before) + lev
        if nb > t0:
            at = a * (nb - t0)
            if at != 0.0:
                cur = cur * math.exp(at) + b * u * (math.expm1(at) / a)
            else:
                cur = cur + b * u * (nb - t0)
        t0 = nb
        if not grid_switched and fdt <= t0:
            grid_switched = True
        while e < n_ev and ev_off[e] <= t0:
            lev += ev_d[e]
            e += 1
        if t0 >= tau:
            break
    return cur


@njit(cache=True)
def _input_at(tau, fdt, g_before, g_after, level, ev_off, ev_d, n_ev):  # pragma: no cover
    """Plant input just before ``t_k + tau`` (for the feed-through term)."""
    u = g_before if (fdt > 0.0 and tau <= fdt) else g_after
    u += level
    for e in range(n_ev):
        if ev_off[e] < tau:
            u += ev_d[e]
    return u


# slots of the per-experiment integer state `ist` and float state `fst`, shared by
# run_loop and the relay kernels so that all take the same event path
Q_HEAD, Q_LEN, N_SW, STATUS, HIGH, EXT_I = 0, 1, 2, 3, 4, 5
LEVEL, YT_NEXT = 0, 1
N_IST, N_FST = 6, 2


@njit(cache=True)
def queue_capacity(m):  # pragma: no cover - numba
    """Capacity of the event queue for a dead time of ``m`` whole samples."""
    return 32 * (m + 3) + 64


@njit(cache=True)
def zoh_matrices(A, B, norm_a, dt, f, Phi, G1, G2):  # pragma: no cover - numba
    """Exact ZOH matrices with the fractional dead-time split (see plants._discretize).

    ``Phi = e^{A dt}``; with ``f > 0`` ``G2 = Gamma((1-f) dt)`` and
    ``G1 = e^{A (1-f) dt} Gamma(f dt)``, else ``G1 = 0`` and ``G2 = Gamma(dt)``. They are
    computed with the same propagator as the event steps, so the regular and the
    event path of the simulator integrate the same dynamics.
    """
    n = A.shape[0]
    work = np.empty((4, n))
    e = np.zeros(n)
    col = np.zeros(n)
    zero = np.zeros(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        _propagate(A, B, norm_a, e, 0.0, dt, col, work)
        for i in range(n):
            Phi[i, j] = col[i]
    if f == 0.0:
        G1[:] = 0.0
        _propagate(A, B, norm_a, zero, 1.0, dt, G2, work)
    else:
        _propagate(A, B, norm_a, zero, 1.0, (1.0 - f) * dt, G2, work)
        _propagate(A, B, norm_a, zero, 1.0, f * dt, col, work)
        _propagate(A, B, norm_a, col, 0.0, (1.0 - f) * dt, G1, work)


@njit(cache=True)
def zoh_batch(A, B, norm_a, dt, f, Phi, G1, G2):  # pragma: no cover - numba
    """`zoh_matrices` over a stack of plants (leading axis)."""
    for j in range(A.shape[0]):
        zoh_matrices(A[j], B[j], norm_a[j], dt[j], f[j], Phi[j], G1[j], G2[j])


@njit(cache=True)
def lower_triangular(Phi):  # pragma: no cover - numba
    """Whether `Phi` is lower triangular.

    Cascades (the reference circuit, lag chains) give a lower-triangular `Phi`; the
    regular step then skips its exact zeros, which halves the work and changes no sum.
    """
    n = Phi.shape[0]
    for i in range(n):
        for l in range(i + 1, n):
            if Phi[i, l] != 0.0:
                return False
    return True


@njit(cache=True, _nrt=False)
def _event_step(  # pragma: no cover - numba
    A, B, C, Dff, Phi, G1, G2, dt, fdt, D, norm_a,
    x, xe, tk, g_b, g_a,
    relay_on, exact, high, low, eps, rk, upid, uext, umin, umax, u0, y0, nk, nk1,
    ext_t, ext_d, q_t, q_d, ev_off, ev_d, sw_times, ist, fst, work,
):
    """Advance one step that has input events or a relay crossing inside it.

    Collects the step's events (queued relay edges reaching the plant after the
    dead time, external steps), propagates exactly through them, finds and
    applies analog-comparator crossings, then stores ``x(t_k+1)`` in `x` and the
    true output at ``t_k+1^-`` in ``fst[YT_NEXT]``.
    """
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
        if n == 1:
            xe[0] = _state_at1(A[0, 0], B[0], x[0], dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
        else:
            _state_at(A, B, norm_a, x, dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
    state_high = ist[HIGH] != 0
    n_sw = ist[N_SW]
    # analog comparator: switch at the exact crossing inside the step
    if relay_on and exact:
        n_here = 0
        tau_lo = 0.0
        pending_end = 0.0
        while n_here < MAX_SWITCH_PER_STEP:
            thr = rk + eps if state_high else rk - eps
            sgn = 1.0 if state_high else -1.0  # crossing when sgn*(y - thr) > 0
            y_end = nk1 + y0
            if Dff != 0.0:
                y_end += Dff * _input_at(dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            for i in range(n):
                y_end += C[i] * xe[i]
            g_hi = sgn * (y_end - thr)
            if g_hi <= 0.0:
                break
            # value at the lower bracket
            if n == 1:
                xe[0] = _state_at1(A[0, 0], B[0], x[0], tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            else:
                _state_at(A, B, norm_a, x, tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
            y_lo = y0 + Dff * _input_at(tau_lo, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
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
                    if n == 1:
                        xe[0] = _state_at1(A[0, 0], B[0], x[0], ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
                    else:
                        _state_at(A, B, norm_a, x, ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
                    ym_t = y0 + Dff * _input_at(ts, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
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
            else:
                q_t[(q_head + q_len) % qcap] = t_on
                q_d[(q_head + q_len) % qcap] = delta
                q_len += 1
            if n == 1:
                xe[0] = _state_at1(A[0, 0], B[0], x[0], dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev)
            else:
                _state_at(A, B, norm_a, x, dt, fdt, g_b, g_a, level, ev_off, ev_d, n_ev, xe, work)
            tau_lo = ts
            # guard: the new threshold must be checked strictly after the switch
            if tau_lo >= dt:
                break
        if n_here >= MAX_SWITCH_PER_STEP:
            ist[STATUS] = CHATTER_CAP
        if pending_end != 0.0:
            # the pulse ends when the next grid sample (which carries the new state) arrives
            q_t[(q_head + q_len) % qcap] = t_next + D
            q_d[(q_head + q_len) % qcap] = -pending_end
            q_len += 1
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
    fst[LEVEL] = level
    fst[YT_NEXT] = yt_next


@njit(cache=True, fastmath=False)
def run_loop(  # pragma: no cover - numba
    A, B, C, Dff, Phi, G1, G2, m, f, dt, norm_a,
    n_steps,
    relay_on, exact, high, low, eps, init_high,
    pid_on, kp, ki, kd, tf, bw, cw, tt,
    umin, umax, u0, y0,
    r0, r_step_k, r_step,
    ext_u, ext_t, ext_d,
    noise, quant,
    y_out, ytrue_out, u_out, sw_times,
):
    """Simulate one loop; fill the output arrays; return (status, n_switches)."""
    n = A.shape[0]
    x = np.zeros(n)
    xe = np.zeros(n)
    L = m + 2
    # grid inputs v_j (deviation) in a ring of m + 2 slots; unwritten slots read as
    # v_j = 0 for j < 0. Slot pointers advance instead of `%`, which is slow in the hot loop.
    ring = np.zeros(L)
    pw = 0  # slot of v_k
    pb = 1 % L  # slot of v_{k-m-1}
    pa = 2 % L  # slot of v_{k-m}
    # event queue (absolute times at the plant input), FIFO in time order
    qcap = queue_capacity(m)
    q_t = np.empty(qcap)
    q_d = np.empty(qcap)
    ev_off = np.empty(MAX_STEP_EVENTS)
    ev_d = np.empty(MAX_STEP_EVENTS)
    ist = np.zeros(N_IST, dtype=np.int64)
    fst = np.zeros(N_FST)
    work = np.empty((4, n))
    ist[HIGH] = 1 if init_high else 0
    fst[YT_NEXT] = y0  # true output at t_k^-, carried over from the end of the previous step
    n_ext = ext_t.shape[0]
    have_ext_u = ext_u.shape[0] > 0
    have_noise = noise.shape[0] > 0
    max_sw = sw_times.shape[0]
    i_term = 0.0
    d_term = 0.0
    y_prev = 0.0
    r_prev = r0
    D = (m + f) * dt
    fdt = f * dt
    lower = lower_triangular(Phi)
    prev_high = init_high
    for k in range(n_steps):
        tk = k * dt
        g_before = ring[pb]
        # 1. measurement at t_k^- (true output, noise, quantisation)
        yt = fst[YT_NEXT]
        nk = noise[k] if have_noise else 0.0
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
        uext = ext_u[k] if have_ext_u else 0.0
        v_unsat = u0 + rel + upid + uext
        v_sat = min(max(v_unsat, umin), umax)
        if pid_on:
            i_term += ki * dt * (rk - ym)
            if tt > 0.0:
                i_term += dt / tt * (v_sat - v_unsat)
            y_prev = ym
            r_prev = rk
        ring[pw] = v_sat - u0
        y_out[k] = ym
        ytrue_out[k] = yt
        u_out[k] = v_sat
        if relay_on and k > 0 and prev_high != state_high:
            # a switch decided at a sample (sample mode, or an analog switch at exactly t_k)
            if ist[N_SW] < max_sw:
                sw_times[ist[N_SW]] = tk
            ist[N_SW] += 1
        prev_high = state_high
        ist[HIGH] = 1 if state_high else 0
        if k == n_steps - 1:
            break
        # 3. propagate to t_{k+1}: one matrix-vector product unless something happens inside
        g_a = ring[pa]
        pw = pw + 1 if pw + 1 < L else 0
        pb = pb + 1 if pb + 1 < L else 0
        pa = pa + 1 if pa + 1 < L else 0
        t_next = tk + dt
        nk1 = noise[k + 1] if have_noise else 0.0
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
        if slow:
            _event_step(A, B, C, Dff, Phi, G1, G2, dt, fdt, D, norm_a, x, xe, tk, g_before, g_a,
                        relay_on, exact, high, low, eps, rk, upid, uext, umin, umax, u0, y0, nk, nk1,
                        ext_t, ext_d, q_t, q_d, ev_off, ev_d, sw_times, ist, fst, work)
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
            for kk in range(k + 1, n_steps):
                y_out[kk] = np.nan
                ytrue_out[kk] = np.nan
                u_out[kk] = np.nan
            break
    return ist[STATUS], ist[N_SW]
