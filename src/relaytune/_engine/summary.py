"""Limit-cycle summaries of relay runs from their switching instants and per-switch extremes.

The relay loop (`relaytune._engine.relay_loop`) can record, instead of whole
signals, the instants of the relay switches and the extremes of the true output
between consecutive switches; `summarise_batch` turns those into one row per
experiment (period, amplitude, extremes, high half period, settled cycles), in
threads. `relaytune.relay.simulate_limit_cycles` is the public face.

Examples
--------
>>> import numpy as np
>>> from relaytune._engine.summary import CYCLES, N_COLUMNS, PERIOD, summarise_batch
>>> sw = np.arange(12.0).reshape(1, 12) * 0.5       # a square wave of period 1 s
>>> hi, lo = np.ones((1, 12)), -np.ones((1, 12))
>>> out = np.full((1, N_COLUMNS), np.nan)
>>> summarise_batch(sw, hi, lo, np.array([12]), np.array([True]), np.array([6.0]), 0.0, 3, out,
...                 0, 1)
>>> float(out[0, PERIOD]), int(out[0, CYCLES])
(1.0, 5)
"""

from __future__ import annotations

import math

import numpy as np

from relaytune._engine.jit import entry, inner
from relaytune._engine.layout import AMPLITUDE, CYCLES, N_COLUMNS, PERIOD, THIGH, YMAX, YMIN

__all__ = ["AMPLITUDE", "CYCLES", "N_COLUMNS", "PERIOD", "THIGH", "YMAX", "YMIN", "summarise",
           "summarise_batch"]


@entry(nogil=True)
def summarise_batch(sw, ext_hi, ext_lo, nsw, high_end, t_end, settle, min_cycles, out, j0,
                    j1):  # pragma: no cover - numba
    """Rows ``j0 .. j1 - 1`` of `out`: period, amplitude, y_max, y_min, high half period,
    cycles (without the GIL: callers summarise several ranges in threads)."""
    for j in range(j0, j1):
        summarise(sw[j], ext_hi[j], ext_lo[j], nsw[j], high_end[j], t_end[j], settle,
                  min_cycles, out[j])


@inner()
def summarise(sw, ext_hi, ext_lo, nsw, high_end, t_end, settle, min_cycles, out):  # pragma: no cover - numba
    """`out` (one row, columns PERIOD...CYCLES) from one experiment's switches and extremes.

    Switches that start no real half period (a dwell under 10 % of the 90th-percentile
    dwell) are dropped, runs of one direction merged, switches before ``settle * t_end``
    skipped; the medians are over whole cycles, rising switch to rising switch.
    """
    k = min(nsw, sw.shape[0])
    out[CYCLES] = 0.0
    if k < 2 * min_cycles + 2:
        return
    dwell = np.empty(k)
    for j in range(k - 1):
        dwell[j] = sw[j + 1] - sw[j]
    dwell[k - 1] = t_end - sw[k - 1]
    floor = 0.1 * _quantile90(dwell)
    # switches that start a real half period, then the first of each run of one direction
    kept = np.empty(k, dtype=np.int64)
    rising = np.empty(k, dtype=np.bool_)
    nk = 0
    for j in range(k):
        if dwell[j] > floor:
            up = high_end != (((nsw - 1 - j) & 1) == 1)  # every switch toggles the relay
            if nk == 0 or up != rising[nk - 1]:
                kept[nk] = j
                rising[nk] = up
                nk += 1
    t_settle = settle * t_end
    first = 0
    while first < nk and sw[kept[first]] < t_settle:
        first += 1
    starts = np.empty(nk, dtype=np.int64)  # positions in `kept` of settled rising switches
    ns = 0
    for p in range(first, nk):
        if rising[p]:
            starts[ns] = p
            ns += 1
    ncyc = ns - 1
    out[CYCLES] = max(ncyc, 0)
    if ncyc < min_cycles:
        return
    period = np.empty(ncyc)
    t_high = np.empty(ncyc)
    cmax = np.empty(ncyc)
    cmin = np.empty(ncyc)
    n_ext = min(k, ext_hi.shape[0], nsw - 1)
    for c in range(ncyc):
        p0 = starts[c]
        p1 = starts[c + 1]
        period[c] = sw[kept[p1]] - sw[kept[p0]]
        t_high[c] = sw[kept[p0 + 1]] - sw[kept[p0]]
        hi = -np.inf
        lo = np.inf
        for q in range(kept[p0], min(kept[p1], n_ext)):
            hi = max(hi, ext_hi[q])
            lo = min(lo, ext_lo[q])
        cmax[c] = hi
        cmin[c] = lo
    out[PERIOD] = _median(period)
    out[THIGH] = _median(t_high)
    out[AMPLITUDE] = _median((cmax - cmin) / 2.0)
    out[YMAX] = _median(cmax)
    out[YMIN] = _median(cmin)


# numba's np.median and np.quantile take a third of this module's compile time for what a
# sort and an index give: the same order statistics and the same arithmetic on them as
# numba's implementations (their results equal np.median / np.quantile bit for bit)


@inner()
def _median(x):  # pragma: no cover - numba
    """``np.median`` of a 1-d array without NaN: the middle order statistic(s)."""
    n = x.shape[0]
    if n == 0:
        return np.nan
    s = np.sort(x)
    half = n >> 1
    if n & 1 == 0:
        return (s[half - 1] + s[half]) / 2
    return s[half]


@inner()
def _quantile90(x):  # pragma: no cover - numba
    """``np.quantile(x, 0.9)`` of a 1-d array: linear between the closest ranks (numba's
    formula, percentile 0.9 * 100 = 90.0)."""
    n = x.shape[0]
    for i in range(n):
        if np.isnan(x[i]):
            return np.nan
    if n == 1:
        return x[0]
    s = np.sort(x)
    rank = 1 + (n - 1) * np.true_divide(90.0, 100.0)
    f = math.floor(rank)
    m = rank - f
    k = int(f - 1)
    return s[k] * (1 - m) + s[k + 1] * m
