"""One entry point for identification: data in, :class:`Identification` out.

``identify`` takes a recorded experiment (or a measured limit cycle), picks
the relay parameters, the static gain and the method, and returns the model
with an uncertainty per parameter and the reasons for every choice.
``identify_from_values`` does the same from the reference's hardware numbers
``(A_p, T, h)`` alone. Method selection (``method='auto'``) lives in
:mod:`relaytune.identification.auto`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from relaytune._validation import as_float, check_choice, check_nonnegative, check_positive
from relaytune.exceptions import IdentificationError, InvalidParameterError
from relaytune.identification import describing as df
from relaytune.identification import exact as ex
from relaytune.identification.auto import choose_method
from relaytune.identification.fit import fit_waveform
from relaytune.identification.harmonic import cycle_harmonics, fit_harmonics, relay_switches
from relaytune.identification.invert import invert_limit_cycle
from relaytune.identification.measured import MeasuredCycle, measure
from relaytune.identification.online import identify_online
from relaytune.identification.result import STRUCTURES, Identification, build_model
from relaytune.identification.ultimate import ultimate_point
from relaytune.relay import PID, Relay
from relaytune.signals import Recording

__all__ = ["METHODS", "STRUCTURES", "identify", "identify_from_values"]

METHODS = ("df", "df-thesis", "exact", "harmonic", "fit", "auto")
#: harmonics used by the harmonic method (odd ones carry a symmetric relay's power)
HARMONICS = (1, 2, 3, 5)


def _closed_form(method: str, structure: str, h: float, a: float, period: float, k: float,
                 eps: float) -> dict[str, float]:
    """The df / df-thesis / exact closed forms for a symmetric relay."""
    if method == "df-thesis":
        if structure != "sopdt":
            raise InvalidParameterError(
                f"`method` 'df-thesis' is the reference's SOPDT formula (eqs. 3.12-3.13); got "
                f"`model`={structure!r}. Use `method='df'` for other structures."
            )
        t1, d = df.df_thesis_sopdt(h, a, period, k)
        return {"K": k, "T1": t1, "D": d}
    if structure == "ipdt":
        kk, d = (df.df_ipdt if method == "df" else ex.exact_ipdt)(h, a, period, hysteresis=eps)
        return {"K": kk, "D": d}
    if method == "df":
        fn = {"fopdt": df.df_fopdt, "sopdt": df.df_sopdt, "ifopdt": df.df_ifopdt,
              "ufopdt": df.df_ufopdt}[structure]
        t1, d = fn(h, a, period, k, hysteresis=eps)
        return {"K": k, "T1": t1, "D": d}
    if structure == "fopdt":
        t1, d = ex.exact_fopdt(h, a, period, k, hysteresis=eps)
        return {"K": k, "T1": t1, "D": d}
    if eps == 0.0:
        fn = {"sopdt": ex.exact_sopdt, "ifopdt": ex.exact_ifopdt, "ufopdt": ex.exact_ufopdt}[structure]
        t1, d = fn(h, a, period, k)
        return {"K": k, "T1": t1, "D": d}
    start = _closed_form("df", structure, h, a, period, k, eps)
    return invert_limit_cycle(structure, Relay(amplitude=h, hysteresis=eps), k, period=period,
                              amplitude=a, start=start)


def _propagate(fn, x: dict[str, float], sx: dict[str, float]) -> dict[str, float]:
    """First-order propagation of independent input uncertainties through `fn`."""
    base = fn(**x)
    var = dict.fromkeys(base, 0.0)
    for name, s in sx.items():
        if not (s > 0 and math.isfinite(s)):
            continue
        step = 1e-6 * abs(x[name])
        try:
            hi = fn(**{**x, name: x[name] + step})
        except IdentificationError:
            continue
        for n in base:
            var[n] += ((hi[n] - base[n]) / step * s) ** 2
    return {n: math.sqrt(v) for n, v in var.items()}


def identify_from_values(
    amplitude: float,
    period: float,
    relay_height: float,
    *,
    gain: float | None = 1.0,
    model: str = "fopdt",
    method: str = "df",
    hysteresis: float = 0.0,
) -> Identification:
    """Identify a model from the limit cycle's amplitude and period alone (the reference's way).

    Parameters
    ----------
    amplitude : float
        Peak amplitude ``A_p`` of the output oscillation.
    period : float
        Full period ``T`` in seconds.
    relay_height : float
        Relay height ``h``.
    gain : float or None
        Static gain ``K`` (the reference measures it in a steady-state test);
        None assumes 1 and says so. Ignored for IPDT (identified).
    model : str
        One of :data:`STRUCTURES`.
    method : {'df', 'df-thesis', 'exact', 'auto'}
        ``auto`` picks ``exact``.
    hysteresis : float
        Relay hysteresis (output units).

    Returns
    -------
    Identification

    Examples
    --------
    >>> from relaytune.identification import identify_from_values
    >>> r = identify_from_values(0.0655, 2.5988, 6.0, model="fopdt", method="df")
    >>> round(r.parameters["T1"], 3), round(r.parameters["D"], 4)
    (48.239, 0.6532)
    """
    a = check_positive("amplitude", amplitude)
    period = check_positive("period", period, unit="seconds")
    h = check_positive("relay_height", relay_height)
    eps = check_nonnegative("hysteresis", hysteresis)
    structure = check_choice("model", model, STRUCTURES)
    method = check_choice("method", method, ("df", "df-thesis", "exact", "auto"))
    warns: list[str] = []
    if gain is None:
        k, source = 1.0, "assumed"
        warns.append("static gain not given: K = 1 assumed (give --gain from a steady-state test).")
    else:
        k, source = check_positive("gain", gain), "given"
    if structure == "ipdt":
        source = "fit"
    if method == "auto":
        method = "exact"
        reason = ("auto: only (amplitude, period) are known, and the exact limit-cycle relations "
                  "invert them without the describing-function approximation.")
    else:
        reason = {"df": "describing-function balance (reference eqs. 3.5-3.6 for FOPDT).",
                  "df-thesis": "the reference's SOPDT eqs. 3.12-3.13 as printed (not a valid "
                               "inversion: see docs/reference-discrepancies.md).",
                  "exact": "exact limit-cycle relations of the relay loop."}[method]
    if method == "df-thesis":
        warns.append("df-thesis reproduces the reference's Table 5.2 but is not a valid SOPDT "
                     "inversion; use 'exact' or 'df' for identification.")
    params = _closed_form(method, structure, h, a, period, k, eps)
    model_ = build_model(structure, params)
    unc = dict.fromkeys(params, math.nan)
    if source == "given":
        unc["K"] = 0.0
    return Identification(
        model=model_, structure=structure, method=method, parameters=params, uncertainty=unc,
        gain_source=source, residual=0.0, reason=reason, warnings=tuple(warns),
        limit_cycle={"amplitude": a, "period": period, "cycles": None},
        ultimate=ultimate_point(model_, h, a, period),
        relay={"amplitude": h, "hysteresis": eps, "bias": 0.0},
    )


def _operating_point(rec: Recording | None, given) -> tuple[float, float] | None:
    if given is not None:
        try:
            u0, y0 = given
        except (TypeError, ValueError):
            raise InvalidParameterError(f"`operating_point` must be a pair (u0, y0); got {given!r}.") from None
        return as_float("operating_point[0]", u0), as_float("operating_point[1]", y0)
    meta = dict(rec.metadata) if rec is not None else {}
    op = (meta.get("settings") or {}).get("operating_point") if isinstance(meta.get("settings"), dict) else None
    op = op if op is not None else meta.get("operating_point")
    if op is not None:
        try:
            return float(op[0]), float(op[1])
        except (TypeError, ValueError, IndexError):
            return None
    return None


def identify(
    data: Any,
    *,
    model: str = "fopdt",
    method: str = "auto",
    gain: float | None = None,
    relay_height: float | None = None,
    hysteresis: float | None = None,
    pid: PID | None = None,
    operating_point: tuple[float, float] | None = None,
    distinct_poles: bool = False,
    settle_tolerance: float = 0.02,
    rng: Any = None,
) -> Identification:
    """Identify a process model from a relay experiment.

    Parameters
    ----------
    data : Recording or LimitCycle
        A recorded experiment (``t``, ``y`` and preferably ``u``), or a limit
        cycle measured with :func:`relaytune.signals.limit_cycle.measure_limit_cycle`.
    model : str
        Structure: 'fopdt', 'sopdt', 'ipdt', 'ifopdt' or 'ufopdt'.
    method : str
        'df', 'df-thesis', 'exact', 'harmonic', 'fit' or 'auto' (default: the most
        accurate method the data allow; the result says which and why).
    gain : float, optional
        Known static gain K. Otherwise K comes from a biased relay
        (``(y_mean - y0)/(u_mean - u0)`` over whole periods) or from the fit.
    relay_height, hysteresis : float, optional
        Override the values measured from ``u`` / the switching levels.
    pid : PID, optional
        The PID in parallel with the relay (online scheme).
    operating_point : (float, float), optional
        ``(u0, y0)`` at rest; default from the recording's metadata.
    distinct_poles : bool
        SOPDT with two lags (``T2``), for the harmonic and fit methods.
    settle_tolerance : float
        Passed to the limit-cycle measurement (loosened up to 5x, with a warning, if
        noisy cycles fail it).
    rng : optional
        Unused (all methods are deterministic); accepted for a uniform API.

    Returns
    -------
    Identification

    Raises
    ------
    InvalidParameterError
        Unknown model/method or a bad option.
    LimitCycleNotFoundError
        No settled relay oscillation in the data.
    IdentificationError
        The method cannot produce a model from these data.

    Examples
    --------
    >>> from relaytune.identification import identify
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> exp = simulate_relay_experiment(FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0), Relay(),
    ...                                 dt=0.005, duration=120.0)
    >>> res = identify(exp.to_recording(), model="fopdt", gain=1.0)
    >>> res.method, round(res.parameters["T1"], 3), round(res.parameters["D"], 3)
    ('harmonic', 5.0, 1.0)
    """
    structure = check_choice("model", model, STRUCTURES)
    method = check_choice("method", method, METHODS)
    if gain is not None:
        gain = check_positive("gain", gain)
    if relay_height is not None:
        relay_height = check_positive("relay_height", relay_height)
    if hysteresis is not None:
        hysteresis = check_nonnegative("hysteresis", hysteresis)
    if pid is not None and not isinstance(pid, PID):
        raise InvalidParameterError(f"`pid` must be a relaytune PID; got {type(pid).__name__}.")
    if distinct_poles and structure != "sopdt":
        raise InvalidParameterError("`distinct_poles` applies to `model='sopdt'` only.")
    rec = data if isinstance(data, Recording) else None
    if rec is None and not (hasattr(data, "period") and hasattr(data, "amplitude")):
        raise InvalidParameterError(
            f"`data` must be a Recording or a LimitCycle; got {type(data).__name__}."
        )
    op = _operating_point(rec, operating_point)
    settle_tolerance = check_positive("settle_tolerance", settle_tolerance)
    mc = measure(data, relay_height=relay_height, hysteresis=hysteresis, operating_point=op,
                 settle_tolerance=settle_tolerance)
    warns = list(mc.warnings)
    h = relay_height if relay_height is not None else mc.relay_amplitude
    # the relay's setting locates the switches; under noise the exact formulas need the
    # effective (earlier-triggering) level that the measurement estimates
    eps_relay = mc.hysteresis_nominal
    noisy = mc.noise_std > 1e-3 * mc.amplitude
    eps = hysteresis if hysteresis is not None else (mc.hysteresis if noisy else eps_relay)
    have_wave = rec is not None and rec.u is not None and mc.cycle_starts is not None
    # ---- harmonics over the used cycles (also the biased-relay gain) -------------------
    ch = None
    if have_wave:
        sp = rec.r if rec.r is not None else (op[1] if op is not None else mc.center)
        switches = relay_switches(rec.t, rec.y, rec.u, setpoint=sp, hysteresis=eps_relay) if pid is None else None
        ch = cycle_harmonics(rec.t, rec.y, rec.u, mc.cycle_starts, HARMONICS, switches=switches)
    bias = mc.relay_bias - (op[0] if op is not None else mc.relay_bias)
    k_cycles = None
    if gain is not None:
        k, source = gain, "given"
    elif structure in ("ipdt", "ifopdt"):
        k, source = None, "fit"
    elif abs(bias) > 0.02 * h and op is not None and ch is not None:
        k_cycles = (ch.y_mean - op[1]) / (ch.u_mean - op[0])
        k, source = float((ch.y_mean.mean() - op[1]) / (ch.u_mean.mean() - op[0])), "biased-relay"
    elif abs(bias) > 0.02 * h and op is not None and mc.y_mean is not None:
        k, source = float((mc.y_mean - op[1]) / (mc.u_mean - op[0])), "biased-relay"
    else:
        k, source = None, None
    choice = choose_method(method, structure=structure, have_wave=have_wave, gain_known=k is not None,
                           at_rest=mc.starts_at_rest, symmetric=abs(bias) <= 0.02 * h, pid=pid is not None)
    chosen, reason = choice
    if k is None and chosen in ("df", "df-thesis", "exact") and structure not in ("ipdt",):
        k, source = 1.0, "assumed"
        warns.append("static gain unknown (symmetric relay, none given): K = 1 assumed; give "
                     "`gain`, use a biased relay, or method 'fit' on a record that starts at rest.")
    unc: dict[str, float]
    residual = 0.0
    if chosen == "harmonic":
        params, unc, residual = _harmonic(structure, ch, k, k_cycles, distinct_poles)
        if source is None:
            source = "fit"
    elif chosen == "fit":
        if rec is None or rec.u is None:
            raise IdentificationError("the waveform fit needs a recording with the plant input `u`.")
        if op is None:
            warns.append("operating point unknown: the fit assumes the record starts at rest at "
                         "u0 = relay centre, y0 = first sample (give `operating_point`).")
        start = _fit_start(structure, ch, k, mc, h, eps, distinct_poles)
        params, unc, residual = fit_waveform(
            structure, rec.t, rec.y, rec.u, start, gain=k if source in ("given", "biased-relay") else None,
            operating_point=op if op is not None else (mc.relay_bias, float(rec.y[0])),
            distinct_poles=distinct_poles,
            switches=relay_switches(rec.t, rec.y, rec.u, setpoint=rec.r if rec.r is not None else
                                    (op[1] if op else mc.center), hysteresis=eps_relay),
        )
        if source not in ("given", "biased-relay"):
            source = "fit"
    elif pid is not None and chosen in ("df", "exact"):
        params = identify_online(structure, h, mc.amplitude, mc.period, pid, k, hysteresis=eps)
        unc = dict.fromkeys(params, math.nan)
        reason += " Online scheme: G(jw) = -1/(N + C(jw)) with the known PID."
    else:
        params, unc = _from_cycle(chosen, structure, mc, h, eps, k, bias)
    _check_plausible(params, mc.period)
    if source in ("given",) and "K" in unc:
        unc["K"] = 0.0
    if chosen == "df-thesis":
        warns.append("df-thesis reproduces the reference's Table 5.2 but is not a valid SOPDT inversion.")
    model_ = build_model(structure, params)
    if residual > 0.05:
        warns.append(f"the model reproduces the data poorly (relative residual {residual:.3g}); "
                     "consider another structure.")
    return Identification(
        model=model_, structure=structure, method=chosen, parameters=params, uncertainty=unc,
        gain_source=source or "fit", residual=float(residual), reason=reason, warnings=tuple(warns),
        limit_cycle=mc.source, ultimate=ultimate_point(model_, h, mc.amplitude, mc.period),
        relay={"amplitude": h, "hysteresis": eps, "bias": bias},
    )


def _check_plausible(params: dict[str, float], period: float) -> None:
    """Refuse numbers no relay experiment can support (noise or a wrong structure fitted)."""
    for name, val in params.items():
        if not math.isfinite(val) or val <= 0 or (name != "K" and val > 1e4 * period):
            raise IdentificationError(
                f"the identified {name} = {val:.6g} is implausible for an oscillation of period "
                f"{period:.6g} s; the data do not look like a relay limit cycle of this model structure."
            )


def _harmonic(structure, ch, k, k_cycles, distinct_poles):
    if ch is None:
        raise IdentificationError(
            "the harmonic method needs the recorded plant input `u` and the cycles; the data have none."
        )
    ks = ch.ks
    w, Y, U = ch.pooled()
    use = [i for i, kk in enumerate(ks) if abs(U[i]) > 1e-6 * abs(U[0])]
    ks_u = tuple(ks[i] for i in use)
    params, residual = fit_harmonics(structure, w, Y[use], U[use], ks_u, gain=k, distinct_poles=distinct_poles)
    # uncertainty: the same fit on every cycle; standard error of the mean over cycles
    per = []
    for i in range(ch.n_cycles):
        ki = float(k_cycles[i]) if k_cycles is not None else k
        try:
            p, _ = fit_harmonics(structure, float(ch.omega[i]), ch.Y[i, use], ch.U[i, use], ks_u, gain=ki,
                                 distinct_poles=distinct_poles, start=params)
            per.append(p)
        except IdentificationError:
            continue
    n = len(per)
    unc = {}
    for name in params:
        vals = np.array([p[name] for p in per])
        with np.errstate(over="ignore", invalid="ignore"):
            sd = float(vals.std(ddof=1) / math.sqrt(n)) if n >= 2 else math.nan
        unc[name] = sd if math.isfinite(sd) else math.nan
    if k_cycles is not None:
        params["K"] = float(k)
    return params, unc, residual


def _fit_start(structure, ch, k, mc, h, eps, distinct_poles):
    if ch is not None:
        try:
            w, Y, U = ch.pooled()
            use = [i for i, kk in enumerate(ch.ks) if abs(U[i]) > 1e-6 * abs(U[0])]
            p, _ = fit_harmonics(structure, w, Y[use], U[use], tuple(ch.ks[i] for i in use), gain=k,
                                 distinct_poles=distinct_poles)
            return p
        except IdentificationError:
            pass
    return _closed_form("df", structure, h, mc.amplitude, mc.period, k or 1.0, eps)


def _from_cycle(method, structure, mc: MeasuredCycle, h, eps, k, bias):
    """df / df-thesis / exact from the measured cycle, with propagated per-cycle spread."""
    a = mc.amplitude
    n = max(mc.cycles_used or 1, 1)
    if method == "exact" and abs(bias) > 0.02 * h:
        if structure != "fopdt" or mc.y_max_rel is None:
            relay = Relay(amplitude=h, hysteresis=eps, bias=bias)
            start = _closed_form("df", structure, h, a, mc.period, k, eps)
            params = invert_limit_cycle(structure, relay, k, period=mc.period, amplitude=a, start=start,
                                        half_period_low=mc.half_period_low)
            return params, dict.fromkeys(params, math.nan)
        h1, h2 = h + bias, h - bias

        def fn(y_max, t_off):
            t1, d = ex.exact_fopdt_asymmetric(h1, h2, y_max, t_off, k, hysteresis=eps)
            return {"K": k, "T1": t1, "D": d}

        x = {"y_max": mc.y_max_rel, "t_off": mc.half_period_low}
        sx = {"y_max": mc.amplitude_std / math.sqrt(n), "t_off": mc.period_std / math.sqrt(n)}
        return fn(**x), _propagate(fn, x, sx)

    def fn2(a, period):
        return _closed_form(method, structure, h, a, period, k, eps)

    x = {"a": a, "period": mc.period}
    sx = {"a": mc.amplitude_std / math.sqrt(n), "period": mc.period_std / math.sqrt(n)}
    return fn2(**x), _propagate(fn2, x, sx)
