"""Will a relay make this plant oscillate, and did it? Checks before and after an experiment.

A relay experiment is only worth a file if a limit cycle forms. Some failures are
known before simulating (:func:`check_relay_oscillation`):

* positive feedback: a plant of negative gain, whose output runs away from the
  setpoint while the relay pushes it;
* thresholds out of reach: with both relay outputs the output settles on one side of
  the hysteresis band (too much hysteresis or bias, too small an amplitude, a
  setpoint the plant cannot reach);
* an unstable ``K/(T1 s - 1)`` that escapes before a switch reaches it through the
  dead time (``D/T1 < ln 2`` for an ideal relay);
* an ideal relay on a plant whose phase never reaches -180 degrees (no dead time):
  it chatters at every sample instead of oscillating;
* an oscillation far faster than the sampling: a period under two samples.

The others show in the result (:func:`check_sustained_oscillation`): too few
switches after the transient, or a switch every one or two samples.

Examples
--------
>>> from relaytune.plants import FOPDT
>>> from relaytune.relay import Relay
>>> from relaytune.relay.oscillation import check_relay_oscillation
>>> check_relay_oscillation(FOPDT(1.0, 10.0, 1.0), Relay(hysteresis=0.1), dt=0.01)
>>> check_relay_oscillation(FOPDT(1.0, 10.0, 1.0), Relay(hysteresis=5.0), dt=0.01)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
relaytune.exceptions.LimitCycleNotFoundError: the relay cannot switch back: ...
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from relaytune._validation import as_float, check_positive
from relaytune.exceptions import LimitCycleNotFoundError, NoCrossoverError
from relaytune.plants import (
    FOPDT,
    IFOPDT,
    IPDT,
    SOPDT,
    HigherOrderPDT,
    LagCascade,
    Plant,
    ReferenceCircuit,
    UnstableFOPDT,
)
from relaytune.relay._runner import limits
from relaytune.relay.elements import Relay

__all__ = ["check_relay_oscillation", "check_sustained_oscillation"]

#: fewest samples per oscillation period a record must have to show it
MIN_SAMPLES_PER_PERIOD = 2.0


def _monotone(plant: Plant) -> bool:
    """Plants whose step response never overshoots its final value (real lags, no zero)."""
    if isinstance(plant, HigherOrderPDT):
        return plant.zero_time == 0.0
    return isinstance(plant, (FOPDT, SOPDT, LagCascade, ReferenceCircuit))


def check_relay_oscillation(plant: Plant, relay: Relay | None = None, *, dt: float | None = None,
                            setpoint: float = 0.0,
                            operating_point: tuple[float, float] = (0.0, 0.0)) -> None:
    """Refuse an offline relay experiment that cannot oscillate, before simulating it.

    Parameters
    ----------
    plant : Plant
    relay : Relay, optional
        Default: an ideal relay of height 1.
    dt : float, optional
        Sample interval in seconds (None: the default, which resolves the period).
    setpoint : float
        Setpoint (output units).
    operating_point : (float, float)
        ``(u0, y0)``: plant input and output at rest.

    Raises
    ------
    LimitCycleNotFoundError
        With the reason and what to change, for the cases in the module docstring.
        Plants whose behaviour is not predictable this way (a transfer function with
        zeros, say) pass; :func:`check_sustained_oscillation` judges their result.
    """
    relay = Relay() if relay is None else relay
    if dt is not None:
        dt = check_positive("dt", dt, unit="seconds")
    r = as_float("setpoint", setpoint)
    u0, y0 = (as_float("operating_point[0]", operating_point[0]),
              as_float("operating_point[1]", operating_point[1]))
    umin, umax = limits(relay, None)
    a = min(max(u0 + relay.high, umin), umax) - u0  # the two plant inputs, from rest
    b = min(max(u0 + relay.low, umin), umax) - u0
    eps = relay.hysteresis
    thr_hi, thr_lo = r - y0 + eps, r - y0 - eps  # thresholds, from rest
    K = plant.static_gain
    spec = plant.spec
    if (_monotone(plant) or isinstance(plant, (IPDT, IFOPDT))) and K < 0:
        raise LimitCycleNotFoundError(
            f"`plant` {spec} has a negative gain (K = {K:g}): the relay drives its output away "
            "from the setpoint (positive feedback) and no oscillation forms; give the plant with "
            "K > 0 (for a reverse-acting process, negate its output)."
        )
    if _monotone(plant) and not (K * a > thr_hi and K * b < thr_lo):
        high_side = not K * a > thr_hi
        reach, need = (K * a, thr_hi) if high_side else (K * b, thr_lo)
        raise LimitCycleNotFoundError(
            f"the relay cannot switch back: with its {'high' if high_side else 'low'} output the "
            f"output of `plant` {spec} settles {reach:+g} from rest, never "
            f"{'above' if high_side else 'below'} the switching threshold ({need:+g}: setpoint "
            f"{'+' if high_side else '-'} hysteresis); reduce `hysteresis` or `bias`, raise the "
            "relay `amplitude`, or move the `setpoint` within reach."
        )
    if isinstance(plant, (IPDT, IFOPDT)) and not (a > 0.0 > b):
        raise LimitCycleNotFoundError(
            f"the relay cannot switch back: both its outputs push the integrating `plant` {spec} "
            f"the same way (inputs {a:+g} and {b:+g} from rest); keep |`bias`| below the relay "
            "`amplitude` (and the output limits around the operating point)."
        )
    if isinstance(plant, UnstableFOPDT):
        _check_unstable(plant, a, b, thr_hi, thr_lo)
    if eps == 0.0:
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                plant.phase_crossover()  # a huge dead time overflows the search grid
        except NoCrossoverError:
            raise LimitCycleNotFoundError(
                f"`plant` {spec} never reaches -180 degrees of phase (no dead time): an ideal relay "
                "chatters at every sample instead of oscillating; give the relay `hysteresis` > 0 "
                "or the plant a dead time `D` > 0."
            ) from None
        # a period shorter than two samples of `dt`: refused by simulate_relay_experiment


def _check_unstable(plant: UnstableFOPDT, a: float, b: float, thr_hi: float,
                    thr_lo: float) -> None:
    """``K/(T1 s - 1)``: after a switch the plant keeps the old input for D seconds and its
    deviation from that input's equilibrium grows as ``e^{t/T1}``; it must not pass the other
    input's equilibrium before the switch arrives."""
    K, T, D = plant.gain, plant.time_constant, plant.dead_time
    if K <= 0.0:
        return
    span = K * (a - b)
    bounds = [math.inf if g <= 0.0 else math.log(span / g) if span > 0.0 else -math.inf
              for g in (thr_hi + K * a, -thr_lo - K * b)]
    bound = min(bounds)
    ratio = D / T
    if ratio >= bound:
        raise LimitCycleNotFoundError(
            f"the unstable `plant` {plant.spec} escapes before a relay switch reaches it through "
            f"the dead time: D/T1 = {ratio:.3g} must be below {bound:.3g} for this relay (ln 2 = "
            "0.693 for an ideal one); shorten `D`, or reduce `hysteresis` or `bias`."
        )


def check_sustained_oscillation(switch_times: ArrayLike, *, dt: float, duration: float,
                                settle_fraction: float = 0.35, min_cycles: int = 3) -> None:
    """Refuse a relay experiment whose record shows no sustained, resolved oscillation.

    Parameters
    ----------
    switch_times : array_like
        The relay's switching instants (s).
    dt : float
        Sample interval (s).
    duration : float
        Length of the record (s).
    settle_fraction : float
        Leading fraction of the record taken as transient.
    min_cycles : int
        Whole cycles needed after the transient.

    Raises
    ------
    LimitCycleNotFoundError
        Fewer than `min_cycles` cycles after the transient (chatter of one switching
        counted once), or half periods of two samples or less (the period the sampling
        itself imposes on a sampled relay).

    Examples
    --------
    >>> check_sustained_oscillation([1.0 + 2.0 * k for k in range(15)], dt=0.01, duration=30.0)
    """
    sw = np.asarray(switch_times, dtype=float)
    t_settle = settle_fraction * duration
    late = sw[sw >= t_settle]
    need = 2 * min_cycles + 1
    if late.size:
        dwell = np.diff(np.append(late, duration))
        # a burst of noise-driven switches around one crossing counts once
        real = int(np.count_nonzero(dwell > 0.1 * np.quantile(dwell, 0.9)))
    else:
        real = 0
    if real < need:
        raise LimitCycleNotFoundError(
            f"no sustained oscillation: the relay switched {sw.size} times in all, {real} after "
            f"the transient (t > {t_settle:.3g} s), and {min_cycles} cycles need {need}; "
            f"lengthen `duration` (now {duration:g} s), or check the plant's gain sign and the "
            "relay's `hysteresis` and `bias`."
        )
    half = float(np.quantile(dwell, 0.9))
    if half <= 2.0 * dt * (1.0 + 1e-9):  # a sampled relay on a fast plant: a cycle of the sampling
        raise LimitCycleNotFoundError(
            f"the relay switches every {half / dt:.2g} samples: the record does not resolve an "
            f"oscillation; give a smaller `dt` (now {dt:g} s) or the relay `hysteresis`."
        )
