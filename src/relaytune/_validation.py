"""Small checkers used once, at the public boundary.

Private kernels trust their inputs; public functions call these helpers so that
every bad value gets the same kind of message: the parameter in backticks, the
rule, what was received.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import InvalidDataError, InvalidParameterError

__all__ = [
    "as_float",
    "as_rng",
    "as_signal",
    "check_choice",
    "check_int",
    "check_limits",
    "check_nonnegative",
    "check_positive",
]


def as_float(name: str, value: Any, *, unit: str = "") -> float:
    """Return `value` as a finite float or raise `InvalidParameterError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(
            f"`{name}` must be a real number{_u(unit)}; got {value!r} ({type(value).__name__})."
        )
    out = float(value)
    if not math.isfinite(out):
        raise InvalidParameterError(f"`{name}` must be finite{_u(unit)}; got {out!r}.")
    return out


def check_positive(name: str, value: Any, *, unit: str = "") -> float:
    """Return `value` as a float > 0 or raise `InvalidParameterError`."""
    out = as_float(name, value, unit=unit)
    if out <= 0.0:
        raise InvalidParameterError(f"`{name}` must be > 0{_u(unit)}; got {out!r}.")
    return out


def check_nonnegative(name: str, value: Any, *, unit: str = "") -> float:
    """Return `value` as a float >= 0 or raise `InvalidParameterError`."""
    out = as_float(name, value, unit=unit)
    if out < 0.0:
        raise InvalidParameterError(f"`{name}` must be >= 0{_u(unit)}; got {out!r}.")
    return out


def check_limits(name: str, value: Any) -> tuple[float, float]:
    """Return `value` as a pair of finite floats ``low < high`` or raise `InvalidParameterError`."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a pair (low, high); got {value!r}.") from None
    lo, hi = as_float(f"{name}[0]", lo), as_float(f"{name}[1]", hi)
    if not lo < hi:
        raise InvalidParameterError(f"`{name}` must satisfy low < high; got ({lo}, {hi}).")
    return lo, hi


def check_int(name: str, value: Any, *, minimum: int | None = None) -> int:
    """Return `value` as an int (>= `minimum`) or raise `InvalidParameterError`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(
            f"`{name}` must be an integer; got {value!r} ({type(value).__name__})."
        )
    out = int(value)
    if minimum is not None and out < minimum:
        raise InvalidParameterError(f"`{name}` must be >= {minimum}; got {out}.")
    return out


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """Return `value` if it is one of `choices`, else raise `InvalidParameterError`."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        listed = ", ".join(repr(c) for c in options)
        raise InvalidParameterError(f"`{name}` must be one of {listed}; got {value!r}.")
    return value


def as_signal(name: str, x: ArrayLike, *, n: int | None = None) -> NDArray[np.float64]:
    """Return `x` as a finite 1-D float64 array (of length `n` if given).

    Raises
    ------
    InvalidDataError
        If `x` is not 1-D, has the wrong length, or holds NaN or inf.
    """
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InvalidDataError(f"`{name}` must be numeric; {err}.") from None
    if arr.ndim != 1:
        raise InvalidDataError(f"`{name}` must be one-dimensional; got shape {arr.shape}.")
    if n is not None and arr.size != n:
        raise InvalidDataError(f"`{name}` must have {n} samples like `t`; got {arr.size}.")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise InvalidDataError(
            f"`{name}` holds {int(bad.sum())} NaN or infinite value(s), the first at index "
            f"{first}; remove or interpolate them before analysis."
        )
    return arr


def check_rng(rng: Any) -> None:
    """Refuse what :func:`as_rng` would refuse, without building a Generator (~30 us)."""
    if isinstance(rng, bool) or not (
        rng is None or isinstance(rng, (int, np.integer, np.random.SeedSequence, np.random.Generator))
    ):
        shown = repr(rng) if isinstance(rng, bool) else type(rng).__name__
        raise InvalidParameterError(
            f"`rng` must be None, an int seed, a SeedSequence or a numpy Generator; got {shown}."
        )
    if isinstance(rng, (int, np.integer)) and rng < 0:
        raise InvalidParameterError(f"`rng` seed must be >= 0; got {rng}.")


def as_rng(rng: None | int | np.random.Generator | np.random.SeedSequence) -> np.random.Generator:
    """Turn `rng` (None, a seed, a SeedSequence or a Generator) into a Generator (SPEC 7)."""
    check_rng(rng)
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(rng)


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""
