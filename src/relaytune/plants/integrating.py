"""Integrating plants: ``K e^{-D s}/s`` and ``K e^{-D s}/(s (T1 s + 1))``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from relaytune.plants import _common as c
from relaytune.plants.base import Plant

__all__ = ["IFOPDT", "IPDT"]


@dataclass(frozen=True, slots=True)
class IPDT(Plant):
    """Integrator plus dead time ``K e^{-D s} / s``.

    Parameters
    ----------
    gain : float
        Integrator gain ``K`` (output units per input unit per second); non-zero.
    dead_time : float
        ``D`` in seconds; > 0 for a relay limit cycle to exist.

    Examples
    --------
    >>> from relaytune.plants import IPDT
    >>> IPDT(gain=0.5, dead_time=1.0).spec
    'ipdt:K=0.5,D=1'
    """

    gain: float = 1.0
    dead_time: float = 0.0
    kind: ClassVar[str] = "ipdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain / s

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), np.array([1.0, 0.0])

    def _realization(self) -> c.Realization:
        return c.series_lags(self.gain, [], integrators=1)

    def _time_constants(self) -> tuple[float, ...]:
        return ()

    def _spec_items(self) -> list[tuple[str, str]]:
        return [("K", c.fmt(self.gain)), ("D", c.fmt(self.dead_time))]


@dataclass(frozen=True, slots=True)
class IFOPDT(Plant):
    """Integrator with a lag and dead time ``K e^{-D s} / (s (T1 s + 1))``.

    Parameters
    ----------
    gain : float
        Integrator gain ``K``; non-zero.
    time_constant : float
        ``T1`` in seconds; > 0.
    dead_time : float
        ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import IFOPDT
    >>> IFOPDT(gain=1.0, time_constant=2.0, dead_time=1.0).integrating
    True
    """

    gain: float = 1.0
    time_constant: float = 1.0
    dead_time: float = 0.0
    kind: ClassVar[str] = "ifopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain / (s * (self.time_constant * s + 1.0))

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), np.array([self.time_constant, 1.0, 0.0])

    def _realization(self) -> c.Realization:
        return c.series_lags(self.gain, [self.time_constant], integrators=1)

    def _time_constants(self) -> tuple[float, ...]:
        return (self.time_constant,)

    def _spec_items(self) -> list[tuple[str, str]]:
        return [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant)), ("D", c.fmt(self.dead_time))]
