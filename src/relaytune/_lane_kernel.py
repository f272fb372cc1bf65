"""Batches of relay experiments; first-order ones advanced in lanes, a few per thread.

A first-order plant's regular step is one multiply-add whose result the next
step needs, so a single experiment mostly waits on its own dependency chain.
`run_relay_lanes` lets `LANES` experiments (each exactly as
`_relay_kernel.run_relay` runs it) take their regular steps together in the
generated ``lanes<L>``, whose chains overlap. A lane leaves the pool for any
step that needs more (a crossing, an edge reaching the plant, the end of the
record) and takes it through the very same `_relay_kernel._pass` as a single
run, then rejoins.

A lane in the pool keeps its plant input fixed and reads no delay line: its
input term is computed once from the line, and the samples it produces are
written to the line when it leaves. That is exact while no grid edge reaches
the plant, so each lane remembers where its line changes value (up to `CHG`
places within a dead time; beyond that it runs alone) and leaves the pool before
the first step that reads a change. The pool serves noise-free, signal-free
analog-relay runs (what a limit-cycle sweep asks for); every other batch runs
experiment by experiment.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from relaytune._kernel import MAX_STEP_EVENTS, N_FST, N_IST, queue_capacity
from relaytune._lean_kernels import LANES, lanes4
from relaytune._relay_kernel import _pass, relay_outputs, run_relay

#: line changes remembered per lane (more within one dead time: the lane runs alone)
CHG = 16
# integer state of a lane (`si` columns)
(_K, _FIN, _HI, _PREV, _NSW, _KEV, _ST, _ALONE, _NEED, _CH_HEAD, _CH_LEN, _CH_LAST,
 _SLOT) = range(13)
_N_SI = 13
# float state of a lane (`sf` columns)
_X0, _YT, _LEV, _RHI, _RLO, _NK1 = range(6)
_N_SF = 6
# pool constants of a slot (`lconst` rows) and why a slot stopped (`lstop`)
_B, _PHI, _C, _Y0, _STH, _SGN, _V = range(7)
_CROSSED, _LARGE = 1, 2


@njit(cache=True, parallel=True)
def run_relay_batch(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
    exact, high, low, eps, init_high, umin, umax, u0, y0, r0,
    noise, quant, y_out, ytrue_out, u_out, sw_times, ext_hi, ext_lo, status_out, nsw_out,
    high_out,
):
    """`run_relay` over a batch (leading axis = experiment) in parallel threads.

    First-order, noise-free, unquantised analog-relay runs that store no signals go
    through `run_relay_lanes`, `LANES` at a time; results are the same either way.
    """
    N = A.shape[0]
    pooled = (A.shape[1] == 1 and exact and noise.shape[1] == 0 and y_out.shape[1] == 0
              and np.all(quant == 0.0))
    if pooled:
        for g in prange((N + LANES - 1) // LANES):
            a = g * LANES
            b = min(N, a + LANES)
            run_relay_lanes(A[a:b], B[a:b], C[a:b], Phi[a:b], G1[a:b], G2[a:b], m[a:b], f[a:b],
                            dt[a:b], norm_a[a:b], n_steps, high[a:b], low[a:b], eps[a:b],
                            init_high[a:b], umin[a:b], umax[a:b], u0[a:b], y0[a:b], r0[a:b],
                            sw_times[a:b], ext_hi[a:b], ext_lo[a:b], status_out[a:b],
                            nsw_out[a:b], high_out[a:b])
        return
    for j in prange(N):
        nz = noise[j] if noise.shape[1] > 0 else noise[j, :0]
        st, ns, hi = run_relay(A[j], B[j], C[j], Phi[j], G1[j], G2[j], m[j], f[j], dt[j], norm_a[j],
                               n_steps, exact, high[j], low[j], eps[j], init_high[j], umin[j],
                               umax[j], u0[j], y0[j], r0[j], nz, quant[j], y_out[j], ytrue_out[j],
                               u_out[j], sw_times[j], ext_hi[j], ext_lo[j])
        status_out[j] = st
        nsw_out[j] = ns
        high_out[j] = hi


@njit(cache=True)
def run_relay_lanes(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
    high, low, eps, init_high, umin, umax, u0, y0, r0,
    sw_times, ext_hi, ext_lo, status_out, nsw_out, high_out,
):
    """`run_relay` of up to `LANES` first-order experiments (leading axis) with an analog
    relay, no noise, no quantisation and no stored signals; results in the ``*_out`` arrays."""
    L = A.shape[0]
    size = 1
    qcap = 1
    for j in range(L):
        while size < m[j] + 2:
            size *= 2
        qcap = max(qcap, queue_capacity(m[j]))
    _lanes_loop(
        A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
        high, low, eps, init_high, umin, umax, u0, y0, r0,
        sw_times, ext_hi, ext_lo, status_out, nsw_out, high_out,
        np.zeros((L, 1)), np.zeros((L, 1)), np.zeros((L, size)), size - 1,
        np.empty((L, qcap)), np.empty((L, qcap)), np.empty((L, MAX_STEP_EVENTS)),
        np.empty((L, MAX_STEP_EVENTS)), np.zeros((L, N_IST), dtype=np.int64),
        np.zeros((L, N_FST)), np.empty((L, 4, 1)), np.zeros(0),
        np.zeros((7, LANES)), np.zeros((4, LANES)), np.zeros(LANES, dtype=np.int64),
        np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64),
        np.zeros(LANES, dtype=np.int64), np.zeros((L, _N_SI), dtype=np.int64), np.zeros((L, _N_SF)),
        np.zeros((L, CHG), dtype=np.int64))


@njit(cache=True, _nrt=False)
def _lanes_loop(  # pragma: no cover - numba
    A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps,
    high, low, eps, init_high, umin, umax, u0, y0, r0,
    sw_times, ext_hi, ext_lo, status_out, nsw_out, high_out,
    x, xe, ring, mask, q_t, q_d, ev_off, ev_d, ist, fst, work, empty,
    lconst, lstate, lstop, lane_of, lane_end, slot_k, si, sf, chg,
):
    """The body of `run_relay_lanes` on its scratch arrays (no reference counting).

    A lane's loop state lives in ``si[j]`` / ``sf[j]`` between passes (columns
    ``_K ...`` and ``_X0 ...``), its line's change points in the FIFO ``chg[j]``.
    """
    L = A.shape[0]
    mask = mask & 0x3FFFFFFFFFFFFFFF  # visibly non-negative indices: no wrap-around code
    for j in range(L):
        si[j, _K] = 0
        si[j, _FIN] = 1 if n_steps <= 0 else 0
        si[j, _HI] = 1 if init_high[j] else 0
        si[j, _PREV] = si[j, _HI]
        si[j, _KEV] = n_steps
        # a dead time under two samples leaves the pool no room; the pool's extremes need
        # monotone samples, which phi >= 0 gives (e^{a dt} always is; the test guards NaN)
        si[j, _ALONE] = 1 if m[j] < 2 or not Phi[j, 0, 0] >= 0.0 else 0
        si[j, _CH_LAST] = -1
        si[j, _SLOT] = -1
        sf[j, _YT] = y0[j]
        sf[j, _RHI] = -np.inf
        sf[j, _RLO] = np.inf
    for p in range(LANES):
        lane_of[p] = -1
        _idle(p, lconst, lstate)
    while True:
        # lanes outside the pool take scalar passes until they can join a free slot
        for j in range(L):
            if si[j, _SLOT] >= 0:
                continue
            p = 0
            while lane_of[p] >= 0:
                p += 1  # a free slot exists: at most LANES lanes, this one outside
            while si[j, _FIN] == 0:
                k = si[j, _K]
                kend = -1
                if si[j, _ALONE] == 0 and si[j, _NEED] == 0 and si[j, _PREV] == si[j, _HI]:
                    kend = _join(j, k, n_steps, m, eps, r0, high, low, u0, umin, umax, y0, C, Phi,
                                 G1, G2, ring, mask, si, sf, chg, lconst, lstate, p)
                if kend > k:
                    lane_of[p] = j
                    lane_end[p] = kend
                    slot_k[p] = k
                    si[j, _SLOT] = p
                    break
                # the step needs the general loop (a lane running alone: the whole
                # single-run path, lean loop included)
                lean_end = n_steps if si[j, _ALONE] != 0 else k
                _scalar_pass(j, lean_end, A, B, C, Phi, G1, G2, m, f,
                             dt, norm_a, n_steps, high, low, eps, umin, umax, u0, y0, r0,
                             sw_times, ext_hi, ext_lo, x, xe, ring, mask, q_t, q_d, ev_off, ev_d,
                             ist, fst, work, empty, si, sf, chg)
        n_iter = -1
        for p in range(LANES):
            if lane_of[p] >= 0 and (n_iter < 0 or lane_end[p] - slot_k[p] < n_iter):
                n_iter = lane_end[p] - slot_k[p]
        if n_iter < 0:
            break  # every lane finished
        done = lanes4(n_iter, lconst[_B], lconst[_PHI], lconst[_C], lconst[_Y0], lconst[_STH],
                      lconst[_SGN], lstate[0], lstate[1], lstate[2], lstate[3], lstop)
        # only the lanes that must leave do: the others stay in their slots
        for p in range(LANES):
            j = lane_of[p]
            if j < 0:
                continue
            slot_k[p] += done
            if lstop[p] == 0 and slot_k[p] < lane_end[p]:
                continue
            k0 = si[j, _K]
            k1 = slot_k[p]
            # the run's samples, written to the line in at most two contiguous pieces (an
            # index per element compiles to scatter stores); only the last m + 2 are read again
            v = lconst[_V, p]
            n_fill = min(k1 - k0, m[j] + 2)
            start = (k1 - n_fill) & mask
            first = min(n_fill, mask + 1 - start)
            ring[j, start:start + first] = v
            ring[j, :n_fill - first] = v
            si[j, _K] = k1
            sf[j, _X0] = lstate[0, p]
            sf[j, _YT] = lstate[1, p]
            sf[j, _RHI] = lstate[2, p]
            sf[j, _RLO] = lstate[3, p]
            if lstop[p] == _CROSSED:
                si[j, _NEED] = 1
            elif lstop[p] == _LARGE:
                si[j, _ALONE] = 1  # growing: the single-run path checks divergence its own way
            lstop[p] = 0
            lane_of[p] = -1
            si[j, _SLOT] = -1
            _idle(p, lconst, lstate)
    for j in range(L):
        status_out[j] = si[j, _ST]
        nsw_out[j] = si[j, _NSW]
        high_out[j] = si[j, _HI] != 0


@njit(cache=True, _nrt=False)
def _idle(p, lconst, lstate):  # pragma: no cover - numba
    """Slot `p` empty: a lane that stays at zero and never stops."""
    lconst[_B, p] = 0.0
    lconst[_PHI, p] = 0.0
    lconst[_C, p] = 0.0
    lconst[_Y0, p] = 0.0
    lconst[_STH, p] = np.inf
    lconst[_SGN, p] = 1.0
    for r in range(4):
        lstate[r, p] = 0.0


@njit(cache=True, _nrt=False)
def _join(  # pragma: no cover - numba
    j, k, n_steps, m, eps, r0, high, low, u0, umin, umax, y0, C, Phi, G1, G2,
    ring, mask, si, sf, chg, lconst, lstate, p,
):
    """Fill pool slot `p` with lane `j` at step `k`; return the first step it must leave
    before (<= k: it cannot join now)."""
    state_high = si[j, _HI] != 0
    thr = r0[j] + eps[j] if state_high else r0[j] - eps[j]
    sgn = 1.0 if state_high else -1.0
    yt = sf[j, _YT]
    if sgn * ((yt + 0.0) - thr) > 0.0:
        return -1  # a switch at this sample: the general loop's
    _, _, v_hi, v_lo = relay_outputs(high[j], low[j], u0[j], umin[j], umax[j])
    v = v_hi if state_high else v_lo
    mj = m[j]
    if ring[j, (k - 1) & mask] != v:
        _record_change(j, k, si, chg)  # the first sample this lane writes changes the line
    # changes the pool's steps no longer read
    while si[j, _CH_LEN] > 0 and chg[j, si[j, _CH_HEAD]] < k - mj:
        si[j, _CH_HEAD] = (si[j, _CH_HEAD] + 1) % chg.shape[1]
        si[j, _CH_LEN] -= 1
    kend = min(n_steps - 1, si[j, _KEV])
    if si[j, _CH_LEN] > 0:
        kend = min(kend, chg[j, si[j, _CH_HEAD]] + mj)
    if si[j, _ALONE] != 0 or kend <= k:
        return -1
    level = sf[j, _LEV]
    gb = ring[j, (k - mj - 1) & mask]
    ga = ring[j, (k - mj) & mask]
    # the lean loop's input term, same operations
    lconst[_B, p] = G1[j, 0] * (gb + level) + G2[j, 0] * (ga + level)
    lconst[_PHI, p] = Phi[j, 0, 0]
    lconst[_C, p] = C[j, 0]
    lconst[_Y0, p] = y0[j]
    # ``sgn (y - thr) > 0`` is ``sgn y > sgn thr`` (a difference of distinct floats is never 0;
    # the sign flip is exact): the same decision with two fewer operations a step
    lconst[_STH, p] = sgn * thr
    lconst[_SGN, p] = sgn
    lconst[_V, p] = v
    lstate[0, p] = sf[j, _X0]
    lstate[1, p] = yt
    lstate[2, p] = sf[j, _RHI]
    lstate[3, p] = sf[j, _RLO]
    return kend


@njit(cache=True, _nrt=False)
def _record_change(j, idx, si, chg):  # pragma: no cover - numba
    """Remember that lane `j`'s line changes value at sample `idx` (once, in order)."""
    if idx <= si[j, _CH_LAST]:
        return
    si[j, _CH_LAST] = idx
    cap = chg.shape[1]
    if si[j, _CH_LEN] == cap:
        si[j, _ALONE] = 1  # chattering: more changes in flight than remembered
        return
    chg[j, (si[j, _CH_HEAD] + si[j, _CH_LEN]) % cap] = idx
    si[j, _CH_LEN] += 1


@njit(cache=True, _nrt=False)
def _scalar_pass(  # pragma: no cover - numba
    j, k_lean_end, A, B, C, Phi, G1, G2, m, f, dt, norm_a, n_steps, high, low, eps, umin, umax,
    u0, y0, r0, sw_times, ext_hi, ext_lo, x, xe, ring, mask, q_t, q_d, ev_off, ev_d,
    ist, fst, work, empty, si, sf, chg,
):
    """One `_relay_kernel._pass` of lane `j`, then the line changes its steps wrote."""
    kb = si[j, _K]
    (k, finished, x0, yt_next, state_high, prev_high, n_sw, level, k_ev, nk1, run_hi, run_lo,
     status) = _pass(
        A[j], B[j], C[j], Phi[j], G1[j], G2[j], m[j], f[j], dt[j], norm_a[j], n_steps, True,
        high[j], low[j], eps[j], umin[j], umax[j], u0[j], y0[j], r0[j], empty, 0.0, empty, empty,
        empty, sw_times[j], ext_hi[j], ext_lo[j], x[j], xe[j], ring[j], mask, q_t[j], q_d[j],
        ev_off[j], ev_d[j], ist[j], fst[j], work[j], empty, True,
        kb, k_lean_end, sf[j, _X0], sf[j, _YT], si[j, _HI] != 0, si[j, _PREV] != 0, si[j, _NSW],
        sf[j, _LEV], si[j, _KEV], sf[j, _NK1], sf[j, _RHI], sf[j, _RLO], si[j, _ST])
    si[j, _K] = k
    si[j, _FIN] = 1 if finished else 0
    si[j, _HI] = 1 if state_high else 0
    si[j, _PREV] = 1 if prev_high else 0
    si[j, _NSW] = n_sw
    si[j, _KEV] = k_ev
    si[j, _ST] = status
    si[j, _NEED] = 0
    sf[j, _X0] = x0
    sf[j, _YT] = yt_next
    sf[j, _LEV] = level
    sf[j, _NK1] = nk1
    sf[j, _RHI] = run_hi
    sf[j, _RLO] = run_lo
    if not finished:
        # the samples this pass wrote (only the last dead time's can still be read)
        for kk in range(max(kb, k - m[j] - 1), k):
            if ring[j, kk & mask] != ring[j, (kk - 1) & mask]:
                _record_change(j, kk, si, chg)
