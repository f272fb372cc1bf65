"""The limit-cycle quantities the identification methods need, from a LimitCycle or a Recording.

The measurement itself belongs to :mod:`relaytune.signals.limit_cycle`
(``measure_limit_cycle``); this adapter reads what the methods use from its
result, relative to the operating point where that is known.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import LimitCycleNotFoundError
from relaytune.signals import Recording
from relaytune.signals.limit_cycle import measure_limit_cycle

__all__ = ["MeasuredCycle", "measure"]


@dataclass(frozen=True)
class MeasuredCycle:
    """Limit-cycle numbers used by the methods (deviation quantities where stated)."""

    period: float
    period_std: float
    amplitude: float
    amplitude_std: float
    half_period_low: float
    half_period_high: float
    relay_amplitude: float
    relay_bias: float
    hysteresis: float
    hysteresis_nominal: float
    noise_std: float
    y_mean: float | None
    u_mean: float | None
    cycles_used: int
    cycle_starts: NDArray[np.float64] | None
    center: float
    y_max_rel: float | None
    starts_at_rest: bool
    warnings: tuple[str, ...]
    source: Any


def _get(obj: Any, name: str, default: Any = None) -> Any:
    val = getattr(obj, name, default)
    return default if val is None else val


def _nominal_hysteresis(rec: Recording | None, given: float | None, measured: float) -> float:
    """The relay's own hysteresis setting: given, else from the record's metadata, else measured.

    The measured effective level differs from the setting under noise (early
    triggering) and by sampling; the setting is what locates the switching
    instants between samples.
    """
    if given is not None:
        return float(given)
    meta = dict(rec.metadata) if rec is not None else {}
    relay = meta.get("relay")
    if isinstance(relay, dict) and relay.get("hysteresis") is not None:
        try:
            return float(relay["hysteresis"])
        except (TypeError, ValueError):
            pass
    return float(measured)


def _from_limit_cycle(lc: Any, op, rec: Recording | None, given_eps: float | None = None) -> MeasuredCycle:
    amp = float(lc.amplitude)
    starts = _get(lc, "cycle_starts")
    if starts is not None:
        starts = np.asarray(starts, dtype=np.float64)
        used = int(_get(lc, "cycles_used", starts.size - 1))
        if starts.size == used:
            starts = np.append(starts, starts[-1] + float(lc.period))
        if starts.size < 2:
            starts = None
    y_max = _get(lc, "y_max")
    center = op[1] if op is not None else (float(lc.y_max + lc.y_min) / 2.0 if y_max is not None else 0.0)
    if rec is not None and rec.r is not None:
        center = float(np.median(rec.r))
    return MeasuredCycle(
        period=float(lc.period), period_std=float(_get(lc, "period_std", math.nan)),
        amplitude=amp, amplitude_std=float(_get(lc, "amplitude_std", math.nan)),
        half_period_low=float(_get(lc, "half_period_low", lc.period / 2.0)),
        half_period_high=float(_get(lc, "half_period_high", lc.period / 2.0)),
        relay_amplitude=float(_get(lc, "relay_amplitude", math.nan)),
        relay_bias=float(_get(lc, "relay_bias", 0.0)), hysteresis=float(_get(lc, "hysteresis", 0.0)),
        hysteresis_nominal=_nominal_hysteresis(rec, given_eps, float(_get(lc, "hysteresis", 0.0))),
        noise_std=float(_get(lc, "noise_std", 0.0)),
        y_mean=_get(lc, "y_mean"), u_mean=_get(lc, "u_mean"),
        cycles_used=int(_get(lc, "cycles_used", 0)), cycle_starts=starts, center=center,
        y_max_rel=None if y_max is None else float(y_max) - center,
        starts_at_rest=_at_rest(rec, op, amp), warnings=tuple(_get(lc, "warnings", ())), source=lc,
    )


def _at_rest(rec: Recording | None, op, amp: float) -> bool:
    if rec is None or op is None:
        return False
    head = rec.y[: max(2, min(10, rec.n // 100))]
    return bool(abs(float(np.median(head)) - op[1]) < 0.05 * amp)


def measure(data: Any, *, relay_height=None, hysteresis=None, operating_point=None,
            settle_tolerance: float = 0.02) -> MeasuredCycle:
    """Measure (or read) the limit cycle of `data` (a Recording or a LimitCycle)."""
    if not isinstance(data, Recording):
        return _from_limit_cycle(data, operating_point, None, hysteresis)
    retry: list[str] = []
    tolerances = (settle_tolerance, 2.5 * settle_tolerance, 5.0 * settle_tolerance)
    for i, tol in enumerate(tolerances):
        try:
            lc = measure_limit_cycle(data, relay_height=relay_height, hysteresis=hysteresis,
                                     settle_tolerance=tol)
            break
        except LimitCycleNotFoundError as err:
            # noisy per-cycle periods/amplitudes can fail a tight settling test although the
            # oscillation is stationary; loosen it twice, and say so, before giving up
            if "not settled" not in str(err) or i == len(tolerances) - 1:
                raise
            retry.append(f"the cycles did not settle within settle_tolerance={tol:g} (noise?); "
                         f"measured again with {tolerances[i + 1]:g}.")
    mc = _from_limit_cycle(lc, operating_point, data, hysteresis)
    if retry:
        mc = replace(mc, warnings=(*mc.warnings, *retry))
    return mc
