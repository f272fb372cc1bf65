"""The classic relay estimate of the ultimate point (Åström & Hägglund 1984).

A relay of amplitude ``h`` makes the loop oscillate near the plant's phase
crossover; the describing function of the relay, ``4h/(pi a)``, is then the gain
that would hold the loop at its stability margin. This is the estimate every
firmware autotune uses. It is approximate (square-wave harmonics, hysteresis move
the frequency): :func:`relaytune.identification.ultimate_point` sets it beside the
ultimate point of the identified model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from relaytune._validation import check_nonnegative, check_positive
from relaytune.exceptions import InvalidParameterError

__all__ = ["RelayUltimate", "ultimate_from_relay"]


class RelayUltimate(NamedTuple):
    """The ultimate gain ``Ku`` and period ``Pu`` (seconds) a relay test indicates."""

    ultimate_gain: float
    ultimate_period: float


def ultimate_from_relay(*, oscillation_amplitude: float, period: float, relay_amplitude: float,
                        hysteresis: float = 0.0) -> RelayUltimate:
    """Ultimate point from a relay limit cycle by the describing function.

    Every argument is named: the closed forms take ``(h, a, period)``, and two amplitudes
    in the wrong order give a plausible, wrong ``Ku``.

    ``Ku = 4 h / (pi sqrt(a^2 - eps^2))`` and ``Pu = period``: the classic estimate
    (Åström & Hägglund, Automatica 20 (1984) 645) with the hysteresis correction. With
    hysteresis the oscillation is at the frequency where the plant phase is
    ``-pi + asin(eps/a)``, not exactly at the ultimate frequency.

    Parameters
    ----------
    oscillation_amplitude : float
        Half the peak-to-peak output amplitude ``a`` (output units); > `hysteresis`.
    period : float
        Oscillation period in seconds.
    relay_amplitude : float
        Relay output amplitude ``h`` (input units).
    hysteresis : float
        Relay hysteresis ``eps`` (output units), >= 0.

    Returns
    -------
    RelayUltimate
        ``(ultimate_gain, ultimate_period)``, a tuple.

    Examples
    --------
    >>> ku, pu = ultimate_from_relay(oscillation_amplitude=1.0, period=4.0, relay_amplitude=1.0)
    >>> round(ku, 6), pu
    (1.27324, 4.0)
    >>> r = ultimate_from_relay(oscillation_amplitude=1.0, period=4.0, relay_amplitude=1.0,
    ...                         hysteresis=0.6)
    >>> round(r.ultimate_gain, 6)  # 4/(pi 0.8)
    1.591549
    """
    a = check_positive("oscillation_amplitude", oscillation_amplitude)
    p = check_positive("period", period, unit="seconds")
    h = check_positive("relay_amplitude", relay_amplitude)
    eps = check_nonnegative("hysteresis", hysteresis)
    if eps >= a:
        raise InvalidParameterError(
            f"`hysteresis` ({eps}) must be smaller than `oscillation_amplitude` ({a}); "
            "check the units of both."
        )
    return RelayUltimate(4.0 * h / (math.pi * math.sqrt(a * a - eps * eps)), p)
