"""PID controller forms and exact conversions between them.

Three forms are in use (Åström & Hägglund, *Advanced PID Control*, 2006, §3.4):

* **parallel**: ``C(s) = kp + ki/s + kd s`` (what relaytune simulates, gains ``kp, ki, kd``);
* **ideal** (ISA, non-interacting): ``C(s) = kc (1 + 1/(ti s) + td s)``;
* **series** (interacting, classical): ``C(s) = kc (1 + 1/(ti s)) (1 + td s)``.

Every parallel or ideal PID with real zeros (``ti >= 4 td``) also has a series form; one
with complex zeros does not, and :func:`ideal_to_series` returns None for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from relaytune._validation import as_float, check_nonnegative
from relaytune.exceptions import InvalidParameterError

__all__ = [
    "FORMS",
    "ControllerForms",
    "IdealGains",
    "ParallelGains",
    "SeriesGains",
    "convert_gains",
    "ideal_to_parallel",
    "ideal_to_series",
    "parallel_to_ideal",
    "series_to_ideal",
]

FORMS: tuple[str, ...] = ("parallel", "ideal", "series")


@dataclass(frozen=True, slots=True)
class ParallelGains:
    """``C(s) = kp + ki/s + kd s``: kp (input/output units), ki (per s), kd (s)."""

    kp: float
    ki: float
    kd: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready ``{'kp', 'ki', 'kd'}``."""
        return {"kp": self.kp, "ki": self.ki, "kd": self.kd}


@dataclass(frozen=True, slots=True)
class IdealGains:
    """``C(s) = kc (1 + 1/(ti s) + td s)``: ti, td in seconds (``ti = inf``: no integral)."""

    kc: float
    ti: float
    td: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready ``{'kc', 'ti', 'td'}`` (``ti = inf`` becomes null in JSON)."""
        return {"kc": self.kc, "ti": self.ti, "td": self.td}


@dataclass(frozen=True, slots=True)
class SeriesGains:
    """``C(s) = kc (1 + 1/(ti s)) (1 + td s)``: ti, td in seconds."""

    kc: float
    ti: float
    td: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready ``{'kc', 'ti', 'td'}``."""
        return {"kc": self.kc, "ti": self.ti, "td": self.td}


@dataclass(frozen=True, slots=True)
class ControllerForms:
    """One controller in all three forms (``series`` is None for complex zeros)."""

    parallel: ParallelGains
    ideal: IdealGains
    series: SeriesGains | None

    def to_dict(self) -> dict[str, dict[str, float] | None]:
        """JSON-ready ``{'parallel': {...}, 'ideal': {...}, 'series': {...} or None}``."""
        return {
            "parallel": self.parallel.to_dict(),
            "ideal": self.ideal.to_dict(),
            "series": None if self.series is None else self.series.to_dict(),
        }


def _ti(name: str, ti: float) -> float:
    if ti == math.inf:
        return ti
    value = as_float(name, ti, unit="seconds")
    if value <= 0:
        raise InvalidParameterError(f"`{name}` must be > 0 seconds (or inf for no integral); got {value}.")
    return value


def ideal_to_parallel(kc: float, ti: float, td: float) -> ParallelGains:
    """Ideal ``kc (1 + 1/(ti s) + td s)`` to parallel ``kp + ki/s + kd s``.

    Examples
    --------
    >>> ideal_to_parallel(2.0, 4.0, 0.5)
    ParallelGains(kp=2.0, ki=0.5, kd=1.0)
    """
    kc = as_float("kc", kc)
    ti = _ti("ti", ti)
    td = check_nonnegative("td", td, unit="seconds")
    return ParallelGains(kp=kc, ki=0.0 if ti == math.inf else kc / ti, kd=kc * td)


def parallel_to_ideal(kp: float, ki: float, kd: float) -> IdealGains:
    """Parallel ``kp + ki/s + kd s`` to ideal ``kc (1 + 1/(ti s) + td s)``.

    Raises
    ------
    InvalidParameterError
        If ``kp`` is 0 (a pure I or ID controller has no ideal form).

    Examples
    --------
    >>> parallel_to_ideal(2.0, 0.5, 1.0)
    IdealGains(kc=2.0, ti=4.0, td=0.5)
    """
    kp, ki, kd = as_float("kp", kp), as_float("ki", ki), as_float("kd", kd)
    if kp == 0.0:
        raise InvalidParameterError("`kp` must be non-zero to express a PID in ideal form; got 0.")
    return IdealGains(kc=kp, ti=math.inf if ki == 0.0 else kp / ki, td=kd / kp)


def series_to_ideal(kc: float, ti: float, td: float) -> IdealGains:
    """Series ``kc (1 + 1/(ti s))(1 + td s)`` to ideal form.

    ``kc' = kc (1 + td/ti)``, ``ti' = ti + td``, ``td' = ti td / (ti + td)``
    (Åström & Hägglund 2006, eq. 3.9); without integral action the series and ideal
    forms coincide.

    Examples
    --------
    >>> series_to_ideal(1.0, 1.0, 1.0)
    IdealGains(kc=2.0, ti=2.0, td=0.5)
    """
    kc = as_float("kc", kc)
    ti = _ti("ti", ti)
    td = check_nonnegative("td", td, unit="seconds")
    if ti == math.inf:
        return IdealGains(kc=kc, ti=ti, td=td)
    return IdealGains(kc=kc * (1.0 + td / ti), ti=ti + td, td=ti * td / (ti + td))


def ideal_to_series(kc: float, ti: float, td: float) -> SeriesGains | None:
    """Ideal to series form, or None when the zeros are complex (``ti < 4 td``).

    ``kc' = kc/2 (1 + r)``, ``ti' = ti/2 (1 + r)``, ``td' = ti/2 (1 - r)`` with
    ``r = sqrt(1 - 4 td/ti)``.

    Examples
    --------
    >>> ideal_to_series(2.0, 2.0, 0.5)
    SeriesGains(kc=1.0, ti=1.0, td=1.0)
    >>> ideal_to_series(1.0, 1.0, 1.0) is None
    True
    """
    kc = as_float("kc", kc)
    ti = _ti("ti", ti)
    td = check_nonnegative("td", td, unit="seconds")
    if ti == math.inf or td == 0.0:
        return SeriesGains(kc=kc, ti=ti, td=td)
    disc = 1.0 - 4.0 * td / ti
    if disc < 0.0:
        return None
    r = math.sqrt(disc)
    return SeriesGains(kc=kc * (1.0 + r) / 2.0, ti=ti * (1.0 + r) / 2.0, td=ti * (1.0 - r) / 2.0)


def convert_gains(kp: float, ki: float, kd: float) -> ControllerForms:
    """All three forms of the parallel PID ``kp + ki/s + kd s``.

    Examples
    --------
    >>> f = convert_gains(2.0, 1.0, 1.0)
    >>> f.ideal
    IdealGains(kc=2.0, ti=2.0, td=0.5)
    >>> f.series
    SeriesGains(kc=1.0, ti=1.0, td=1.0)
    """
    ideal = parallel_to_ideal(kp, ki, kd)
    return ControllerForms(
        parallel=ParallelGains(float(kp), float(ki), float(kd)),
        ideal=ideal,
        series=ideal_to_series(ideal.kc, ideal.ti, ideal.td),
    )
