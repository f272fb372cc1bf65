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

import numpy as np
from numpy.typing import NDArray

from relaytune import _kernel
from relaytune.plants.base import StateSpaceRealization

__all__ = ["Discretization", "discretize", "discretize_batch", "split_delay"]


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
    """
    q = dead_time / dt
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
    n = realizations[0].A.shape[0]
    if any(ss.A.shape[0] != n for ss in realizations):
        raise ValueError("discretize_batch needs realisations of one state dimension")
    N = len(realizations)
    dts = np.asarray(dts, dtype=float)
    A = np.ascontiguousarray(np.stack([ss.A for ss in realizations]).reshape(N, n, n))
    B = np.ascontiguousarray(np.stack([ss.B for ss in realizations]).reshape(N, n))
    splits = [split_delay(ss.dead_time, float(dt)) for ss, dt in zip(realizations, dts, strict=True)]
    f = np.array([sp[1] for sp in splits])
    norm_a = np.abs(A).sum(axis=2).max(axis=1) if n else np.zeros(N)
    Phi = np.empty((N, n, n))
    G1 = np.empty((N, n))
    G2 = np.empty((N, n))
    _kernel.zoh_batch(A, B, norm_a, dts, f, Phi, G1, G2)
    return [
        Discretization(
            A=A[j], B=B[j], C=np.ascontiguousarray(ss.C), Dff=float(ss.Dff), Phi=Phi[j],
            G1=G1[j], G2=G2[j], m=splits[j][0], f=splits[j][1], dt=float(dts[j]),
            norm_a=float(norm_a[j]),
        )
        for j, ss in enumerate(realizations)
    ]
