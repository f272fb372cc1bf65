"""The online scheme: relay in parallel with a PID whose gains are known (reference Fig. 1.2).

With the loop closed by ``N(a) + C(s)`` the harmonic balance reads
``G(j w) (N + C(j w)) = -1``, so the plant's frequency point is
``G(j w) = -1/(N + C(j w))`` (the describing function of the relay, ``N``,
and the controller's exact frequency response ``C``). When the plant input
``u`` is recorded, the harmonic method measures ``G`` directly instead.
"""

from __future__ import annotations

import math

from relaytune.identification.describing import describing_function
from relaytune.identification.harmonic import fit_harmonics
from relaytune.relay import PID

__all__ = ["identify_online", "online_frequency_point"]


def online_frequency_point(h: float, a: float, period: float, pid: PID, *, hysteresis: float = 0.0) -> complex:
    """Plant frequency point ``G(j w) = -1/(N(a) + C(j w))`` of the online relay scheme.

    Examples
    --------
    >>> from relaytune.identification.online import online_frequency_point
    >>> from relaytune.relay import PID
    >>> g = online_frequency_point(1.0, 4 / 3.141592653589793, 4.0, PID(kp=1.0, ki=0.0, kd=0.0))
    >>> round(g.real, 12), round(g.imag, 12)
    (-0.5, 0.0)
    """
    w = 2.0 * math.pi / period
    n = describing_function(h, a, hysteresis)
    c = complex(pid.frequency_response(w))
    return -1.0 / (n + c)


def identify_online(
    structure: str, h: float, a: float, period: float, pid: PID, gain: float, *, hysteresis: float = 0.0
) -> dict[str, float]:
    """Fit `structure` (K known) to the online scheme's frequency point.

    Examples
    --------
    >>> import math
    >>> from relaytune.identification.online import identify_online
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import PID
    >>> plant, pid = FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0), PID(kp=0.3, ki=0.0, kd=0.0)
    >>> w = plant.phase_crossover(); g = abs(complex(plant.frequency_response(w)))
    >>> a = 4 / (math.pi * (1 / g - 0.3))     # N + kp = 1/|G(j w180)|
    >>> p = identify_online("fopdt", 1.0, a, 2 * math.pi / w, pid, 1.0)
    >>> round(p["T1"], 6), round(p["D"], 6)
    (5.0, 1.0)
    """
    g = online_frequency_point(h, a, period, pid, hysteresis=hysteresis)
    w = 2.0 * math.pi / period
    params, _ = fit_harmonics(structure, w, [g], [1.0 + 0j], (1,), gain=gain)
    return params
