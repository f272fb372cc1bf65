"""Least squares of the exact model response against the recorded samples.

The model's output at the sample times is computed exactly from the relay's
switching instants (:mod:`.response`), so the fit is exact whatever the
sampling (20 samples per period as well as 5000) and whichever way the relay
switched (at the crossing, or at the samples). The parameters that enter
linearly, the static gain when unknown, the output at rest when unknown and the
free response of an unknown initial state, are solved for inside every residual
evaluation (variable projection, Golub & Pereyra 1973); the optimiser searches
only the lags and the dead time.

Two views of the same residual:

* the time domain (the ``fit`` method): every sample, optionally from rest;
* whole-period harmonics of the residual (the exact form of the ``harmonic``
  method): the residual's Fourier coefficients at ``k w`` over the settled
  cycles, which ignores offsets, drift and noise outside those frequencies.

The one-sigma uncertainty is the Gauss-Newton covariance at the optimum, scaled
by the residual's own variance, so a structure that does not fit gets wide
error bars, and widened by the residual's autocorrelation (a misfit is a
correlated residual, not white noise).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import IdentificationError
from relaytune.identification.response import InputSteps, free_response_basis, step_response_sum
from relaytune.identification.structures import from_free, get_structure, to_free
from relaytune.signals.switching import estimate_quantization

__all__ = [
    "MAX_EVAL_SAMPLES",
    "WaveformFit",
    "fit_response",
    "harmonic_projector",
    "profile_gain_sigma",
    "quantization_variance",
    "split_lags",
]

#: samples the residual is evaluated at (a uniform subset of a longer record; the steps stay exact)
MAX_EVAL_SAMPLES = 60_000


@dataclass(frozen=True)
class WaveformFit:
    """Result of :func:`fit_response`.

    Attributes
    ----------
    parameters : dict
        ``K``, the lags and ``D``.
    uncertainty : dict
        One-sigma per parameter (misfit included, see the module docstring).
    residual : float
        RMS residual relative to the RMS of the signal it fits.
    chi2 : float
        Residual variance over the noise variance, when the noise is known (NaN otherwise).
    cost : float
        Sum of the squared residual components, in the units of ``y`` squared.
    variance : float
        Variance of one residual component the uncertainty was scaled by (the residual's,
        at least the noise's).
    """

    parameters: dict[str, float]
    uncertainty: dict[str, float]
    residual: float
    chi2: float
    cost: float = math.nan
    variance: float = math.nan


def harmonic_projector(t: NDArray[np.float64], start: float, period: float, n_periods: int,
                       ks: tuple[int, ...]) -> NDArray[np.complex128]:
    """Rows ``(2/L) w_n e^{-j k w (t_n - start)}`` over whole periods: the trapezoid harmonics.

    Applied to samples on ``[start, start + n_periods period]`` it gives their
    one-sided Fourier coefficients; applied to a residual, the residual's.
    """
    length = n_periods * period
    inside = (t >= start) & (t <= start + length)
    tau = np.where(inside, t - start, 0.0)
    h = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    w = np.where(inside, w, 0.0)
    omega = 2.0 * math.pi / period
    return np.stack([(2.0 / length) * w * np.exp(-1j * k * omega * tau) for k in ks])


def _unpack_factory(names: list[str], d_floor: float) -> Callable[[NDArray[np.float64]], dict[str, float]]:
    def unpack(z: NDArray[np.float64]) -> dict[str, float]:
        out = {}
        for n, v in zip(names, z, strict=True):
            out[n] = from_free(n, float(v), d_floor)
        return out

    return unpack


def _pack(names: list[str], start: dict[str, float], d_floor: float) -> NDArray[np.float64]:
    z = []
    for n in names:
        z.append(to_free(n, float(start[n]), d_floor))
    return np.array(z)


def _autocorrelation_factor(r: NDArray[np.floating[Any]], lags: int) -> float:
    """``1 + 2 sum_k (1 - k/(L+1)) rho_k`` (Bartlett window): effective samples per independent one."""
    n = r.size
    if n < 8 or lags < 1:
        return 1.0
    r = r - r.mean()
    var = float(np.dot(r, r)) / n
    if not var > 0:
        return 1.0
    lags = min(lags, n // 4)
    # autocorrelation from the FFT (O(n log n)); zero-padded so it is not circular
    m = 1 << int(math.ceil(math.log2(2 * n)))
    spec = np.fft.rfft(r, m)
    acov = np.fft.irfft(spec * np.conj(spec), m)[: lags + 1] / n
    rho = acov[1:] / var
    k = np.arange(1, lags + 1)
    return float(max(1.0, 1.0 + 2.0 * np.sum((1.0 - k / (lags + 1.0)) * rho)))


def fit_response(
    structure: str,
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    steps: InputSteps,
    start: dict[str, float],
    *,
    gain: float | None,
    y0: float | None,
    free_state: bool,
    distinct_poles: bool = False,
    projector: NDArray[np.complex128] | None = None,
    noise_var: float | None = None,
    correlation_lags: int = 0,
    free_step_times: tuple[float, ...] = (),
    max_evaluations: int = 400,
    other_starts: tuple[dict[str, float], ...] = (),
) -> WaveformFit:
    """Fit `structure` to samples ``y(t)`` driven by the input `steps`.

    Parameters
    ----------
    structure : str
        'fopdt', 'sopdt', 'ipdt' or 'ifopdt'.
    t, y : ndarray
        Uniformly spaced evaluation times (s) and the measured output there.
    steps : InputSteps
        The plant input (deviation from the rest input) as steps.
    start : dict
        Starting parameters (K, lags, D).
    gain : float or None
        Known K (held fixed), else solved for.
    y0 : float or None
        Known output at rest, else solved for (a constant column).
    free_state : bool
        The record does not start at rest: the free response of an unknown initial
        state is solved for too (use samples after one period of the record).
    distinct_poles : bool
        SOPDT with ``T2``.
    projector : ndarray, optional
        Complex rows applied to the residual (e.g. :func:`harmonic_projector`); the
        least squares is then on ``projector @ residual``.
    noise_var : float, optional
        Variance of one projected residual component from noise alone; with it the
        uncertainty is scaled by ``max(1, chi2)`` instead of the raw residual variance.
    correlation_lags : int
        Lags (samples) of the residual autocorrelation that widen the time-domain
        uncertainty (0: none).
    free_step_times : tuple of float
        Instants of input steps of unknown size (e.g. the relay's start from an
        unknown rest input): each adds the unit step response there as a column.
    max_evaluations : int
        Residual evaluations the optimiser may use (a quick comparison needs fewer).
    other_starts : tuple of dict
        Further starting parameters: the optimiser starts from whichever of `start` and these
        has the smallest residual (a start near a wrong local minimum is not fatal).

    Returns
    -------
    WaveformFit

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.identification.response import InputSteps, step_response_sum
    >>> t = np.arange(0.0, 40.0, 0.25)
    >>> steps = InputSteps(np.array([0.0, 3.13, 6.9, 10.2]), np.array([1.0, -2.0, 2.0, -2.0]))
    >>> y = step_response_sum("fopdt", {"K": 1.5, "T1": 3.0, "D": 0.7}, steps, t)
    >>> fit = fit_response("fopdt", t, y, steps, {"K": 1.0, "T1": 2.0, "D": 0.5}, gain=None,
    ...                    y0=0.0, free_state=False)
    >>> [round(fit.parameters[k], 9) for k in ("K", "T1", "D")]
    [1.5, 3.0, 0.7]
    """
    from scipy.optimize import least_squares

    names_all = list(get_structure(structure).names(distinct_poles=distinct_poles))
    nonlin = [n for n in names_all if n != "K"]
    dt = float(t[1] - t[0])
    d_floor = 1e-9 * dt
    p0 = {n: float(start[n]) for n in names_all if n in start}
    if distinct_poles and "T2" not in p0:
        p0["T2"], p0["T1"] = 0.5 * p0["T1"], 1.5 * p0["T1"]
    unpack = _unpack_factory(nonlin, d_floor)
    proj = projector
    target = np.asarray(y, dtype=np.float64) - (0.0 if y0 is None else y0)
    scale = float(np.sqrt(np.mean((target - target.mean()) ** 2))) or 1.0
    tproj = None if proj is None else proj @ target

    def columns(q: dict[str, float]) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
        params = {**q, "K": 1.0}
        forced = step_response_sum(structure, params, steps, t)
        cols = []
        if gain is None:
            cols.append(forced)
        if free_step_times:
            unit = InputSteps(np.asarray(free_step_times, dtype=np.float64), np.ones(len(free_step_times)))
            cols.append(step_response_sum(structure, params, unit, t))
        if free_state:
            basis = free_response_basis(structure, params, t)
            cols.extend(basis[:, i] for i in range(basis.shape[1]) if i > 0 or y0 is None)
        elif y0 is None:
            cols.append(np.ones_like(t))
        return forced, cols

    def system(z: NDArray[np.float64]) -> tuple[NDArray[np.float64] | None, NDArray[np.float64]]:
        """The linear system ``b ~ A c`` of the linear parameters at nonlinear parameters `z`."""
        q = unpack(z)
        forced, cols = columns(q)
        if proj is not None and tproj is not None:  # both or neither
            rhs_p = tproj - (gain * (proj @ forced) if gain is not None else 0.0)
            mats = [proj @ c for c in cols]
            a = np.stack([np.concatenate([m.real, m.imag]) for m in mats], axis=1) if mats else None
            return a, np.concatenate([rhs_p.real, rhs_p.imag])
        rhs = target - (gain * forced if gain is not None else 0.0)
        return (np.stack(cols, axis=1) if cols else None), rhs

    def solve(z: NDArray[np.float64]) -> tuple[NDArray[np.floating[Any]], NDArray[np.floating[Any]]]:
        a, b = system(z)
        if a is None:
            return b / scale, np.zeros(0)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            # an overflowing model: no solution (LAPACK would print to the terminal, or stall on inf)
            return np.full(b.size, np.nan), np.full(a.shape[1], np.nan)
        coef, *_ = np.linalg.lstsq(a, b, rcond=None)
        return (b - a @ coef) / scale, coef

    def resid(z: NDArray[np.float64]) -> NDArray[np.floating[Any]]:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            r, _ = solve(z)
        return r if np.all(np.isfinite(r)) else np.full(r.size, 1e6)

    z0 = _pack(nonlin, p0, d_floor)
    candidates = [z0]
    if other_starts:
        def cost(z: NDArray[np.float64]) -> float:
            r = resid(z)
            return float(np.dot(r, r))

        candidates += [_pack(nonlin, {**p0, **{k: float(v) for k, v in o.items() if k in nonlin}}, d_floor)
                       for o in other_starts]
        candidates.sort(key=cost)
    # a family with parameters beyond the lags (damping, zero) has more than one valley: descend
    # from the best few starts, not the best one alone
    tries = 3 if get_structure(structure).extra_starts else 1
    sol = None
    for z_start in candidates[:tries]:
        try:
            found = least_squares(resid, z_start, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                                  max_nfev=max_evaluations)
        except (ValueError, np.linalg.LinAlgError) as err:
            if sol is None and z_start is candidates[min(tries, len(candidates)) - 1]:
                raise IdentificationError(f"the waveform fit of a {structure} model failed ({err}).") from None
            continue
        if sol is None or found.cost < sol.cost:
            sol = found
    if sol is None:
        raise IdentificationError(f"the waveform fit of a {structure} model failed from every start.")
    r, coef = solve(sol.x)
    params = unpack(sol.x)
    if gain is None:
        k_lin = float(coef[0])
        if not k_lin > 0:
            raise IdentificationError(
                f"the waveform fit found no {structure} model with a positive gain for this relay's "
                "action; check the sign of the loop (a reverse-acting process has K < 0)."
            )
        params["K"] = k_lin
    else:
        params["K"] = float(gain)
    if not all(math.isfinite(v) for v in params.values()):
        raise IdentificationError(f"the waveform fit of a {structure} model diverged.")
    unc = _uncertainty(sol.x, r, params, nonlin, gain is None, coef, scale, noise_var,
                       correlation_lags, proj is not None, system)
    if distinct_poles and params["T2"] > params["T1"]:
        params["T1"], params["T2"] = params["T2"], params["T1"]
        unc["T1"], unc["T2"] = unc["T2"], unc["T1"]
    denom = float(np.sqrt(np.mean(np.abs(tproj) ** 2))) if tproj is not None else scale
    rel = float(np.sqrt(np.mean(r ** 2)) * scale / denom) if denom > 0 else math.nan
    rss = float(np.dot(r, r)) * scale**2
    variance = rss / max(r.size - len(nonlin) - coef.size, 1)  # per residual component
    chi2 = math.nan
    if noise_var is not None and noise_var > 0:
        chi2 = variance / noise_var
        variance = max(variance, noise_var)
    ordered = {n: params[n] for n in names_all}
    return WaveformFit(parameters=ordered, uncertainty={n: unc[n] for n in names_all}, residual=rel,
                       chi2=chi2, cost=rss, variance=variance)


def _uncertainty(
    z: NDArray[np.float64], r: NDArray[np.floating[Any]], params: dict[str, float], nonlin: list[str],
    gain_free: bool, coef: NDArray[np.floating[Any]], scale: float, noise_var: float | None, lags: int,
    projected: bool,
    system: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64] | None, NDArray[np.float64]]],
) -> dict[str, float]:
    """One-sigma from the Jacobian of every parameter (nonlinear and linear) at the optimum."""
    a0, _ = system(z)
    ncoef = coef.size

    def model_resid(zz: NDArray[np.float64]) -> NDArray[np.float64]:
        a, b = system(zz)
        return b - (a @ coef if a is not None else 0.0)

    base = model_resid(z)
    cols = []
    for i, name in enumerate(nonlin):
        step = 1e-6 * max(abs(z[i]), 1e-3)
        zp = z.copy()
        zp[i] += step
        dz = (model_resid(zp) - base) / step
        # chain rule to the physical parameter (D = floor + z^2, lags = e^z)
        dpar_dz = 2.0 * z[i] if name == "D" else params[name]
        cols.append(dz / dpar_dz if dpar_dz != 0 else dz * 0.0)
    if a0 is not None:
        cols.extend(-a0[:, i] for i in range(ncoef))
    names = list(nonlin) + (["K"] if gain_free else [])
    unc = dict.fromkeys([*nonlin, "K"], math.nan)
    unc["K"] = math.nan if gain_free else 0.0
    dof = max(r.size - len(nonlin) - ncoef, 1)
    s2 = float(np.dot(r, r)) / dof * scale**2
    if noise_var is not None and noise_var > 0:
        s2 = max(s2, noise_var)
    elif not projected and lags > 0:
        s2 *= _autocorrelation_factor(r, lags)
    if not cols:
        return unc
    j = np.stack(cols, axis=1)
    with np.errstate(all="ignore"):
        cov = np.linalg.pinv(j.T @ j) * s2
    for i, name in enumerate(names):
        v = float(cov[i, i])
        unc[name] = math.sqrt(v) if math.isfinite(v) and v >= 0 else math.nan
    return unc


def split_lags(q: dict[str, float]) -> tuple[dict[str, float], ...]:
    """Starts with two lags 3:1 apart, beside two (nearly) equal ones.

    Two equal lags are a saddle of the distinct-pole fit (swapping them changes
    nothing), where the optimiser can stay.
    """
    t1, t2 = q.get("T1"), q.get("T2")
    if t1 is None or t2 is None or not (t1 > 0 and t2 > 0) or abs(t1 - t2) > 0.1 * max(t1, t2):
        return ()
    total = t1 + t2
    return ({**q, "T1": 0.75 * total, "T2": 0.25 * total},)


def profile_gain_sigma(fit: WaveformFit, run: Callable[[float, dict[str, float]], WaveformFit]) -> float:
    """K's one-sigma from the profile of the cost, at least the linearised one.

    With K unknown and no rest, K rests on the harmonics' shape alone; the valley of
    the cost along K can be far flatter (and more curved) than the Gauss-Newton
    covariance at the optimum says. The fit is repeated with K held at
    ``K +- 2 sigma`` and ``+- 4 sigma``; where the cost rises by less than the
    quadratic ``(dK/sigma)^2`` variances, sigma is widened to the ``dK`` whose rise
    is one variance (a side where the cost falls is a better fit the optimiser
    missed: sigma then covers that ``dK`` too).
    """
    k, sigma = fit.parameters["K"], fit.uncertainty["K"]
    s2 = fit.variance
    if not (math.isfinite(sigma) and sigma > 0 and math.isfinite(s2) and s2 > 0 and k > 0):
        return sigma
    widest = sigma
    for m in (2.0, 4.0):
        for side in (-1.0, 1.0):
            k_held = k + side * m * sigma
            if not k_held > 0:
                continue
            try:
                held = run(k_held, fit.parameters)
            except IdentificationError:
                continue
            rise = (held.cost - fit.cost) / s2
            delta = abs(k_held - k)
            widest = max(widest, delta / math.sqrt(rise) if rise > 1.0 else delta)
    return widest


def quantization_variance(y: NDArray[np.float64], period: float, dt: float) -> float:
    """Variance of one projected harmonic component from a quantised `y` (0 if not quantised).

    The quantisation error of a cycle sampled in step with the grid repeats every
    cycle, so unlike noise it does not average out over the cycles, and the cycles'
    scatter does not show it: each component keeps the error of one period,
    ``2 (q^2/12) dt / period`` for an ADC step ``q``.
    """
    q = estimate_quantization(y[:200_000])
    if not (q > 0 and period > 0 and dt > 0):
        return 0.0
    return 2.0 * (q * q / 12.0) * dt / period
