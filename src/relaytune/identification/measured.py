"""The limit-cycle quantities the identification methods need, from a LimitCycle or a Recording.

The measurement itself belongs to :mod:`relaytune.signals.limit_cycle`
(``measure_limit_cycle``). This adapter reads what the methods use from its
result, and holds a basic fallback measurement (relay switches from ``u``,
the first third of the cycles dropped as transient) for installations where
that module is not available.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune.exceptions import InvalidDataError, LimitCycleNotFoundError
from relaytune.identification.harmonic import relay_switches
from relaytune.signals import Recording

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


def _from_limit_cycle(lc: Any, op, rec: Recording | None) -> MeasuredCycle:
    amp = float(lc.amplitude)
    wave = getattr(lc, "waveform", None)
    if wave is not None and getattr(wave, "y", None) is not None and len(wave.y) > 8:
        # the synchronous average removes most of the noise's upward bias of peak picking
        amp = float((np.max(wave.y) - np.min(wave.y)) / 2.0)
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


def _basic(rec: Recording, relay_height, hysteresis, op) -> MeasuredCycle:
    """Fallback measurement from the relay switches in ``u`` (used only without signals.limit_cycle)."""
    if rec.u is None:
        raise LimitCycleNotFoundError(
            "the record has no relay output `u`, and the full limit-cycle measurement "
            "(relaytune.signals.limit_cycle) is not available to find the switches from `y`."
        )
    meta = dict(rec.metadata)
    relay_meta = meta.get("relay") if isinstance(meta.get("relay"), dict) else {}
    eps = hysteresis if hysteresis is not None else float(relay_meta.get("hysteresis", 0.0) or 0.0)
    setpoint = rec.r if rec.r is not None else (op[1] if op is not None else 0.0)
    sw = relay_switches(rec.t, rec.y, rec.u, setpoint=setpoint, hysteresis=eps)
    if sw is None:
        raise InvalidDataError("`u` is not a two-level relay signal; cannot find the relay switches.")
    times, levels, _ = sw
    lo, hi = float(rec.u.min()), float(rec.u.max())
    down = times[levels == lo]
    if down.size < 4:
        raise LimitCycleNotFoundError(
            f"only {max(down.size - 1, 0)} relay period(s) found; record at least 4 settled cycles."
        )
    starts = down[down.size // 3:]
    per = np.diff(starts)
    amps, ymean, umean, toff = [], [], [], []
    for a, b in itertools.pairwise(starts):
        m = (rec.t >= a) & (rec.t < b)
        amps.append((rec.y[m].max() - rec.y[m].min()) / 2.0)
        ymean.append(np.trapezoid(rec.y[m], rec.t[m]) / (rec.t[m][-1] - rec.t[m][0]))
        umean.append(np.trapezoid(rec.u[m], rec.t[m]) / (rec.t[m][-1] - rec.t[m][0]))
        up = times[(times > a) & (times < b) & (levels == hi)]
        toff.append(up[0] - a if up.size else (b - a) / 2.0)
    center = float(np.median(setpoint)) if np.ndim(setpoint) else float(setpoint)
    y_max = float(np.median([rec.y[(rec.t >= a) & (rec.t < b)].max()
                             for a, b in itertools.pairwise(starts)]))
    h = relay_height if relay_height is not None else (hi - lo) / 2.0
    period = float(np.median(per))
    amp = float(np.median(amps))
    info = {"amplitude": amp, "period": period, "cycles": int(per.size), "method": "basic-fallback",
            "hysteresis": eps, "relay_amplitude": h, "relay_bias": (hi + lo) / 2.0,
            "half_period_low": float(np.median(toff)), "half_period_high": period - float(np.median(toff))}
    return MeasuredCycle(
        period=period, period_std=float(per.std(ddof=1)) if per.size > 1 else math.nan,
        amplitude=amp, amplitude_std=float(np.std(amps, ddof=1)) if len(amps) > 1 else math.nan,
        half_period_low=float(np.median(toff)), half_period_high=period - float(np.median(toff)),
        relay_amplitude=h, relay_bias=(hi + lo) / 2.0, hysteresis=eps,
        y_mean=float(np.mean(ymean)), u_mean=float(np.mean(umean)), cycles_used=int(per.size),
        cycle_starts=starts, center=center, y_max_rel=y_max - center,
        starts_at_rest=_at_rest(rec, op, amp),
        warnings=(("limit cycle measured with the basic fallback (relay switches from u; "
                  "relaytune.signals.limit_cycle unavailable)."),), source=info,
    )


def measure(data: Any, *, relay_height=None, hysteresis=None, operating_point=None) -> MeasuredCycle:
    """Measure (or read) the limit cycle of `data` (a Recording or a LimitCycle)."""
    if not isinstance(data, Recording):
        return _from_limit_cycle(data, operating_point, None)
    try:
        from relaytune.signals.limit_cycle import measure_limit_cycle
    except ImportError:
        return _basic(data, relay_height, hysteresis, operating_point)
    lc = measure_limit_cycle(data, relay_height=relay_height, hysteresis=hysteresis)
    return _from_limit_cycle(lc, operating_point, data)
