"""Cascades of first-order lags, and the reference hardware circuit (eqs. 4.1-4.3)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import check_positive
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import _common as c
from relaytune.plants.base import Plant

__all__ = ["LagCascade", "ReferenceCircuit"]


def _group(values: Sequence[float], sep: str) -> str:
    """``[0.1, 0.1, 0.001]`` -> ``'0.1x2+0.001'`` (runs of equal values)."""
    parts: list[str] = []
    i = 0
    while i < len(values):
        j = i
        while j + 1 < len(values) and values[j + 1] == values[i]:
            j += 1
        n = j - i + 1
        parts.append(c.fmt(values[i]) + (f"{sep}{n}" if n > 1 else ""))
        i = j + 1
    return "+".join(parts)


@dataclass(frozen=True, slots=True)
class LagCascade(Plant):
    """A cascade of first-order lags ``K e^{-D s} / prod (T_i s + 1)``.

    Parameters
    ----------
    gain : float
        Static gain ``K``; non-zero.
    time_constants : sequence of float
        The lags ``T_i`` in seconds, each > 0 (at least one).
    dead_time : float
        ``D`` in seconds; >= 0.

    Examples
    --------
    >>> from relaytune.plants import LagCascade
    >>> LagCascade(gain=1.0, time_constants=[0.1] * 3 + [0.001] * 5, dead_time=0.8).spec
    'lags:K=1,T=0.1x3+0.001x5,D=0.8'
    """

    gain: float = 1.0
    time_constants: tuple[float, ...] = (1.0,)
    dead_time: float = 0.0
    kind: ClassVar[str] = "lags"

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", c.nonzero_gain("gain", self.gain))
        tcs = tuple(self.time_constants) if not np.isscalar(self.time_constants) else None
        if not tcs:
            raise InvalidParameterError(
                f"`time_constants` must be a non-empty sequence of seconds; got {self.time_constants!r}."
            )
        if len(tcs) > 40:
            raise InvalidParameterError(f"`time_constants` may hold at most 40 lags; got {len(tcs)}.")
        tcs = tuple(c.time_constant(f"time_constants[{i}]", t) for i, t in enumerate(tcs))
        object.__setattr__(self, "time_constants", tcs)
        object.__setattr__(self, "dead_time", c.dead_time(self.dead_time))

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return self.gain * c.lag_product(s, self.time_constants)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([self.gain]), c.lag_polynomial(self.time_constants)

    def _realization(self) -> c.Realization:
        return c.series_lags(self.gain, self.time_constants)

    def _time_constants(self) -> tuple[float, ...]:
        return self.time_constants

    def _spec_items(self) -> list[tuple[str, str]]:
        return [
            ("K", c.fmt(self.gain)),
            ("T", _group(self.time_constants, "x")),
            ("D", c.fmt(self.dead_time)),
        ]


@dataclass(frozen=True, slots=True)
class ReferenceCircuit(Plant):
    """The reference hardware: five process RC stages and three buffered RC delay stages.

    Each stage is an RC low-pass ``1/(R_i C_i s + 1)`` isolated by a voltage
    buffer, so the stages do not load each other and the transfer function is
    ``G(s) = Gp(s) Gd(s)`` (eqs. 4.1-4.3) with unit static gain and no pure
    dead time: the "delay" is the phase lag of the three delay stages.

    Parameters
    ----------
    resistances : sequence of 8 float
        ``R1..R8`` in ohms (R1..R5 process, R6..R8 delay stages).
    capacitances : sequence of 8 float
        ``C1..C8`` in farads.

    Examples
    --------
    >>> from relaytune.plants import ReferenceCircuit
    >>> rc = ReferenceCircuit()
    >>> rc.time_constants[:2]
    (0.1, 0.1)
    >>> rc.spec
    'circuit:R=10k*8,C=10u*8'
    """

    resistances: tuple[float, ...] = (10e3,) * 8
    capacitances: tuple[float, ...] = (10e-6,) * 8
    kind: ClassVar[str] = "circuit"
    n_stages: ClassVar[int] = 8
    n_process: ClassVar[int] = 5

    def __post_init__(self) -> None:
        for name, unit in (("resistances", "ohms"), ("capacitances", "farads")):
            vals = getattr(self, name)
            vals = (vals,) * self.n_stages if np.isscalar(vals) else tuple(vals)
            if len(vals) != self.n_stages:
                raise InvalidParameterError(
                    f"`{name}` must hold {self.n_stages} values (5 process + 3 delay stages); "
                    f"got {len(vals)}."
                )
            vals = tuple(check_positive(f"{name}[{i}]", v, unit=unit) for i, v in enumerate(vals))
            object.__setattr__(self, name, vals)

    @property
    def dead_time(self) -> float:
        """The circuit has no pure dead time (0 s); its delay stages are lags."""
        return 0.0

    @property
    def gain(self) -> float:
        """Static gain of the buffered RC chain (1)."""
        return 1.0

    @property
    def time_constants(self) -> tuple[float, ...]:
        """``R_i C_i`` in seconds, process stages first."""
        return tuple(r * cap for r, cap in zip(self.resistances, self.capacitances, strict=True))

    def as_lag_cascade(self) -> LagCascade:
        """The same transfer function as a :class:`LagCascade`."""
        return LagCascade(gain=1.0, time_constants=self.time_constants, dead_time=0.0)

    def _delay_free(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        return c.lag_product(s, self.time_constants)

    def _polynomials(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return np.array([1.0]), c.lag_polynomial(self.time_constants)

    def _realization(self) -> c.Realization:
        return c.series_lags(1.0, self.time_constants)

    def _time_constants(self) -> tuple[float, ...]:
        return self.time_constants

    def _spec_items(self) -> list[tuple[str, str]]:
        from relaytune.plants.spec import format_si

        def grp(vals: tuple[float, ...]) -> str:
            parts, i = [], 0
            while i < len(vals):
                j = i
                while j + 1 < len(vals) and vals[j + 1] == vals[i]:
                    j += 1
                n = j - i + 1
                parts.append(format_si(vals[i]) + (f"*{n}" if n > 1 else ""))
                i = j + 1
            return "+".join(parts)

        return [("R", grp(self.resistances)), ("C", grp(self.capacitances))]
