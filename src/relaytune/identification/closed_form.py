"""The closed-form methods: ``df``, ``df-thesis`` and ``exact``, from the cycle's numbers.

They use the limit cycle's amplitude and period (and, for a biased relay, the
peak and the off-time) with the relay's height and hysteresis; the waveform
itself is not needed. Their uncertainty is the per-cycle spread of those
numbers propagated to first order. With a PID in parallel (online scheme) the
plant's frequency point is ``-1/(N + C(jw))`` (:mod:`.online`).

A relay decided at the samples switches, on average, half a sample after the
crossing the formulas assume: the dead time they return is then corrected by
``dt/2`` and its uncertainty widened by the spread of that delay, ``dt/sqrt(12)``
(the harmonic and fit methods are exact there instead).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from relaytune.exceptions import IdentificationError, InvalidParameterError, RelayTuneError
from relaytune.identification import describing as df
from relaytune.identification import exact as ex
from relaytune.identification.invert import invert_limit_cycle
from relaytune.identification.online import identify_online
from relaytune.identification.problem import Estimate, Problem
from relaytune.relay import Relay

__all__ = ["run_df", "run_df_thesis", "run_exact"]


def _propagate(fn: Callable[..., dict[str, float]], x: dict[str, float], sx: dict[str, float]
               ) -> dict[str, float]:
    """First-order propagation of independent input uncertainties through `fn`."""
    base = fn(**x)
    if not any(s > 0 and math.isfinite(s) for s in sx.values()):
        return dict.fromkeys(base, math.nan)  # no spread known (from values alone)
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


def _gain(p: Problem) -> tuple[float, str | None, tuple[str, ...]]:
    """K for a closed form: known, identified by the form itself (IPDT), or assumed 1."""
    if p.gain is not None:
        return p.gain, None, ()
    if p.structure.name == "ipdt":
        return 1.0, "fit", ()
    return 1.0, "assumed", (_assumed_gain_note(p),)


def _assumed_gain_note(p: Problem) -> str:
    """Why K could not be measured, that K = 1 is assumed, and the option that gives it."""
    assumed = ("K = 1 is assumed, not measured (its uncertainty is unknown, and the "
               "lags and dead time hold for K = 1 only)")
    if p.from_values:
        return (f"the static gain cannot be measured from the limit cycle's values alone: {assumed}; "
                "give `gain` (--gain) from a steady-state test.")
    if p.recording is None or p.recording.u is None:
        return (f"the record has no plant input `u`, so the static gain cannot be measured: {assumed}; "
                "give `gain` (--gain) from a steady-state test, or record u too: a biased relay (a "
                "0/100 % heater) about a known rest, `operating_point` (--operating-point U0,Y0), "
                "measures K.")
    if p.operating_point is None:
        return (f"the rest point (u0, y0) is unknown (the record does not start at rest), so a biased "
                f"relay cannot show the static gain: {assumed}; give `operating_point` (--operating-point "
                "U0,Y0) for K from a biased relay (a 0/100 % heater), or `gain` (--gain).")
    if p.symmetric:
        return (f"a relay symmetric about the rest input does not show the static gain: {assumed}; "
                "give `gain` (--gain), use a biased relay, or the fit method on a record that starts "
                "at rest.")
    return (f"the biased-relay gain is undefined for these data (see the warning above): {assumed}; "
            "give `gain` (--gain).")


def _sampled(p: Problem, params: dict[str, float], unc: dict[str, float]) -> tuple[str, ...]:
    """Correct the dead time of a relay decided at the samples (see the module docstring)."""
    if p.switching != "sample" or p.from_values or not math.isfinite(p.cycle.dt):
        return ()
    dt = p.cycle.dt
    params["D"] = max(params["D"] - 0.5 * dt, 0.0)
    unc["D"] = math.hypot(unc.get("D", 0.0) if math.isfinite(unc.get("D", math.nan)) else 0.0,
                          dt / math.sqrt(12.0))
    return ((f"the relay switched at the samples: the closed forms assume an analog relay, so D was "
            f"corrected by half a sample ({0.5 * dt:.4g} s) and its uncertainty includes the switching "
            "delay's spread; the harmonic and fit methods are exact for this relay."),)


def _symmetric_form(method: str, p: Problem, k: float) -> Callable[..., dict[str, float]]:
    s, h, eps = p.structure, p.relay_height, p.hysteresis
    if method == "df-thesis":
        if s.name != "sopdt":
            raise InvalidParameterError(
                f"`method` 'df-thesis' is the reference's SOPDT formula (eqs. 3.12-3.13); got "
                f"`model`={s.name!r}. Use `method='df'` for other structures."
            )

        def thesis(a: float, period: float) -> dict[str, float]:
            t1, d = df.df_thesis_sopdt(h, a, period, k)
            return {"K": k, "T1": t1, "D": d}

        return thesis
    form = s.df if method == "df" else s.exact
    if form is None:  # pragma: no cover - every registered structure has both
        raise IdentificationError(f"model {s.name!r} has no {method} closed form.")
    if method == "exact" and eps > 0 and not s.exact_hysteresis:
        # no closed form with hysteresis: invert the exact forward model numerically
        def inverted(a: float, period: float) -> dict[str, float]:
            start = s.df(h, a, period, k, eps) if s.df is not None else {}
            return invert_limit_cycle(s.name, Relay(amplitude=h, hysteresis=eps), k,
                                      period=period, amplitude=a, start=start)

        return inverted
    return lambda a, period: form(h, a, period, k, eps)


def _run(method: str, p: Problem) -> Estimate:
    k, source, notes = _gain(p)
    lc, s = p.cycle, p.structure
    a, period = float(lc.amplitude), float(lc.period)
    if p.hysteresis >= a:
        raise IdentificationError(
            f"the hysteresis ({p.hysteresis:.4g}) is not smaller than the oscillation amplitude "
            f"({a:.4g}): no relay limit cycle has that shape; check `hysteresis` (--hysteresis)."
        )
    if p.pid is not None:
        if method == "df-thesis":
            raise InvalidParameterError("`method` 'df-thesis' has no online (PID in parallel) form.")
        params = identify_online(s.name, p.relay_height, a, period, p.pid, k, hysteresis=p.hysteresis)
        unc = dict.fromkeys(params, math.nan)
        return Estimate(params, unc, gain_source=source, notes=notes,
                        detail="Online scheme: G(jw) = -1/(N + C(jw)) with the known PID.")
    n = max(int(lc.cycles_used or 1), 1)
    sa = float(lc.amplitude_std) / math.sqrt(n)
    sp = float(lc.period_std) / math.sqrt(n)
    if method == "exact" and not p.symmetric:
        params, unc = _biased_exact(p, k, sa, sp)
    else:
        fn = _symmetric_form(method, p, k)
        params = fn(a=a, period=period)
        unc = _propagate(fn, {"a": a, "period": period}, {"a": sa, "period": sp})
        if method in ("df", "df-thesis"):
            notes = (*notes, *_against_exact(p, k, params, unc))
    notes = (*notes, *_sampled(p, params, unc))
    if method == "df-thesis":
        notes = (*notes, ("df-thesis reproduces the reference's Table 5.2 but is not a valid SOPDT "
                         "inversion; use 'exact' or 'df' for identification."))
    return Estimate(params, unc, gain_source=source, notes=notes)


def _against_exact(p: Problem, k: float, params: dict[str, float], unc: dict[str, float]
                   ) -> tuple[str, ...]:
    """Widen a describing-function estimate to the exact relation of the same cycle, and say so.

    The DF formulas neglect the relay's harmonics: on a delay-dominant process T1 can be off
    by +168 % with a 1-sigma of 1e-6 from the cycle's spread alone. The exact relation of the
    same amplitude and period is the reference the uncertainty must cover.
    """
    try:
        exact = _symmetric_form("exact", p, k)(a=float(p.cycle.amplitude), period=float(p.cycle.period))
    except RelayTuneError:
        return ()
    off = {n: exact[n] / params[n] - 1.0 for n in params
           if n in exact and params[n] != 0 and math.isfinite(exact[n])}
    for n in off:
        own = unc.get(n, math.nan)
        if math.isfinite(own):  # an unknown one (an assumed K, values alone) stays unknown
            unc[n] = math.hypot(own, exact[n] - params[n])
    big = {n: v for n, v in off.items() if abs(v) > 0.02}
    if not big:
        return ()
    by = " and ".join(f"{100 * (-v / (1 + v)):+.3g} % in {n}" for n, v in big.items())
    return ((f"the describing-function result differs from the exact limit-cycle relation of the "
             f"same cycle by {by} (DF neglects the relay's harmonics); its uncertainty covers the "
             "difference. Method 'exact' (or 'auto') is exact for this structure."),)


def _biased_exact(p: Problem, k: float, sa: float, sp: float
                  ) -> tuple[dict[str, float], dict[str, float]]:
    """Exact inversion for a biased relay: closed form for FOPDT, else numerical."""
    lc, s, h, eps = p.cycle, p.structure, p.relay_height, p.hysteresis
    y_max_rel = None
    if p.operating_point is not None and math.isfinite(lc.y_max):
        y_max_rel = float(lc.y_max) - p.operating_point[1]
    if s.name != "fopdt" or y_max_rel is None:
        relay = Relay(amplitude=h, hysteresis=eps, bias=p.bias)
        start = s.df(h, lc.amplitude, lc.period, k, eps) if s.df is not None else {}
        params = invert_limit_cycle(s.name, relay, k, period=lc.period, amplitude=lc.amplitude,
                                    start=start, half_period_low=lc.half_period_low)
        return params, dict.fromkeys(params, math.nan)
    h1, h2 = h + p.bias, h - p.bias
    if not (h1 > 0 and h2 > 0):
        u0 = p.operating_point[0] if p.operating_point is not None else math.nan
        raise IdentificationError(
            f"the relay's {'low' if h2 <= 0 else 'high'} level is at the operating input u0 = {u0:.6g} "
            "(a heater switched off at ambient, say): the exact biased-relay formula needs a relay that "
            "drives both ways about u0; use --method harmonic or fit, which are exact for this relay.")

    def fn(y_max: float, t_off: float) -> dict[str, float]:
        t1, d = ex.exact_fopdt_asymmetric(h1, h2, y_max, t_off, k, hysteresis=eps)
        return {"K": k, "T1": t1, "D": d}

    x = {"y_max": y_max_rel, "t_off": float(lc.half_period_low)}
    return fn(**x), _propagate(fn, x, {"y_max": sa, "t_off": sp})


def run_df(p: Problem) -> Estimate:
    """The describing-function balance (reference eqs. 3.5-3.6 for FOPDT)."""
    return _run("df", p)


def run_df_thesis(p: Problem) -> Estimate:
    """The reference's SOPDT eqs. 3.12-3.13 exactly as printed."""
    return _run("df-thesis", p)


def run_exact(p: Problem) -> Estimate:
    """The exact limit-cycle relations of the relay loop."""
    return _run("exact", p)
