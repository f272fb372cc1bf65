"""The white-noise level of a limit-cycle record: the least of three difference estimates.

Private helper of :func:`relaytune.signals.measure_limit_cycle`; vectorised over
samples, trusting its inputs.

Each estimate is a normalised difference of samples whose signal nearly cancels, so it
reads the noise plus a leakage of the signal that only adds: the curvature of `y`
over three samples, the change of the cycle between neighbouring phases, or the change
of the difference of two half cycles over three samples. Each leakage vanishes in a
different regime, and the smallest estimate is the one with the least (see
:func:`cycle_noise_std`). None interpolates a folded waveform: at 12-40 samples per
period the residual about an interpolated fold held the fold's own interpolation error
(bin centres taken for the samples' phases), up to 70x the noise.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["cycle_noise_std"]

#: the upper quartile of |z| for unit Gaussian z
_Q75_TO_STD = 1.1503493803760079
#: differences used per estimate at most (a long record is subsampled)
_MAX_TERMS = 200_000


def _trimmed_rms(z: NDArray[np.float64]) -> float:
    """RMS of `z` (unit-variance noise terms) within 4 robust std of zero; inf if empty.

    The few terms that straddle a kink, a chatter burst or a half cycle of another
    shape are left out; the rms of the rest does not step with the ADC's lattice as a
    median of quantised terms does. The robust std is from the upper quartile of ``|z|``,
    not the median: noise below the ADC step makes more than half the terms exactly 0.
    For Gaussian terms the cut costs 0.1 %.
    """
    if z.size == 0:
        return math.inf
    cut = 4.0 * float(np.quantile(np.abs(z), 0.75)) / _Q75_TO_STD
    kept = z[np.abs(z) <= cut]
    return float(np.sqrt(np.mean(kept * kept))) if kept.size else 0.0


def _along_time(y: NDArray[np.float64]) -> float:
    """Second differences of consecutive samples: exact for a signal straight over 3 samples."""
    d2 = np.diff(y, 2)
    return _trimmed_rms(d2[:: max(d2.size // _MAX_TERMS, 1)] / math.sqrt(6.0))


def _along_phase(phase: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Samples of all cycles sorted by phase, each against the line through its two neighbours.

    The pseudo-residuals of Gasser, Sargent and Engel (Biometrika 73, 1986), with the
    neighbours' own phases (no bins): exact for a cycle that repeats and is straight
    between phase neighbours, which all the cycles together place densely (an analog
    relay). Neighbours at the same phase (a grid-locked cycle) weigh half each.
    """
    step = max(phase.size // _MAX_TERMS, 1)
    order = np.argsort(phase[::step], kind="stable")
    x, v = phase[::step][order], y[::step][order]
    if x.size < 3:
        return math.inf
    span = x[2:] - x[:-2]
    w = np.where(span > 0, (x[2:] - x[1:-1]) / np.where(span > 0, span, 1.0), 0.5)
    e = w * v[:-2] + (1.0 - w) * v[2:] - v[1:-1]
    return _trimmed_rms(e / np.sqrt(w * w + (1.0 - w) ** 2 + 1.0))


def _along_lag(y: NDArray[np.float64], first: NDArray[np.intp], end: int) -> float:
    """Two half cycles of one direction, sample by sample after their switches, differenced twice.

    ``first`` are the first samples after the switches of the used cycles, in order
    (the directions alternate), ``end`` the sample ending the last half. A relay decided
    at the samples switches on the grid, so the k-th sample after a switch has the same
    delay in every half cycle; two half cycles may still differ (their switches one sample
    apart a cycle or two before), but by a sum of decaying modes that is straight over
    three samples, while the kink at the delayed switch cancels. Second differences along
    the lag of ``y[a + k] - y[b + k]`` carry ``12 sigma^2``.
    """
    ends = np.append(first[1:], end)
    length = ends - first
    a, b = first[:-2], first[2:]
    n = np.minimum(length[:-2], length[2:])
    keep = n >= 3
    a, b, n = a[keep], b[keep], n[keep]
    if n.size == 0:
        return math.inf
    step = max(int(n.sum()) // _MAX_TERMS, 1)
    a, b, n = a[::step], b[::step], n[::step]
    start = np.cumsum(n) - n
    k = np.arange(int(n.sum())) - np.repeat(start, n)
    d = y[np.repeat(a, n) + k] - y[np.repeat(b, n) + k]
    inner = (k <= np.repeat(n, n) - 3)[:-2]  # k, k+1, k+2 in the same pair
    e = (d[:-2] - 2.0 * d[1:-1] + d[2:])[inner]
    return _trimmed_rms(e / math.sqrt(12.0))


def cycle_noise_std(y: NDArray[np.float64], i0: int, i1: int, phase: NDArray[np.float64],
                    valid: NDArray[np.bool_], first: NDArray[np.intp], lsb: float) -> float:
    """White-noise std per sample of `y` over the used cycles ``y[i0:i1]``.

    Parameters
    ----------
    y : ndarray
        The whole record.
    i0, i1 : int
        The samples of the used cycles.
    phase, valid : ndarray
        Cycle phase of each sample of ``y[i0:i1]``, and which samples it is valid for.
    first : ndarray of int
        First sample after each switch within the used cycles, in order.
    lsb : float
        The ADC step (0 if `y` is not quantised).

    Notes
    -----
    Measured on heater relay tests with known white noise and ADC steps (FOPDT and
    SOPDT, 12-100 samples per period, 8-12 bits, 10 seeds; ``tests/signals/test_noise.py``
    holds one seed of each): along the time axis the signal's curvature leaks in below
    about 40 samples per period (up to 50x the noise); along the phase the cycle-to-cycle
    change does when the cycles are not copies (a relay decided at the samples, up to 9x;
    an analog relay under noise, 1.2-1.6x); along the lag the analog relay's sub-sample
    switch offsets do (up to 4x). Each only adds to the noise, so the smallest is the
    closest. For a relay decided at the samples (a firmware log) it read 0.84-1.13x the
    truth in every case, grid-locked or not, and 0.94-1.06x at 100 samples per period;
    for an analog relay 0.9-1.3x from 19 samples per period (1.5x on noise-free quantised
    records, where the instants located between samples blur the phase by about an ADC
    step), up to 1.7x at 12. Rounding to the ADC step is noise of ``lsb/sqrt(12)`` that
    a cycle repeating on the grid cancels exactly (every difference is 0), hence the
    floor.
    """
    span = y[i0:i1]
    best = min(_along_time(span), _along_phase(phase[valid], span[valid]),
               _along_lag(y, first, i1))
    best = best if math.isfinite(best) else 0.0
    return max(best, lsb / math.sqrt(12.0))
