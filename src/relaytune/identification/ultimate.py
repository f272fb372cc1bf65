"""Ultimate gain and period: from the identified model and from the classic relay estimate.

The relay measures the plant at its own oscillation frequency, which is not
exactly the phase crossover (hysteresis, square-wave harmonics), and
``Ku = 4h/(pi a)`` is a describing-function approximation. Computing the
ultimate point from the identified model removes both errors; both are
reported side by side.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from relaytune.exceptions import InvalidParameterError, NoCrossoverError
from relaytune.plants import Plant
from relaytune.relay import ultimate_from_relay

__all__ = ["UltimatePoint", "ultimate_point"]


@dataclass(frozen=True)
class UltimatePoint:
    """Ultimate gain and period, model-based and classic.

    Attributes
    ----------
    ku_model, pu_model : float
        ``1/|G(j w180)|`` and ``2 pi/w180`` of the identified model (NaN if it has no
        phase crossover).
    ku_relay, pu_relay : float
        Classic relay estimates ``4h/(pi a)`` and the oscillation period.
    """

    ku_model: float
    pu_model: float
    ku_relay: float
    pu_relay: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dictionary."""
        return asdict(self)


def ultimate_point(model: Plant, h: float, a: float, period: float) -> UltimatePoint:
    """Both ultimate-point estimates for an identified `model` and a measured cycle.

    Examples
    --------
    >>> from relaytune.identification.ultimate import ultimate_point
    >>> from relaytune.plants import FOPDT
    >>> up = ultimate_point(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), 1.0, 0.632, 2.98)
    >>> round(up.pu_model, 4), round(up.ku_model, 4)
    (3.0971, 2.2618)
    """
    if not isinstance(model, Plant):
        raise InvalidParameterError(f"`model` must be a relaytune Plant; got {type(model).__name__}.")
    ku_relay, pu_relay = ultimate_from_relay(oscillation_amplitude=a, period=period, relay_amplitude=h)
    try:
        ku, pu = model.ultimate_point()
    except NoCrossoverError:
        ku, pu = math.nan, math.nan
    return UltimatePoint(ku_model=float(ku), pu_model=float(pu), ku_relay=ku_relay, pu_relay=pu_relay)
