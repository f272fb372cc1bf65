"""Relay switching instants from ``u`` (level changes) or from ``y`` (Schmitt trigger).

Private helpers of :func:`relaytune.signals.measure_limit_cycle`. They trust
their (validated, finite) inputs and never loop over samples in Python; loops
run over switching events only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from relaytune.signals.segmentation import half_period_scale, merge_bursts

__all__ = [
    "Events",
    "RelayLevels",
    "burst_scale",
    "cluster_levels",
    "estimate_noise_std",
    "estimate_quantization",
    "events_from_u",
    "events_from_y",
    "schmitt_state",
    "switching_levels",
]

# 1.4826 * MAD is the std of a normal sample; a second difference of white noise has std sqrt(6) sigma
_MAD_TO_STD = 1.482602218505602


@dataclass(frozen=True, slots=True)
class RelayLevels:
    """The two output levels of the relay seen in ``u``."""

    high: float
    low: float
    two_level: bool  # u is a clean two-level signal (offline relay test)


@dataclass(frozen=True, slots=True)
class Events:
    """Switching events (chatter bursts merged), in time order, alternating direction.

    ``direction`` is +1 where ``u`` goes high (``y`` falling through the lower
    switching level) and -1 where it goes low. ``after`` is the index of the first
    sample after the event's last raw switch (noise there is independent of the
    switching decision). ``raw_times``/``raw_direction`` are all level changes of
    ``u`` (empty for y-only events), ``raw_index`` the first sample at each new level,
    ``n_bursts`` counts events that merged chatter and ``burst_times`` gives their
    instants (a caller measuring a window counts the bursts inside it).
    """

    times: NDArray[np.float64]
    direction: NDArray[np.int8]
    after: NDArray[np.intp]
    raw_times: NDArray[np.float64]
    raw_direction: NDArray[np.int8]
    n_bursts: int
    levels: tuple[float, float] = (float("nan"), float("nan"))  # (upper, lower) seen in y
    reverse: bool = False  # u goes low when y falls (a plant with negative gain)
    raw_index: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    burst_times: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


def estimate_quantization(y: NDArray[np.float64]) -> float:
    """The step of a quantised `y` (an ADC's LSB), or 0 when `y` is not visibly quantised.

    A quantised record takes few distinct values: the step is the smallest spacing
    between them that recurs (a single close pair from rounding does not count).
    """
    sub = y[:: max(y.size // 200000, 1)]
    values = np.unique(sub)
    if values.size < 3 or values.size > 0.5 * sub.size:
        return 0.0
    gaps = np.diff(values)
    smallest = float(gaps.min())
    if not smallest > 0:
        return 0.0
    # the LSB: spacings are whole multiples of it; take the median of the near-smallest ones
    near = gaps[gaps < 1.5 * smallest]
    return float(np.median(near)) if near.size >= 2 else 0.0


def estimate_noise_std(y: NDArray[np.float64]) -> float:
    """Robust white-noise std of `y`: MAD of second differences / sqrt(6), at least an LSB's.

    Second differences cancel the (locally linear) signal, so the estimate is
    insensitive to the oscillation itself; the MAD ignores the few large values
    at the relay-induced kinks. A quantised record whose noise is below its step
    (the MAD is then 0) still carries the quantisation error, ``LSB/sqrt(12)``.
    """
    if y.size < 5:
        return 0.0
    d2 = np.diff(y, 2)[:: max(y.size // 100000, 1)]  # a subsample of the differences will do
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return max(_MAD_TO_STD * mad / np.sqrt(6.0), estimate_quantization(y) / np.sqrt(12.0))


def cluster_levels(u: NDArray[np.float64]) -> RelayLevels | None:
    """Two-level (1-D 2-means) clustering of `u`; None if `u` is constant."""
    lo, hi = float(u.min()), float(u.max())
    span = hi - lo
    if not span > 1e-12 * max(abs(hi), abs(lo), 1e-300):
        return None
    # the levels from a subsample (medians are robust); the two-level check on every sample
    sub = u[:: max(u.size // 20000, 1)]
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        below, above = sub[sub < mid], sub[sub >= mid]
        if below.size == 0 or above.size == 0:
            break
        new_lo, new_hi = float(np.median(below)), float(np.median(above))
        if new_lo == lo and new_hi == hi:
            break
        lo, hi = new_lo, new_hi
    if not hi > lo:
        return None
    tol = 0.02 * (hi - lo)
    near_lo, near_hi = np.abs(u - lo) <= tol, np.abs(u - hi) <= tol
    off = ~(near_lo | near_hi)
    # a lone sample between one level and the other is a switch caught mid-way (an analog
    # sampler, or a log resampled onto a uniform grid), not a third level
    passing = off[1:-1] & ((near_lo[:-2] & near_hi[2:]) | (near_hi[:-2] & near_lo[2:]))
    two_level = bool(np.count_nonzero(off) - np.count_nonzero(passing) <= 0.005 * u.size)
    return RelayLevels(high=hi, low=lo, two_level=two_level)


def schmitt_state(x: NDArray[np.float64], lower: float, upper: float, initial: bool) -> NDArray[np.bool_]:
    """Vectorised Schmitt trigger: True after `x` > `upper`, False after `x` < `lower`."""
    above = x > upper
    decided = above | (x < lower)
    idx = np.where(decided, np.arange(x.size), -1)
    np.maximum.accumulate(idx, out=idx)
    return np.where(idx >= 0, above[np.maximum(idx, 0)], initial)


def _alternate(times: NDArray[np.float64], direction: NDArray[np.int8],
               *rest: NDArray) -> tuple[NDArray, ...]:
    """Drop events that repeat the previous direction (keep the first of a run)."""
    if direction.size == 0:
        return (times, direction, *rest)
    keep = np.ones(direction.size, dtype=bool)
    keep[1:] = direction[1:] != direction[:-1]
    return (times[keep], direction[keep], *(r[keep] for r in rest))


def _steadiest_level(t0: NDArray[np.float64], t1: NDArray[np.float64], y0: NDArray[np.float64],
                     y1: NDArray[np.float64], lo: float, hi: float) -> float:
    """The level in ``[lo, hi]`` whose interpolated crossings make the settled cycles steadiest.

    Every level in the range is consistent with every sample, but only the true one
    makes the (noise-free, stationary) cycle repeat: a wrong level moves each
    interpolated instant by an amount that depends on where the samples fall, which
    shows as jitter of the intervals between consecutive crossings (the second half
    of the record, past the transient). A level on the range's edge (a record that
    starts at rest on the threshold) is found as well as one inside.
    """
    if not hi > lo or t0.size < 6:
        return 0.5 * (lo + hi)
    late = slice(t0.size // 2, None)
    a0, a1, b0, b1 = t0[late], t1[late], y0[late], y1[late]
    dy = np.where(b1 != b0, b1 - b0, 1.0)

    def spread(c: float) -> float:
        f = np.clip((c - b0) / dy, 0.0, 1.0)
        return float(np.var(np.diff(a0 + f * (a1 - a0))))

    grid = np.linspace(lo, hi, 41)
    vals = np.array([spread(c) for c in grid])
    best = vals.min()
    # the midpoint unless a level makes the cycles clearly steadier (where the samples fall
    # can make every level in the range about as good)
    if not best < 0.25 * vals[grid.size // 2]:
        return 0.5 * (lo + hi)
    flat = np.flatnonzero(vals <= best + 1e-9 * max(float(vals.max()), 1e-300))
    i = int(flat[flat.size // 2])
    if flat.size == 1 and 0 < i < grid.size - 1:  # a parabola through the best three
        v0, v1, v2 = vals[i - 1], vals[i], vals[i + 1]
        curv = v0 - 2 * v1 + v2
        if curv > 0:
            shift = 0.5 * (v0 - v2) / curv
            return float(grid[i] + np.clip(shift, -1.0, 1.0) * (grid[1] - grid[0]))
    return float(grid[i])


def _crossing_level(y0: NDArray[np.float64], y1: NDArray[np.float64], rising: bool,
                    hint: float | None, t0: NDArray[np.float64] | None = None,
                    t1: NDArray[np.float64] | None = None) -> float:
    """The threshold consistent with every switch interval of one direction.

    An analog comparator on the (interpolated) measured ``y`` switched inside
    each interval, so the threshold lies in every ``[y_k, y_k+1]``; their
    intersection pins it down, to the `hint` (the known setpoint +- hysteresis)
    if it lies inside, else to the level that makes the cycles steadiest
    (:func:`_steadiest_level`). If the intervals do not intersect (digital relay,
    noisy record) the median interval midpoint is used.
    """
    lo_end, hi_end = (y0, y1) if rising else (y1, y0)
    lo_b, hi_b = float(lo_end.max()), float(hi_end.min())
    if lo_b <= hi_b:
        if hint is not None and lo_b <= hint <= hi_b:
            return hint
        if t0 is not None and t1 is not None:
            return _steadiest_level(t0, t1, y0, y1, lo_b, hi_b)
        return 0.5 * (lo_b + hi_b)
    return float(np.median(0.5 * (y0 + y1)))


def _cubic_crossings(t: NDArray[np.float64], y: NDArray[np.float64], k: NDArray[np.intp],
                     frac: NDArray[np.float64], level: NDArray[np.float64], sigma: float
                     ) -> NDArray[np.float64]:
    """Crossing fractions from a cubic through the four samples around each switch.

    The straight line between two samples places a crossing with an error of order
    ``dt^2 y''/y'``; the cubic through samples ``k-1 .. k+2`` cuts it to ``dt^4``, which
    keeps the identification exact at coarse sampling. Used only where the noise is
    far below the change over the interval (noise would be amplified, not averaged)
    and the cubic agrees with the line to within a quarter sample (no kink inside).
    """
    n = y.size
    ok = (k >= 1) & (k + 2 < n) & np.isfinite(level) & (frac > 0.0) & (frac < 1.0)
    if not ok.any():
        return frac
    i = k[ok]
    ys = np.stack([y[i - 1], y[i], y[i + 1], y[i + 2]], axis=1)
    span = t[i + 1] - t[i]
    xs = np.stack([(t[i - 1] - t[i]) / span, np.zeros(i.size), np.ones(i.size),
                   (t[i + 2] - t[i]) / span], axis=1)
    quiet = np.abs(ys[:, 2] - ys[:, 1]) > 1e4 * sigma
    f = frac[ok].copy()
    lv = level[ok]

    def poly(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        val = np.zeros_like(x)
        der = np.zeros_like(x)
        for a in range(4):
            num = np.ones_like(x)
            dnum = np.zeros_like(x)
            den = np.ones_like(x)
            for b in range(4):
                if b == a:
                    continue
                dnum = dnum * (x - xs[:, b]) + num
                num = num * (x - xs[:, b])
                den = den * (xs[:, a] - xs[:, b])
            val += ys[:, a] * num / den
            der += ys[:, a] * dnum / den
        return val, der

    g = f.copy()
    for _ in range(4):
        val, der = poly(g)
        with np.errstate(divide="ignore", invalid="ignore"):
            g = g - np.where(der != 0, (val - lv) / der, 0.0)
    good = quiet & np.isfinite(g) & (g >= 0.0) & (g <= 1.0) & (np.abs(g - f) < 0.25)
    out = frac.copy()
    sub = out[ok]
    sub[good] = g[good]
    out[ok] = sub
    return out


def _common_level(t: NDArray[np.float64], k: NDArray[np.intp], y0: NDArray[np.float64],
                  y1: NDArray[np.float64], direction: NDArray[np.int8], reverse: bool) -> float | None:
    """The one level inside every switch interval of both directions (an ideal relay), if any."""
    rising = (direction == -1) != reverse
    lo = np.where(rising, y0, y1)
    hi = np.where(rising, y1, y0)
    lo_b, hi_b = float(lo.max()), float(hi.min())
    if not lo_b <= hi_b or not (rising.any() and (~rising).any()):
        return None
    return _steadiest_level(t[k], t[k + 1], y0, y1, lo_b, hi_b)


def _raw_switches_from_u(
    u: NDArray[np.float64], levels: RelayLevels
) -> tuple[NDArray[np.intp], NDArray[np.int8]]:
    """Intervals ``k`` (switch between samples k and k+1) and directions of level changes."""
    h = levels.high - levels.low
    if levels.two_level:
        mid = 0.5 * (levels.high + levels.low)
        state = schmitt_state(u, mid - 0.25 * h, mid + 0.25 * h, bool(u[0] >= mid))
        k = np.flatnonzero(state[1:] != state[:-1])
        direction = np.where(state[k + 1], 1, -1).astype(np.int8)
        return k, direction
    # u with a continuous part (PID in parallel with the relay): the relay shows as jumps
    du = np.diff(u)
    big = np.abs(du) > 0.5 * float(np.abs(du).max())
    k = np.flatnonzero(big)
    direction = np.sign(du[k]).astype(np.int8)
    keep = np.ones(k.size, dtype=bool)
    keep[1:] = direction[1:] != direction[:-1]
    return k[keep], direction[keep]


def burst_scale(t: NDArray[np.float64], y: NDArray[np.float64], sigma: float,
                raw_times: NDArray[np.float64], raw_direction: NDArray[np.int8]) -> float:
    """Time scale of a half period, robust to chatter: from a noise-band Schmitt trigger on `y`.

    Falls back to the switches alone (:func:`~relaytune.signals.segmentation.half_period_scale`,
    as for a switch sequence without signals) when `y` crosses its median too rarely.
    """
    second = y[y.size // 2:]
    centre = float(np.median(second))
    band = 4.0 * sigma
    state = schmitt_state(y, centre - band, centre + band, bool(y[0] >= centre))
    k = np.flatnonzero(state[1:] != state[:-1])
    if k.size >= 5:
        gaps = np.diff(t[k])
        return float(min(np.median(gaps[0::2]), np.median(gaps[1::2])))
    scale = float(half_period_scale(raw_times, raw_direction)[0])
    return scale if np.isfinite(scale) else float(t[-1] - t[0])


def events_from_u(
    t: NDArray[np.float64], y: NDArray[np.float64], u: NDArray[np.float64],
    levels: RelayLevels, sigma: float, centre: float | None = None, hysteresis: float | None = None,
    switching: str = "analog",
) -> Events:
    """Switching events from level changes of `u`, chatter bursts merged.

    With ``switching='analog'`` each level change is timed inside its sample
    interval where the measured `y` crosses that direction's switching level
    (exact for an analog comparator), else at the interval midpoint; `centre`
    (the setpoint) and `hysteresis`, when known, pin the levels within what the
    samples allow. With ``switching='sample'`` (a relay decided by firmware at
    the samples) the change happened at the first sample that shows the new
    level, exactly. A burst (switches closer than
    ``BURST_FRACTION`` of the shorter half period) becomes one event at its
    area-equivalent instant (:func:`~relaytune.signals.segmentation.merge_bursts`).
    """
    k, direction = _raw_switches_from_u(u, levels)
    if k.size == 0:
        empty_f, empty_i = np.zeros(0), np.zeros(0, dtype=np.int8)
        return Events(empty_f, empty_i, np.zeros(0, dtype=np.intp), empty_f, empty_i, 0)
    y0, y1 = y[k], y[k + 1]
    # direct action: u goes low while y rises through the upper level; reverse otherwise
    to_low = direction == -1
    reverse = bool(to_low.any() and np.median(np.sign(y1[to_low] - y0[to_low])) < 0)
    frac = np.full(k.size, 0.5)
    crossing_level = np.full(k.size, np.nan)
    seen = {1: float("nan"), -1: float("nan")}
    if centre is None and hysteresis in (None, 0.0):
        # no setpoint known: if one level is consistent with every switch of both directions
        # (an ideal relay), that level is the switching level, exactly (also for a record whose
        # first switch leaves y at rest on the threshold, where an interval midpoint is off)
        centre = _common_level(t, k, y0, y1, direction, reverse)
        if centre is not None:
            hysteresis = 0.0
    for d in (1, -1):
        sel = direction == d
        if not sel.any():
            continue
        rising = (d == -1) != reverse  # u goes low when y rises through the upper level
        hint = None
        if centre is not None:
            hint = centre + (1.0 if rising else -1.0) * (hysteresis or 0.0)
        level = _crossing_level(y0[sel], y1[sel], rising, hint, t[k[sel]], t[k[sel] + 1])
        seen[d] = level
        dy = y1[sel] - y0[sel]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (level - y0[sel]) / dy
        ok = np.isfinite(f) & (f >= 0.0) & (f <= 1.0) & ((dy > 0) == rising)
        frac[sel] = np.where(ok, f, 0.5)
        crossing_level[sel] = level
    if switching == "analog":
        frac = _cubic_crossings(t, y, k, frac, crossing_level, sigma)
    raw_t = t[k] + frac * (t[k + 1] - t[k]) if switching == "analog" else t[k + 1]

    bursts = merge_bursts(raw_t, direction, burst_scale(t, y, sigma, raw_t, direction))
    after = np.minimum(k[bursts.last] + 1, t.size - 1)
    lv = (seen[1], seen[-1]) if reverse else (seen[-1], seen[1])
    return Events(bursts.times, bursts.direction, after.astype(np.intp), raw_t, direction,
                  int(bursts.merged_times.size), lv, reverse, (k + 1).astype(np.intp),
                  bursts.merged_times)


def _fit_crossing(t: NDArray[np.float64], y: NDArray[np.float64], i0: int, i1: int,
                  level: float) -> float:
    """Instant where a straight line fitted to samples i0..i1 crosses `level`."""
    ts, ys = t[i0:i1 + 1], y[i0:i1 + 1]
    if ts.size < 2:
        return float(ts[0])
    tc = ts - ts[0]
    tm, ym = tc.mean(), ys.mean()
    var = float(np.dot(tc - tm, tc - tm))
    slope = float(np.dot(tc - tm, ys - ym)) / var if var > 0 else 0.0
    if slope == 0.0 or not np.isfinite(slope):
        return float(0.5 * (ts[0] + ts[-1]))
    tx = tm + (level - ym) / slope
    return float(ts[0] + min(max(tx, 0.0), tc[-1]))


def events_from_y(
    t: NDArray[np.float64], y: NDArray[np.float64], centre: float, hysteresis: float, band: float,
    first_passage: bool = False,
) -> Events:
    """Switching events from `y` alone with a Schmitt trigger of half-width ``hysteresis + band``.

    The relay went low where `y` rose through ``centre + hysteresis`` and high
    where it fell through ``centre - hysteresis``. Each instant is the crossing
    of that level by a straight line fitted to the samples between the last
    sample on the far side of the noise band and the detecting sample, so noise
    averages out instead of triggering early.

    With `first_passage` (a known hysteresis well above the noise) the trigger
    is the relay itself: thresholds exactly at the switching levels, each
    instant the interpolated first crossing, as an analog comparator on this
    ``y`` would switch (noise makes it switch early; this reproduces that).
    """
    upper, lower = centre + hysteresis, centre - hysteresis
    if first_passage:
        state = schmitt_state(y, lower, upper, bool(y[0] >= centre))
        k = np.flatnonzero(state[1:] != state[:-1])  # crossing between samples k and k+1
        direction = np.where(state[k + 1], -1, 1).astype(np.int8)
        level = np.where(direction < 0, upper, lower)
        dy = y[k + 1] - y[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.clip(np.where(dy != 0, (level - y[k]) / dy, 0.5), 0.0, 1.0)
        times = t[k] + f * (t[k + 1] - t[k])
        after = np.minimum(k + 1, y.size - 1).astype(np.intp)
        times, direction, after = _alternate(times, direction, after)
        return Events(times, direction, after, np.zeros(0), np.zeros(0, dtype=np.int8), 0)
    state = schmitt_state(y, lower - band, upper + band, bool(y[0] >= centre))
    k = np.flatnonzero(state[1:] != state[:-1]) + 1  # detecting samples
    n = y.size
    idx = np.arange(n)
    last_below = np.maximum.accumulate(np.where(y < upper - band, idx, -1))
    last_above = np.maximum.accumulate(np.where(y > lower + band, idx, -1))
    times = np.empty(k.size)
    direction = np.where(state[k], -1, 1).astype(np.int8)  # y went high -> u went low
    for j, (e, d) in enumerate(zip(k, direction, strict=True)):
        if d == -1:
            start = max(int(last_below[e]), 0)
            times[j] = _fit_crossing(t, y, start, int(e), upper)
        else:
            start = max(int(last_above[e]), 0)
            times[j] = _fit_crossing(t, y, start, int(e), lower)
    after = np.minimum(k, n - 1).astype(np.intp)
    times, direction, after = _alternate(times, direction, after)
    return Events(times, direction, after, np.zeros(0), np.zeros(0, dtype=np.int8), 0)


def switching_levels(
    t: NDArray[np.float64], y: NDArray[np.float64], events: Events, window: float,
) -> tuple[float, float]:
    """Effective switching levels (upper, lower): noise-free ``y`` at the switches.

    The measured ``y`` at a switch is correlated with the noise that triggered
    it (first passage), so it overstates the noise-free level. Samples *after*
    the switch (but the first, which entered the comparator's interpolation)
    carry independent noise: a straight line fitted to them over
    `window` seconds, extrapolated back to the switching instant, estimates the
    noise-free level without that bias; the mean over switches averages it.
    """
    n = t.size
    dt = float(np.median(np.diff(t)))
    m = int(min(max(round(window / dt), 3), 200))
    # skip the first sample after the switch: an analog comparator interpolates between
    # the samples around the crossing, so that sample's noise helped trigger the switch
    first = events.after + (t[np.minimum(events.after, n - 1)] <= events.times)
    start = np.minimum(first + 1, n - m)
    ok = start >= 0
    idx = start[ok, None] + np.arange(m)[None, :]
    tc = t[idx] - events.times[ok, None]  # local times: no cancellation
    ys = y[idx]
    tm, ym = tc.mean(axis=1, keepdims=True), ys.mean(axis=1, keepdims=True)
    var = ((tc - tm) ** 2).sum(axis=1)
    slope = np.where(var > 0, ((tc - tm) * (ys - ym)).sum(axis=1) / np.where(var > 0, var, 1), 0)
    level = ym[:, 0] - slope * tm[:, 0]
    d = events.direction[ok] * (-1 if events.reverse else 1)
    out = []
    for sel in (d == -1, d == 1):
        out.append(float(np.mean(level[sel])) if sel.any() else float("nan"))
    return out[0], out[1]
