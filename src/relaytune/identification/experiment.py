"""Measure a relay experiment once: everything the methods share, resolved and checked.

:func:`measure_experiment` measures the limit cycle (one retry ladder for noisy
cycles, here and nowhere else), then settles what every method needs and the
data or the user may state in contradiction: the relay's height and hysteresis,
the operating point (given, from the sidecar, or the record's own rest before the
test), whether the relay switched at the samples, and the process's sign. Each
contradiction is reported with the value used. The result feeds any number of
:func:`~relaytune.identification.identify` calls (methods, structures) without
measuring again.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._validation import (
    as_float,
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
)
from relaytune.exceptions import InvalidParameterError, LimitCycleNotFoundError
from relaytune.identification.problem import Problem
from relaytune.identification.structures import Structure
from relaytune.signals import SWITCHING, ExperimentInfo, LimitCycle, Recording, measure_limit_cycle
from relaytune.signals.switching import estimate_quantization

__all__ = ["MeasuredExperiment", "measure_experiment"]

#: the settling tolerance is loosened up to this many times (with a warning) for noisy cycles
_SETTLE_LADDER = (1.0, 2.5, 5.0)


@dataclass(frozen=True)
class MeasuredExperiment:
    """A relay experiment measured once, with every shared choice resolved.

    Attributes
    ----------
    recording : Recording or None
        The data (None when only the cycle's values are known).
    cycle : LimitCycle
        The measured limit cycle, as the data show it.
    info : ExperimentInfo
        What the recording's metadata states.
    relay_height : float
        Relay height ``h`` used (input units).
    hysteresis_setting : float
        The relay's hysteresis setting (given, stated, or measured).
    hysteresis : float
        Hysteresis for the closed forms: the setting, or the effective level under noise.
    bias : float
        Relay bias relative to the rest input.
    operating_point : (float, float) or None
        ``(u0, y0)`` at rest.
    operating_point_source : str or None
        'given', 'metadata' or 'rest' (the record's own rest before the test).
    at_rest : bool
        The record starts at rest at the operating point.
    switching : {'analog', 'sample'}
        How the relay switched.
    switching_source : str
        'given', 'metadata' or 'default' (refined by the identification when unknown).
    sign : int
        +1 for a direct-acting loop, -1 for a reverse-acting one (the relay's action).
    notes : tuple of str
        Warnings about the data and every contradiction, with the value used.
    from_values : bool
        Only the cycle's amplitude and period are known.
    cache : dict
        Decisions taken from the data once and reused (e.g. the switching per structure).
    """

    recording: Recording | None
    cycle: LimitCycle
    info: ExperimentInfo
    relay_height: float
    hysteresis_setting: float
    hysteresis: float
    bias: float
    operating_point: tuple[float, float] | None
    operating_point_source: str | None
    at_rest: bool
    switching: str
    switching_source: str
    sign: int
    notes: tuple[str, ...]
    from_values: bool = False
    cache: dict[Any, Any] = field(default_factory=dict, compare=False, repr=False)

    def problem(self, structure: Structure, *, gain: float | None = None,
                gain_source: str | None = None, gain_cycles: Any = None, pid: Any = None,
                distinct_poles: bool = False, switching: str | None = None) -> Problem:
        """The direct-acting view of this experiment for one structure (``y`` negated if reverse)."""
        lc, rec, op = self.cycle, self.recording, self.operating_point
        if self.sign < 0:
            lc = lc.with_output_negated()
            if rec is not None:
                rec = Recording(t=rec.t, y=-rec.y, u=rec.u, r=None if rec.r is None else -rec.r,
                                y_true=None if rec.y_true is None else -rec.y_true,
                                metadata=rec.metadata)
            op = None if op is None else (op[0], -op[1])
        return Problem(
            structure=structure, cycle=lc, recording=rec, relay_height=self.relay_height,
            hysteresis=self.hysteresis, hysteresis_setting=self.hysteresis_setting, bias=self.bias,
            operating_point=op, at_rest=self.at_rest, switching=switching or self.switching,
            gain=gain, gain_source=gain_source, gain_cycles=gain_cycles, pid=pid,
            distinct_poles=distinct_poles, from_values=self.from_values,
        )

    @classmethod
    def from_cycle_values(cls, amplitude: float, period: float, relay_height: float, *,
                    hysteresis: float = 0.0) -> MeasuredExperiment:
        """An experiment known only by the cycle's amplitude and period and the relay."""
        a = check_positive("amplitude", amplitude)
        period = check_positive("period", period, unit="seconds")
        h = check_positive("relay_height", relay_height)
        eps = check_nonnegative("hysteresis", hysteresis)
        lc = LimitCycle.from_values(a, period, h, hysteresis=eps)
        return cls(recording=None, cycle=lc, info=ExperimentInfo(), relay_height=h,
                   hysteresis_setting=eps, hysteresis=eps, bias=0.0, operating_point=None,
                   operating_point_source=None, at_rest=False, switching="analog",
                   switching_source="default", sign=1, notes=(), from_values=True)


def _measure(rec: Recording, relay_height: float | None, hysteresis: float | None,
             settle_tolerance: float, min_cycles: int, notes: list[str]) -> LimitCycle:
    """The limit cycle; the settling test loosened (and said) for noisy stationary cycles."""
    for i, factor in enumerate(_SETTLE_LADDER):
        tol = settle_tolerance * factor
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                lc = measure_limit_cycle(rec, relay_height=relay_height, hysteresis=hysteresis,
                                         settle_tolerance=tol, min_cycles=min_cycles)
            for w in caught:
                warnings.warn(w.message, w.category, stacklevel=3)
            break
        except LimitCycleNotFoundError as err:
            # noisy per-cycle periods/amplitudes can fail a tight settling test although the
            # oscillation is stationary: loosen it twice, and say so, before giving up
            if "not settled" not in str(err) or i == len(_SETTLE_LADDER) - 1:
                raise
    if factor != 1.0:
        notes.append(f"the cycles did not settle within settle_tolerance={settle_tolerance:g} (noise?); "
                     f"measured with {settle_tolerance * factor:g} (--settle-tolerance).")
    return lc


def _rest_before_test(rec: Recording, lc: LimitCycle) -> tuple[float, float] | None:
    """``(u0, y0)`` of a stretch at rest before the relay's first switch, if the record has one.

    A rig that logs from before the test shows the input at its rest value and a
    flat output; a record that starts with the relay already driving shows ``y``
    moving within a dead time, so it is not mistaken for rest.
    """
    if rec.u is None or lc.switches is None or not lc.switches.sample.size:
        return None
    k = int(lc.switches.sample[0])
    if k < 8:
        return None
    u_head, y_head = rec.u[:k], rec.y[:k]
    if np.ptp(u_head) > 0.02 * 2 * lc.relay_amplitude:
        return None
    if np.ptp(y_head) > max(6.0 * lc.noise_std, 0.02 * lc.amplitude, 1e-12 * abs(float(y_head[0]))):
        return None
    # y is also flat for a dead time after a relay starts driving: it is a rest only if the
    # input is not what the relay would output for that y (a heater off below its setpoint)
    u_rest, y_rest = float(np.median(u_head)), float(np.median(y_head))
    centre = float(np.median(rec.r)) if rec.r is not None else 0.5 * float(lc.y_max + lc.y_min)
    below = y_rest < centre - lc.hysteresis
    above = y_rest > centre + lc.hysteresis
    wants_high = below != lc.reverse if (below or above) else None
    level = lc.u_high if abs(u_rest - lc.u_high) <= abs(u_rest - lc.u_low) else lc.u_low
    on_level = abs(u_rest - level) <= 0.02 * 2 * lc.relay_amplitude
    if on_level and wants_high is not None and (level == lc.u_high) == wants_high:
        return None
    if on_level and wants_high is None:
        return None
    return u_rest, y_rest


def _head(rec: Recording, lc: LimitCycle) -> tuple[NDArray[np.float64], float]:
    """The record's first 5 % of a period (1 to 10 samples) and the tolerance of a level there.

    At 20 samples per period ten samples already span half a period of the start-up,
    which is no rest. The tolerance covers the noise and an ADC's step as well as 5 %
    of the amplitude.
    """
    dt = float(rec.t[1] - rec.t[0]) if rec.n > 1 else math.inf
    n = int(min(10, max(1, 0.05 * lc.period / dt))) if dt > 0 else 1
    noise = float(lc.noise_std) if math.isfinite(lc.noise_std) else 0.0
    tol = max(0.05 * float(lc.amplitude), 3.0 * noise, estimate_quantization(rec.y[:20000]))
    return rec.y[:n], tol


def _starts_at(rec: Recording, y0: float, lc: LimitCycle) -> bool:
    """Whether the record starts at the operating point's output `y0` (a test from rest)."""
    head, tol = _head(rec, lc)
    return bool(abs(float(np.median(head)) - y0) < tol)


def _rest_contradiction(rec: Recording, u0: float, y0: float, lc: LimitCycle) -> str | None:
    """A note when the record starts flat, as from rest, at another output than the given `y0`."""
    head, tol = _head(rec, lc)
    first = rec.y[: max(3, head.size)]
    y_start = float(np.median(first))
    if np.ptp(first) > tol or abs(y_start - y0) < tol:
        return None
    return (f"the record starts flat at y = {y_start:.6g}, not at the given operating point's "
            f"y0 = {y0:.6g}: if the test started from rest there, give --operating-point "
            f"{u0:.6g},{y_start:.6g}; the given value is used (K, taken against it, moves with it).")


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InvalidParameterError(f"`{name}` must be a pair (u0, y0); got {value!r}.") from None
    return as_float(f"{name}[0]", a), as_float(f"{name}[1]", b)


def measure_experiment(
    data: Recording | LimitCycle | MeasuredExperiment,
    *,
    relay_height: float | None = None,
    hysteresis: float | None = None,
    operating_point: tuple[float, float] | None = None,
    switching: str | None = None,
    settle_tolerance: float = 0.02,
    min_cycles: int = 3,
) -> MeasuredExperiment:
    """Measure a relay experiment once and resolve what every method shares.

    Parameters
    ----------
    data : Recording, DataFrame, LimitCycle or MeasuredExperiment
        A recorded experiment (``t``, ``y`` and preferably ``u``; a pandas DataFrame
        is read with :meth:`Recording.from_frame`), its measured limit cycle, or an
        experiment measured before (returned unchanged).
    relay_height : float, optional
        Relay height ``h`` (input units); default measured from ``u``.
    hysteresis : float, optional
        Relay hysteresis ``eps`` (output units); default the sidecar's, else measured.
    operating_point : (float, float), optional
        ``(u0, y0)`` at rest; default the sidecar's, else the record's rest before the test.
    switching : {'analog', 'sample'}, optional
        How the relay switched; default the sidecar's, else decided by the identification.
    settle_tolerance : float
        Relative cycle-to-cycle change that counts as settled (loosened up to 5x, with a
        warning, for noisy cycles).
    min_cycles : int
        Settled cycles required (1 is enough for a clean record; more average noise).

    Returns
    -------
    MeasuredExperiment

    Raises
    ------
    InvalidParameterError
        For a bad option.
    LimitCycleNotFoundError
        If the data hold no settled relay oscillation.

    Examples
    --------
    A reverse-acting process (cooling): the relay acts the other way round, which
    the measurement sees; a process ``-G`` under a direct relay, its output negated,
    is exactly that experiment.

    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.signals import Recording
    >>> exp = simulate_relay_experiment(FOPDT(2.0, 5.0, 1.0), Relay(), duration=80.0)
    >>> cooling = Recording(t=exp.t, y=-exp.y, u=exp.u, metadata=exp.metadata())
    >>> m = measure_experiment(cooling)
    >>> m.sign, m.operating_point, m.at_rest
    (-1, (0.0, 0.0), True)
    """
    if isinstance(data, MeasuredExperiment):
        return data
    relay_height = None if relay_height is None else check_positive("relay_height", relay_height)
    hysteresis = None if hysteresis is None else check_nonnegative("hysteresis", hysteresis)
    settle_tolerance = check_positive("settle_tolerance", settle_tolerance)
    min_cycles = check_int("min_cycles", min_cycles, minimum=1)
    if switching is not None:
        switching = check_choice("switching", switching, SWITCHING)
    op = None if operating_point is None else _pair("operating_point", operating_point)
    notes: list[str] = []
    if not isinstance(data, (Recording, LimitCycle)) and hasattr(data, "columns") and hasattr(data, "index"):
        data = Recording.from_frame(data)  # a pandas DataFrame with columns t (or time), y, u
    elif not isinstance(data, (Recording, LimitCycle)) and callable(getattr(data, "to_recording", None)):
        data = data.to_recording()  # a simulated RelayExperiment: what its rig would have logged
    if isinstance(data, Recording):
        rec, info = data, data.info
        lc = _measure(rec, relay_height, hysteresis, settle_tolerance, min_cycles, notes)
    elif isinstance(data, LimitCycle):
        rec, info, lc = None, ExperimentInfo(), data
    else:
        raise InvalidParameterError(
            f"`data` must be a Recording, a RelayExperiment, a pandas DataFrame or a LimitCycle; got "
            f"{type(data).__name__}."
        )
    notes.extend(lc.warnings)
    h = relay_height if relay_height is not None else float(lc.relay_amplitude)
    if not (h > 0 and math.isfinite(h)):
        raise InvalidParameterError(
            "the relay height is unknown (no `u` recorded): give `relay_height` (--relay-height)."
        )
    # the operating point: given, else the sidecar's, else the record's own rest before the test
    op_source = None
    if op is not None:
        op_source = "given"
    elif info.operating_point is not None:
        op, op_source = info.operating_point, "metadata"
    elif rec is not None:
        op = _rest_before_test(rec, lc)
        op_source = "rest" if op is not None else None
    at_rest = op is not None and rec is not None and (op_source == "rest" or _starts_at(rec, op[1], lc))
    if op is not None and rec is not None and not at_rest and op_source == "given":
        contradiction = _rest_contradiction(rec, op[0], op[1], lc)
        if contradiction is not None:
            notes.append(contradiction)
    bias = float(lc.relay_bias) - (op[0] if op is not None else float(lc.relay_bias))
    # the hysteresis: given, else the relay's setting from the sidecar, else measured; under noise
    # the closed forms need the effective (earlier-triggering) level the measurement found
    measured_eps = float(lc.hysteresis)
    setting = hysteresis if hysteresis is not None else info.relay.hysteresis
    if setting is None:
        setting = measured_eps
    elif hysteresis is None and _contradicts(setting, measured_eps, lc):
        notes.append(f"the sidecar's relay hysteresis ({setting:.4g}) differs from the {measured_eps:.4g} "
                     f"the switches show; using the measured {measured_eps:.4g} (give --hysteresis to "
                     "override).")
        setting = measured_eps
    if setting >= lc.amplitude:
        raise InvalidParameterError(
            f"`hysteresis` ({setting:.4g}) must be smaller than the oscillation amplitude "
            f"({lc.amplitude:.4g}): a relay band wider than the oscillation cannot produce it; "
            "check --hysteresis."
        )
    noisy = math.isfinite(lc.noise_std) and lc.noise_std > 1e-3 * lc.amplitude
    eps = hysteresis if hysteresis is not None else (measured_eps if noisy else setting)
    if relay_height is not None and math.isfinite(lc.relay_amplitude) and rec is not None and \
            rec.u is not None and abs(relay_height - lc.relay_amplitude) > 0.05 * relay_height:
        notes.append(f"the given relay height ({relay_height:.4g}) differs from the "
                     f"{lc.relay_amplitude:.4g} seen in u; using the given {relay_height:.4g}.")
    if switching is not None:
        sw, sw_source = switching, "given"
    elif info.relay.switching is not None:
        sw, sw_source = info.relay.switching, "metadata"
    else:
        sw, sw_source = "analog", "default"
    return MeasuredExperiment(
        recording=rec, cycle=lc, info=info, relay_height=float(h), hysteresis_setting=float(setting),
        hysteresis=float(eps), bias=bias, operating_point=op, operating_point_source=op_source,
        at_rest=bool(at_rest), switching=sw, switching_source=sw_source,
        sign=-1 if lc.reverse else 1, notes=tuple(dict.fromkeys(notes)),
    )


def _contradicts(setting: float, measured: float, lc: LimitCycle) -> bool:
    """The stated hysteresis is not what the switches show (beyond what noise explains)."""
    noise = lc.noise_std if math.isfinite(lc.noise_std) else 0.0
    # the switching level is located between samples only to about what y moves in a sample
    resolution = 2.0 * math.pi * lc.amplitude * lc.dt / lc.period if math.isfinite(lc.dt) else 0.0
    tol = 0.25 * max(setting, measured) + 3.0 * noise + resolution + 1e-9 * lc.amplitude
    return abs(setting - measured) > tol


def with_notes(m: MeasuredExperiment, *notes: str) -> MeasuredExperiment:
    """`m` with more notes (deduplicated)."""
    return replace(m, notes=tuple(dict.fromkeys((*m.notes, *notes))))
