"""Whole-period Fourier coefficients and synchronous (folded) averaging of a limit cycle.

Private helpers of :func:`relaytune.signals.measure_limit_cycle`; vectorised over
samples, trusting their inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Fold", "fold_bins", "fold_phase", "fourier_piecewise", "fourier_samples", "span"]


def span(t: NDArray[np.float64], x: NDArray[np.float64], t0: float, t1: float
         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Samples of `x` on ``[t0, t1]`` with linearly interpolated end points added."""
    i0 = int(np.searchsorted(t, t0, side="right"))
    i1 = int(np.searchsorted(t, t1, side="left"))
    tt = np.concatenate([[t0], t[i0:i1], [t1]])
    xx = np.concatenate([[np.interp(t0, t, x)], x[i0:i1], [np.interp(t1, t, x)]])
    return tt, xx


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
    term = xx.astype(np.complex128)
    for k in range(1, orders + 1):
        term = term * base
        out[k] = 2.0 * np.dot(w, term) / length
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
