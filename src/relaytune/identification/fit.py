"""Least-squares fit of a model's simulated response to the whole recorded waveform.

The model is driven by the recorded plant input from rest at the operating
point and simulated exactly (zero-order hold, dead time split at fractional
samples, :mod:`relaytune.plants._discretize`); ``scipy.optimize.least_squares``
adjusts ``K`` (unless known), ``T1``, ``D`` and ``T2``. Using the transient as
well as the cycles makes the static gain identifiable from a symmetric relay
test, and distinct-pole SOPDT models need nothing but the record. The
uncertainty is the Gauss-Newton covariance ``s^2 (J^T J)^-1`` at the optimum
(white-residual assumption, stated in the result).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.signal import lfilter, ss2tf

from relaytune.exceptions import IdentificationError, InvalidDataError
from relaytune.identification.result import build_model
from relaytune.plants._discretize import discretize

__all__ = ["fit_waveform", "simulate_model"]

#: at most this many samples enter the residual (the simulation always runs at full rate)
MAX_RESIDUAL_SAMPLES = 60_000


def _interval_means(t: NDArray[np.float64], u: NDArray[np.float64], switches) -> NDArray[np.float64]:
    """Mean of the plant input over each sample interval ``[t_k, t_k+1)``.

    With the relay's switching instants the square wave is integrated exactly,
    so the zero-order-hold model sees the right input area in the interval
    instead of a switch up to one sample late (the remaining timing error within
    the sample is of order ``(dt/T)^2``).
    """
    if switches is None:
        return 0.5 * (u[:-1] + u[1:])
    times, levels, initial = switches
    edges = np.concatenate([[t[0]], times, [t[-1]]])
    levs = np.concatenate([[initial], levels])
    # cumulative integral of the square wave at every sample time
    cum_edges = np.concatenate([[0.0], np.cumsum(levs * np.diff(edges))])
    j = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, levs.size - 1)
    cum = cum_edges[j] + levs[j] * (t - edges[j])
    return np.diff(cum) / np.diff(t)


def simulate_model(structure: str, params: dict[str, float], t: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Response from rest of a model to interval-mean inputs `v` (``len(t) - 1`` values).

    Parameters
    ----------
    structure : str
        Model structure.
    params : dict
        K, T1, D (and T2).
    t : array_like
        Uniform sample times.
    v : array_like
        Input (deviation from the operating point) held over each interval.

    Returns
    -------
    ndarray
        Output deviation at every sample time.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.fit import simulate_model
    >>> t = np.linspace(0.0, 5.0, 501)
    >>> y = simulate_model("fopdt", {"K": 2.0, "T1": 1.0, "D": 1.0}, t, np.ones(500))
    >>> abs(float(y[-1]) - 2 * (1 - float(np.exp(-4.0)))) < 1e-12
    True
    """
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    dt = float(t[1] - t[0])
    disc = discretize(build_model(structure, params).state_space(), dt)
    n = t.size
    y = np.zeros(n)
    _, a = ss2tf(disc.Phi, disc.G2.reshape(-1, 1), disc.C.reshape(1, -1), np.zeros((1, 1)))
    for gvec, shift in ((disc.G2, disc.m), (disc.G1, disc.m + 1)):
        if not np.any(gvec):
            continue
        b, _ = ss2tf(disc.Phi, gvec.reshape(-1, 1), disc.C.reshape(1, -1), np.zeros((1, 1)))
        # x[k+1] = Phi x[k] + g v[k - shift]  ->  y[k] = C x[k]
        src = np.zeros(n)
        if shift < n - 1:
            src[shift:n - 1] = v[: n - 1 - shift]
        y += lfilter(b[0], a, src)
    return y


def fit_waveform(
    structure: str,
    t: ArrayLike,
    y: ArrayLike,
    u: ArrayLike,
    start: dict[str, float],
    *,
    gain: float | None = None,
    operating_point: tuple[float, float] = (0.0, 0.0),
    distinct_poles: bool = False,
    switches=None,
) -> tuple[dict[str, float], dict[str, float], float]:
    """Fit `structure` to the whole record ``y(t)`` driven by ``u(t)`` from rest.

    Parameters
    ----------
    structure : str
        'fopdt', 'sopdt', 'ipdt', 'ifopdt' or 'ufopdt'.
    t, y, u : array_like
        Uniformly sampled record that starts at rest at `operating_point`.
    start : dict
        Starting parameters (e.g. from the harmonic method).
    gain : float, optional
        Known static gain (held fixed); else fitted.
    operating_point : (float, float)
        ``(u0, y0)`` at rest before the experiment.
    distinct_poles : bool
        Fit ``T2`` as well (SOPDT).
    switches : tuple, optional
        Relay switching instants (:func:`relaytune.identification.harmonic.relay_switches`).

    Returns
    -------
    (parameters, uncertainty, residual) : (dict, dict, float)
        Parameters, their one-sigma Gauss-Newton uncertainty, and the RMS residual
        relative to the RMS of ``y - y0``.

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.fit import fit_waveform, simulate_model
    >>> t = np.linspace(0.0, 40.0, 4001); u = np.sign(np.sin(t))
    >>> true = {"K": 1.5, "T1": 3.0, "D": 0.7}
    >>> y = simulate_model("fopdt", true, t, 0.5 * (u[:-1] + u[1:]))
    >>> p, s, r = fit_waveform("fopdt", t, y, u, {"K": 1.0, "T1": 2.0, "D": 0.5})
    >>> [round(p[k], 6) for k in ("K", "T1", "D")]
    [1.5, 3.0, 0.7]
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    if t.size < 10:
        raise InvalidDataError(f"`t` must hold at least 10 samples for a waveform fit; got {t.size}.")
    steps = np.diff(t)
    if np.ptp(steps) > 1e-6 * steps.mean():
        raise InvalidDataError("the waveform fit needs uniform sampling; resample the record first.")
    u0, y0 = operating_point
    v = _interval_means(t, u, switches) - u0
    dy = y - y0
    names = ["K", "T1", "D"] if structure != "ipdt" else ["K", "D"]
    if structure == "sopdt" and distinct_poles:
        names.insert(2, "T2")
    free = [n for n in names if not (n == "K" and gain is not None)]
    p0 = {n: float(start[n]) for n in names if n in start}
    if "T2" in names and "T2" not in p0:
        p0["T2"] = 0.5 * p0["T1"]
    if gain is not None:
        p0["K"] = float(gain)
    stride = max(1, t.size // MAX_RESIDUAL_SAMPLES)
    scale = float(np.sqrt(np.mean(dy[::stride] ** 2))) or 1.0
    dt = float(steps.mean())

    def unpack(z):
        p = dict(p0)
        for n, val in zip(free, z, strict=True):
            p[n] = math.exp(val) if n != "D" else dt * 1e-6 + val * val
        return p

    def resid(z):
        return (simulate_model(structure, unpack(z), t, v) - dy)[::stride] / scale

    z0 = np.array([math.log(p0[n]) if n != "D" else math.sqrt(max(p0[n], 0.0)) for n in free])
    try:
        sol = least_squares(resid, z0, method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                            max_nfev=300)
    except (ValueError, np.linalg.LinAlgError) as err:
        raise IdentificationError(f"the waveform fit failed: {err}") from None
    p = unpack(sol.x)
    r = sol.fun
    dof = max(r.size - len(free), 1)
    s2 = float(r @ r) / dof
    jac = sol.jac
    try:
        cov = np.linalg.inv(jac.T @ jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((len(free), len(free)), np.nan)
    unc: dict[str, float] = {}
    for i, n in enumerate(free):
        sd = math.sqrt(max(cov[i, i], 0.0))
        unc[n] = p[n] * sd if n != "D" else 2.0 * math.sqrt(max(p["D"], 0.0)) * sd
    if gain is not None:
        unc["K"] = 0.0
    if "T2" in p and p["T2"] > p["T1"]:
        p["T1"], p["T2"] = p["T2"], p["T1"]
        unc["T1"], unc["T2"] = unc["T2"], unc["T1"]
    residual = float(np.sqrt(np.mean(r**2)))
    return {n: float(p[n]) for n in names}, unc, residual
