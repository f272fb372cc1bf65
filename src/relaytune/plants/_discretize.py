"""Exact zero-order-hold discretisation with a fractional dead-time split.

For a sample interval ``dt`` and dead time ``D = (m + f) dt`` (``m`` integer,
``0 <= f < 1``) the plant sees, during ``[t_k, t_k+1)``, the input sample
``v[k-m-1]`` for the first ``f dt`` seconds and ``v[k-m]`` for the rest, so

    x[k+1] = Phi x[k] + G1 v[k-m-1] + G2 v[k-m]

with ``Phi = e^{A dt}``, ``G2 = Gamma((1-f) dt)``, ``G1 = e^{A (1-f) dt} Gamma(f dt)``
and ``Gamma(tau) = int_0^tau e^{A s} ds B``. This is the modified z-transform:
exact for piecewise-constant inputs, no Padé anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import InvalidParameterError
from relaytune.plants.base import StateSpaceRealization

__all__ = ["Discretization", "discretize", "discretize_batch", "discretize_stack", "split_delay"]

#: longest dead time, in samples (beyond any record the simulator accepts)
MAX_DELAY_SAMPLES = 2.0**53


@dataclass(frozen=True, slots=True)
class Discretization:
    """ZOH matrices of one plant at one step (see the module docstring)."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    Dff: float
    Phi: NDArray[np.float64]
    G1: NDArray[np.float64]
    G2: NDArray[np.float64]
    m: int
    f: float
    dt: float
    norm_a: float


def split_delay(dead_time: float, dt: float) -> tuple[int, float]:
    """Split ``dead_time = (m + f) dt`` with an integer ``m`` and ``0 <= f < 1``.

    Values within 1e-9 of a whole number of samples snap to it, so that a dead
    time given as a multiple of ``dt`` is treated as exactly that multiple.

    Raises
    ------
    InvalidParameterError
        If the dead time is ``2^53`` samples or more (or not a number).

    Examples
    --------
    >>> split_delay(0.35, 0.1)[0]
    3
    """
    q = dead_time / dt
    if not q < MAX_DELAY_SAMPLES:  # also NaN; math.floor of inf would raise OverflowError
        raise InvalidParameterError(
            f"the dead time `D` ({dead_time:g} s) is {q:.3g} samples of `dt` ({dt:g} s), more "
            f"than the {MAX_DELAY_SAMPLES:.0e} a record can hold; give a shorter `D` or a "
            "larger `dt`."
        )
    m = math.floor(q + 1e-9)
    f = q - m
    if f < 1e-9:
        f = 0.0
    return int(m), float(f)


def discretize(ss: StateSpaceRealization, dt: float) -> Discretization:
    """Discretise a realisation exactly for step `dt` (seconds), dead time included."""
    return discretize_batch([ss], np.array([float(dt)]))[0]


def discretize_batch(realizations: list[StateSpaceRealization],
                     dts: NDArray[np.float64]) -> list[Discretization]:
    """:func:`discretize` for many realisations of one state dimension in one compiled loop.

    The matrices come from the simulator's own propagator (a sub-stepped Taylor
    series of the augmented system, closed form for first-order plants), accurate to
    rounding; `scipy.linalg.expm` agrees to ~1e-15 (tested) but costs a Python call per
    matrix, which dominates batches of thousands of small plants.
    """
    if not realizations:
        return []
    st = discretize_stack(realizations, dts)
    return [
        Discretization(
            A=st["A"][j], B=st["B"][j], C=st["C"][j], Dff=float(ss.Dff), Phi=st["Phi"][j],
            G1=st["G1"][j], G2=st["G2"][j], m=int(st["m"][j]), f=float(st["f"][j]),
            dt=float(st["dt"][j]), norm_a=float(st["norm_a"][j]),
        )
        for j, ss in enumerate(realizations)
    ]


def discretize_stack(realizations: list[StateSpaceRealization],
                     dts: NDArray[np.float64]) -> dict[str, NDArray[Any]]:
    """The matrices of :func:`discretize_batch` stacked along a leading axis (no per-plant objects).

    Keys ``A, B, C, Phi, G1, G2, m, f, dt, norm_a``; what the batch kernel takes.
    """
    n = realizations[0].A.shape[0]
    if any(ss.A.shape[0] != n for ss in realizations):
        raise InvalidParameterError(
            f"discretize_batch needs realisations of one state dimension; got {sorted({ss.A.shape[0] for ss in realizations})}."
        )
    N = len(realizations)
    dts = np.asarray(dts, dtype=float)
    A = np.ascontiguousarray(np.stack([ss.A for ss in realizations]).reshape(N, n, n))
    B = np.ascontiguousarray(np.stack([ss.B for ss in realizations]).reshape(N, n))
    C = np.ascontiguousarray(np.stack([ss.C for ss in realizations]).reshape(N, n))
    splits = [split_delay(ss.dead_time, float(dt)) for ss, dt in zip(realizations, dts, strict=True)]
    m = np.array([sp[0] for sp in splits], dtype=np.int64)
    f = np.array([sp[1] for sp in splits])
    norm_a = np.abs(A).sum(axis=2).max(axis=1) if n else np.zeros(N)
    from relaytune._engine import runs  # numba only once a kernel runs

    Phi, G1, G2 = runs.zoh(A, B, norm_a, dts, f)
    return {"A": A, "B": B, "C": C, "Phi": Phi, "G1": G1, "G2": G2, "m": m, "f": f, "dt": dts,
            "norm_a": norm_a}
