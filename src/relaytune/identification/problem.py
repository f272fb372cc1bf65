"""What an identification method is given, and what it returns.

The experiment is measured once (:func:`relaytune.identification.measure_experiment`);
each method then sees the same :class:`Problem` and returns an :class:`Estimate`.
A method works on a direct-acting loop: for a reverse-acting process the output
is negated before (``Problem.cycle``, ``Problem.recording``) and the gain's sign
restored after, by the pipeline.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from relaytune.identification.structures import Structure
    from relaytune.relay import PID
    from relaytune.signals import LimitCycle, Recording

__all__ = ["Estimate", "Problem"]


@dataclass(frozen=True)
class Problem:
    """The measured experiment as every method sees it (direct-acting view).

    Attributes
    ----------
    structure : Structure
        The model structure to identify.
    cycle : LimitCycle
        The measured limit cycle (``y`` negated for a reverse-acting loop).
    recording : Recording or None
        The record (same orientation as `cycle`); None when only values are known.
    relay_height : float
        Relay height ``h`` (input units).
    hysteresis : float
        Hysteresis ``eps`` for the closed forms: the relay's setting, or, under
        noise, the effective (earlier-triggering) level the measurement found.
    hysteresis_setting : float
        The relay's own setting (locates the switches between samples).
    bias : float
        Relay bias relative to the rest input ``u0`` (input units).
    operating_point : (float, float) or None
        ``(u0, y0)`` at rest, in the same orientation as `cycle`.
    at_rest : bool
        The record starts at rest at the operating point.
    switching : {'analog', 'sample'}
        How the relay switched.
    gain : float or None
        ``|K|`` when known (given, or from a biased relay).
    gain_source : str or None
        'given' or 'biased-relay' (None: the method finds K, or assumes it).
    gain_cycles : ndarray or None
        Per-cycle biased-relay gains.
    gain_error : float
        One-sigma of a biased-relay gain (their spread and the quantisation of y;
        NaN from one cycle, or when K is not from a biased relay).
    pid : PID or None
        The PID in parallel with the relay (online scheme).
    distinct_poles : bool
        SOPDT with two different lags.
    from_values : bool
        Only the cycle's amplitude and period are known (no waveform).
    method_options : mapping
        Options of the method being run (e.g. ``{"model_dir": ...}`` for 'ml').
    """

    structure: Structure
    cycle: LimitCycle
    recording: Recording | None
    relay_height: float
    hysteresis: float
    hysteresis_setting: float
    bias: float
    operating_point: tuple[float, float] | None
    at_rest: bool
    switching: str
    gain: float | None = None
    gain_source: str | None = None
    gain_cycles: NDArray[np.float64] | None = None
    gain_error: float = math.nan
    pid: PID | None = None
    distinct_poles: bool = False
    from_values: bool = False
    method_options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def has_waveform(self) -> bool:
        """A record with the plant input ``u`` and the cycles located in it."""
        return (self.recording is not None and self.recording.u is not None
                and not self.from_values and self.cycle.cycle_starts.size >= 2)

    @property
    def symmetric(self) -> bool:
        """The relay is symmetric about the rest input (bias within 2 % of h)."""
        return abs(self.bias) <= 0.02 * self.relay_height

    @property
    def samples_per_period(self) -> float:
        """Samples per oscillation period (inf from values alone)."""
        dt = self.cycle.dt
        return self.cycle.period / dt if dt > 0 and math.isfinite(dt) else math.inf


@dataclass(frozen=True)
class Estimate:
    """A method's parameters, their one-sigma uncertainty and its misfit.

    Attributes
    ----------
    parameters : dict
        ``K``, ``T1``, ``D`` (``T2``) of the direct-acting loop.
    uncertainty : dict
        One-sigma per parameter, including the structure's misfit where the
        method can assess it (NaN where it cannot).
    residual : float
        Relative RMS misfit of the data the method used (0 for closed forms).
    gain_source : str or None
        Where K came from if the method found it ('fit', 'assumed'); None keeps
        the problem's.
    notes : tuple of str
        Warnings for the user.
    detail : str
        Appended to the method's reason (what it did on these data).
    extra : dict
        Method-specific diagnostics (e.g. residuals of both switching interpretations).
    """

    parameters: dict[str, float]
    uncertainty: dict[str, float]
    residual: float = 0.0
    gain_source: str | None = None
    notes: tuple[str, ...] = ()
    detail: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
