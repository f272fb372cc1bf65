"""Second-order plus dead time plants (real, complex poles, with a zero) and the reference's general
lag/zero model (eq. 3.7)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import as_float, check_int
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import _common as c
from relaytune.plants.base import Plant

__all__ = ["SOPDT", "HigherOrderPDT", "UnderdampedSOPDT", "ZeroSOPDT"]


@dataclass(frozen=True, slots=True)
class SOPDT(Plant):
    """Second-order plus dead time ``K e^{-D s} / ((T1 s + 1)(T2 s + 1))``.

    With ``time_constant2=None`` the poles coincide: ``K e^{-D s}/(T1 s + 1)^2``,
    the reference document's model (eq. 3.14).

    Parameters
    ----------
    gain : float
        Static gain ``K``; non-zero.
    time_constant : float
        ``T1`` in seconds; > 0.
    dead_time : float
        ``D`` in seconds; >= 0.
    time_constant2 : float or None
        ``T2`` in seconds (> 0), or None for a double pole at ``-1/T1``.

    Examples
    --------
    >>> from relaytune.plants import SOPDT
    >>> SOPDT(gain=2.0, time_constant=3.0, dead_time=0.5).spec
    'sopdt:K=2,T1=3,D=0.5'
    >>> SOPDT(gain=1.0, time_constant=2.0, dead_time=0.3, time_constant2=0.5).spec
    'sopdt:K=1,T1=2,T2=0.5,D=0.3'
    """

    gain: float = 1.0
    time_constant: float = 1.0
    dead_time: float = 0.0
    time_constant2: float | None = None
    kind: ClassVar[str] = "sopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))
        if self.time_constant2 is not None:
            object.__setattr__(
                self, "time_constant2", c.time_constant("time_constant2", self.time_constant2)
            )

    @property
    def double_pole(self) -> bool:
        """True for the repeated-pole model ``(T1 s + 1)^2``."""
        return self.time_constant2 is None

    @property
    def lags(self) -> tuple[float, float]:
        """The two time constants in seconds."""
        t2 = self.time_constant if self.time_constant2 is None else self.time_constant2
        return (self.time_constant, t2)

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain * c.lag_product(s, self.lags)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), c.lag_polynomial(self.lags)

    def _realization(self) -> c.Realization:
        return c.series_lags(self.gain, self.lags)

    def _time_constants(self) -> tuple[float, ...]:
        return self.lags

    def _spec_items(self) -> list[tuple[str, str]]:
        items = [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant))]
        if self.time_constant2 is not None:
            items.append(("T2", c.fmt(self.time_constant2)))
        return [*items, ("D", c.fmt(self.dead_time))]


@dataclass(frozen=True, slots=True)
class HigherOrderPDT(Plant):
    """The reference's general model (eq. 3.7): ``K (-T0 s + 1) e^{-D s} / (T1 s + 1)^p``.

    Parameters
    ----------
    gain : float
        Static gain ``K``; non-zero.
    time_constant : float
        ``T1`` in seconds; > 0.
    order : int
        Pole multiplicity ``p`` >= 1.
    zero_time : float
        ``T0`` in seconds. ``T0 > 0`` is a right-half-plane (non-minimum-phase)
        zero, ``T0 < 0`` a left-half-plane one, 0 none.
    dead_time : float
        ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import HigherOrderPDT
    >>> HigherOrderPDT(gain=1.0, time_constant=1.0, order=3, zero_time=0.5, dead_time=0.2).spec
    'hopdt:K=1,T1=1,n=3,T0=0.5,D=0.2'
    """

    gain: float = 1.0
    time_constant: float = 1.0
    order: int = 1
    zero_time: float = 0.0
    dead_time: float = 0.0
    kind: ClassVar[str] = "hopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "order", check_int("order", self.order, minimum=1))
        object.__setattr__(self, "zero_time", as_float("zero_time", self.zero_time, unit="seconds"))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))
        if self.order > 40:
            raise InvalidParameterError(f"`order` must be <= 40; got {self.order}.")

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        lag = 1.0 / (self.time_constant * s + 1.0)
        return self.gain * (1.0 - self.zero_time * s) * lag**self.order

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        num = np.array([-self.gain * self.zero_time, self.gain]) if self.zero_time else np.array([self.gain])
        return num, c.lag_polynomial([self.time_constant] * self.order)

    def _realization(self) -> c.Realization:
        A, B, C, _ = c.series_lags(self.gain, [self.time_constant] * self.order)
        if self.zero_time:
            # y = x_p - T0 x_p' with x_p' = (x_{p-1} - x_p)/T1 (x_0 = K u for p = 1)
            t0, t1 = self.zero_time, self.time_constant
            C = C.copy()
            C[-1] = 1.0 + t0 / t1
            if self.order >= 2:
                C[-2] = -t0 / t1
                return A, B, C, 0.0
            return A, B, C, -t0 * self.gain / t1
        return A, B, C, 0.0

    def _time_constants(self) -> tuple[float, ...]:
        return (self.time_constant,) * self.order

    def _spec_items(self) -> list[tuple[str, str]]:
        return [
            ("K", c.fmt(self.gain)),
            ("T1", c.fmt(self.time_constant)),
            ("n", str(self.order)),
            ("T0", c.fmt(self.zero_time)),
            ("D", c.fmt(self.dead_time)),
        ]


def _realize(num: NDArray[np.float64], den: NDArray[np.float64]) -> c.Realization:
    """Controllable canonical realisation of ``num/den`` (``A, B, C, Dff``)."""
    from scipy.signal import tf2ss

    A, B, C, D = tf2ss(num, den)
    return A, B.ravel(), C.ravel(), float(D.ravel()[0]) if D.size else 0.0


@dataclass(frozen=True, slots=True)
class UnderdampedSOPDT(Plant):
    """Second-order plus dead time with complex poles: ``K e^{-D s} / (T^2 s^2 + 2 zeta T s + 1)``.

    The oscillatory process of the Åström–Hägglund benchmark (and any resonant
    mechanical or level loop); ``zeta >= 1`` is an overdamped double lag.

    Parameters
    ----------
    gain : float
        Static gain ``K``; non-zero.
    time_constant : float
        ``T = 1/w_n`` in seconds; > 0.
    damping : float
        Damping ratio ``zeta``; > 0.
    dead_time : float
        ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import UnderdampedSOPDT
    >>> UnderdampedSOPDT(gain=1.0, time_constant=1.0, damping=0.3, dead_time=0.5).spec
    'usopdt:K=1,T1=1,zeta=0.3,D=0.5'
    """

    gain: float = 1.0
    time_constant: float = 1.0
    damping: float = 0.5
    dead_time: float = 0.0
    kind: ClassVar[str] = "usopdt"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        damping = as_float("damping", self.damping)
        if not damping > 0.0:
            raise InvalidParameterError(f"`damping` must be > 0; got {damping!r}.")
        object.__setattr__(self, "damping", damping)
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        t, z = self.time_constant, self.damping
        return self.gain / (t * t * s * s + 2.0 * z * t * s + 1.0)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        t, z = self.time_constant, self.damping
        return np.array([self.gain]), np.array([t * t, 2.0 * z * t, 1.0])

    def _realization(self) -> c.Realization:
        return _realize(*self._polynomials())

    def _time_constants(self) -> tuple[float, ...]:
        return (self.time_constant, self.time_constant)

    def _spec_items(self) -> list[tuple[str, str]]:
        return [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant)),
                ("zeta", c.fmt(self.damping)), ("D", c.fmt(self.dead_time))]


@dataclass(frozen=True, slots=True)
class ZeroSOPDT(Plant):
    """SOPDT with a zero: ``K (-T0 s + 1) e^{-D s} / ((T1 s + 1)(T2 s + 1))``.

    ``T0 > 0`` is a right-half-plane zero (an inverse response: a drum level, a
    non-minimum-phase loop), ``T0 < 0`` a left-half-plane one (lead), as in
    :class:`HigherOrderPDT`. Without ``time_constant2`` the poles coincide.

    Parameters
    ----------
    gain : float
        Static gain ``K``; non-zero.
    time_constant : float
        ``T1`` in seconds; > 0.
    zero_time : float
        ``T0`` in seconds.
    dead_time : float
        ``D`` in seconds; >= 0.
    time_constant2 : float or None
        ``T2`` in seconds (> 0), or None for a double pole.

    Examples
    --------
    >>> from relaytune.plants import ZeroSOPDT
    >>> ZeroSOPDT(gain=1.0, time_constant=1.0, zero_time=0.5, dead_time=0.1).spec
    'sopdtz:K=1,T1=1,T0=0.5,D=0.1'
    """

    gain: float = 1.0
    time_constant: float = 1.0
    zero_time: float = 0.0
    dead_time: float = 0.0
    time_constant2: float | None = None
    kind: ClassVar[str] = "sopdtz"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        object.__setattr__(self, "time_constant", c.time_constant("time_constant", self.time_constant))
        object.__setattr__(self, "zero_time", as_float("zero_time", self.zero_time, unit="seconds"))
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))
        if self.time_constant2 is not None:
            object.__setattr__(
                self, "time_constant2", c.time_constant("time_constant2", self.time_constant2)
            )

    @property
    def lags(self) -> tuple[float, float]:
        """The two time constants in seconds."""
        t2 = self.time_constant if self.time_constant2 is None else self.time_constant2
        return (self.time_constant, t2)

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain * (1.0 - self.zero_time * s) * c.lag_product(s, self.lags)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        num = np.array([-self.gain * self.zero_time, self.gain]) if self.zero_time else np.array([self.gain])
        return num, c.lag_polynomial(self.lags)

    def _realization(self) -> c.Realization:
        return _realize(*self._polynomials())

    def _time_constants(self) -> tuple[float, ...]:
        return (*self.lags, abs(self.zero_time)) if self.zero_time else self.lags

    def _spec_items(self) -> list[tuple[str, str]]:
        items = [("K", c.fmt(self.gain)), ("T1", c.fmt(self.time_constant))]
        if self.time_constant2 is not None:
            items.append(("T2", c.fmt(self.time_constant2)))
        return [*items, ("T0", c.fmt(self.zero_time)), ("D", c.fmt(self.dead_time))]
