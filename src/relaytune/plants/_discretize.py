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
from scipy.linalg import expm
from threadpoolctl import threadpool_limits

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


def _phi_gamma(A: NDArray[np.float64], B: NDArray[np.float64], tau: float):
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * tau
    M[:n, n] = B * tau
    E = expm(M)
    return E[:n, :n], E[:n, n]


def discretize(ss: StateSpaceRealization, dt: float) -> Discretization:
    """Discretise a realisation exactly for step `dt` (seconds), dead time included."""
    A, B = ss.A, ss.B
    m, f = split_delay(ss.dead_time, dt)
    Phi, _ = _phi_gamma(A, B, dt)
    if f == 0.0:
        G1 = np.zeros_like(B)
        _, G2 = _phi_gamma(A, B, dt)
    else:
        Ea, Gf = _phi_gamma(A, B, (1.0 - f) * dt)
        _, Gfd = _phi_gamma(A, B, f * dt)
        G1 = Ea @ Gfd
        G2 = Gf
    norm_a = float(np.abs(A).sum(axis=1).max()) if A.size else 0.0
    return Discretization(
        A=np.ascontiguousarray(A),
        B=np.ascontiguousarray(B),
        C=np.ascontiguousarray(ss.C),
        Dff=float(ss.Dff),
        Phi=np.ascontiguousarray(Phi),
        G1=np.ascontiguousarray(G1),
        G2=np.ascontiguousarray(G2),
        m=m,
        f=f,
        dt=float(dt),
        norm_a=norm_a,
    )


def discretize_batch(realizations: list[StateSpaceRealization],
                     dts: NDArray[np.float64]) -> list[Discretization]:
    """:func:`discretize` for many realisations of one state dimension in a few stacked `expm` calls.

    `scipy.linalg.expm` works matrix by matrix on a stack, so every result equals the
    single-plant call; only the Python overhead is shared.
    """
    if not realizations:
        return []
    n = realizations[0].A.shape[0]
    if any(ss.A.shape[0] != n for ss in realizations):
        raise ValueError("discretize_batch needs realisations of one state dimension")
    N = len(realizations)
    A = np.stack([ss.A for ss in realizations])
    B = np.stack([ss.B for ss in realizations])
    splits = [split_delay(ss.dead_time, float(dt)) for ss, dt in zip(realizations, dts, strict=True)]
    f = np.array([sp[1] for sp in splits])

    def stacked(tau: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        M = np.zeros((N, n + 1, n + 1))
        M[:, :n, :n] = A * tau[:, None, None]
        M[:, :n, n] = B * tau[:, None]
        E = expm(M)
        return E[:, :n, :n], E[:, :n, n]

    dts = np.asarray(dts, dtype=float)
    # tiny matrices: BLAS threads only spin against the simulation's own threads
    with threadpool_limits(limits=1):
        Phi, G_full = stacked(dts)
        Ea, Gf = stacked((1.0 - f) * dts)
        _, Gfd = stacked(f * dts)
    out = []
    for j, ss in enumerate(realizations):
        m_j, f_j = splits[j]
        if f_j == 0.0:
            G1, G2 = np.zeros_like(ss.B), G_full[j]
        else:
            G1, G2 = Ea[j] @ Gfd[j], Gf[j]
        out.append(Discretization(
            A=np.ascontiguousarray(ss.A), B=np.ascontiguousarray(ss.B),
            C=np.ascontiguousarray(ss.C), Dff=float(ss.Dff),
            Phi=np.ascontiguousarray(Phi[j]), G1=np.ascontiguousarray(G1),
            G2=np.ascontiguousarray(G2), m=m_j, f=f_j, dt=float(dts[j]),
            norm_a=float(np.abs(ss.A).sum(axis=1).max()) if ss.A.size else 0.0,
        ))
    return out
