"""Harmonic identification: fit the model to ``G(j k w) = Y_k / U_k`` measured over whole periods.

The stationary limit cycle is the periodic response of the plant to the
periodic relay output, so every harmonic satisfies ``Y_k = G(j k w) U_k``
exactly, whatever the relay (hysteresis, bias, chattering) and without the
describing-function approximation. Measurement noise enters ``Y_k`` with the
same variance for every ``k``, so the least-squares fit minimises
``sum_k |Y_k - G(j k w; theta) U_k|^2`` (the ``U_k``-weighted fit of G).

=============================  ===================================================
:func:`cycle_harmonics`        per-cycle Fourier coefficients of y and u (:mod:`.cycle_harmonics`)
:func:`model_response`         ``G(j w)`` of a structure for a parameter vector
:func:`fit_harmonics`          weighted least-squares fit of a structure to G(j k w)
:func:`run_harmonic`           the ``harmonic`` method on a measured experiment
=============================  ===================================================

The trapezoid harmonics of sampled ``y`` are exact only for dense sampling; with
a relay decided at the samples, or fewer than a few hundred samples per period,
:func:`run_harmonic` refines the fit by comparing the harmonics of the data with
the same harmonics of the model's exact sampled response (:mod:`.waveform`),
which is exact at any sampling. The one-sigma uncertainty is the spread of the
per-cycle fits, widened by the misfit of the structure (the residual at the
harmonics against the per-cycle noise) and by the gain's own uncertainty.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune.exceptions import IdentificationError
from relaytune.identification.cycle_harmonics import CycleHarmonics, cycle_harmonics
from relaytune.identification.inputs import input_steps, is_two_level, merged_before, square_wave
from relaytune.identification.problem import Estimate, Problem
from relaytune.identification.response import TIME_DOMAIN_STRUCTURES
from relaytune.identification.structures import DOMAINS, from_free, get_structure, to_free
from relaytune.identification.waveform import (
    WaveformFit,
    fit_response,
    harmonic_projector,
    profile_gain_sigma,
    quantization_variance,
    split_lags,
)

__all__ = [
    "HARMONICS",
    "CycleHarmonics",
    "cycle_harmonics",
    "fit_harmonics",
    "harmonic_start",
    "model_response",
    "run_harmonic",
]

#: harmonics used by the harmonic method (odd ones carry a symmetric relay's power, 2 a bias)
HARMONICS = (1, 2, 3, 5)
#: below this many samples per period (or with a relay decided at the samples) the fit is exact
EXACT_BELOW_SAMPLES_PER_PERIOD = 400
#: samples the exact refinement evaluates the model at (both data and model use the same ones,
#: so a subset is still exact; it only averages less noise than all of them)
_REFINE_SAMPLES = 20_000
#: settled cycles the harmonics are pooled over, the last of the record
MAX_CYCLES = 100


def model_response(structure: str, p: dict[str, float], w: ArrayLike) -> NDArray[np.complex128]:
    """``G(j w)`` of `structure` with parameters `p` (keys K, T1, D, optional T2).

    Examples
    --------
    >>> from relaytune.identification.harmonic import model_response
    >>> complex(model_response("fopdt", {"K": 1.0, "T1": 1.0, "D": 0.0}, 1.0))
    (0.5-0.5j)
    """
    return get_structure(structure).build(p).frequency_response(w)


def _initial(structure: str, w: float, g1: complex, g3: complex | None, gain: float | None) -> dict[str, float]:
    """Closed-form start from the fundamental (and the 3rd harmonic when K is unknown)."""
    mag = abs(g1)
    ph = math.atan2(g1.imag, g1.real)
    if ph > 0:
        ph -= 2.0 * math.pi  # the relay oscillates near -180 deg: take the branch in (-2pi, 0]
    if structure == "ipdt":
        return {"K": mag * w, "D": max((-ph - math.pi / 2) / w, 0.0)}
    if get_structure(structure).extra_starts:
        # a family containing the repeated-pole SOPDT starts there (its `starts` add the rest)
        return _initial("sopdt", w, g1, g3, gain)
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
        A name of :data:`~relaytune.identification.structures.STRUCTURES`.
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
    st = get_structure(structure)
    names = list(st.names(distinct_poles=distinct_poles))
    free = [n for n in names if not (n == "K" and gain is not None and structure != "ipdt")]
    if 2 * len(ks) < len(free):
        raise IdentificationError(
            f"{len(free)} parameters cannot be fitted to {len(ks)} harmonic(s); use more harmonics."
        )
    starts = [dict(start)] if start else st.starts(_initial(structure, omega, complex(g[0]), g3, gain))
    best: tuple[dict[str, float], float] | None = None
    failure: IdentificationError | None = None
    for p0 in starts:
        try:
            found = _solve_harmonics(structure, omega, Y, U, wk, p0, names, free, gain)
        except IdentificationError as err:
            failure = err
            continue
        if best is None or found[1] < best[1]:
            best = found
    if best is None:
        assert failure is not None
        raise failure
    return best


def _solve_harmonics(structure: str, omega: float, Y: NDArray[np.complex128], U: NDArray[np.complex128],
                     wk: NDArray[np.float64], start: dict[str, float], names: list[str], free: list[str],
                     gain: float | None) -> tuple[dict[str, float], float]:
    """One Levenberg-Marquardt run of :func:`fit_harmonics` from `start`."""
    from scipy.optimize import least_squares

    p0 = dict(start)
    for name, val in list(p0.items()):
        if not math.isfinite(val) or (DOMAINS.get(name) != "real" and val <= 0):
            p0[name] = {"K": 1.0, "zeta": 1.0, "T0": 0.0}.get(name, 1.0 / omega)  # unusable: a neutral start
    if gain is not None and structure != "ipdt":
        p0["K"] = gain
    if "T2" in names and "T2" not in p0:
        p0["T2"] = p0["T1"] * 0.5
        p0["T1"] = p0["T1"] * 1.5
        p0["D"] = max(p0["D"] * 0.9, 1e-9)
    scale = np.sqrt(np.sum(np.abs(Y) ** 2))
    d_floor = 1e-9 / omega

    def unpack(z: NDArray[np.float64]) -> dict[str, float]:
        p = dict(p0)
        for n, v in zip(free, z, strict=True):
            p[n] = from_free(n, v, d_floor)
        return p

    def resid(z: NDArray[np.float64]) -> NDArray[np.float64]:
        r = (Y - model_response(structure, unpack(z), wk) * U) / scale
        return np.concatenate([r.real, r.imag])

    z0 = np.array([to_free(n, p0[n], d_floor) for n in free])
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


def _eval_grid(t: NDArray[np.float64], start: float, end: float, most: int) -> NDArray[np.intp]:
    """Uniformly strided sample indices on ``[start, end]`` (at most `most`)."""
    i0, i1 = np.searchsorted(t, [start, end])
    stride = max(1, (int(i1) - int(i0)) // most + 1)
    return np.arange(int(i0), int(i1), stride)


def _exact_refine(p: Problem, params: dict[str, float], ks: tuple[int, ...], noise_var: float | None,
                  start_at: Callable[[float], dict[str, float]] | None = None,
                  ) -> tuple[dict[str, float], float, float, dict[str, float]]:
    """The harmonics of the model's exact sampled response fitted to the data's (see the module)."""
    rec, lc = p.recording, p.cycle
    assert rec is not None
    starts = _recent(lc.cycle_starts)
    rest = p.operating_point if p.at_rest else None  # a known rest point, (u0, y0)
    at_rest = rest is not None
    if not at_rest:
        # whole cycles that start a period after the record: before that, inputs from before
        # the record (unknown) still arrive through the dead time
        starts = starts[starts >= float(rec.t[0]) + float(lc.period)]
        if starts.size < 2:
            raise IdentificationError("too few cycles a period after the record's start for the "
                                      "exact harmonics.")
    s0, s1 = float(starts[0]), float(starts[-1])
    n_periods = starts.size - 1
    period = (s1 - s0) / n_periods
    idx = _eval_grid(rec.t, s0, s1 + 0.5 * rec.dt, _REFINE_SAMPLES)
    t, y = rec.t[idx], rec.y[idx]
    if t.size < 8:
        raise IdentificationError("too few samples in the settled cycles for the harmonic method.")
    u0 = p.operating_point[0] if p.operating_point is not None else float(lc.relay_bias)
    proj = harmonic_projector(t, s0, period, n_periods, ks)
    steps = input_steps(p, u0)
    if not at_rest:  # the free state absorbs what the steps before the window leave
        steps = merged_before(steps, s0 - float(lc.period))
    def run(gain: float | None, begin: dict[str, float]) -> WaveformFit:
        others: tuple[dict[str, float], ...] = ()
        if gain is not None and p.gain is None:  # K held for its profile: start from that K too
            others = split_lags(begin)
            if start_at is not None:
                with contextlib.suppress(IdentificationError):
                    others = (*others, start_at(gain))
        return fit_response(p.structure.name, t, y, steps, begin, gain=gain,
                            y0=rest[1] if rest is not None else None, free_state=not at_rest,
                            distinct_poles=p.distinct_poles, projector=proj, noise_var=noise_var,
                            max_evaluations=150, other_starts=others)

    fit = run(p.gain, params)
    unc = dict(fit.uncertainty)
    if p.gain is None and not at_rest:
        unc["K"] = profile_gain_sigma(fit, run)
    return fit.parameters, fit.residual, fit.chi2, unc


def _recent(starts: NDArray[np.float64]) -> NDArray[np.float64]:
    """The last `MAX_CYCLES` cycles' starts: the pooled harmonics' noise falls as 1/sqrt(cycles),
    so more only multiply the time of a long log (thousands of per-cycle windows)."""
    return starts[-(MAX_CYCLES + 1):]


def harmonic_start(p: Problem) -> dict[str, float]:
    """The classic harmonic fit alone: a good start for the exact fits (no uncertainty, no refinement)."""
    rec, lc, s = p.recording, p.cycle, p.structure
    if not p.has_waveform or rec is None or rec.u is None:
        raise IdentificationError("the harmonic start needs the recorded plant input `u`.")
    sw = square_wave(p) if is_two_level(p) and p.pid is None else None
    ch = cycle_harmonics(rec.t, rec.y, rec.u, _recent(lc.cycle_starts), HARMONICS, switches=sw)
    w, Y, U = ch.pooled()
    use = [i for i in range(len(HARMONICS)) if abs(U[i]) > 1e-6 * abs(U[0])]
    fixed = p.gain if not s.integrating else None
    params, _ = fit_harmonics(s.name, w, Y[use], U[use], tuple(HARMONICS[i] for i in use), gain=fixed,
                              distinct_poles=p.distinct_poles)
    return params


def run_harmonic(p: Problem) -> Estimate:
    """The ``harmonic`` method: fit ``G(j k w) = Y_k/U_k`` over the settled cycles.

    Raises
    ------
    IdentificationError
        Without a recorded ``u`` and settled cycles, or if no model of the structure fits.
    """
    if not p.has_waveform:
        raise IdentificationError(
            "the harmonic method needs the recorded plant input `u` and the cycles; the data have "
            "none (identify from the record, or use method 'exact')."
        )
    rec, lc, s = p.recording, p.cycle, p.structure
    assert rec is not None
    assert rec.u is not None
    sw = square_wave(p) if is_two_level(p) and p.pid is None else None
    starts = _recent(lc.cycle_starts)
    ch = cycle_harmonics(rec.t, rec.y, rec.u, starts, HARMONICS, switches=sw)
    w, Y, U = ch.pooled()
    use = [i for i in range(len(HARMONICS)) if abs(U[i]) > 1e-6 * abs(U[0])]
    ks = tuple(HARMONICS[i] for i in use)
    fixed = p.gain if not s.integrating else None
    params, residual = fit_harmonics(s.name, w, Y[use], U[use], ks, gain=fixed,
                                     distinct_poles=p.distinct_poles)
    n = ch.n_cycles
    # noise of the pooled coefficients from the scatter of the cycles (sum of n cycles)
    var_k = np.var(ch.Y[:, use], axis=0, ddof=1) * n if n >= 2 else np.full(len(use), np.nan)
    chi2 = math.nan
    notes: list[str] = []
    detail = ""
    exact = (s.name in TIME_DOMAIN_STRUCTURES and p.pid is None and sw is not None
             and (p.switching == "sample" or p.samples_per_period < EXACT_BELOW_SAMPLES_PER_PERIOD))
    if exact:
        # noise per projected component: the pooled variance divided into (2/L)-normalised units
        length = float(starts[-1] - starts[0])
        nv = float(np.nanmean(var_k)) * (2.0 / length) ** 2 / 2.0 if n >= 2 else None
        nv_q = quantization_variance(rec.y, float(lc.period), float(rec.t[1] - rec.t[0]))
        if nv_q > 0:
            nv = nv_q if nv is None or not math.isfinite(nv) else nv + nv_q
        try:
            def start_at(k: float) -> dict[str, float]:  # the classic fit with K held at k
                return fit_harmonics(s.name, w, Y[use], U[use], ks, gain=k, distinct_poles=p.distinct_poles)[0]

            params, residual, chi2, misfit = _exact_refine(p, params, ks, nv, start_at)
            detail = (f" Exact sampled-data harmonics ({p.samples_per_period:.0f} samples per period, "
                      f"relay switching {'at the samples' if p.switching == 'sample' else 'between them'}).")
        except IdentificationError as exc:
            exact = False
            notes.append(f"the exact sampled-data harmonics were not used ({exc}); the trapezoid "
                         "harmonics carry a quadrature error of order (samples per period)^-2.")
    else:
        g_fit = model_response(s.name, params, w * np.array(ks)) * U[use]
        if n >= 2 and np.all(var_k > 0):
            dof = max(2 * len(ks) - len(params) + (1 if fixed is not None else 0), 1)
            chi2 = float(np.sum(np.abs(Y[use] - g_fit) ** 2 / var_k) / dof)
    unc = _per_cycle_spread(p, ch, use, ks, params, fixed)
    if not exact:
        # the structure's misfit: the Gauss-Newton covariance scaled by the residual at the harmonics
        misfit = _misfit_sigma(s.name, w, Y[use], U[use], ks, params, fixed, p.distinct_poles)
    for name, sm in misfit.items():
        if math.isfinite(sm):
            base = unc.get(name, math.nan)
            unc[name] = math.hypot(base if math.isfinite(base) else 0.0, sm)
    if residual > 0.01 and (not math.isfinite(chi2) or chi2 > 9.0):
        notes.append(f"the {s.name} model misses the measured harmonics by {100 * residual:.2g} % "
                     "(more than the noise explains): the uncertainty includes that misfit; another "
                     "structure may fit better.")
    if fixed is not None and p.gain_cycles is not None and p.gain_cycles.size >= 2:
        _add_gain_uncertainty(p, ch, use, ks, params, unc, w, Y, U)
    if fixed is not None:
        unc["K"] = 0.0 if p.gain_source == "given" else unc.get("K", 0.0)
        if p.gain_source == "biased-relay" and (p.gain_cycles is None or p.gain_cycles.size < 2):
            unc["K"] = math.nan  # one cycle's mean has no spread to tell its error by
    source = None if fixed is not None else "fit"
    return Estimate(params, unc, residual=residual, gain_source=source, notes=tuple(notes),
                    detail=detail, extra={"chi2": chi2})


def _misfit_sigma(structure: str, omega: float, Y: NDArray[np.complex128], U: NDArray[np.complex128],
                  ks: tuple[int, ...], params: dict[str, float], fixed: float | None,
                  distinct: bool) -> dict[str, float]:
    """One-sigma of each fitted parameter from the residual left at the harmonics (misfit)."""
    names = [n for n in get_structure(structure).names(distinct_poles=distinct)
             if not (n == "K" and fixed is not None)]
    wk = omega * np.asarray(ks, dtype=np.float64)

    def resid(q: dict[str, float]) -> NDArray[np.float64]:
        r = Y - model_response(structure, q, wk) * U
        return np.concatenate([r.real, r.imag])

    r0 = resid(params)
    dof = r0.size - len(names)
    if dof <= 0:
        return dict.fromkeys(names, math.nan)
    cols = []
    for n in names:
        step = 1e-7 * max(abs(params[n]), 1e-9)
        cols.append((resid({**params, n: params[n] + step}) - r0) / step)
    j = np.stack(cols, axis=1)
    s2 = float(np.dot(r0, r0)) / dof
    with np.errstate(all="ignore"):
        cov = np.linalg.pinv(j.T @ j) * s2
    return {n: (math.sqrt(cov[i, i]) if cov[i, i] >= 0 else math.nan) for i, n in enumerate(names)}


def _per_cycle_spread(p: Problem, ch: CycleHarmonics, use: list[int], ks: tuple[int, ...],
                      params: dict[str, float], fixed: float | None) -> dict[str, float]:
    """Standard error of the mean of the same fit on every cycle.

    Each cycle's fit is one Gauss-Newton step from the pooled optimum (the cycles
    differ from the pool by noise only, so the step is the fit to first order):
    ``d theta_i = -(J_i^T J_i)^+ J_i^T r_i`` with the cycle's own frequency and input.
    """
    names = [n for n in get_structure(p.structure.name).names(distinct_poles=p.distinct_poles)
             if not (n == "K" and fixed is not None)]
    ks_arr = np.asarray(ks, dtype=np.float64)
    steps = {n: 1e-7 * max(abs(params[n]), 1e-9) for n in names}
    shifted = {n: {**params, n: params[n] + steps[n]} for n in names}
    deltas = []
    for i in range(ch.n_cycles):
        wk = float(ch.omega[i]) * ks_arr
        yi, ui = ch.Y[i, use], ch.U[i, use]
        g0 = model_response(p.structure.name, params, wk)
        r0 = yi - g0 * ui
        cols = [((model_response(p.structure.name, shifted[n], wk) - g0) / steps[n]) * ui for n in names]
        j = np.stack([np.concatenate([c.real, c.imag]) for c in cols], axis=1)
        rr = np.concatenate([r0.real, r0.imag])
        with np.errstate(all="ignore"):
            d, *_ = np.linalg.lstsq(j, rr, rcond=None)
        if np.all(np.isfinite(d)):
            deltas.append(d)
    n = len(deltas)
    unc = dict.fromkeys(params, math.nan)
    if fixed is not None:
        unc["K"] = math.nan
    if n >= 2:
        sd = np.std(np.stack(deltas), axis=0, ddof=1) / math.sqrt(n)
        for name, v in zip(names, sd, strict=True):
            unc[name] = float(v) if math.isfinite(v) else math.nan
    return unc


def _add_gain_uncertainty(p: Problem, ch: CycleHarmonics, use: list[int], ks: tuple[int, ...],
                          params: dict[str, float], unc: dict[str, float], w: float,
                          Y: NDArray[np.complex128], U: NDArray[np.complex128]) -> None:
    """Carry the biased-relay gain's standard error into the lags and dead time."""
    assert p.gain_cycles is not None
    assert p.gain is not None
    sk = p.gain_error
    if not (sk > 0 and math.isfinite(sk)):
        return
    try:
        q, _ = fit_harmonics(p.structure.name, w, Y[use], U[use], ks, gain=p.gain + sk,
                             distinct_poles=p.distinct_poles, start=params)
    except IdentificationError:
        return
    for name, value in params.items():
        if name == "K":
            unc["K"] = math.hypot(unc.get("K", 0.0) if math.isfinite(unc.get("K", math.nan)) else 0.0, sk)
        elif math.isfinite(unc.get(name, math.nan)):
            unc[name] = math.hypot(unc[name], q[name] - value)
