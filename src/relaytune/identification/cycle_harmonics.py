"""Fourier coefficients of a recorded ``y`` and ``u`` over each period of the limit cycle.

The measurement the harmonic method (:mod:`.harmonic`) and the biased-relay gain
(:mod:`.gain`) start from: per period, ``int y e^{-j k w t} dt`` and the same of
``u`` (exactly from the switches for a two-level relay), and the means of both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import InvalidDataError

__all__ = ["CycleHarmonics", "cycle_harmonics"]


@dataclass(frozen=True)
class CycleHarmonics:
    """Fourier coefficients over individual periods.

    Attributes
    ----------
    ks : tuple of int
        Harmonic numbers.
    omega : ndarray, shape (n_cycles,)
        Fundamental angular frequency of each cycle (rad/s).
    Y, U : ndarray, shape (n_cycles, len(ks))
        ``int y e^{-j k w t} dt`` and the same of u over each period.
    y_mean, u_mean : ndarray, shape (n_cycles,)
        Means of y and u over each period (the k = 0 terms, divided by the period).
    """

    ks: tuple[int, ...]
    omega: NDArray[np.float64]
    Y: NDArray[np.complex128]
    U: NDArray[np.complex128]
    y_mean: NDArray[np.float64]
    u_mean: NDArray[np.float64]

    @property
    def n_cycles(self) -> int:
        """Number of periods."""
        return int(self.omega.size)

    def pooled(self) -> tuple[float, NDArray[np.complex128], NDArray[np.complex128]]:
        """Mean frequency and the coefficients summed over all cycles."""
        return float(self.omega.mean()), self.Y.sum(axis=0), self.U.sum(axis=0)


def _window(t: NDArray[np.float64], x: NDArray[np.float64], a: float, b: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    i0, i1 = np.searchsorted(t, [a, b])
    tt = np.concatenate([[a], t[i0:i1], [b]])
    xx = np.concatenate([[_at(t, x, a, i0)], x[i0:i1], [_at(t, x, b, i1)]])
    return tt, xx


def _at(t: NDArray[np.float64], x: NDArray[np.float64], when: float, i: int) -> float:
    """``x`` linearly interpolated at `when`, given ``i = searchsorted(t, when)``.

    The same value as ``np.interp(when, t, x)`` from the two neighbouring samples only
    (np.interp of a scalar still reads the whole record: O(N) per window end).
    """
    lo, hi = max(i - 1, 0), min(i + 1, t.size)
    return float(np.interp(when, t[lo:hi], x[lo:hi]))


def _square_wave(times: NDArray[np.float64], levels: NDArray[np.float64], initial: float, a: float, b: float, k: int, w: float) -> complex:
    """Exact ``int_a^b u e^{-j k w (t-a)} dt`` of a piecewise-constant signal (k = 0: plain integral)."""
    i0, i1 = np.searchsorted(times, [a, b])
    level0 = levels[i0 - 1] if i0 > 0 else initial
    edges = np.concatenate([[a], times[i0:i1], [b]])
    levs = np.concatenate([[level0], levels[i0:i1]])
    if k == 0:
        return complex(np.sum(levs * np.diff(edges)))
    e = np.exp(-1j * k * w * (edges - a))
    return complex(np.sum(levs * (e[:-1] - e[1:])) / (1j * k * w))


def cycle_harmonics(
    t: ArrayLike,
    y: ArrayLike,
    u: ArrayLike,
    cycle_starts: ArrayLike,
    ks: tuple[int, ...] = (1, 3, 5),
    *,
    switches: tuple[NDArray[np.float64], NDArray[np.float64], float] | None = None,
) -> CycleHarmonics:
    """Fourier coefficients of `y` and `u` over each period between `cycle_starts`.

    Each window is shifted by a quarter period from the cycle start (a relay
    switch), so that the window ends do not fall on a jump of `u`; for a
    periodic signal any one-period window gives the same harmonics.

    Parameters
    ----------
    t, y, u : array_like
        Sample times and signals (same length).
    cycle_starts : array_like
        Start times of consecutive periods (at least two values).
    ks : tuple of int
        Harmonic numbers to compute.
    switches : tuple, optional
        ``(times, level after each change, level before the first)`` of a
        two-level ``u`` (:func:`relaytune.identification.inputs.square_wave`); if
        given, the coefficients of ``u`` are integrated exactly from the switches.

    Returns
    -------
    CycleHarmonics

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.cycle_harmonics import cycle_harmonics
    >>> t = np.linspace(0, 10, 10001)
    >>> u = np.sin(2 * np.pi * t); y = 0.5 * np.sin(2 * np.pi * t - 1.0)
    >>> ch = cycle_harmonics(t, y, u, np.arange(0.0, 9.5, 1.0), ks=(1,))
    >>> g = ch.Y[:, 0] / ch.U[:, 0]
    >>> bool(np.allclose(g, 0.5 * np.exp(-1j), atol=1e-6))
    True
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    starts = np.asarray(cycle_starts, dtype=np.float64)
    if starts.size < 2:
        raise InvalidDataError(f"`cycle_starts` must hold at least two times; got {starts.size}.")
    lengths = np.diff(starts)
    if np.any(lengths <= 0):
        raise InvalidDataError("`cycle_starts` must be strictly increasing.")
    n, nk = lengths.size, len(ks)
    omega = 2.0 * np.pi / lengths
    Y = np.empty((n, nk), dtype=np.complex128)
    U = np.empty((n, nk), dtype=np.complex128)
    ym = np.empty(n)
    um = np.empty(n)
    for i in range(n):
        a = starts[i] + 0.25 * lengths[i]
        b = a + lengths[i]
        if b > t[-1]:
            a, b = starts[i], starts[i + 1]
        ty, yy = _window(t, y, a, b)
        _, uu = _window(t, u, a, b)
        ym[i] = np.trapezoid(yy, ty) / lengths[i]
        yy = yy - ym[i]  # a large operating level must not leak into the harmonics
        if switches is None:
            um[i] = np.trapezoid(uu, ty) / lengths[i]
        else:
            um[i] = _square_wave(*switches, a, b, 0, omega[i]).real / lengths[i]
        for j, k in enumerate(ks):
            e = np.exp(-1j * k * omega[i] * (ty - a))
            Y[i, j] = np.trapezoid(yy * e, ty)
            U[i, j] = (np.trapezoid(uu * e, ty) if switches is None
                       else _square_wave(*switches, a, b, k, omega[i]))
    return CycleHarmonics(ks=tuple(int(k) for k in ks), omega=omega, Y=Y, U=U, y_mean=ym, u_mean=um)
