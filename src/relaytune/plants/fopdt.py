"""First-order plus dead time plants, stable and unstable."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from relaytune.plants import _common as c
from relaytune.plants.base import Plant

__all__ = ["FOPDT", "UnstableFOPDT"]


@dataclass(frozen=True, slots=True)
class FOPDT(Plant):
    """First-order plus dead time ``K e^{-D s} / (T1 s + 1)``.

    Parameters
    ----------
    gain : float
        Static gain ``K`` (output units per input unit); non-zero.
    time_constant : float
        Lag ``T1`` in seconds; > 0.
    dead_time : float
        Dead time ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import FOPDT
    >>> FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0).spec
    'fopdt:K=1,T1=10,D=1'
    """

    gain: float = 1.0
    time_constant: float = 1.0
    dead_time: float = 0.0
    kind: ClassVar[str] = "fopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain / (self.time_constant * s + 1.0)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), np.array([self.time_constant, 1.0])

    def _realization(self) -> c.Realization:
        return c.series_lags(self.gain, [self.time_constant])

    def _time_constants(self) -> tuple[float, ...]:
        return (self.time_constant,)

    def _spec_items(self) -> list[tuple[str, str]]:
        return [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant)), ("D", c.fmt(self.dead_time))]


@dataclass(frozen=True, slots=True)
class UnstableFOPDT(Plant):
    """Unstable first-order plus dead time ``K e^{-D s} / (T1 s - 1)``.

    An ideal relay sustains a limit cycle around it only while ``D/T1 < ln 2``.

    Parameters
    ----------
    gain : float
        Gain ``K``; non-zero.
    time_constant : float
        ``T1`` in seconds; > 0 (the pole is at ``+1/T1``).
    dead_time : float
        Dead time ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import UnstableFOPDT
    >>> UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=1.0).stable
    False
    """

    gain: float = 1.0
    time_constant: float = 1.0
    dead_time: float = 0.0
    kind: ClassVar[str] = "ufopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain / (self.time_constant * s - 1.0)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), np.array([self.time_constant, -1.0])

    def _realization(self) -> c.Realization:
        t = self.time_constant
        return np.array([[1.0 / t]]), np.array([self.gain / t]), np.array([1.0]), 0.0

    def _time_constants(self) -> tuple[float, ...]:
        return (self.time_constant,)

    def _spec_items(self) -> list[tuple[str, str]]:
        return [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant)), ("D", c.fmt(self.dead_time))]
