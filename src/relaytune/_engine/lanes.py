"""First-order relay experiments of a batch advanced in lanes, four at a time.

A first-order plant's regular step is one multiply-add whose result the next
step needs, so a single experiment mostly waits on its own dependency chain.
`relay_lanes` lets `LANES` experiments take their regular steps together in the
generated ``lanes<L>``, whose chains overlap. A lane leaves the pool for any
step that needs more (a crossing, an edge reaching the plant, the end of the
record) and takes it through the very same pass of `relay_chunk` as a single run, then
rejoins.

A lane in the pool keeps its plant input fixed and reads no delay line: its
input term is computed once from the line, and the samples it produces are
written to the line when it leaves. That is exact while no grid edge reaches
the plant, so each lane remembers where its line changes value (up to `CHG`
places within a dead time; beyond that it runs alone) and leaves the pool before
the first step that reads a change. The pool serves noise-free, signal-free
analog-relay runs (what a limit-cycle sweep asks for); every other batch runs
experiment by experiment (`relaytune._engine.runs.run_batch`). A lane's state is its row
of the batch's ``ist``/``fst`` (the slots of `relaytune._engine.layout`, lane
bookkeeping included). `lane_groups` releases the GIL: the caller runs several ranges
of groups in threads.

Examples
--------
>>> from relaytune._engine.lanes import CHG, LANES
>>> LANES, CHG
(4, 16)
"""

from __future__ import annotations

import numpy as np

from relaytune._engine._lean import LANES, lanes4
from relaytune._engine.events import queue_capacity
from relaytune._engine.layout import (
    ALONE,
    CH_HEAD,
    CH_LAST,
    CH_LEN,
    EPS,
    FIN,
    HIGH,
    HIGH_OUT,
    K_EV,
    LEVEL,
    LOW_OUT,
    MAX_STEP_EVENTS,
    N_STEPS,
    NEED,
    PREV,
    R0,
    RUN_HI,
    RUN_LO,
    SLOT,
    U0,
    UMAX,
    UMIN,
    X0,
    Y0,
    YT_NEXT,
    K,
)
from relaytune._engine.layout import M as M_SLOT
from relaytune._engine.relay_loop import (
    init_relay_state,
    relay_chunk,
    relay_outputs,
)

__all__ = ["CHG", "LANES", "lane_groups"]

#: no work limit on a lane's pass (the pool's own calls bound the work)
_NO_LIMIT = 1 << 62

#: line changes remembered per lane (more within one dead time: the lane runs alone)
CHG = 16
# pool constants of a slot (`lconst` rows) and why a slot stopped (`lstop`)
_B, _PHI, _C, _Y0, _STH, _SGN, _V = range(7)
_CROSSED, _LARGE = 1, 2
from relaytune._engine.jit import entry, inner


@entry(nogil=True)
def lane_groups(mats, ipar, fpar, ist, fst, sw, g0, g1):  # pragma: no cover - numba
    """Lane groups ``g0 .. g1 - 1`` (`LANES` experiments each) of a stack, without the GIL.

    The stack (leading axis: experiment) is of first-order plants under an analog relay,
    noise-free, unquantised, storing no signals: `mats` ``(A, B, C, Phi, G1, G2)``,
    `ipar`, `fpar`, `ist`, `fst` one row per experiment (outcomes in `ist`: STATUS, N_SW,
    HIGH), `sw` ``(switch_times, ext_hi, ext_lo)`` one row each. Each experiment is run
    exactly as its single run (`relay_loop.relay_chunk`) would; callers run several
    ranges of groups in threads.
    """
    N = mats[0].shape[0]
    for g in range(g0, g1):
        a = g * LANES
        b = min(N, a + LANES)
        relay_lanes(_rows(mats, a, b), ipar[a:b], fpar[a:b], ist[a:b], fst[a:b],
                    (sw[0][a:b], sw[1][a:b], sw[2][a:b]))


@inner()
def _rows(mats, a, b):  # pragma: no cover - numba
    """Experiments ``a:b`` of the stacked matrices."""
    return (mats[0][a:b], mats[1][a:b], mats[2][a:b], mats[3][a:b], mats[4][a:b], mats[5][a:b])


@inner()
def relay_lanes(mats, ipar, fpar, ist, fst, sw):  # pragma: no cover - numba
    """Up to `LANES` first-order experiments (leading axis) with an analog relay, no noise, no
    quantisation and no stored signals, each exactly as its single run; outcomes in `ist`."""
    L = mats[0].shape[0]
    size = 1
    qcap = 1
    for j in range(L):
        while size < ipar[j, M_SLOT] + 2:
            size *= 2
        qcap = max(qcap, queue_capacity(ipar[j, M_SLOT]))
    _lanes_loop(
        mats, ipar, fpar, ist, fst, sw,
        (np.zeros((L, 1)), np.zeros((L, 1)), np.zeros((L, size)), np.empty((L, qcap)),
         np.empty((L, qcap)), np.empty((L, MAX_STEP_EVENTS)), np.empty((L, MAX_STEP_EVENTS))),
        np.zeros(0), np.zeros((7, LANES)), np.zeros((4, LANES)), np.zeros(LANES, dtype=np.int64),
        np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64),
        np.zeros(LANES, dtype=np.int64), np.zeros((L, CHG), dtype=np.int64))


@inner(_nrt=False)
def _lanes_loop(  # pragma: no cover - numba
    mats, ipar, fpar, ist, fst, sw, scratch, empty, lconst, lstate, lstop, lane_of, lane_end,
    slot_k, chg,
):
    """The body of `relay_lanes` on its scratch arrays (no reference counting).

    A lane's loop state lives in ``ist[j]`` / ``fst[j]`` between passes, its line's
    change points in the FIFO ``chg[j]``.
    """
    L = mats[0].shape[0]
    ring = scratch[2]
    mask = (ring.shape[1] - 1) & 0x3FFFFFFFFFFFFFFF  # visibly non-negative: no wrap-around code
    Phi = mats[3]
    for j in range(L):
        init_relay_state(ipar[j], fpar[j], ist[j], fst[j], empty)
        # a dead time under two samples leaves the pool no room; the pool's extremes need
        # monotone samples, which phi >= 0 gives (e^{a dt} always is; the test guards NaN)
        ist[j, ALONE] = 1 if ipar[j, M_SLOT] < 2 or not Phi[j, 0, 0] >= 0.0 else 0
        ist[j, CH_LAST] = -1
        ist[j, SLOT] = -1
    for p in range(LANES):
        lane_of[p] = -1
        _idle(p, lconst, lstate)
    while True:
        # lanes outside the pool take scalar passes until they can join a free slot
        for j in range(L):
            if ist[j, SLOT] >= 0:
                continue
            p = 0
            while lane_of[p] >= 0:
                p += 1  # a free slot exists: at most LANES lanes, this one outside
            while ist[j, FIN] == 0:
                k = ist[j, K]
                kend = -1
                if ist[j, ALONE] == 0 and ist[j, NEED] == 0 and ist[j, PREV] == ist[j, HIGH]:
                    kend = _join(j, k, mats, ipar, fpar, ist, fst, ring, mask, chg, lconst,
                                 lstate, p)
                if kend > k:
                    lane_of[p] = j
                    lane_end[p] = kend
                    slot_k[p] = k
                    ist[j, SLOT] = p
                    break
                # the step needs the general loop (a lane running alone: the whole
                # single-run path, lean loop included)
                lean_end = ipar[j, N_STEPS] if ist[j, ALONE] != 0 else k
                _scalar_pass(j, lean_end, mats, ipar, fpar, ist, fst, sw, scratch, empty, mask,
                             chg)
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
            k0 = ist[j, K]
            k1 = slot_k[p]
            # the run's samples, written to the line in at most two contiguous pieces (an
            # index per element compiles to scatter stores); only the last m + 2 are read again
            v = lconst[_V, p]
            n_fill = min(k1 - k0, ipar[j, M_SLOT] + 2)
            start = (k1 - n_fill) & mask
            first = min(n_fill, mask + 1 - start)
            ring[j, start:start + first] = v
            ring[j, :n_fill - first] = v
            ist[j, K] = k1
            fst[j, X0] = lstate[0, p]
            fst[j, YT_NEXT] = lstate[1, p]
            fst[j, RUN_HI] = lstate[2, p]
            fst[j, RUN_LO] = lstate[3, p]
            if lstop[p] == _CROSSED:
                ist[j, NEED] = 1
            elif lstop[p] == _LARGE:
                ist[j, ALONE] = 1  # growing: the single-run path checks divergence its own way
            lstop[p] = 0
            lane_of[p] = -1
            ist[j, SLOT] = -1
            _idle(p, lconst, lstate)


@inner(_nrt=False)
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


@inner(_nrt=False)
def _join(j, k, mats, ipar, fpar, ist, fst, ring, mask, chg, lconst, lstate,
          p):  # pragma: no cover - numba
    """Fill pool slot `p` with lane `j` at step `k`; return the first step it must leave
    before (<= k: it cannot join now)."""
    state_high = ist[j, HIGH] != 0
    r0 = fpar[j, R0]
    eps = fpar[j, EPS]
    thr = r0 + eps if state_high else r0 - eps
    sgn = 1.0 if state_high else -1.0
    yt = fst[j, YT_NEXT]
    if sgn * ((yt + 0.0) - thr) > 0.0:
        return -1  # a switch at this sample: the general loop's
    _, _, v_hi, v_lo = relay_outputs(fpar[j, HIGH_OUT], fpar[j, LOW_OUT], fpar[j, U0],
                                     fpar[j, UMIN], fpar[j, UMAX])
    v = v_hi if state_high else v_lo
    mj = ipar[j, M_SLOT]
    if ring[j, (k - 1) & mask] != v:
        record_change(j, k, ist, chg)  # the first sample this lane writes changes the line
    # changes the pool's steps no longer read
    while ist[j, CH_LEN] > 0 and chg[j, ist[j, CH_HEAD]] < k - mj:
        ist[j, CH_HEAD] = (ist[j, CH_HEAD] + 1) % chg.shape[1]
        ist[j, CH_LEN] -= 1
    kend = min(ipar[j, N_STEPS] - 1, ist[j, K_EV])
    if ist[j, CH_LEN] > 0:
        kend = min(kend, chg[j, ist[j, CH_HEAD]] + mj)
    if ist[j, ALONE] != 0 or kend <= k:
        return -1
    level = fst[j, LEVEL]
    gb = ring[j, (k - mj - 1) & mask]
    ga = ring[j, (k - mj) & mask]
    # the lean loop's input term, same operations
    lconst[_B, p] = mats[4][j, 0] * (gb + level) + mats[5][j, 0] * (ga + level)
    lconst[_PHI, p] = mats[3][j, 0, 0]
    lconst[_C, p] = mats[2][j, 0]
    lconst[_Y0, p] = fpar[j, Y0]
    # ``sgn (y - thr) > 0`` is ``sgn y > sgn thr`` (a difference of distinct floats is never 0;
    # the sign flip is exact): the same decision with two fewer operations a step
    lconst[_STH, p] = sgn * thr
    lconst[_SGN, p] = sgn
    lconst[_V, p] = v
    lstate[0, p] = fst[j, X0]
    lstate[1, p] = yt
    lstate[2, p] = fst[j, RUN_HI]
    lstate[3, p] = fst[j, RUN_LO]
    return kend


@inner(_nrt=False)
def record_change(j, idx, ist, chg):  # pragma: no cover - numba
    """Remember that lane `j`'s line changes value at sample `idx` (once, in order)."""
    if idx <= ist[j, CH_LAST]:
        return
    ist[j, CH_LAST] = idx
    cap = chg.shape[1]
    if ist[j, CH_LEN] == cap:
        ist[j, ALONE] = 1  # chattering: more changes in flight than remembered
        return
    chg[j, (ist[j, CH_HEAD] + ist[j, CH_LEN]) % cap] = idx
    ist[j, CH_LEN] += 1


@inner(_nrt=False)
def _scalar_pass(j, k_lean_end, mats, ipar, fpar, ist, fst, sw, scratch, empty, mask,
                 chg):  # pragma: no cover - numba
    """One pass (`relay_chunk`) of lane `j`, then the line changes its steps wrote."""
    kb = ist[j, K]
    mj = (mats[0][j], mats[1][j], mats[2][j], mats[3][j], mats[4][j], mats[5][j])
    ring = scratch[2][j]
    relay_chunk(mj, ipar[j], fpar[j], ist[j], fst[j],
                (scratch[0][j], scratch[1][j], ring, scratch[3][j], scratch[4][j], scratch[5][j],
                 scratch[6][j]),
                None, empty, None, (sw[0][j], sw[1][j], sw[2][j]), ipar[j, N_STEPS], _NO_LIMIT,
                k_lean_end, 1)
    ist[j, NEED] = 0
    if ist[j, FIN] == 0:
        # the samples this pass wrote (only the last dead time's can still be read)
        k = ist[j, K]
        for kk in range(max(kb, k - ipar[j, M_SLOT] - 1), k):
            if ring[kk & mask] != ring[(kk - 1) & mask]:
                record_change(j, kk, ist, chg)
