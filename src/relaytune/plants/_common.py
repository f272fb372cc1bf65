"""Shared private helpers for the plant classes (realisations, number formatting)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError


def fmt(x: float) -> str:
    """Shortest text that parses back to exactly `x` (``10.0`` -> ``'10'``)."""
    text = repr(float(x))
    return text.removesuffix(".0")


def nonzero_gain(name: str, value: object) -> float:
    """A finite, non-zero gain (negative gains are legal: reverse-acting plants)."""
    from relaytune._validation import as_float

    out = as_float(name, value)
    if out == 0.0:
        raise InvalidParameterError(f"`{name}` must be non-zero; got 0.")
    return out


def time_constant(name: str, value: object) -> float:
    return check_positive(name, value, unit="seconds")


def dead_time(value: object) -> float:
    return check_nonnegative("dead_time", value, unit="seconds")


# A delay-free state-space realisation ``(A, B, C, Dff)``: matrices and the direct feed-through.
Realization = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]


def series_lags(gain: float, lags: Sequence[float], *, integrators: int = 0) -> Realization:
    """Series realisation ``K/((T1 s + 1)...(Tn s + 1) s^m)``: lower-bidiagonal A.

    The input enters the first state with the gain; each following state is
    driven by the previous one, and the output is the last state. Widely
    spread time constants stay well conditioned.
    """
    stages = [("lag", float(t)) for t in lags] + [("int", 0.0)] * integrators
    n = len(stages)
    A = np.zeros((n, n))
    B = np.zeros(n)
    C = np.zeros(n)
    # Python floats in the loop: numpy scalar arithmetic would cost a batch's set-up dearly
    gain = float(gain)
    for i, (what, t) in enumerate(stages):
        drive = gain if i == 0 else 1.0
        if what == "lag":
            A[i, i] = -1.0 / t
            if i == 0:
                B[0] = drive / t
            else:
                A[i, i - 1] = 1.0 / t
        else:
            if i == 0:
                B[0] = drive
            else:
                A[i, i - 1] = 1.0
    C[-1] = 1.0
    return A, B, C, 0.0


def lag_polynomial(lags: Sequence[float]) -> NDArray[np.float64]:
    """Coefficients of ``prod (T_i s + 1)``, highest power first."""
    den = np.array([1.0])
    for t in lags:
        den = np.polymul(den, [t, 1.0])
    return den


def lag_product(s: NDArray[np.complex128], lags: Sequence[float]) -> NDArray[np.complex128]:
    """``prod 1/(T_i s + 1)`` evaluated factor by factor (no polynomial expansion)."""
    out = np.ones_like(s)
    for t in lags:
        out = out / (t * s + 1.0)
    return out
