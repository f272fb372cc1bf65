"""Exact limit-cycle relations of a relay loop, inverted in closed form or by a 1-D root solve.

Unlike the describing function these use the true periodic response of the
plant to the relay's square wave, so noise-free data give the parameters to
machine precision (``docs/identification.md``, sections 1.2-1.5).
Signals are deviations from the operating point; the relay switches at ``+-eps``.

==================================  ==================================================
:func:`exact_fopdt`                 FOPDT, symmetric ideal or hysteresis relay (K known)
:func:`exact_fopdt_unknown_gain`    FOPDT, ideal relay, K from the switch-to-peak time
:func:`exact_fopdt_asymmetric`      FOPDT, biased relay ``+h1/-h2`` with hysteresis
:func:`exact_sopdt`                 ``K e^{-Ds}/(T1 s+1)^2``, ideal relay
:func:`exact_ipdt`                  ``K e^{-Ds}/s``, ideal or hysteresis relay
:func:`exact_ifopdt`                ``K e^{-Ds}/(s(T1 s+1))``, ideal relay
:func:`exact_ufopdt`                ``K e^{-Ds}/(T1 s-1)``, ideal relay
==================================  ==================================================

Structures and relays without a closed form here are inverted numerically with
the exact forward model :func:`relaytune.identification.forward.predict_limit_cycle`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from relaytune._validation import check_nonnegative, check_positive
from relaytune.exceptions import IdentificationError
from relaytune.identification._edges import closed_form
from relaytune.identification.relations import GainDelay, GainLagDelay, LagDelay

__all__ = [
    "exact_fopdt",
    "exact_fopdt_asymmetric",
    "exact_fopdt_unknown_gain",
    "exact_ifopdt",
    "exact_ipdt",
    "exact_sopdt",
    "exact_ufopdt",
]


def _base(h: float, a: float, period: float) -> tuple[float, float, float]:
    return (check_positive("relay_height", h), check_positive("amplitude", a),
            check_positive("period", period, unit="seconds"))


def _need(cond: bool, what: str) -> None:
    if not cond:
        raise IdentificationError(what)


def _root(f: Callable[[float], float], lo: float, hi: float, what: str, xtol: float = 1e-15) -> float:
    """``brentq`` on ``[lo, hi]``, or an IdentificationError naming `what` if there is no sign change."""
    from scipy.optimize import brentq

    with np.errstate(over="ignore", invalid="ignore"):
        try:
            flo, fhi = f(lo), f(hi)
        except (OverflowError, ValueError, ZeroDivisionError):
            flo = fhi = math.nan
        if not (math.isfinite(flo) and math.isfinite(fhi)) or flo * fhi > 0:
            raise IdentificationError(
                f"no {what} reproduces the measured limit cycle: the values are outside what this "
                "model structure can produce; check `gain`, `relay_height` and the model."
            )
        if flo == 0.0:
            return lo
        if fhi == 0.0:
            return hi
        return float(brentq(f, lo, hi, xtol=xtol, rtol=1e-15, maxiter=500))


@closed_form("exact FOPDT")
def exact_fopdt(
    h: float, a: float, period: float, gain: float = 1.0, *, hysteresis: float = 0.0
) -> LagDelay:
    """FOPDT ``K e^{-Ds}/(T1 s+1)`` from the exact symmetric limit cycle (K known).

    ``a = K h tanh(P/(4 T1))`` holds for any symmetric relay, so
    ``T1 = P/(4 artanh(a/(K h)))``; the peak gives
    ``D = T1 ln((K h - eps)/(K h - a))``.

    Parameters
    ----------
    h : float
        Relay height.
    a : float
        Peak amplitude of the output (half of peak-to-peak).
    period : float
        Oscillation period in seconds.
    gain : float
        Static gain ``K`` (> 0).
    hysteresis : float
        Relay hysteresis ``eps`` (output units).

    Returns
    -------
    LagDelay
        ``(time_constant, dead_time)``, the ``T1`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> import math
    >>> from relaytune.identification import exact_fopdt
    >>> period = 2 * math.log(2 * math.e - 1)        # K = h = T1 = D = 1
    >>> [round(v, 9) for v in exact_fopdt(1.0, 1 - math.exp(-1.0), period)]
    [1.0, 1.0]
    """
    h, a, period = _base(h, a, period)
    k = check_positive("gain", gain)
    eps = check_nonnegative("hysteresis", hysteresis)
    kh = k * h
    _need(a < kh, f"the exact FOPDT relation needs amplitude < K h; got a={a}, K h={kh}: "
                  "check `gain` and `relay_height` (or the plant is not first order).")
    _need(eps < a, f"`hysteresis` ({eps}) must be smaller than the amplitude ({a}).")
    t1 = period / (4.0 * math.atanh(a / kh))
    d = t1 * math.log((kh - eps) / (kh - a))
    return LagDelay(t1, d)


@closed_form("exact FOPDT (unknown gain)")
def exact_fopdt_unknown_gain(h: float, a: float, period: float, time_to_peak: float) -> GainLagDelay:
    """FOPDT with unknown K from an ideal relay: ``D`` = switch-to-peak time.

    Solves ``P/2 = T1 ln(2 e^{D/T1} - 1)`` for ``T1`` and gives ``K = a/(h(1-e^{-D/T1}))``.

    Returns
    -------
    GainLagDelay
        ``(gain, time_constant, dead_time)``, the ``K``, ``T1`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> import math
    >>> from relaytune.identification import exact_fopdt_unknown_gain
    >>> p = 2 * 2.0 * math.log(2 * math.exp(0.5) - 1)   # K=3, T1=2, D=1, h=1
    >>> a = 3 * (1 - math.exp(-0.5))
    >>> [round(v, 9) for v in exact_fopdt_unknown_gain(1.0, a, p, 1.0)]
    [3.0, 2.0, 1.0]
    """
    h, a, period = _base(h, a, period)
    d = check_positive("time_to_peak", time_to_peak, unit="seconds")
    ph = period / 2.0
    _need(d < ph < 2.0 * d, f"an FOPDT under an ideal relay has D < P/2 < 2D; got D={d}, "
                            f"P/2={ph}: the data are not from a first-order plant with this relay.")

    def f(t1: float) -> float:
        return t1 * (math.log(2.0 * math.exp(d / t1) - 1.0) if d / t1 < 700 else d / t1 + math.log(2)) - ph

    lo, hi = d * 1e-6, d * 1e9
    _need(f(lo) * f(hi) < 0, "no FOPDT lag fits the half period and the time to peak.")
    t1 = _root(f, lo, hi, "FOPDT lag", xtol=1e-15 * d)
    k = a / (h * (1.0 - math.exp(-d / t1)))
    return GainLagDelay(k, t1, d)


@closed_form("exact biased-relay FOPDT")
def exact_fopdt_asymmetric(
    h_high: float,
    h_low: float,
    y_max: float,
    t_off: float,
    gain: float,
    *,
    hysteresis: float = 0.0,
) -> LagDelay:
    """FOPDT from a biased relay's limit cycle (K known, e.g. from the bias integral).

    With the relay at ``+h1`` (``h_high``) and ``-h2`` (``-h_low``) about the
    operating point and switching at ``+-eps``:
    ``theta = ln((K h1 - eps)/(K h1 - y_max))``,
    ``T1 = t_off/(theta + ln((y_max + K h2)/(K h2 - eps)))``, ``D = theta T1``.

    Parameters
    ----------
    h_high, h_low : float
        ``h1 = u_high - u0 > 0`` and ``h2 = u0 - u_low > 0``.
    y_max : float
        Output maximum relative to the operating point.
    t_off : float
        Time the relay spends at its low level per period (s).
    gain : float
        Static gain ``K``.
    hysteresis : float
        Relay hysteresis ``eps``.

    Returns
    -------
    LagDelay
        ``(time_constant, dead_time)``, the ``T1`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> import math
    >>> from relaytune.identification import exact_fopdt_asymmetric
    >>> th = 1.0; ymax = 1.0 - (1.0 - 0.05) * math.exp(-th)      # K=T1=D=1, +1/-0.5, eps=.05
    >>> toff = 1.0 + math.log((ymax + 0.5) / (0.5 - 0.05))
    >>> [round(v, 9) for v in exact_fopdt_asymmetric(1.0, 0.5, ymax, toff, 1.0, hysteresis=0.05)]
    [1.0, 1.0]
    """
    h1 = check_positive("h_high", h_high)
    h2 = check_positive("h_low", h_low)
    k = check_positive("gain", gain)
    t_off = check_positive("t_off", t_off, unit="seconds")
    eps = check_nonnegative("hysteresis", hysteresis)
    _need(eps < y_max < k * h1, f"the asymmetric FOPDT relation needs eps < y_max < K h1; got "
                                f"y_max={y_max}, eps={eps}, K h1={k * h1}.")
    _need(eps < k * h2, f"`hysteresis` ({eps}) must be below K h2 = {k * h2}.")
    theta = math.log((k * h1 - eps) / (k * h1 - y_max))
    t1 = t_off / (theta + math.log((y_max + k * h2) / (k * h2 - eps)))
    return LagDelay(t1, theta * t1)


@closed_form("exact SOPDT")
def exact_sopdt(h: float, a: float, period: float, gain: float = 1.0) -> LagDelay:
    """SOPDT ``K e^{-Ds}/(T1 s+1)^2`` from the exact ideal-relay limit cycle (K known).

    With ``p = (P/2)/T1``, ``q = e^{-p}``, ``c = p q/(1+q)``: the amplitude
    ``a/(K h) = 2 e^{-c}/(1+q) - 1`` gives ``p`` (monotone); the switching
    condition ``(1+q)/2 = (1 + x - c) e^{-x}`` with ``x = p - D/T1`` gives ``D``.

    Examples
    --------
    >>> from relaytune.identification import exact_sopdt
    >>> from relaytune.identification.forward import predict_limit_cycle
    >>> from relaytune.plants import SOPDT
    >>> from relaytune.relay import Relay
    >>> lc = predict_limit_cycle(SOPDT(gain=1.0, time_constant=2.0, dead_time=1.0), Relay())
    >>> [round(v, 6) for v in exact_sopdt(1.0, lc.amplitude, lc.period)]
    [2.0, 1.0]
    """
    h, a, period = _base(h, a, period)
    k = check_positive("gain", gain)
    r = a / (k * h)
    _need(r < 1.0, f"the exact SOPDT relation needs amplitude < K h; got a={a}, K h={k * h}.")
    ph = period / 2.0

    def amp(p: float) -> float:
        q = math.exp(-p)
        c = p * q / (1.0 + q)
        return 2.0 * math.exp(-c) / (1.0 + q) - 1.0 - r

    lo, hi = 1e-9, 60.0
    _need(amp(lo) < 0 < amp(hi), f"no SOPDT lag reproduces a/(K h) = {r:.6g}.")
    p = _root(amp, lo, hi, "SOPDT lag")
    q = math.exp(-p)
    c = p * q / (1.0 + q)

    def switch(x: float) -> float:
        return (1.0 + x - c) * math.exp(-x) - (1.0 + q) / 2.0

    _need(switch(c) > 0 >= switch(p) - 1e-15,
          "the SOPDT switching condition has no root: the data are not from this structure.")
    x = p if switch(p) >= 0 else _root(switch, c, p, "SOPDT dead time")
    t1 = ph / p
    return LagDelay(t1, (p - x) * t1)


@closed_form("exact IPDT")
def exact_ipdt(h: float, a: float, period: float, *, hysteresis: float = 0.0) -> GainDelay:
    """IPDT ``K e^{-Ds}/s``: ``D = P (a - eps)/(4 a)``, ``K = (a - eps)/(h D)``.

    The output ramps at ``+-K h``; it peaks ``D`` after each switch.

    Returns
    -------
    GainDelay
        ``(gain, dead_time)``, the ``K`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> from relaytune.identification import exact_ipdt
    >>> exact_ipdt(1.0, 0.5, 4.0)
    GainDelay(gain=0.5, dead_time=1.0)
    """
    h, a, period = _base(h, a, period)
    eps = check_nonnegative("hysteresis", hysteresis)
    _need(eps < a, f"`hysteresis` ({eps}) must be smaller than the amplitude ({a}).")
    d = period * (a - eps) / (4.0 * a)
    return GainDelay((a - eps) / (h * d), d)


@closed_form("exact IFOPDT")
def exact_ifopdt(h: float, a: float, period: float, gain: float = 1.0) -> LagDelay:
    """IFOPDT ``K e^{-Ds}/(s(T1 s+1))`` from the exact ideal-relay limit cycle (K known).

    ``a = K h T1 ln cosh(P/(4 T1))`` gives ``T1``; the switching condition
    ``x - 2(1-e^{-x})/(1+q) = p/2 - tanh(p/2)`` with ``x = p - D/T1``,
    ``p = (P/2)/T1``, ``q = e^{-p}`` gives ``D``.

    Examples
    --------
    >>> from relaytune.identification import exact_ifopdt
    >>> from relaytune.identification.forward import predict_limit_cycle
    >>> from relaytune.plants import IFOPDT
    >>> from relaytune.relay import Relay
    >>> lc = predict_limit_cycle(IFOPDT(gain=1.0, time_constant=2.0, dead_time=1.0), Relay())
    >>> [round(v, 6) for v in exact_ifopdt(1.0, lc.amplitude, lc.period)]
    [2.0, 1.0]
    """
    h, a, period = _base(h, a, period)
    k = check_positive("gain", gain)
    r = a / (k * h)
    _need(r < period / 4.0, f"an IFOPDT under an ideal relay has a < K h P/4; got a={a}, "
                            f"K h P/4={k * h * period / 4}: check `gain`.")

    def amp(t1: float) -> float:
        z = period / (4.0 * t1)
        lncosh = z + math.log1p(math.exp(-2.0 * z)) - math.log(2.0)
        return t1 * lncosh - r

    t1 = _root(amp, period * 1e-9, period * 1e9, "IFOPDT lag", xtol=1e-15 * period)
    p = period / 2.0 / t1
    q = math.exp(-p)
    rhs = p / 2.0 - math.tanh(p / 2.0)

    def switch(x: float) -> float:
        return x - 2.0 * (1.0 - math.exp(-x)) / (1.0 + q) - rhs

    # switch(0) = -rhs < 0 and switch(p) = p/2 - tanh(p/2) > 0: one root in (0, p)
    x = _root(switch, 0.0, p, "IFOPDT dead time")
    return LagDelay(t1, (p - x) * t1)


@closed_form("exact unstable-FOPDT")
def exact_ufopdt(h: float, a: float, period: float, gain: float = 1.0) -> LagDelay:
    """Unstable FOPDT ``K e^{-Ds}/(T1 s-1)`` from the exact ideal-relay limit cycle (K known).

    ``theta = D/T1 = ln(1 + a/(K h))`` and ``T1 = (P/2)/(theta - ln(2 - e^theta))``;
    a limit cycle exists only for ``theta < ln 2``.

    Examples
    --------
    >>> import math
    >>> from relaytune.identification import exact_ufopdt
    >>> th = 0.2; a = math.exp(th) - 1; p = 2 * 5.0 * (th - math.log(2 - math.exp(th)))
    >>> [round(v, 9) for v in exact_ufopdt(1.0, a, p)]
    [5.0, 1.0]
    """
    h, a, period = _base(h, a, period)
    k = check_positive("gain", gain)
    theta = math.log1p(a / (k * h))
    _need(theta < math.log(2.0), f"an unstable FOPDT limit cycle needs a < K h; got a={a}, "
                                 f"K h={k * h}: check `gain`.")
    t1 = (period / 2.0) / (theta - math.log(2.0 - math.exp(theta)))
    return LagDelay(t1, theta * t1)
