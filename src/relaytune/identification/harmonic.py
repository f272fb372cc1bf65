"""Harmonic identification: fit the model to ``G(j k w) = Y_k / U_k`` measured over whole periods.

The stationary limit cycle is the periodic response of the plant to the
periodic relay output, so every harmonic satisfies ``Y_k = G(j k w) U_k``
exactly, whatever the relay (hysteresis, bias, chattering) and without the
describing-function approximation. Measurement noise enters ``Y_k`` with the
same variance for every ``k``, so the least-squares fit minimises
``sum_k |Y_k - G(j k w; theta) U_k|^2`` (the ``U_k``-weighted fit of G).

=============================  ===================================================
:func:`cycle_harmonics`        per-cycle Fourier coefficients of y and u
:func:`model_response`         ``G(j w)`` of a structure for a parameter vector
:func:`fit_harmonics`          weighted least-squares fit of a structure to G(j k w)
=============================  ===================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from relaytune.exceptions import IdentificationError, InvalidDataError

__all__ = [
    "CycleHarmonics",
    "cycle_harmonics",
    "fit_harmonics",
    "model_response",
    "parameter_names",
    "relay_switches",
]


@dataclass(frozen=True)
class CycleHarmonics:
    """Fourier coefficients over individual periods.

    Attributes
    ----------
    ks : tuple of int
        Harmonic numbers.
    omega : ndarray, shape (n_cycles,)
        Fundamental angular frequency of each cycle (rad/s).
    Y, U : ndarray, shape (n_cycles, len(ks))
        ``int y e^{-j k w t} dt`` and the same of u over each period.
    y_mean, u_mean : ndarray, shape (n_cycles,)
        Means of y and u over each period (the k = 0 terms, divided by the period).
    """

    ks: tuple[int, ...]
    omega: NDArray[np.float64]
    Y: NDArray[np.complex128]
    U: NDArray[np.complex128]
    y_mean: NDArray[np.float64]
    u_mean: NDArray[np.float64]

    @property
    def n_cycles(self) -> int:
        """Number of periods."""
        return int(self.omega.size)

    def pooled(self) -> tuple[float, NDArray[np.complex128], NDArray[np.complex128]]:
        """Mean frequency and the coefficients summed over all cycles."""
        return float(self.omega.mean()), self.Y.sum(axis=0), self.U.sum(axis=0)


def _window(t, x, a: float, b: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    i0, i1 = np.searchsorted(t, [a, b])
    tt = np.concatenate([[a], t[i0:i1], [b]])
    xx = np.concatenate([[np.interp(a, t, x)], x[i0:i1], [np.interp(b, t, x)]])
    return tt, xx


def relay_switches(
    t: ArrayLike, y: ArrayLike, u: ArrayLike, *, setpoint: float | ArrayLike = 0.0, hysteresis: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], float] | None:
    """Switching instants of a two-level relay output, located between samples from `y`.

    A sampled ``u`` only says that the relay switched somewhere within a
    sample interval; the relay switched when ``y`` crossed ``setpoint +- eps``,
    so the instant is the linear interpolation of that crossing (error
    ``O(dt^2)`` instead of ``O(dt)``). This removes a dead-time bias of up to
    half a sample from the harmonic estimate.

    Returns
    -------
    (times, levels, initial) or None
        Switch instants, the level after each switch and the level before the
        first; None if `u` is not a two-level signal (e.g. the online scheme).
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    umax, umin = float(u.max()), float(u.min())
    if not umax > umin:
        return None
    high = u > 0.5 * (umax + umin)
    # a logged relay output may carry a little noise: the levels are the medians of the two
    # clusters, and every sample must lie within 2 % of the swing of its level
    hi, lo = float(np.median(u[high])), float(np.median(u[~high]))
    if np.any(np.abs(u - np.where(high, hi, lo)) > 0.02 * (hi - lo)):
        return None
    r = np.broadcast_to(np.asarray(setpoint, dtype=np.float64), t.shape)
    idx = np.flatnonzero(high[1:] != high[:-1])
    times = np.empty(idx.size)
    levels = np.where(high[idx + 1], hi, lo)
    for n, i in enumerate(idx):
        # going low: y rose through r + eps; going high: y fell through r - eps
        thr = r[i] + (hysteresis if levels[n] == lo else -hysteresis)
        y0, y1 = y[i] - thr, y[i + 1] - thr
        frac = y0 / (y0 - y1) if y0 != y1 else 0.5
        frac = min(max(frac, 0.0), 1.0) if np.isfinite(frac) else 0.5
        times[n] = t[i] + frac * (t[i + 1] - t[i])
    return times, levels, float(u[0])


def _square_wave(times, levels, initial, a: float, b: float, k: int, w: float) -> complex:
    """Exact ``int_a^b u e^{-j k w (t-a)} dt`` of a piecewise-constant signal (k = 0: plain integral)."""
    i0, i1 = np.searchsorted(times, [a, b])
    level0 = levels[i0 - 1] if i0 > 0 else initial
    edges = np.concatenate([[a], times[i0:i1], [b]])
    levs = np.concatenate([[level0], levels[i0:i1]])
    if k == 0:
        return complex(np.sum(levs * np.diff(edges)))
    e = np.exp(-1j * k * w * (edges - a))
    return complex(np.sum(levs * (e[:-1] - e[1:])) / (1j * k * w))


def cycle_harmonics(
    t: ArrayLike,
    y: ArrayLike,
    u: ArrayLike,
    cycle_starts: ArrayLike,
    ks: tuple[int, ...] = (1, 3, 5),
    *,
    switches: tuple[NDArray[np.float64], NDArray[np.float64], float] | None = None,
) -> CycleHarmonics:
    """Fourier coefficients of `y` and `u` over each period between `cycle_starts`.

    Each window is shifted by a quarter period from the cycle start (a relay
    switch), so that the window ends do not fall on a jump of `u`; for a
    periodic signal any one-period window gives the same harmonics.

    Parameters
    ----------
    t, y, u : array_like
        Sample times and signals (same length).
    cycle_starts : array_like
        Start times of consecutive periods (at least two values).
    ks : tuple of int
        Harmonic numbers to compute.
    switches : tuple, optional
        Output of :func:`relay_switches`; if given, the coefficients of ``u``
        are integrated exactly from the switching instants.

    Returns
    -------
    CycleHarmonics

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.harmonic import cycle_harmonics
    >>> t = np.linspace(0, 10, 10001)
    >>> u = np.sin(2 * np.pi * t); y = 0.5 * np.sin(2 * np.pi * t - 1.0)
    >>> ch = cycle_harmonics(t, y, u, np.arange(0.0, 9.5, 1.0), ks=(1,))
    >>> g = ch.Y[:, 0] / ch.U[:, 0]
    >>> bool(np.allclose(g, 0.5 * np.exp(-1j), atol=1e-6))
    True
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    starts = np.asarray(cycle_starts, dtype=np.float64)
    if starts.size < 2:
        raise InvalidDataError(f"`cycle_starts` must hold at least two times; got {starts.size}.")
    lengths = np.diff(starts)
    if np.any(lengths <= 0):
        raise InvalidDataError("`cycle_starts` must be strictly increasing.")
    n, nk = lengths.size, len(ks)
    omega = 2.0 * np.pi / lengths
    Y = np.empty((n, nk), dtype=np.complex128)
    U = np.empty((n, nk), dtype=np.complex128)
    ym = np.empty(n)
    um = np.empty(n)
    for i in range(n):
        a = starts[i] + 0.25 * lengths[i]
        b = a + lengths[i]
        if b > t[-1]:
            a, b = starts[i], starts[i + 1]
        ty, yy = _window(t, y, a, b)
        _, uu = _window(t, u, a, b)
        ym[i] = np.trapezoid(yy, ty) / lengths[i]
        if switches is None:
            um[i] = np.trapezoid(uu, ty) / lengths[i]
        else:
            um[i] = _square_wave(*switches, a, b, 0, omega[i]).real / lengths[i]
        for j, k in enumerate(ks):
            e = np.exp(-1j * k * omega[i] * (ty - a))
            Y[i, j] = np.trapezoid(yy * e, ty)
            U[i, j] = (np.trapezoid(uu * e, ty) if switches is None
                       else _square_wave(*switches, a, b, k, omega[i]))
    return CycleHarmonics(ks=tuple(int(k) for k in ks), omega=omega, Y=Y, U=U, y_mean=ym, u_mean=um)


def parameter_names(structure: str, *, distinct_poles: bool = False) -> tuple[str, ...]:
    """Parameter names of a structure in the order used by :func:`model_response`."""
    if structure == "ipdt":
        return ("K", "D")
    if structure == "sopdt" and distinct_poles:
        return ("K", "T1", "T2", "D")
    return ("K", "T1", "D")


def model_response(structure: str, p: dict[str, float], w: ArrayLike) -> NDArray[np.complex128]:
    """``G(j w)`` of `structure` with parameters `p` (keys K, T1, D, optional T2).

    Examples
    --------
    >>> from relaytune.identification.harmonic import model_response
    >>> complex(model_response("fopdt", {"K": 1.0, "T1": 1.0, "D": 0.0}, 1.0))
    (0.5-0.5j)
    """
    s = 1j * np.asarray(w, dtype=np.float64)
    k, delay = p["K"], np.exp(-s * p["D"])
    if structure == "fopdt":
        g = k / (p["T1"] * s + 1.0)
    elif structure == "sopdt":
        t2 = p.get("T2", p["T1"])
        g = k / ((p["T1"] * s + 1.0) * (t2 * s + 1.0))
    elif structure == "ipdt":
        g = k / s
    elif structure == "ifopdt":
        g = k / (s * (p["T1"] * s + 1.0))
    elif structure == "ufopdt":
        g = k / (p["T1"] * s - 1.0)
    else:
        raise KeyError(structure)
    return g * delay


def _initial(structure: str, w: float, g1: complex, g3: complex | None, gain: float | None) -> dict[str, float]:
    """Closed-form start from the fundamental (and the 3rd harmonic when K is unknown)."""
    mag = abs(g1)
    ph = math.atan2(g1.imag, g1.real)
    if ph > 0:
        ph -= 2.0 * math.pi  # the relay oscillates near -180 deg: take the branch in (-2pi, 0]
    if structure == "ipdt":
        return {"K": mag * w, "D": max((-ph - math.pi / 2) / w, 0.0)}
    k = gain
    if k is None:
        if g3 is None or abs(g3) == 0:
            raise IdentificationError("the gain is unknown and no 3rd harmonic is available to estimate it.")
        r = (mag / abs(g3)) ** 2
        if structure == "sopdt":
            r = mag / abs(g3)
        if structure == "ifopdt":
            r = (mag / abs(g3)) ** 2 / 9.0
        x2 = (r - 1.0) / (9.0 - r) if 1.0 < r < 9.0 else 1.0
        if structure == "sopdt":
            k = mag * (1.0 + x2)
        elif structure == "ifopdt":
            k = mag * w * math.sqrt(1.0 + x2)
        else:
            k = mag * math.sqrt(1.0 + x2)
    if structure == "sopdt":
        t1 = math.sqrt(max(k / mag - 1.0, 1e-12)) / w
        d = (-ph - 2.0 * math.atan(w * t1)) / w
    elif structure == "ifopdt":
        t1 = math.sqrt(max((k / (w * mag)) ** 2 - 1.0, 1e-12)) / w
        d = (-ph - math.pi / 2.0 - math.atan(w * t1)) / w
    elif structure == "ufopdt":
        t1 = math.sqrt(max((k / mag) ** 2 - 1.0, 1e-12)) / w
        d = (-ph - math.pi + math.atan(w * t1)) / w
    else:
        t1 = math.sqrt(max((k / mag) ** 2 - 1.0, 1e-12)) / w
        d = (-ph - math.atan(w * t1)) / w
    return {"K": k, "T1": t1, "D": max(d, 1e-6 / w)}


def fit_harmonics(
    structure: str,
    omega: float,
    Y: ArrayLike,
    U: ArrayLike,
    ks: tuple[int, ...],
    *,
    gain: float | None = None,
    distinct_poles: bool = False,
    start: dict[str, float] | None = None,
) -> tuple[dict[str, float], float]:
    """Weighted least-squares fit of `structure` to the harmonics ``Y_k = G(j k w) U_k``.

    Parameters
    ----------
    structure : str
        'fopdt', 'sopdt', 'ipdt', 'ifopdt' or 'ufopdt'.
    omega : float
        Fundamental angular frequency (rad/s).
    Y, U : array_like of complex
        Output and input coefficients at the harmonics `ks`.
    ks : tuple of int
        Harmonic numbers (the first must be 1).
    gain : float, optional
        Known static gain (fixed in the fit); else it is fitted (IPDT always fits it).
    distinct_poles : bool
        SOPDT with two different lags ``T1 >= T2`` (needs harmonics beyond the first).
    start : dict, optional
        Starting parameters (default: closed forms from the fundamental).

    Returns
    -------
    (parameters, residual) : (dict, float)
        Parameters and the relative RMS residual ``|Y - G U| / |Y|``.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.harmonic import fit_harmonics, model_response
    >>> true = {"K": 1.0, "T1": 5.0, "D": 1.0}; w = 2 * np.pi / 5.39; ks = (1, 3, 5)
    >>> U = np.array([4 / (np.pi * k) for k in ks], dtype=complex)
    >>> Y = model_response("fopdt", true, w * np.array(ks)) * U
    >>> p, res = fit_harmonics("fopdt", w, Y, U, ks, gain=1.0)
    >>> round(p["T1"], 9), round(p["D"], 9)
    (5.0, 1.0)
    """
    Y = np.asarray(Y, dtype=np.complex128)
    U = np.asarray(U, dtype=np.complex128)
    wk = omega * np.asarray(ks, dtype=np.float64)
    g = Y / U
    if not np.all(np.isfinite(g)):
        raise IdentificationError("the relay input has no component at a requested harmonic.")
    g3 = complex(g[list(ks).index(3)]) if 3 in ks else None
    p0 = dict(start) if start else _initial(structure, omega, complex(g[0]), g3, gain)
    for name, val in list(p0.items()):
        if not (math.isfinite(val) and val > 0):
            p0[name] = 1.0 / omega if name != "K" else 1.0  # unusable start: a neutral one
    if gain is not None and structure != "ipdt":
        p0["K"] = gain
    names = list(parameter_names(structure, distinct_poles=distinct_poles))
    if "T2" in names and "T2" not in p0:
        p0["T2"] = p0["T1"] * 0.5
        p0["T1"] = p0["T1"] * 1.5
        p0["D"] = max(p0["D"] * 0.9, 1e-9)
    free = [n for n in names if not (n == "K" and gain is not None and structure != "ipdt")]
    if 2 * len(ks) < len(free):
        raise IdentificationError(
            f"{len(free)} parameters cannot be fitted to {len(ks)} harmonic(s); use more harmonics."
        )
    scale = np.sqrt(np.sum(np.abs(Y) ** 2))
    d_floor = 1e-9 / omega

    def unpack(z: NDArray[np.float64]) -> dict[str, float]:
        p = dict(p0)
        for n, v in zip(free, z, strict=True):
            p[n] = math.exp(min(v, 700.0)) if n != "D" else d_floor + v * v
        return p

    def resid(z: NDArray[np.float64]) -> NDArray[np.float64]:
        r = (Y - model_response(structure, unpack(z), wk) * U) / scale
        return np.concatenate([r.real, r.imag])

    z0 = np.array([math.log(p0[n]) if n != "D" else math.sqrt(max(p0[n] - d_floor, 0.0)) for n in free])
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            sol = least_squares(resid, z0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=4000)
    except (ValueError, OverflowError, np.linalg.LinAlgError) as err:
        raise IdentificationError(f"the harmonic fit failed ({err}); the data do not look like a "
                                  f"{structure} relay limit cycle.") from None
    p = unpack(sol.x)
    if not all(math.isfinite(v) for v in p.values()):
        raise IdentificationError(f"the harmonic fit diverged; the data do not look like a {structure} "
                                  "relay limit cycle.")
    if "T2" in p and p["T2"] > p["T1"]:
        p["T1"], p["T2"] = p["T2"], p["T1"]
    with np.errstate(over="ignore", invalid="ignore"):
        res = float(np.sqrt(np.mean(resid(sol.x) ** 2) * 2.0))
    return {n: float(p[n]) for n in names}, res
