"""Segmentation of a relay's switch sequence into half periods, cycles and the settled cycles.

The one home of these rules: :func:`relaytune.signals.measure_limit_cycle` applies
them to the switching events it finds in a recording, and
:func:`relaytune.relay.simulate_limit_cycles` to the switching instants its
kernel records (no signals stored), so both decide alike

* which switches start a real half period (:func:`merge_bursts`: switches closer
  than ``BURST_FRACTION`` of the shorter half period are chatter of one switch);
* the complete cycles, rising switch (the relay goes high) to rising switch
  (:func:`find_cycles`);
* which cycles are settled (:func:`settled_from`: period and amplitude, and the
  mean where one is measured, within a tolerance of the final cycles);
* the summary of the settled cycles (:func:`settled_means`: the period is the
  span of the settled cycles over their count, other quantities their means).

Every function takes a *batch* of sequences laid end to end: ``group`` gives each
entry's sequence (0 .. n_groups - 1, non-decreasing), so a sweep of ten thousand
experiments is segmented in a few vectorised calls, not ten thousand.

Examples
--------
>>> import numpy as np
>>> from relaytune.signals import segmentation as seg
>>> t = np.arange(12) * 0.5                     # a square wave of period 1 s ...
>>> t = np.insert(t, 6, [2.51, 2.52])           # ... and a chatter burst at 2.5 s
>>> d = np.where(np.arange(14) % 2 == 0, 1, -1).astype(np.int8)   # rising first
>>> ev = seg.merge_bursts(t, d, seg.half_period_scale(t, d))
>>> ev.times.size, ev.n_merged, round(float(ev.times[5]), 6)       # area-equivalent instant
(12, 1, 2.51)
>>> cyc = seg.find_cycles(ev.times, ev.direction)
>>> int(cyc.count[0]), float(np.median(cyc.period))
(5, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BURST_FRACTION",
    "Bursts",
    "Cycles",
    "SwitchCycles",
    "SwitchSummary",
    "find_cycles",
    "half_period_scale",
    "merge_bursts",
    "settled_cycles",
    "settled_from",
    "settled_means",
    "summarise_cycles",
    "switch_cycles",
]

#: gaps shorter than this fraction of the shorter half period are chatter within one switch
BURST_FRACTION = 0.25


def _groups(n: int, group: NDArray[np.intp] | None) -> NDArray[np.intp]:
    return np.zeros(n, dtype=np.intp) if group is None else group


def half_period_scale(times: NDArray[np.float64], direction: NDArray[np.int8],
                      group: NDArray[np.intp] | None = None, n_groups: int = 1
                      ) -> NDArray[np.float64]:
    """The shorter half period of each sequence, robust to chatter, from its switches alone.

    Per direction, the time-weighted median of the gaps after the switches of that
    direction (the gaps inside a chatter burst hold little time, so the median is a
    real half period); the smaller of the two directions (an asymmetric relay's
    short half period). A sequence without gaps gets ``inf`` (nothing to merge).
    """
    g = _groups(times.size, group)
    out = np.full(n_groups, np.inf)
    same = g[1:] == g[:-1]
    if not same.any():
        return out
    gaps = np.diff(times)[same]
    gg = g[:-1][same]
    key = 2 * gg + (direction[:-1][same] > 0)
    # one sort for all sequences and both directions: the key plus the gap as a fraction of
    # its sequence's largest (a relative resolution of 2^-52 * 2 n_groups, ample for a scale)
    heads = np.flatnonzero(np.concatenate([[True], gg[1:] != gg[:-1]]))
    big = np.zeros(n_groups)
    big[gg[heads]] = np.maximum.reduceat(gaps, heads)
    big = np.where(big > 0, big, 1.0)
    v = np.sort(key + 0.5 * gaps / big[gg])
    ks = v.astype(np.intp)
    gs = 2.0 * (v - ks) * big[ks // 2]
    cum = np.cumsum(gs)
    first = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
    last = np.concatenate([first[1:], [gs.size]]) - 1
    before = np.concatenate([[0.0], cum])[first]
    pos = np.searchsorted(cum, before + 0.5 * (cum[last] - before), side="left")
    med = gs[np.clip(pos, first, last)]
    np.minimum.at(out, ks[first] // 2, med)
    return out


@dataclass(frozen=True, slots=True)
class Bursts:
    """Switching events after chatter is merged: alternating in direction within a sequence.

    ``first``/``last`` are the indices of each event's first and last raw switch,
    ``group`` its sequence; ``merged_times`` the instants of the switches that merged
    several raw ones (before repeats of a direction are dropped), ``n_merged`` their count.
    """

    times: NDArray[np.float64]
    direction: NDArray[np.int8]
    first: NDArray[np.intp]
    last: NDArray[np.intp]
    group: NDArray[np.intp]
    merged_times: NDArray[np.float64]

    @property
    def n_merged(self) -> int:
        """Switches that merged several raw ones."""
        return int(self.merged_times.size)


def merge_bursts(times: NDArray[np.float64], direction: NDArray[np.int8],
                 scale: NDArray[np.float64] | float, group: NDArray[np.intp] | None = None
                 ) -> Bursts:
    """Merge chatter: the switches that start a real half period, as events.

    Raw switches closer than ``BURST_FRACTION * scale`` (`scale`: the shorter half
    period of each sequence) form a burst. A burst of an odd count of switches is
    one switch at its area-equivalent instant (the clean switch that gives the
    plant the same input integral over the burst); an even one returns to the old
    level (a glitch, no switch) and is dropped. Events that then repeat the previous
    direction are dropped too (the first of a run is kept).
    """
    g = _groups(times.size, group)
    n = times.size
    if n == 0:
        empty = np.zeros(0, dtype=np.intp)
        return Bursts(np.zeros(0), np.zeros(0, dtype=np.int8), empty, empty, empty, np.zeros(0))
    floor = BURST_FRACTION * np.asarray(scale, dtype=np.float64)
    gaps = np.diff(times)
    if floor.ndim:
        floor = floor[g[1:]]
    new_burst = np.concatenate([[True], (gaps >= floor) | (g[1:] != g[:-1])])
    starts = np.flatnonzero(new_burst)
    ends = np.concatenate([starts[1:], [n]]) - 1
    count = ends - starts + 1
    # area-equivalent instant: last switch minus the time already spent at the new level
    # (segments after the burst's 1st, 3rd, ... switch); alternating sums via cumsum
    sign = np.where(np.arange(n) % 2 == 0, -1.0, 1.0)
    alt = np.concatenate([[0.0], np.cumsum(sign * times)])
    seg = alt[ends] - alt[starts]  # sum over switches starts..ends-1 of +-t
    par = np.where(starts % 2 == 0, 1.0, -1.0)
    # for a burst t1..tm: sum_{i odd} (t_{i+1} - t_i) over i = 1, 3, .., m-2
    new_time = times[ends] - par * seg
    odd = count % 2 == 1  # even bursts return to the old level: a glitch, not a switch
    ev_t, ev_d, ev_g = new_time[odd], direction[starts][odd], g[starts][odd]
    ev_first, ev_last = starts[odd], ends[odd]
    merged_times = ev_t[count[odd] > 1]
    keep = np.ones(ev_t.size, dtype=bool)
    keep[1:] = (ev_d[1:] != ev_d[:-1]) | (ev_g[1:] != ev_g[:-1])
    return Bursts(ev_t[keep], ev_d[keep].astype(np.int8), ev_first[keep].astype(np.intp),
                  ev_last[keep].astype(np.intp), ev_g[keep].astype(np.intp), merged_times)


@dataclass(frozen=True, slots=True)
class Cycles:
    """Complete cycles, rising switch to the next rising switch, in sequence order.

    ``index`` is the position of each cycle's starting event among the events,
    ``start``/``down``/``end`` its rising, falling and next rising instants (s),
    ``group`` its sequence and ``count`` the cycles of each sequence.
    """

    index: NDArray[np.intp]
    start: NDArray[np.float64]
    down: NDArray[np.float64]
    end: NDArray[np.float64]
    group: NDArray[np.intp]
    count: NDArray[np.intp]

    @property
    def period(self) -> NDArray[np.float64]:
        """Each cycle's period (s)."""
        return self.end - self.start

    @property
    def high(self) -> NDArray[np.float64]:
        """Each cycle's time with the relay high (s)."""
        return self.down - self.start

    @property
    def low(self) -> NDArray[np.float64]:
        """Each cycle's time with the relay low (s)."""
        return self.end - self.down


def find_cycles(times: NDArray[np.float64], direction: NDArray[np.int8],
                group: NDArray[np.intp] | None = None, n_groups: int = 1) -> Cycles:
    """The complete cycles of alternating events (``direction`` +1: the relay goes high).

    A cycle runs from a rising event to the next rising event of its sequence, the
    falling event between them (alternation guarantees one) ending its high part.
    The closing rising event must be followed by another event: a record can end
    inside a chatter burst, so its last event may start no real half period.
    """
    g = _groups(times.size, group)
    up = np.flatnonzero(direction > 0)
    up = up[up + 3 < times.size]
    ok = (g[up + 3] == g[up]) & (direction[up + 2] > 0)
    i = up[ok]
    gi = g[i]
    return Cycles(index=i.astype(np.intp), start=times[i], down=times[i + 1], end=times[i + 2],
                  group=gi.astype(np.intp), count=np.bincount(gi, minlength=n_groups).astype(np.intp))


def _median5(a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64],
             d: NDArray[np.float64], e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Elementwise median of five arrays (a min/max network: np.median's value, faster)."""
    a, b = np.minimum(a, b), np.maximum(a, b)
    d, e = np.minimum(d, e), np.maximum(d, e)
    # min(a, d) lies below three others and max(b, e) above three: neither is the median,
    # which is then the middle of the remaining three
    lo, hi = np.maximum(a, d), np.minimum(b, e)
    return np.maximum(np.minimum(lo, hi), np.minimum(np.maximum(lo, hi), c))


def settled_from(periods: NDArray[np.float64], amps: NDArray[np.float64],
                 means: NDArray[np.float64] | None, tol: float,
                 resolution: NDArray[np.float64] | float = 0.0) -> NDArray[np.intp]:
    """Index of the first settled cycle of each row, or -1 where the final cycles still drift.

    Rows are sequences of the same number of cycles (a 1-D input is one row). The
    reference is the median of the last half of the cycles; the tolerance is widened
    to 3 robust std of their scatter (noise makes single cycles wander) and, by
    `resolution` (the sample interval over the period), to what the sampling can
    resolve; a median of 5 cycles ignores single outliers; a drift across the last
    half larger than ``2 tol`` (and than 4 standard errors) means not settled. The
    mean (relative to the amplitude), where one is measured (`means` not None), is
    held 4x tighter: the static gain from a biased relay, mean(y)/mean(u), needs the
    slow drift of the mean to have died out.
    See :func:`relaytune.signals.measure_limit_cycle`, Notes 2.
    """
    P, A = np.atleast_2d(periods), np.atleast_2d(amps)
    rows, n = P.shape
    res = np.broadcast_to(np.asarray(resolution, dtype=np.float64), (rows,))
    h = max((n + 1) // 2, 1)
    bad = np.zeros((rows, n), dtype=bool)
    failed = np.zeros(rows, dtype=bool)
    ref_a = np.median(A[:, -h:], axis=1)
    tol_q = np.maximum(tol, 2.5 * res)
    tol_a = np.maximum(tol, 2.0 * math.pi * res)
    tol_m = np.maximum(tol / 4.0, math.pi * res)
    tests = [(P, np.median(P[:, -h:], axis=1), tol_q, True), (A, ref_a, tol_a, True)]
    if means is not None:
        tests.append((np.atleast_2d(means), ref_a, tol_m, False))
    for x, scale, tol_x, trend in tests:
        failed |= ~(scale > 0)
        scale = np.where(scale > 0, scale, 1.0)
        tail = x[:, -h:]
        ref = np.median(tail, axis=1)
        if h >= 4 and trend:
            k = np.arange(h) - (h - 1) / 2.0
            kk = float(np.dot(k, k))
            centred = tail - tail.mean(axis=1, keepdims=True)
            slope = centred @ k / kk
            resid = centred - slope[:, None] * k
            se = np.sqrt(np.einsum("ij,ij->i", resid, resid) / (h - 2) / kk)
            change = np.abs(slope) * (h - 1) / scale
            failed |= change > np.maximum(2.0 * tol, 4.0 * se * (h - 1) / scale)
        dev = np.abs(x - ref[:, None]) / scale[:, None]
        spread = 1.4826 * np.median(np.abs(tail - ref[:, None]), axis=1) / scale
        if n >= 5:
            # median of 5 ignores single noisy cycles; the left edge repeats, so a
            # leading transient stays flagged; the right edge reflects, so one noisy
            # last cycle does not reject the record
            padded = np.concatenate([dev[:, :1], dev[:, :1], dev, dev[:, -2:-4:-1]], axis=1)
            dev = _median5(*(padded[:, i:i + n] for i in range(5)))
        bad |= ~(dev <= np.maximum(tol_x, 3.0 * spread)[:, None])
    last_bad = n - 1 - np.argmax(bad[:, ::-1], axis=1)
    first = np.where(bad.any(axis=1), last_bad + 1, 0)
    return np.where(failed, -1, first).astype(np.intp)


def settled_cycles(cycles: Cycles, amps: NDArray[np.float64], means: NDArray[np.float64] | None,
                   tol: float, dt: NDArray[np.float64] | float, min_cycles: int = 1
                   ) -> NDArray[np.intp]:
    """:func:`settled_from` of every sequence: its first settled cycle (local index), or -1.

    `amps` and `means` (or None) hold one value per cycle; `dt` the sample interval of each
    sequence (s). Sequences with fewer than `min_cycles` cycles get -1. Sequences of
    one cycle count are tested together (one vectorised call per count).
    """
    n_groups = cycles.count.size
    out = np.full(n_groups, -1, dtype=np.intp)
    dts = np.broadcast_to(np.asarray(dt, dtype=np.float64), (n_groups,))
    offset = np.concatenate([[0], np.cumsum(cycles.count)[:-1]])
    period = cycles.period
    for n in np.unique(cycles.count):
        if n < max(min_cycles, 1):
            continue
        rows = np.flatnonzero(cycles.count == n)
        idx = offset[rows, None] + np.arange(n)
        p = period[idx]
        out[rows] = settled_from(p, amps[idx], None if means is None else means[idx], tol,
                                 dts[rows] / np.median(p, axis=1))
    return out


def settled_means(cycles: Cycles, first: NDArray[np.intp], *values: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.intp], tuple[NDArray[np.float64], ...]]:
    """Period, settled cycle count and means of per-cycle `values` over each sequence's settled cycles.

    The period is the span from the first settled cycle's start to the last
    cycle's end over their count (whole periods, as the harmonics use them). A
    sequence without settled cycles (`first` -1) gets NaN and a count of 0.
    """
    n_groups = cycles.count.size
    offset = np.concatenate([[0], np.cumsum(cycles.count)[:-1]])
    local = np.arange(cycles.group.size) - offset[cycles.group]
    f = first[cycles.group]
    used = np.where(first >= 0, cycles.count - first, 0).astype(np.intp)
    sel = (f >= 0) & (local >= f)
    ok = used > 0
    period = np.full(n_groups, np.nan)
    rows = np.flatnonzero(ok)
    period[rows] = (cycles.end[offset[rows] + cycles.count[rows] - 1]
                    - cycles.start[offset[rows] + first[rows]]) / used[rows]
    means = []
    for v in values:
        s = np.bincount(cycles.group[sel], weights=v[sel], minlength=n_groups)
        means.append(np.where(ok, s / np.maximum(used, 1), np.nan))
    return period, used, tuple(means)


@dataclass(frozen=True, slots=True)
class SwitchCycles:
    """The cycles of a batch of switch sequences with each cycle's output extremes."""

    cycles: Cycles
    y_max: NDArray[np.float64]
    y_min: NDArray[np.float64]

    @staticmethod
    def concatenate(parts: list[SwitchCycles]) -> SwitchCycles:
        """The parts' sequences one after the other, their groups renumbered in order.

        (Each cycle's ``index`` keeps referring to the events of its own part.)
        """
        shift = np.cumsum([0] + [p.cycles.count.size for p in parts])

        def cat(name: str, dtype: type = np.float64) -> NDArray:
            return np.concatenate([np.zeros(0, dtype)] + [getattr(p.cycles, name) for p in parts])

        groups = [p.cycles.group + s0 for p, s0 in zip(parts, shift, strict=False)]
        cycles = Cycles(index=cat("index", np.intp), start=cat("start"), down=cat("down"),
                        end=cat("end"), group=np.concatenate([np.zeros(0, np.intp), *groups]),
                        count=cat("count", np.intp))
        return SwitchCycles(cycles, np.concatenate([np.zeros(0)] + [p.y_max for p in parts]),
                            np.concatenate([np.zeros(0)] + [p.y_min for p in parts]))


def switch_cycles(times: NDArray[np.float64], direction: NDArray[np.int8],
                  ext_hi: NDArray[np.float64], ext_lo: NDArray[np.float64],
                  group: NDArray[np.intp], n_groups: int) -> SwitchCycles:
    """The cycles of raw switch sequences and the output's extremes in each.

    `times`, `direction` (+1: the relay goes high), `ext_hi` and `ext_lo` (max and
    min of the output from each switch to the next; -inf/+inf for an interval
    without a sample) hold every sequence's raw switches end to end, `group` the
    sequence of each. Chatter is merged (:func:`merge_bursts`, the half period from
    :func:`half_period_scale`); a cycle's extremes are those of its raw intervals,
    from its rising burst's first switch to the next one's.
    """
    ev = merge_bursts(times, direction, half_period_scale(times, direction, group, n_groups),
                      group)
    cyc = find_cycles(ev.times, ev.direction, ev.group, n_groups)
    a = ev.first[cyc.index]
    if not a.size:
        return SwitchCycles(cyc, np.zeros(0), np.zeros(0))
    bounds = np.stack([a, ev.first[cyc.index + 2]], axis=1).ravel()
    cmax = np.maximum.reduceat(np.concatenate([ext_hi, [-np.inf]]), bounds)[::2]
    cmin = np.minimum.reduceat(np.concatenate([ext_lo, [np.inf]]), bounds)[::2]
    return SwitchCycles(cyc, cmax, cmin)


@dataclass(frozen=True, slots=True)
class SwitchSummary:
    """Settled limit cycles of a batch of switch sequences (one entry per sequence)."""

    period: NDArray[np.float64]
    half_period_high: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    y_max: NDArray[np.float64]
    y_min: NDArray[np.float64]
    cycles: NDArray[np.intp]


def summarise_cycles(sc: SwitchCycles, *, dt: NDArray[np.float64] | float, tol: float,
                     min_cycles: int) -> SwitchSummary:
    """Settled limit cycles of switch sequences from their cycles' extremes.

    The settled cycles (:func:`settled_cycles` on the periods and the amplitudes
    ``(max - min)/2``; no mean level is measured from extremes, so none is tested)
    give the period, the mean high half period and the mean extremes; the
    amplitude is half their difference. Sequences with fewer than `min_cycles`
    settled cycles are NaN.
    """
    cyc = sc.cycles
    first = settled_cycles(cyc, 0.5 * (sc.y_max - sc.y_min), None, tol, dt, min_cycles)
    period, used, (t_high, y_max, y_min) = settled_means(cyc, first, cyc.high, sc.y_max,
                                                         sc.y_min)
    nan = np.where(used < min_cycles, np.nan, 1.0)
    return SwitchSummary(period=period * nan, half_period_high=t_high * nan,
                         amplitude=0.5 * (y_max - y_min) * nan, y_max=y_max * nan,
                         y_min=y_min * nan, cycles=used)
