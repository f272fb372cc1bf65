"""The computation behind :func:`relaytune.signals.measure_limit_cycle` (validated inputs)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import LimitCycleNotFoundError
from relaytune.signals import harmonics as _hm
from relaytune.signals import noise as _noise
from relaytune.signals import segmentation as _seg
from relaytune.signals import switching as _sw
from relaytune.signals.limit_cycle import (
    HARMONIC_ORDERS,
    NOISY_FRACTION,
    FoldedWaveform,
    Harmonic,
    LimitCycle,
    RelaySwitches,
)

__all__ = ["measure"]

_MAX_BINS = 20000
#: fewer samples per period than this cannot locate the cycle's shape at all
MIN_SAMPLES_PER_PERIOD = 8
_NAN = float("nan")


def _n_bins(n_samples: int, n_cycles: int, amplitude: float, sigma: float, floor: int) -> int:
    """Phase bins: as fine as the sampling when clean, coarser when noise dominates.

    Noise in a bin mean grows like ``sigma sqrt(M / n)``, peak rounding by the
    bin width like ``a / M``; ``(8 a sqrt(n) / sigma)^(2/3)`` balances the two.
    """
    # cycles sample different phases, so bins may be finer than the sampling (>= 4 samples each)
    m = max(n_samples // 4, 1)
    if sigma > 1e-9 * amplitude and amplitude > 0:
        m = min(m, int((8.0 * amplitude * math.sqrt(n_samples) / sigma) ** (2.0 / 3.0)))
    return int(min(max(m, min(floor, n_samples)), _MAX_BINS))


def _square_wave(edges_in: NDArray, dirs_in: NDArray, t0: float, t1: float, high: float,
                 low: float) -> tuple[NDArray, NDArray]:
    """Edges and values of the relay output on ``[t0, t1]`` from switch times and directions."""
    inside = (edges_in > t0) & (edges_in < t1)
    e, d = edges_in[inside], dirs_in[inside]
    before = dirs_in[edges_in <= t0]
    first = (before[-1] > 0) if before.size else (d[0] < 0 if d.size else True)
    edges = np.concatenate([[t0], e, [t1]])
    values = np.concatenate([[high if first else low], np.where(d > 0, high, low)])
    return edges, values


def _cycle_summaries(t: NDArray, y: NDArray, starts: NDArray, periods: NDArray
                     ) -> tuple[NDArray, NDArray]:
    """Fundamental amplitude and mean of `y` in each cycle between `starts`."""
    n_total = periods.size
    i0s = int(np.searchsorted(t, starts[0], side="left"))
    i1s = int(np.searchsorted(t, starts[-1], side="right"))
    # (a few hundred samples per cycle suffice for these per-cycle summaries)
    stride = max((i1s - i0s) // (n_total * 512), 1)
    ts, ys = t[i0s:i1s:stride], y[i0s:i1s:stride]
    cyc = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, n_total - 1)
    ph = (ts - starts[cyc]) / periods[cyc]
    w = np.gradient(ts) if ts.size > 1 else np.ones(ts.size)
    # the mean of each cycle first: a DC level far above the oscillation (a temperature of
    # 25 oscillating by 0.4) would otherwise leak into the fundamental through the quadrature
    # error of a discrete sum over one cycle
    wsum = np.bincount(cyc, weights=w, minlength=n_total)
    means_w = np.bincount(cyc, weights=w * ys, minlength=n_total) / np.where(wsum > 0, wsum, 1.0)
    yd = ys - means_w[cyc]
    c1 = np.bincount(cyc, weights=w * yd * np.cos(2 * np.pi * ph), minlength=n_total) \
        - 1j * np.bincount(cyc, weights=w * yd * np.sin(2 * np.pi * ph), minlength=n_total)
    amp1 = 2.0 * np.abs(c1) / periods
    return amp1, means_w


def eps_ratio_note(eps: float, amplitude: float) -> str:
    """A warning when the hysteresis band is nearly as wide as the oscillation ('' otherwise)."""
    if amplitude > 0 and eps > 0.8 * amplitude:
        return (f"the hysteresis ({eps:.4g}) is {100 * eps / amplitude:.0f} % of the amplitude "
                f"({amplitude:.4g}): the relay barely switches, so the lags and dead time are poorly "
                "determined; use a smaller hysteresis (2-3 noise std is enough).")
    return ""


def _cycle_amplitudes(cyc: NDArray, phase: NDArray, y: NDArray, n_cycles: int, n_bins: int
                      ) -> NDArray:
    """Half the peak-to-peak of each cycle's bin means (bins tame the noise of a raw max)."""
    b = cyc * n_bins + np.minimum((phase * n_bins).astype(np.intp), n_bins - 1)
    cnt = np.bincount(b, minlength=n_cycles * n_bins).reshape(n_cycles, n_bins)
    sums = np.bincount(b, weights=y, minlength=n_cycles * n_bins).reshape(n_cycles, n_bins)
    means_b = sums / np.maximum(cnt, 1)
    return 0.5 * (np.where(cnt > 0, means_b, -np.inf).max(axis=1)
                  - np.where(cnt > 0, means_b, np.inf).min(axis=1))


def _find_events(
    t: NDArray, y: NDArray, u: NDArray | None, r: NDArray | None, sigma: float,
    hysteresis: float | None, notes: list[str], switching: str,
) -> tuple[_sw.RelayLevels | None, _sw.Events]:
    """Relay levels (from `u`) and switching events, from `u` if present, else from `y`."""
    levels = None
    if u is not None:
        levels = _sw.cluster_levels(u)
        if levels is None:
            raise LimitCycleNotFoundError(
                f"`u` is constant ({float(u[0]):.6g}) over the {t[-1] - t[0]:.6g} s record: the relay "
                "never switched. Check the relay wiring and sign, or reduce its hysteresis."
            )
        r_hint = float(np.median(r)) if r is not None and np.ptp(r) == 0 else None
        ev = _sw.events_from_u(t, y, u, levels, sigma, r_hint, hysteresis, switching)
        if not levels.two_level:
            notes_u = ("`u` is not a two-level signal (a controller in parallel with the relay?):"
                       " the relay levels are estimated from the jumps of `u`.")
            notes.append(notes_u)
    else:
        centre = float(np.median(r)) if r is not None else float(np.median(y[y.size // 2:]))
        eps = hysteresis or 0.0
        band = 4.0 * sigma
        # a known hysteresis well above the noise: emulate the relay (first passage)
        first_passage = eps > 2.0 * sigma
        ev = _sw.events_from_y(t, y, centre, eps, band, first_passage)
        if r is None and ev.times.size >= 4:
            # refine the centre: the mean over whole cycles of the first pass
            ups = ev.times[ev.direction > 0]
            if ups.size >= 2:
                tt, yy = _hm.span(t, y, float(ups[0]), float(ups[-1]))
                centre = float(np.trapezoid(yy, tt) / (tt[-1] - tt[0]))
                ev = _sw.events_from_y(t, y, centre, eps, band, first_passage)
    return levels, ev


def _fourier(
    t: NDArray, y: NDArray, u: NDArray | None, levels: _sw.RelayLevels | None, ev: _sw.Events,
    s0: float, s1: float, omega: float, relay_height: float | None, relay_bias: float | None,
    notes: list[str],
) -> tuple[NDArray, NDArray, float, float, list[Harmonic]]:
    """Whole-period coefficients of y and u on ``[s0, s1]``, relay levels and ``G = Y/U``."""
    tt, yy = _hm.span(t, y, s0, s1)
    yc = _hm.fourier_samples(tt, yy, omega, HARMONIC_ORDERS)
    if levels is not None and levels.two_level:
        edges, vals = _square_wave(ev.raw_times, ev.raw_direction, s0, s1, levels.high,
                                   levels.low)
        uc = _hm.fourier_piecewise(edges, vals, omega, HARMONIC_ORDERS)
        u_high, u_low = levels.high, levels.low
    elif u is not None:
        tu, uu = _hm.span(t, u, s0, s1)
        uc = _hm.fourier_samples(tu, uu, omega, HARMONIC_ORDERS)
        at = np.searchsorted(t, ev.raw_times) if ev.raw_times.size else np.zeros(0, int)
        jumps = np.abs(u[np.minimum(at, t.size - 1)] - u[np.maximum(at - 1, 0)])
        jump = float(np.median(jumps)) if jumps.size else _NAN
        centre_u = float(uc[0].real)
        u_high, u_low = centre_u + jump / 2, centre_u - jump / 2
    elif relay_height is not None:
        b = relay_bias or 0.0
        edges, vals = _square_wave(ev.times, ev.direction, s0, s1, b + relay_height,
                                   b - relay_height)
        uc = _hm.fourier_piecewise(edges, vals, omega, HARMONIC_ORDERS)
        u_high, u_low = b + relay_height, b - relay_height
    else:
        uc = np.full(HARMONIC_ORDERS + 1, complex(_NAN, _NAN))
        u_high = u_low = _NAN
    if relay_height is not None or relay_bias is not None:
        b = relay_bias if relay_bias is not None else 0.5 * (u_high + u_low)
        h = relay_height if relay_height is not None else 0.5 * (u_high - u_low)
        if u is not None and relay_height is not None and abs(h - 0.5 * (u_high - u_low)) > 0.05 * h:
            notes.append(f"`relay_height`={h} differs from the {0.5 * (u_high - u_low):.6g} "
                         "seen in `u`; using `relay_height`.")
        u_high, u_low = b + h, b - h
    harmonics = []
    u_ref = abs(uc[1]) if np.isfinite(uc[1]) else _NAN
    for k in range(1, HARMONIC_ORDERS + 1):
        yk, uk = complex(yc[k]), complex(uc[k])
        g = yk / uk if abs(uk) > 1e-3 * u_ref else complex(_NAN, _NAN)
        harmonics.append(Harmonic(k=k, omega=k * omega, Y=yk, U=uk, G=g))

    return yc, uc, u_high, u_low, harmonics


def measure(
    t: NDArray[np.float64], y: NDArray[np.float64], u: NDArray[np.float64] | None,
    r: NDArray[np.float64] | None, *, relay_height: float | None, relay_bias: float | None,
    hysteresis: float | None, settle_tolerance: float, min_cycles: int, switching: str = "analog",
) -> tuple[LimitCycle, list[str]]:
    """Measure the limit cycle; returns it and the texts of warnings to issue."""
    notes: list[str] = []
    dt = float(np.median(np.diff(t)))
    sigma = _sw.estimate_noise_std(y)
    levels, ev = _find_events(t, y, u, r, sigma, hysteresis, notes, switching)
    cyc = _seg.find_cycles(ev.times, ev.direction)
    n_switch = int(ev.times.size)
    if cyc.start.size == 0:
        span_s = t[-1] - t[0]
        raise LimitCycleNotFoundError(
            f"No sustained oscillation: found {n_switch} relay switch(es) "
            f"{'in `u`' if u is not None else 'of `y` through its centre'} in {span_s:.6g} s, "
            f"i.e. no complete cycle (need >= {min_cycles}). Record longer, check that the "
            "relay actually oscillates, or reduce its hysteresis."
        )
    starts = np.concatenate([cyc.start, cyc.end[-1:]])
    periods = cyc.period
    n_total = periods.size

    # per-cycle fundamental amplitude and mean (robust to noise) for the settling test
    amp1, means = _cycle_summaries(t, y, starts, periods)
    if n_total < min_cycles:
        raise LimitCycleNotFoundError(
            f"Too few relay cycles: found {n_total} complete cycle(s) ({n_switch} switches) in "
            f"{t[-1] - t[0]:.6g} s; need >= {min_cycles}. Record longer (several more periods "
            f"of about {float(np.median(periods)):.6g} s) or lower `min_cycles` (--min-cycles)."
        )
    level = float(np.max(np.abs(y))) + float(np.ptp(y))
    if not float(np.median(amp1)) > 1e-9 * level:
        raise LimitCycleNotFoundError(
            f"`y` holds no measurable oscillation: the relay switched {n_switch} times but `y` "
            f"does not move with it (range {float(np.ptp(y)):.3g}). Check that `y` is the "
            "process output of this relay test."
        )
    # the fundamental of white noise over one cycle of n samples has an amplitude of about
    # sigma sqrt(4/n): a cycle must stand well above that to be an oscillation at all
    per_cycle = max(int(np.searchsorted(t, starts[-1]) - np.searchsorted(t, starts[0])), 1) / n_total
    if per_cycle < MIN_SAMPLES_PER_PERIOD:
        raise LimitCycleNotFoundError(
            f"the record has only {per_cycle:.1f} samples per period (dt = {dt:.4g} s for a period of "
            f"{float(np.median(periods)):.4g} s): too coarse to measure the limit cycle; record at "
            f"least 20 samples per period (a shorter sample interval, --dt for a simulation)."
        )
    noise_fund = sigma * math.sqrt(4.0 / per_cycle)
    if float(np.median(amp1)) < 5.0 * noise_fund:
        raise LimitCycleNotFoundError(
            f"`y` does not oscillate with the relay beyond its noise: the fundamental over a cycle is "
            f"{float(np.median(amp1)):.3g} against {noise_fund:.3g} from noise alone (noise std "
            f"{sigma:.3g}). Check that `y` is this relay test's process output, raise the relay "
            "height, or record with a finer sensor range."
        )
    first = int(_seg.settled_from(periods, amp1, means, settle_tolerance,
                                  dt / float(np.median(periods)))[0])
    used = n_total - first if first >= 0 else 0
    if used < min_cycles:
        raise LimitCycleNotFoundError(
            f"The oscillation has not settled: of {n_total} complete cycles only the last "
            f"{used} have period and amplitude within `settle_tolerance`={settle_tolerance} of "
            f"the final cycles (need >= {min_cycles}). Record longer so the transient dies out, "
            "or raise `settle_tolerance` (--settle-tolerance)."
        )
    s0, s1 = float(starts[first]), float(starts[-1])
    p_used, _, (t_high_m, t_low_m) = _seg.settled_means(cyc, np.array([first]), cyc.high, cyc.low)
    period, t_high, t_low = float(p_used[0]), float(t_high_m[0]), float(t_low_m[0])
    period_std = float(np.std(periods[first:], ddof=1)) if used > 1 else 0.0
    omega = 2.0 * math.pi / period

    # Fourier coefficients over the whole used periods
    yc, uc, u_high, u_low, harmonics = _fourier(
        t, y, u, levels, ev, s0, s1, omega, relay_height, relay_bias, notes)

    # folded (synchronous) average
    i0 = int(np.searchsorted(t, s0, side="left"))
    i1 = int(np.searchsorted(t, s1, side="left"))
    tf, yf = t[i0:i1], y[i0:i1]
    uf = u[i0:i1] if u is not None else None
    phase, valid = _hm.fold_phase(tf, ev.times, ev.direction, t_high, t_low)
    a0 = float(np.median(amp1[first:]))
    n_valid = int(np.count_nonzero(valid))
    if n_valid < 4:
        raise LimitCycleNotFoundError(
            f"Too few samples per cycle: {tf.size} samples in {used} cycles. Sample faster."
        )
    m = _n_bins(n_valid, used, a0, sigma, 16)
    fold = _hm.fold_bins(phase[valid], yf[valid], uf[valid] if uf is not None else None, m)
    fold_times = ev.times
    # chatter that matters is chatter in the cycles used: an ideal relay started on its threshold
    # switches in quick succession while the oscillation builds up, which is no noise
    bursts = int(np.count_nonzero((ev.burst_times >= s0) & (ev.burst_times <= s1)))
    if (u is None or bursts) and sigma > 1e-6 * a0:
        # y-only under noise: align each half cycle on the average, then fold again
        fold_times = _hm.register_events(tf, yf, ev.times, ev.direction, t_high, t_low, fold.y)
        phase, valid = _hm.fold_phase(tf, fold_times, ev.direction, t_high, t_low)
        n_valid = int(np.count_nonzero(valid))
        fold = _hm.fold_bins(phase[valid], yf[valid], uf[valid] if uf is not None else None, m)
    resid = yf[valid] - _hm.interp_periodic(phase[valid], fold.y)
    resid_std = float(np.std(resid) * math.sqrt(n_valid / max(n_valid - m, 1)))
    # white-noise level of a bin mean (the residual also holds within-bin signal change)
    noise_bin = min(sigma, resid_std) * math.sqrt(m / n_valid)
    # the noise itself not from that residual: at coarse sampling it holds the interpolation
    # error of the fold (up to 70x the noise at 12-40 samples per period)
    in_used = (ev.times >= s0) & (ev.times <= s1)
    noise_std = _noise.cycle_noise_std(y, i0, i1, phase, valid, ev.after[in_used],
                                       _sw.estimate_quantization(yf))
    y_max, ph_max = _hm.fit_extremum(fold.phase, fold.y, fold.counts, 1.0, noise_bin)
    y_min, ph_min = _hm.fit_extremum(fold.phase, fold.y, fold.counts, -1.0, noise_bin)
    amplitude = 0.5 * (y_max - y_min)

    # time from a switch to the following extremum (from the folded waveform)
    frac_h = t_high / period
    ttp = []
    for p in (ph_max, ph_min):
        ttp.append(p / frac_h * t_high if p < frac_h else (p - frac_h) / (1 - frac_h) * t_low)
    time_to_peak = float(np.mean(ttp))

    # per-cycle amplitudes on bin-averaged cycles (for the spread)
    cyc_f = np.clip(np.searchsorted(starts, tf, side="right") - 1 - first, 0, used - 1)
    amps_c = _cycle_amplitudes(cyc_f[valid], phase[valid], yf[valid], used,
                               _n_bins(n_valid // used, 1, a0, sigma, 8))
    amplitude_std = float(np.std(amps_c, ddof=1)) if used > 1 else 0.0
    cycle_amps = np.concatenate([amp1[:first] * 0 + _NAN, amps_c])

    # effective switching levels -> hysteresis
    used_ev = _sw.Events(ev.times[in_used], ev.direction[in_used], ev.after[in_used],
                         ev.raw_times, ev.raw_direction, bursts, ev.levels, ev.reverse)
    if hysteresis is not None:
        eps = hysteresis
    elif u is not None:
        clean = sigma <= 1e-6 * max(amplitude, 1e-300) and bursts == 0
        if clean and all(math.isfinite(v) for v in ev.levels):
            upper, lower = ev.levels  # noise-free: y at the switches is the level itself
        else:
            upper, lower = _sw.switching_levels(t, y, used_ev, 0.01 * min(t_high, t_low))
        eps = 0.5 * (upper - lower)
        eps = eps if eps > 1e-6 * amplitude else 0.0
    else:
        eps = 0.0
        notes.append("no `u`: switching instants are the crossings of the centre level of `y`;"
                     " the hysteresis is taken as 0 (pass `hysteresis=` if known).")
    y_mean = float(yc[0].real)
    u_mean = float(uc[0].real) if np.isfinite(uc[0]) else _NAN

    if bursts:
        notes.append(f"{bursts} chattering switch bursts (noise near the switching level) "
                     "were merged into single switches; a relay hysteresis of 2-3 noise std "
                     "avoids chatter.")
    per_period = n_valid / used
    if per_period < 50:
        notes.append(f"only {per_period:.0f} samples per period: the amplitude and half periods read "
                     "off the samples are coarse (the closed-form methods inherit it; the harmonic and "
                     "fit methods are exact at any sampling).")
    if used < 5:
        gain_pct = 100.0 * (1.0 - math.sqrt(used / (used + 1.0)))
        notes.append(f"only {used} settled cycle{'s' if used > 1 else ''} used: one more would cut "
                     f"the noise part of every uncertainty by {gain_pct:.0f} %; record longer if you can.")
    if eps_ratio_note(eps, amplitude):
        notes.append(eps_ratio_note(eps, amplitude))
    loud = []
    if noise_std > NOISY_FRACTION * amplitude:
        text = (f"the noise std ({noise_std:.3g}) is {100 * noise_std / amplitude:.0f} % of the "
                "oscillation amplitude; the measurement is degraded (increase the relay "
                "height or filter the sensor).")
        notes.append(text)
        loud.append(text)
    scalars = (period, amplitude, y_mean)
    if not all(math.isfinite(v) for v in scalars) or not period > 0 or not amplitude > 0:
        raise LimitCycleNotFoundError(
            f"the record does not hold a measurable oscillation (period {period!r}, amplitude "
            f"{amplitude!r}); check the data scaling and the relay switching."
        )
    lc = LimitCycle(
        period=period, period_std=period_std, half_period_high=t_high, half_period_low=t_low,
        amplitude=amplitude, amplitude_std=amplitude_std,
        amplitude_fourier=float(abs(yc[1])), y_max=y_max, y_min=y_min, y_mean=y_mean,
        u_high=float(u_high), u_low=float(u_low), u_mean=u_mean,
        relay_amplitude=float(0.5 * (u_high - u_low)), relay_bias=float(0.5 * (u_high + u_low)),
        hysteresis=float(eps), cycles_used=used, cycles_total=n_total, settled_at=s0,
        noise_std=noise_std, time_to_peak=time_to_peak, harmonics=tuple(harmonics),
        waveform=FoldedWaveform(phase=fold.phase, y=fold.y, u=fold.u, y_std=fold.y_std),
        switch_times=ev.times.copy(), cycle_starts=starts[first:].copy(), dt=dt,
        switching=switching, reverse=bool(ev.reverse),
        switches=None if u is None else RelaySwitches(ev.raw_times.copy(), ev.raw_index.copy(),
                                                      ev.raw_direction.copy()),
        warnings=tuple(notes), cycle_periods=periods, cycle_amplitudes=cycle_amps,
        t=t, y=y, u=u,
    )
    return lc, loud
