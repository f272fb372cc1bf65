"""What the closed-form relations return: named parameter records.

Each DF and exact relation (:mod:`.describing`, :mod:`.exact`) gives the few
parameters its structure leaves unknown. The records name them with the
attribute names of :class:`~relaytune.plants.Plant` (``time_constant``,
``dead_time``, ``gain``) and stay tuples, so ``t1, d = df_fopdt(...)`` unpacks
as before.

Examples
--------
>>> import math
>>> from relaytune.identification import df_fopdt
>>> r = df_fopdt(1.0, 0.5, 6.0)  # h, a, P; K = 1
>>> w = 2 * math.pi / 6.0
>>> math.isclose(r.time_constant, math.sqrt((4 / (math.pi * 0.5)) ** 2 - 1) / w)
True
>>> t1, d = r
>>> d == r.dead_time
True
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["GainDelay", "GainLagDelay", "LagDelay"]


class LagDelay(NamedTuple):
    """A lag and a dead time, in seconds (the gain was known)."""

    time_constant: float
    dead_time: float


class GainDelay(NamedTuple):
    """An integrator's velocity gain and a dead time (integrating structures)."""

    gain: float
    dead_time: float


class GainLagDelay(NamedTuple):
    """Gain, lag and dead time: all three from one limit cycle."""

    gain: float
    time_constant: float
    dead_time: float
