"""Numerical inversion of the exact forward model for cases without a closed form.

SOPDT/IFOPDT/unstable FOPDT under a hysteresis relay, and any structure under a
biased relay: the parameters are adjusted with ``scipy.optimize.least_squares``
until :func:`~relaytune.identification.forward.predict_limit_cycle` reproduces
the measured period, amplitude (and, for a biased relay, the low half period).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import IdentificationError
from relaytune.identification.forward import predict_limit_cycle
from relaytune.identification.structures import get_structure
from relaytune.relay import Relay

__all__ = ["invert_limit_cycle"]


def invert_limit_cycle(
    structure: str,
    relay: Relay,
    gain: float | None,
    *,
    period: float,
    amplitude: float,
    start: dict[str, float],
    half_period_low: float | None = None,
) -> dict[str, float]:
    """Find the parameters whose exact limit cycle matches the measured one.

    Examples
    --------
    >>> from relaytune.identification.invert import invert_limit_cycle
    >>> from relaytune.identification.forward import predict_limit_cycle
    >>> from relaytune.plants import SOPDT
    >>> from relaytune.relay import Relay
    >>> relay = Relay(hysteresis=0.05)
    >>> lc = predict_limit_cycle(SOPDT(gain=1.0, time_constant=2.0, dead_time=1.0), relay)
    >>> p = invert_limit_cycle("sopdt", relay, 1.0, period=lc.period, amplitude=lc.amplitude,
    ...                        start={"K": 1.0, "T1": 1.5, "D": 1.2})
    >>> round(p["T1"], 5), round(p["D"], 5)
    (2.0, 1.0)
    """
    from scipy.optimize import least_squares

    names = ["K", "D"] if structure == "ipdt" else ["K", "T1", "D"]
    free = [n for n in names if not (n == "K" and gain is not None and structure != "ipdt")]
    p0 = {n: float(start[n]) for n in names}
    if gain is not None and structure != "ipdt":
        p0["K"] = float(gain)
    targets = [period, amplitude] + ([half_period_low] if half_period_low and not relay.symmetric else [])

    def unpack(z: NDArray[np.float64]) -> dict[str, float]:
        p = dict(p0)
        for n, v in zip(free, z, strict=True):
            p[n] = math.exp(v)
        return p

    def resid(z: NDArray[np.float64]) -> NDArray[np.float64]:
        try:
            lc = predict_limit_cycle(get_structure(structure).build(unpack(z)), relay, n_grid=96, period_guess=period)
        except IdentificationError:
            return np.full(len(targets), 10.0)
        pred = [lc.period, lc.amplitude] + ([lc.half_period_low] if len(targets) == 3 else [])
        return np.array([p / t - 1.0 for p, t in zip(pred, targets, strict=True)])

    z0 = np.log([p0[n] for n in free])
    sol = least_squares(resid, z0, method="trf", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200,
                        diff_step=1e-7)
    if np.max(np.abs(sol.fun)) > 1e-6:
        raise IdentificationError(
            f"no {structure} model reproduces the measured limit cycle (misfit {np.max(np.abs(sol.fun)):.2g}); "
            "try another model structure or method."
        )
    return {n: float(v) for n, v in unpack(sol.x).items()}
