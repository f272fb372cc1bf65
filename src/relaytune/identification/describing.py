"""Describing-function (DF) identification: the reference's formulas and their consistent forms.

The relay's describing function ``N(a) = 4h/(pi a)`` turns the harmonic-balance
condition ``N(a) G(j w) = -1`` into two real equations (magnitude and phase),
which, with the static gain known, give a two-parameter model. These formulas
are approximations: the relay output is a square wave, not a sinusoid, and
their error grows with the lag/dead-time ratio (see ``benchmarks/identify.py``).

=============================  =====================================================
:func:`describing_function`    ``N(a)`` of an ideal or hysteresis relay (complex)
:func:`df_fopdt`               reference eqs. 3.5-3.6 (+ hysteresis phase term)
:func:`df_sopdt`               consistent DF inversion for ``K e^{-Ds}/(T1 s+1)^2``
:func:`df_thesis_sopdt`        reference eqs. 3.12-3.13 exactly as printed
:func:`df_ipdt`                ``K e^{-Ds}/s`` (K and D, no gain needed)
:func:`df_ifopdt`              ``K e^{-Ds}/(s(T1 s+1))``
:func:`df_ufopdt`              ``K e^{-Ds}/(T1 s-1)``
=============================  =====================================================

The reference document computed its Tables 5.1 and 5.2 with ``pi = 3.1415``;
pass ``pi=THESIS_PI`` to reproduce them digit for digit
(``docs/reference-discrepancies.md``).
"""

from __future__ import annotations

import math

from relaytune._validation import check_nonnegative, check_positive
from relaytune.exceptions import IdentificationError
from relaytune.identification._edges import closed_form
from relaytune.identification.relations import GainDelay, LagDelay

__all__ = [
    "THESIS_PI",
    "describing_function",
    "df_fopdt",
    "df_ifopdt",
    "df_ipdt",
    "df_sopdt",
    "df_thesis_sopdt",
    "df_ufopdt",
]

#: the value of pi with which the reference's Tables 5.1 and 5.2 were computed
THESIS_PI = 3.1415


def _check(h: float, a: float, period: float, gain: float | None, hysteresis: float) -> tuple:
    h = check_positive("relay_height", h)
    a = check_positive("amplitude", a)
    period = check_positive("period", period, unit="seconds")
    eps = check_nonnegative("hysteresis", hysteresis)
    if eps >= a:
        raise IdentificationError(
            f"`hysteresis` ({eps}) must be smaller than the oscillation `amplitude` ({a}); "
            "the relay band cannot be wider than the oscillation it produces."
        )
    if gain is not None:
        gain = check_positive("gain", gain)
    return h, a, period, gain, eps


def describing_function(h: float, a: float, hysteresis: float = 0.0) -> complex:
    """Describing function ``N(a)`` of a symmetric relay of height `h`.

    Ideal relay: ``4h/(pi a)``; hysteresis ``eps``:
    ``(4h/(pi a)) (sqrt(1-(eps/a)^2) - j eps/a)``.

    Parameters
    ----------
    h : float
        Relay height (> 0).
    a : float
        Oscillation amplitude at the relay input (> hysteresis).
    hysteresis : float
        Half-width of the hysteresis band (>= 0).

    Returns
    -------
    complex

    Examples
    --------
    >>> from relaytune.identification import describing_function
    >>> round(describing_function(1.0, 4 / 3.141592653589793).real, 12)
    1.0
    """
    h, a, _, _, eps = _check(h, a, 1.0, None, hysteresis)
    r = eps / a
    return (4.0 * h / (math.pi * a)) * complex(math.sqrt(1.0 - r * r), -r)


def _magnitude_and_phase(h: float, a: float, eps: float, pi: float) -> tuple[float, float]:
    """``|G(jw)| = pi a/(4h)``, ``angle G(jw) = -pi + asin(eps/a)`` (the DF balance)."""
    return pi * a / (4.0 * h), -pi + math.asin(eps / a)


@closed_form("DF FOPDT")
def df_fopdt(
    h: float,
    a: float,
    period: float,
    gain: float = 1.0,
    *,
    hysteresis: float = 0.0,
    pi: float = math.pi,
) -> LagDelay:
    """FOPDT ``K e^{-Ds}/(T1 s+1)`` from the DF balance: reference eqs. 3.5 and 3.6.

    ``T1 = sqrt((4hK/(pi a))^2 - 1)/w`` and ``D = (pi - asin(eps/a) - atan(w T1))/w``
    with ``w = 2 pi/P`` (``eps = 0`` gives eq. 3.6 exactly).

    Parameters
    ----------
    h : float
        Relay height.
    a : float
        Peak amplitude ``A_p`` of the output oscillation.
    period : float
        Full oscillation period ``T`` in seconds.
    gain : float
        Static gain ``K`` (the reference takes it from a steady-state test).
    hysteresis : float
        Relay hysteresis ``eps`` (output units); adds the ``asin(eps/a)`` phase term.
    pi : float
        The value of pi; ``THESIS_PI`` reproduces the reference's Table 5.1.

    Returns
    -------
    LagDelay
        ``(time_constant, dead_time)``, the ``T1`` and ``D`` of the model (a tuple).

    Raises
    ------
    IdentificationError
        If ``4hK/(pi a) <= 1`` (the amplitude is too large for a first-order lag).

    Examples
    --------
    >>> from relaytune.identification import THESIS_PI, df_fopdt
    >>> [round(v, 6) for v in df_fopdt(6.0, 0.0655, 2.5988, pi=THESIS_PI)]  # Table 5.1, row 0
    [48.241712, 0.653227]
    """
    h, a, period, gain, eps = _check(h, a, period, gain, hysteresis)
    mag, phase = _magnitude_and_phase(h, a, eps, pi)
    w = 2.0 * pi / period
    ratio = gain / mag
    if ratio <= 1.0:
        raise IdentificationError(
            f"the DF FOPDT formula needs 4hK/(pi a) > 1; got {ratio:.6g} (h={h}, K={gain}, "
            f"a={a}): the amplitude is too large for this gain; check `gain` (--gain) and `relay_height` (--relay-height)."
        )
    t1 = math.sqrt(ratio * ratio - 1.0) / w
    d = (-phase - math.atan(w * t1)) / w
    return LagDelay(t1, d)


@closed_form("DF SOPDT")
def df_sopdt(
    h: float, a: float, period: float, gain: float = 1.0, *, hysteresis: float = 0.0
) -> LagDelay:
    """SOPDT ``K e^{-Ds}/(T1 s+1)^2`` from the DF balance, derived consistently.

    ``K/(1 + w^2 T1^2) = pi a/(4h)`` and ``w D + 2 atan(w T1) = pi - asin(eps/a)``.

    Examples
    --------
    >>> from relaytune.identification import df_sopdt
    >>> t1, d = df_sopdt(1.0, 0.5, 4.0)
    >>> round(t1, 6), round(d, 6)
    (0.791685, 0.862309)
    """
    h, a, period, gain, eps = _check(h, a, period, gain, hysteresis)
    mag, phase = _magnitude_and_phase(h, a, eps, math.pi)
    w = 2.0 * math.pi / period
    ratio = gain / mag
    if ratio <= 1.0:
        raise IdentificationError(
            f"the DF SOPDT formula needs 4hK/(pi a) > 1; got {ratio:.6g}: check `gain` and "
            "`relay_height`."
        )
    t1 = math.sqrt(ratio - 1.0) / w
    d = (-phase - 2.0 * math.atan(w * t1)) / w
    if d < 0:
        raise IdentificationError(
            f"the DF SOPDT formula gives a negative dead time ({d:.6g} s): the oscillation is "
            "faster than a double lag alone allows; try `model='fopdt'` or `method='exact'`."
        )
    return LagDelay(t1, d)


@closed_form("reference's SOPDT (eqs. 3.12-3.13)")
def df_thesis_sopdt(
    h: float, a: float, period: float, gain: float = 1.0, *, pi: float = math.pi
) -> LagDelay:
    """SOPDT from the reference's eqs. 3.12 and 3.13, exactly as printed.

    ``D = T asin(1 - pi A_p/(2Kh))/pi`` and ``T1 = -T tan((pi D/T - pi)/2)/pi`` with
    ``T`` the full period. These reproduce the reference's Table 5.2 (with
    ``pi=THESIS_PI``) but are *not* a valid inversion of the DF balance: they
    become one only with ``T = P/2`` and ``acos`` in place of ``asin``
    (``docs/reference-discrepancies.md``). Use :func:`df_sopdt` or the exact
    methods for identification.

    Returns
    -------
    LagDelay
        ``(time_constant, dead_time)``, the ``T1`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> from relaytune.identification import THESIS_PI, df_thesis_sopdt
    >>> [round(v, 6) for v in df_thesis_sopdt(6.0, 0.0655, 2.5988, pi=THESIS_PI)]  # Table 5.2 row 0
    [0.996787, 1.146022]
    """
    h, a, period, gain, _ = _check(h, a, period, gain, 0.0)
    arg = 1.0 - pi * a / (2.0 * gain * h)
    if not -1.0 <= arg <= 1.0:
        raise IdentificationError(
            f"eq. 3.12 needs |1 - pi a/(2Kh)| <= 1; got {arg:.6g}: check `gain` (--gain) and `relay_height` (--relay-height)."
        )
    d = period * math.asin(arg) / pi
    t1 = -period * math.tan((pi * d / period - pi) / 2.0) / pi
    return LagDelay(t1, d)


@closed_form("DF IPDT")
def df_ipdt(h: float, a: float, period: float, *, hysteresis: float = 0.0) -> GainDelay:
    """IPDT ``K e^{-Ds}/s`` from the DF balance: ``K = w pi a/(4h)``, ``D = (pi/2 - asin(eps/a))/w``.

    Returns
    -------
    GainDelay
        ``(gain, dead_time)``, the ``K`` and ``D`` of the model (a tuple).

    Examples
    --------
    >>> from relaytune.identification import df_ipdt
    >>> [round(v, 6) for v in df_ipdt(1.0, 1.0, 4.0)]
    [1.233701, 1.0]
    """
    h, a, period, _, eps = _check(h, a, period, None, hysteresis)
    mag, phase = _magnitude_and_phase(h, a, eps, math.pi)
    w = 2.0 * math.pi / period
    return GainDelay(mag * w, (-phase - math.pi / 2.0) / w)


@closed_form("DF IFOPDT")
def df_ifopdt(
    h: float, a: float, period: float, gain: float = 1.0, *, hysteresis: float = 0.0
) -> LagDelay:
    """IFOPDT ``K e^{-Ds}/(s(T1 s+1))`` from the DF balance (K known).

    ``K/(w sqrt(1 + w^2 T1^2)) = pi a/(4h)``, ``w D + atan(w T1) = pi/2 - asin(eps/a)``.

    Examples
    --------
    >>> from relaytune.identification import df_ifopdt
    >>> t1, d = df_ifopdt(1.0, 0.5, 6.0)
    >>> round(t1, 4), round(d, 4)
    (2.1167, 0.4047)
    """
    h, a, period, gain, eps = _check(h, a, period, gain, hysteresis)
    mag, phase = _magnitude_and_phase(h, a, eps, math.pi)
    w = 2.0 * math.pi / period
    ratio = gain / (w * mag)
    if ratio <= 1.0:
        raise IdentificationError(
            f"the DF IFOPDT formula needs 4hK/(pi a w) > 1; got {ratio:.6g}: check `gain`."
        )
    t1 = math.sqrt(ratio * ratio - 1.0) / w
    d = (-phase - math.pi / 2.0 - math.atan(w * t1)) / w
    if d < 0:
        raise IdentificationError(f"the DF IFOPDT formula gives a negative dead time ({d:.6g} s).")
    return LagDelay(t1, d)


@closed_form("DF unstable-FOPDT")
def df_ufopdt(
    h: float, a: float, period: float, gain: float = 1.0, *, hysteresis: float = 0.0
) -> LagDelay:
    """Unstable FOPDT ``K e^{-Ds}/(T1 s-1)`` from the DF balance (K known).

    ``K/sqrt(1 + w^2 T1^2) = pi a/(4h)`` and ``w D = atan(w T1) - asin(eps/a)``.

    Examples
    --------
    >>> from relaytune.identification import df_ufopdt
    >>> t1, d = df_ufopdt(1.0, 0.2, 4.5)
    >>> round(t1, 3), round(d, 3)
    (4.503, 1.012)
    """
    h, a, period, gain, eps = _check(h, a, period, gain, hysteresis)
    mag, phase = _magnitude_and_phase(h, a, eps, math.pi)
    w = 2.0 * math.pi / period
    ratio = gain / mag
    if ratio <= 1.0:
        raise IdentificationError(
            f"the DF unstable-FOPDT formula needs 4hK/(pi a) > 1; got {ratio:.6g}: check `gain`."
        )
    t1 = math.sqrt(ratio * ratio - 1.0) / w
    d = (math.atan(w * t1) - (math.pi + phase)) / w
    if d < 0:
        raise IdentificationError(f"the DF unstable-FOPDT formula gives a negative dead time ({d:.6g} s).")
    return LagDelay(t1, d)
