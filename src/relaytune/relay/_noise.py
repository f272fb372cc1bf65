"""Measurement noise of an experiment, drawn in one piece or window by window (same numbers).

White noise is ``std * N(0, 1)``; coloured noise the stationary first-order (AR(1))
process of correlation time ``tau`` sampled at ``dt``, started from its stationary
law. A numpy Generator draws the same normal variates whether asked for them at
once or in pieces, and the AR(1) filter carries its state between pieces, so a
streamed experiment gets exactly the noise of the experiment held in memory.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["NoiseSource"]


class NoiseSource:
    """Sequential measurement noise: ``take(n)`` returns the next `n` samples.

    Parameters
    ----------
    rng : numpy.random.Generator
        The experiment's generator (consumed sequentially).
    std : float
        Standard deviation (output units), > 0.
    tau : float
        Correlation time in seconds; 0 for white noise.
    dt : float
        Sample interval in seconds.

    Examples
    --------
    >>> import numpy as np
    >>> whole = NoiseSource(np.random.default_rng(1), 0.1, 0.5, 0.01).take(1000)
    >>> src = NoiseSource(np.random.default_rng(1), 0.1, 0.5, 0.01)
    >>> bool(np.array_equal(whole, np.concatenate([src.take(300), src.take(700)])))
    True
    """

    __slots__ = ("_a", "_first", "_rng", "_std", "_zi")

    def __init__(self, rng: np.random.Generator, std: float, tau: float, dt: float) -> None:
        self._rng = rng
        self._std = std
        self._a = math.exp(-dt / tau) if tau > 0.0 else None
        self._first = True
        self._zi = np.zeros(1)

    def take(self, n: int) -> NDArray[np.float64]:
        """The next `n` noise samples (a fresh C-contiguous array)."""
        w = self._rng.standard_normal(n)
        if self._a is not None:
            from scipy.signal import lfilter

            a = self._a
            if self._first and n:
                # stationary AR(1) with the requested std: start from the stationary law
                w[0] = w[0] / math.sqrt(1.0 - a * a)
            w, self._zi = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], w, zi=self._zi)
        if n:
            self._first = False
        return np.ascontiguousarray(w * self._std)
