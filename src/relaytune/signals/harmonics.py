"""Whole-period Fourier coefficients and synchronous (folded) averaging of a limit cycle.

Private helpers of :func:`relaytune.signals.measure_limit_cycle`; vectorised over
samples, trusting their inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

_FIT_ROWS = 400

__all__ = ["Fold", "fit_extremum", "fold_bins", "fold_phase", "fourier_piecewise", "fourier_samples",
           "interp_periodic", "register_events", "span"]


def span(t: NDArray[np.float64], x: NDArray[np.float64], t0: float, t1: float
         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Samples of `x` on ``[t0, t1]`` with linearly interpolated end points added."""
    i0 = int(np.searchsorted(t, t0, side="right"))
    i1 = int(np.searchsorted(t, t1, side="left"))
    tt = np.concatenate([[t0], t[i0:i1], [t1]])
    xx = np.concatenate([[np.interp(t0, t, x)], x[i0:i1], [np.interp(t1, t, x)]])
    return tt, xx


def interp_periodic(phase: NDArray[np.float64], table: NDArray[np.float64]) -> NDArray[np.float64]:
    """Linear interpolation of `table` (values at bin centres ``(i + 0.5)/M``), periodic in phase.

    Equivalent to ``np.interp(phase, centres, table, period=1)`` on the uniform
    grid, without its per-call sort: index arithmetic only.
    """
    m = table.size
    x = phase * m - 0.5
    i = np.floor(x)
    f = x - i
    i0 = i.astype(np.intp) % m
    return table[i0] * (1.0 - f) + table[(i0 + 1) % m] * f


def fourier_samples(tt: NDArray[np.float64], xx: NDArray[np.float64], omega: float,
                    orders: int) -> NDArray[np.complex128]:
    """One-sided Fourier coefficients ``c_k = (2/T) ∫ x e^{-j k w (t - t0)} dt``, k = 0..orders.

    Trapezoid rule on the samples (``c_0`` is twice the mean, so it is
    returned halved: ``c_0`` = the mean). With this scaling ``|c_1|`` is the
    amplitude of the fundamental sinusoid.
    """
    length = tt[-1] - tt[0]
    tau = tt - tt[0]
    base = np.exp(-1j * omega * tau)
    w = np.empty_like(tau)
    h = np.diff(tau)
    w[0], w[-1] = 0.5 * h[0], 0.5 * h[-1]
    w[1:-1] = 0.5 * (h[:-1] + h[1:])
    out = np.empty(orders + 1, dtype=np.complex128)
    out[0] = np.dot(w, xx) / length
    # harmonics of the deviation from the mean: the quadrature of a constant times e^{-jkwt}
    # is not exactly zero, and a large operating level would leak into every harmonic
    term = (w * (xx - out[0].real)).astype(np.complex128)
    for k in range(1, orders + 1):
        term *= base
        out[k] = 2.0 * term.sum() / length
    return out


def fourier_piecewise(edges: NDArray[np.float64], values: NDArray[np.float64], omega: float,
                      orders: int) -> NDArray[np.complex128]:
    """The coefficients of :func:`fourier_samples` for a piecewise-constant signal, exactly.

    ``values[i]`` holds on ``[edges[i], edges[i+1])``; integrated in closed form,
    so the relay's square wave adds no quadrature error at sub-sample switches.
    """
    length = edges[-1] - edges[0]
    tau = edges - edges[0]
    out = np.empty(orders + 1, dtype=np.complex128)
    out[0] = np.dot(values, np.diff(tau)) / length
    for k in range(1, orders + 1):
        e = np.exp(-1j * k * omega * tau)
        out[k] = 2.0 * np.dot(values, e[:-1] - e[1:]) / (1j * k * omega) / length
    return out


def fold_phase(
    t: NDArray[np.float64], ev_times: NDArray[np.float64], ev_dir: NDArray[np.int8],
    t_high: float, t_low: float,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Cycle phase in [0, 1) of each sample, aligned on the time since the last switch.

    Phase 0 is the switch of ``u`` to high; the high half covers
    ``[0, t_high/P)``. Within each half the phase is proportional to the time
    since that half's switch (not to the fraction of that half's own length),
    so an extremum that follows a switch by a fixed delay (the dead time of a
    FOPDT plant) lands on the same phase in every cycle even when noise jitters
    the switching instants; jittered switches would otherwise smear the peak of
    the average. Samples later than the mean half length are marked invalid.
    """
    j = np.searchsorted(ev_times, t, side="right") - 1
    valid = j >= 0
    jj = np.maximum(j, 0)
    tau = t - ev_times[jj]
    high = ev_dir[jj] > 0
    period = t_high + t_low
    frac_h = t_high / period
    ph = np.where(high, tau / t_high * frac_h, frac_h + tau / t_low * (1.0 - frac_h))
    valid &= np.where(high, tau < t_high, tau < t_low)
    return np.clip(ph, 0.0, np.nextafter(1.0, 0.0)), valid


@dataclass(frozen=True, slots=True)
class Fold:
    """Bin means of the folded waveform (NaN-free: empty bins interpolated)."""

    phase: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    y_std: NDArray[np.float64]
    counts: NDArray[np.int64]


def fold_bins(phase: NDArray[np.float64], y: NDArray[np.float64], u: NDArray[np.float64] | None,
              n_bins: int) -> Fold:
    """Synchronous average: mean (and std) of `y` (and `u`) in `n_bins` phase bins."""
    b = np.minimum((phase * n_bins).astype(np.intp), n_bins - 1)
    counts = np.bincount(b, minlength=n_bins)
    centres = (np.arange(n_bins) + 0.5) / n_bins
    have = counts > 0
    safe = np.maximum(counts, 1)

    def mean_of(x: NDArray[np.float64]) -> NDArray[np.float64]:
        m = np.bincount(b, weights=x, minlength=n_bins) / safe
        if not have.all():
            m = np.interp(centres, centres[have], m[have], period=1.0)
        return m

    ym = mean_of(y)
    resid = y - ym[b]
    var = np.bincount(b, weights=resid * resid, minlength=n_bins) / np.maximum(counts - 1, 1)
    ys = np.sqrt(var)
    if not have.all():
        ys = np.interp(centres, centres[have], ys[have], period=1.0)
    um = mean_of(u) if u is not None else np.full(n_bins, np.nan)
    return Fold(phase=centres, y=ym, u=um, y_std=ys, counts=counts)


def fit_extremum(phase: NDArray[np.float64], yb: NDArray[np.float64], counts: NDArray[np.int64],
                 sign: float, noise_bin: float) -> tuple[float, float]:
    """Extreme value and its phase of a folded waveform, by a local hinge-quadratic fit.

    The raw max of noisy bins is biased upwards (most on a flat top, where many
    bins compete). Around the extremum the bin means are fitted by least squares
    with ``c + s_l m + s_r p + q_l m² + q_r p²`` (``m = min(x - x0, 0)``,
    ``p = max(x - x0, 0)``), the breakpoint ``x0`` found by a grid search: this
    represents a corner (the FOPDT peak, a kink at the delayed switch), a flat
    top and a smooth peak alike. The window holds the bins within a drop of
    ``max(2 %, 10 noise_bin / range)`` of the range below the extremum, so that
    it is narrow on clean data (tiny model error) and wide under noise.

    The location is the breakpoint where the fit has a clear kink (a corner),
    else the fitted maximum.

    Returns ``(value, phase)``; ``sign`` = +1 for the maximum, -1 for the minimum.
    """
    n = yb.size
    z = sign * yb
    k = max(n // 100, 1)
    if k > 1:  # locate on a lightly smoothed copy (circular moving average)
        zs = np.convolve(np.concatenate([z[-k:], z, z[:k]]), np.ones(k) / k, mode="same")[k:-k]
    else:
        zs = z
    i_pk = int(np.argmax(zs))
    rng = float(zs.max() - zs.min())
    if not rng > 0 or n < 12:
        return float(sign * z[i_pk]), float(phase[i_pk])
    drop = max(0.02, min(0.15, 10.0 * noise_bin / rng)) * rng
    below = zs < zs[i_pk] - drop
    # walk out from the peak (circularly) to the first bins below the level
    order = (i_pk + np.arange(1, n // 2)) % n
    right = int(np.argmax(below[order])) if below[order].any() else n // 4
    order_l = (i_pk - np.arange(1, n // 2)) % n
    left = int(np.argmax(below[order_l])) if below[order_l].any() else n // 4
    right, left = max(right, 6), max(left, 6)
    value, at, x0, kink = _hinge_fit(z, counts, i_pk, left, right, rng, noise_bin, float(zs[i_pk]))
    # the location from a window at most 3:1 lopsided: on a flat top that ends in a steep
    # drop it spans the corner at the plateau's end, not the plateau's soft start (the
    # value keeps the wide window: more bins average more noise)
    cap_r, cap_l = min(right, 3 * left), min(left, 3 * right)
    if (cap_r, cap_l) != (right, left):
        v_cap, at, x0, kink = _hinge_fit(z, counts, i_pk, cap_l, cap_r, rng, noise_bin, value)
        left, right = cap_l, cap_r
        if 10.0 * noise_bin < 0.02 * rng:  # noise negligible: the tighter model wins
            value = v_cap
    # an extremum between bins exceeds the highest bin by less than the drop over two bins on
    # either side (a corner: by at most the gentler slope times a bin; a smooth peak: by a
    # quarter of its curvature's drop over one). A quadratic through an exponential's approach
    # to a plateau overshot that by 0.4 % of the amplitude at T1/D = 0.2, which the exact FOPDT
    # relation turned into -8 % in T1. Bins that hold samples only: a cycle locked to the
    # sample grid leaves the others empty
    filled = np.flatnonzero(counts > 0)
    if filled.size >= 5:
        j = int(np.argmax(z[filled]))
        top = float(z[filled[j]])
        drop = min(top - z[filled[j - 2]], top - z[filled[(j + 2) % filled.size]])
        value = min(value, top + max(float(drop), 0.0) + 3.0 * noise_bin)
    if noise_bin <= 1e-7 * rng:  # clean: the finest bins locate the extremum best
        return float(sign * value), float(phase[int(np.argmax(z))])
    # a corner (the kink explains far more than the noise across the window) sits at the
    # breakpoint: the location of a max on a noisy flat top would wander over the plateau
    if kink * min(left, right) > 10.0 * noise_bin:
        at = x0
    ph = (phase[i_pk] + at / n) % 1.0
    return float(sign * value), float(ph)


def _hinge_fit(z: NDArray[np.float64], counts: NDArray[np.int64], i_pk: int, left: int,
               right: int, rng: float, noise_bin: float, start_val: float
               ) -> tuple[float, float, float, float]:
    """Hinge-quadratic fit on bins ``i_pk - left .. i_pk + right`` (circular).

    Returns the fitted maximum, its (latest near-maximal) offset in bins, the
    breakpoint offset and the kink (left minus right slope at the breakpoint).
    """
    n = z.size
    off = np.arange(-left, right + 1)
    idx = (i_pk + off) % n
    x, zw, cw = off.astype(float), z[idx], np.maximum(counts[idx], 1).astype(float)
    if x.size > _FIT_ROWS:  # merge neighbouring bins (count-weighted) to bound the cost
        g = np.arange(x.size) * _FIT_ROWS // x.size
        wsum = np.bincount(g, weights=cw)
        x = np.bincount(g, weights=cw * x) / wsum
        zw = np.bincount(g, weights=cw * zw) / wsum
        cw = wsum
    w = np.sqrt(cw)
    lo_x, hi_x = -left / 2.0, right / 2.0
    best_x0, best_val, best_at, kink = 0.0, start_val, 0.0, 0.0
    for _ in range(3):  # grid search for the breakpoint, refined twice around the best
        x0 = np.linspace(lo_x, hi_x, 25)
        m = np.minimum(x[None, :] - x0[:, None], 0.0)
        p = np.maximum(x[None, :] - x0[:, None], 0.0)
        a = np.stack([np.ones_like(m), m, p, m * m, p * p], axis=2) * w[None, :, None]
        ata = np.einsum("crk,crl->ckl", a, a) + 1e-12 * np.eye(5)
        atb = np.einsum("crk,r->ck", a, zw * w)
        coef = np.linalg.solve(ata, atb[..., None])[..., 0]
        resid = zw[None, :] * w[None, :] - np.einsum("crk,ck->cr", a, coef)
        c = int(np.argmin(np.einsum("cr,cr->c", resid, resid)))
        fine = np.linspace(x[0], x[-1], 8 * x.size)
        mf, pf = np.minimum(fine - x0[c], 0.0), np.maximum(fine - x0[c], 0.0)
        k5 = coef[c]
        val = k5[0] + k5[1] * mf + k5[2] * pf + k5[3] * mf * mf + k5[4] * pf * pf
        # on a flat top the latest point within a hair of the maximum: the corner where
        # the delayed switch ends the plateau (a smooth peak is unaffected)
        near = val >= val.max() - (1e-4 * rng + 0.1 * noise_bin)
        jv = int(np.flatnonzero(near)[-1])
        best_x0, best_val, best_at = float(x0[c]), float(val.max()), float(fine[jv])
        kink = float(k5[1] - k5[2])  # slope left of x0 minus slope right of it, per bin
        half = (hi_x - lo_x) / 24.0
        lo_x, hi_x = best_x0 - half, best_x0 + half
    return best_val, best_at, best_x0, kink


def register_events(
    t: NDArray[np.float64], y: NDArray[np.float64], ev_times: NDArray[np.float64],
    ev_dir: NDArray[np.int8], t_high: float, t_low: float, template: NDArray[np.float64],
    n_grid: int = 25,
) -> NDArray[np.float64]:
    """Shift each switching event so its half cycle best matches the folded `template`.

    Without ``u`` the switching instants are estimated from level crossings of
    the noisy ``y``, but the real relay switched at the noise's first passage:
    the waveform that follows (its extremum a dead time later) is displaced
    from the estimate by that jitter, which smears the folded average. A
    least-squares time shift of each half cycle against the template (grid
    search plus a parabola through the best three) undoes it. The mean shift
    of each direction is removed, so the timing convention is unchanged.
    """
    width = 0.1 * min(t_high, t_low)
    stride = max(t.size // 60000, 1)  # the shift of a half cycle needs far fewer samples
    t, y = t[::stride], y[::stride]
    j = np.searchsorted(ev_times, t, side="right") - 1
    keep = (j >= 0) & (j < ev_times.size)
    t, y, j = t[keep], y[keep], j[keep]
    high = ev_dir[j] > 0
    length = np.where(high, t_high, t_low)
    tau0 = t - ev_times[j]
    core = (tau0 >= width) & (tau0 < length - width)
    t, y, j, high, tau0 = t[core], y[core], j[core], high[core], tau0[core]
    if t.size == 0:
        return ev_times
    frac_h = t_high / (t_high + t_low)
    scale = np.where(high, frac_h / t_high, (1.0 - frac_h) / t_low)
    offset = np.where(high, 0.0, frac_h)
    shifts = np.linspace(-width, width, n_grid)
    sse = np.empty((n_grid, ev_times.size))
    for g, d in enumerate(shifts):
        ph = offset + (tau0 - d) * scale
        r = y - interp_periodic(ph, template)
        sse[g] = np.bincount(j, weights=r * r, minlength=ev_times.size)
    best = np.argmin(sse, axis=0)
    inner = np.clip(best, 1, n_grid - 2)
    cols = np.arange(ev_times.size)
    s_m, s_0, s_p = sse[inner - 1, cols], sse[inner, cols], sse[inner + 1, cols]
    curv = s_m - 2.0 * s_0 + s_p
    step = shifts[1] - shifts[0]
    frac = np.where(curv > 0, 0.5 * (s_m - s_p) / np.where(curv > 0, curv, 1.0), 0.0)
    delta = shifts[inner] + np.clip(frac, -1.0, 1.0) * step
    has = np.bincount(j, minlength=ev_times.size) > 0
    delta = np.where(has, delta, 0.0)
    for d in (-1, 1):
        sel = has & (ev_dir == d)
        if sel.any():
            delta[sel] -= delta[sel].mean()
    return ev_times + np.where(has, delta, 0.0)
