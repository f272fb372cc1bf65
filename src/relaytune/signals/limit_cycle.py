"""Measurement of a relay-induced limit cycle from a (noisy) record: `measure_limit_cycle`."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import (
    as_float,
    as_signal,
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
)
from relaytune.exceptions import (
    InvalidParameterError,
    LimitCycleNotFoundError,
    NoisySignalWarning,
)
from relaytune.signals.info import SWITCHING
from relaytune.signals.recording import Recording, check_time

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["HARMONIC_ORDERS", "FoldedWaveform", "Harmonic", "LimitCycle", "RelaySwitches",
           "measure_limit_cycle"]

#: harmonics k = 1..HARMONIC_ORDERS are estimated
HARMONIC_ORDERS = 7
#: noise std (relative to the amplitude) above which a NoisySignalWarning is issued
NOISY_FRACTION = 0.2


@dataclass(frozen=True, slots=True)
class Harmonic:
    """One harmonic of the limit cycle: ``G(j k w) = Y_k / U_k``.

    Attributes
    ----------
    k : int
        Harmonic order (1 = fundamental).
    omega : float
        Angular frequency ``k w`` in rad/s.
    Y, U : complex
        One-sided Fourier coefficients ``(2/T) ∫ x(t) e^{-j k w (t - t0)} dt`` of
        ``y`` and ``u`` over the whole used periods (``|Y_1|`` is the amplitude of
        the fundamental sinusoid, ``t0`` the start of the first used cycle).
    G : complex
        ``Y / U``: the plant's frequency response at ``omega`` (exact for an LTI
        plant in a stationary cycle); NaN where ``U`` is ~0 (even harmonics of a
        symmetric relay) or unknown (no ``u`` and no `relay_height`).
    """

    k: int
    omega: float
    Y: complex
    U: complex
    G: complex

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: real and imaginary parts, ``|G|`` and its phase (rad)."""
        return {
            "k": self.k, "omega": _num(self.omega),
            "Y": [_num(self.Y.real), _num(self.Y.imag)],
            "U": [_num(self.U.real), _num(self.U.imag)],
            "G": [_num(self.G.real), _num(self.G.imag)],
            "G_abs": _num(abs(self.G)), "G_phase": _num(math.atan2(self.G.imag, self.G.real)),
        }


@dataclass(frozen=True, eq=False, slots=True)
class FoldedWaveform:
    """Synchronous average of one cycle over the used cycles.

    Attributes
    ----------
    phase : ndarray
        Bin centres in [0, 1); 0 is the switch of ``u`` to high, and the high half
        covers ``[0, half_period_high / period)``.
    y, u : ndarray
        Mean of ``y`` and ``u`` in each phase bin (``u`` NaN without a recorded ``u``).
    y_std : ndarray
        Standard deviation of ``y`` in each bin (noise plus cycle-to-cycle variation).
    """

    phase: NDArray[np.float64]
    y: NDArray[np.float64]
    u: NDArray[np.float64]
    y_std: NDArray[np.float64]


@dataclass(frozen=True, eq=False, slots=True)
class RelaySwitches:
    """Every level change of the relay output as recorded (chatter included).

    Attributes
    ----------
    time : ndarray
        Instant of each change in seconds: where ``y`` crossed the switching level
        inside the sample interval (an analog comparator), or the first sample at the
        new level (a relay decided at the samples).
    sample : ndarray of int
        Index of the first sample at the new level.
    direction : ndarray of int8
        +1 for a change to the high level, -1 to the low level.
    """

    time: NDArray[np.float64]
    sample: NDArray[np.intp]
    direction: NDArray[np.int8]


@dataclass(frozen=True, eq=False, slots=True)
class LimitCycle:
    """The measured limit cycle (result of :func:`measure_limit_cycle`).

    Attributes
    ----------
    period, period_std : float
        Mean period over the used cycles (end-to-end, so switching jitter averages
        out) and the spread (std) of the per-cycle periods, in seconds.
    half_period_high, half_period_low : float
        Mean time with ``u`` high and low (s); unequal for a biased relay.
    amplitude, amplitude_std : float
        Half the peak-to-peak of the folded (synchronous-average) waveform, in
        output units; equal to the median per-cycle ``(max - min)/2`` on clean data,
        and unbiased by noise (the raw max of noisy samples is biased up). The std is
        the spread of the per-cycle amplitudes (bin-averaged cycles).
    amplitude_fourier : float
        ``|Y_1|``: amplitude of the fundamental of ``y`` over whole periods (as the
        reference document uses).
    y_max, y_min, y_mean : float
        Extremes of the folded waveform and the mean of ``y`` over whole used periods.
    u_high, u_low, u_mean : float
        Relay output levels and the mean of ``u`` over whole used periods (NaN if
        unknown: no ``u`` and no `relay_height`).
    relay_amplitude, relay_bias : float
        ``h = (u_high - u_low)/2`` and ``(u_high + u_low)/2``.
    hysteresis : float
        Effective switching level ``eps`` of ``y`` (half the distance between the
        noise-free ``y`` at down- and up-switches); 0 for an ideal relay.
    cycles_used, cycles_total : int
        Settled cycles analysed, and complete cycles found.
    settled_at : float
        Start (s) of the first used cycle.
    noise_std : float
        White-noise std of one sample of ``y`` over the used cycles, the ADC's rounding
        (``LSB/sqrt(12)``) included: the smallest of three differences that cancel the
        cycle (of consecutive samples, of phase neighbours across cycles, and of two half
        cycles sample by sample after their switches), none interpolating the fold, so
        it holds at 12 samples per period and on a cycle locked to the sample grid.
    time_to_peak : float
        Mean time (s) from a switch to the following extremum of the folded waveform
        (the dead time, for a FOPDT plant).
    harmonics : tuple of Harmonic
        ``k = 1..7``.
    waveform : FoldedWaveform
    switch_times : ndarray
        All switching events (chatter bursts merged) in the record, in seconds.
    cycle_starts : ndarray
        Starts of the used cycles plus the end of the last (``cycles_used + 1`` values).
    dt : float
        Median sample interval (s).
    switching : {'analog', 'sample'}
        How the switching instants were timed: at the crossing inside a sample
        interval (an analog comparator) or at the samples (a relay decided by firmware).
    reverse : bool
        The relay acts in reverse (``u`` goes high when ``y`` rises): the loop
        oscillates only around a process of negative gain (or with an inverted channel).
    switches : RelaySwitches or None
        Every recorded level change of ``u`` (None without ``u``).
    warnings : tuple of str
    cycle_periods, cycle_amplitudes : ndarray
        Per-cycle period of every complete cycle (the used ones are the last
        `cycles_used`) and per-cycle amplitude (half the peak-to-peak of the
        cycle's bin means; NaN for the dropped transient cycles).
    t, y, u : ndarray
        The analysed record (kept for :meth:`plot`).
    """

    period: float
    period_std: float
    half_period_high: float
    half_period_low: float
    amplitude: float
    amplitude_std: float
    amplitude_fourier: float
    y_max: float
    y_min: float
    y_mean: float
    u_high: float
    u_low: float
    u_mean: float
    relay_amplitude: float
    relay_bias: float
    hysteresis: float
    cycles_used: int
    cycles_total: int
    settled_at: float
    noise_std: float
    time_to_peak: float
    harmonics: tuple[Harmonic, ...]
    waveform: FoldedWaveform
    switch_times: NDArray[np.float64]
    cycle_starts: NDArray[np.float64]
    dt: float
    switching: str = "analog"
    reverse: bool = False
    switches: RelaySwitches | None = field(default=None, repr=False)
    warnings: tuple[str, ...] = ()
    cycle_periods: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)
    cycle_amplitudes: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)
    t: NDArray[np.float64] | None = field(default=None, repr=False)
    y: NDArray[np.float64] | None = field(default=None, repr=False)
    u: NDArray[np.float64] | None = field(default=None, repr=False)

    @property
    def omega(self) -> float:
        """Oscillation frequency ``2 pi / period`` in rad/s."""
        return 2.0 * math.pi / self.period

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary with stable keys (NaN becomes None; no sample arrays)."""
        keys = ("amplitude", "amplitude_std", "amplitude_fourier", "period", "period_std",
                "half_period_high", "half_period_low", "y_max", "y_min", "y_mean", "u_high",
                "u_low", "u_mean", "relay_amplitude", "relay_bias", "hysteresis", "settled_at",
                "noise_std", "time_to_peak", "dt")
        out: dict[str, Any] = {k: _num(getattr(self, k)) for k in keys}
        out.update(
            cycles=self.cycles_used, cycles_used=self.cycles_used,
            cycles_total=self.cycles_total, switching=self.switching, reverse=self.reverse,
            harmonics=[h.to_dict() for h in self.harmonics],
            warnings=list(self.warnings),
        )
        return out

    @classmethod
    def from_values(cls, amplitude: float, period: float, relay_amplitude: float, *,
                    hysteresis: float = 0.0, relay_bias: float = 0.0) -> LimitCycle:
        """A limit cycle known only by its amplitude and period (the reference's hardware numbers).

        Everything the two numbers do not determine is NaN or empty; the closed-form
        identification methods need nothing more.

        Examples
        --------
        >>> lc = LimitCycle.from_values(0.0655, 2.5988, 6.0)
        >>> lc.amplitude, lc.period, lc.cycles_used
        (0.0655, 2.5988, 0)
        """
        nan = math.nan
        empty = np.zeros(0)
        half = period / 2.0
        return cls(
            period=float(period), period_std=nan, half_period_high=half, half_period_low=half,
            amplitude=float(amplitude), amplitude_std=nan, amplitude_fourier=nan,
            y_max=float(amplitude), y_min=-float(amplitude), y_mean=nan,
            u_high=relay_bias + relay_amplitude, u_low=relay_bias - relay_amplitude, u_mean=nan,
            relay_amplitude=float(relay_amplitude), relay_bias=float(relay_bias),
            hysteresis=float(hysteresis), cycles_used=0, cycles_total=0, settled_at=nan,
            noise_std=nan, time_to_peak=nan, harmonics=(),
            waveform=FoldedWaveform(phase=empty, y=empty, u=empty, y_std=empty),
            switch_times=empty, cycle_starts=empty, dt=nan,
        )

    def with_output_negated(self) -> LimitCycle:
        """The same cycle with ``y`` negated: how a reverse-acting loop looks as a direct one.

        A process of negative gain oscillates only under a reversed relay; with
        ``y -> -y`` the loop is a direct-acting one of gain ``-K``, so every method
        written for positive gains applies, and the sign is restored afterwards.
        Timing, amplitude and hysteresis are unchanged.

        Examples
        --------
        >>> from relaytune.plants import FOPDT
        >>> from relaytune.relay import Relay, simulate_relay_experiment
        >>> exp = simulate_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(), duration=30.0)
        >>> lc = measure_limit_cycle(exp.to_recording())
        >>> m = lc.with_output_negated()
        >>> (m.y_max, m.amplitude, m.reverse) == (-lc.y_min, lc.amplitude, not lc.reverse)
        True
        """
        harmonics = tuple(Harmonic(k=h.k, omega=h.omega, Y=-h.Y, U=h.U, G=-h.G) for h in self.harmonics)
        wf = self.waveform
        return replace(
            self, y_max=-self.y_min, y_min=-self.y_max, y_mean=-self.y_mean, harmonics=harmonics,
            waveform=FoldedWaveform(phase=wf.phase, y=-wf.y, u=wf.u, y_std=wf.y_std),
            reverse=not self.reverse, y=None if self.y is None else -self.y,
        )

    def plot(self, ax: Any = None, *, units: Any = None) -> Figure:
        """Plot ``y`` and ``u`` (used cycles shaded, switches marked, the switching band) and
        the folded waveform.

        Parameters
        ----------
        ax : sequence of 3 or 4 matplotlib Axes, optional
            Axes for ``y``, ``u``, the folded ``y`` (and the folded ``u``); a new figure
            (not registered with pyplot) otherwise.
        units : mapping, optional
            Units of the axes, e.g. ``{'y': '°C', 'u': '%'}``.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from relaytune.signals._plot_limit_cycle import plot_limit_cycle

        return plot_limit_cycle(self, ax=ax, units=units)


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _parse(data: Any, y: Any, u: Any
           ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None,
                      NDArray[np.float64] | None]:
    if isinstance(data, Recording):
        if y is not None or u is not None:
            raise InvalidParameterError(
                "pass either a Recording or arrays `t, y` (and `u`); got a Recording and "
                "`y`/`u` as well. Drop the extra arrays or build a new Recording."
            )
        r = data.r
        if r is None and data.info.setpoint is not None:
            # the setpoint the metadata states: the relay's switching centre
            r = np.full(data.t.size, data.info.setpoint)
        return data.t, data.y, data.u, r
    if y is None:
        raise InvalidParameterError(
            "`y` is required when `data` is a time array; got None. Call "
            "measure_limit_cycle(t, y, u) or pass a Recording."
        )
    t = check_time(data)
    yy = as_signal("y", y, n=t.size)
    uu = as_signal("u", u, n=t.size) if u is not None else None
    return t, yy, uu, None


def measure_limit_cycle(
    data: Recording | ArrayLike,
    y: ArrayLike | None = None,
    u: ArrayLike | None = None,
    *,
    relay_height: float | None = None,
    relay_bias: float | None = None,
    hysteresis: float | None = None,
    settle_tolerance: float = 0.02,
    min_cycles: int = 3,
    switching: str = "analog",
) -> LimitCycle:
    """Measure period, amplitude and harmonics of a relay limit cycle.

    Parameters
    ----------
    data : Recording or array_like, shape (n,)
        A recording, or the sample times ``t`` in seconds (strictly increasing).
    y : array_like, shape (n,), optional
        Measured process output (required with a time array).
    u : array_like, shape (n,), optional
        Relay output / plant input. Without it the switching instants are found
        from ``y`` alone.
    relay_height : float, optional
        Relay height ``h`` in input units; overrides the value found from ``u``
        (and lets the harmonics be computed without ``u``).
    relay_bias : float, optional
        Relay bias (centre of the two levels), input units; default from ``u``, else 0.
    hysteresis : float, optional
        Relay hysteresis ``eps`` (output units). Reported instead of the estimate;
        without ``u`` it sets the switching levels ``centre ± eps`` on ``y``.
    settle_tolerance : float
        Relative change of period and amplitude (and mean, relative to the
        amplitude) below which a cycle counts as settled; default 0.02.
    min_cycles : int
        Settled cycles required; default 3.
    switching : {'analog', 'sample'}
        How the relay switched: ``'analog'`` (default; a comparator switching where
        ``y`` crosses its level, timed inside the sample interval) or ``'sample'``
        (firmware deciding at the samples: each change is at the first sample that
        shows the new level).

    Returns
    -------
    LimitCycle
        See :class:`LimitCycle` for the attributes.

    Raises
    ------
    InvalidParameterError
        For a bad option.
    InvalidDataError
        If the arrays are not finite 1-D series of equal length with increasing ``t``.
    LimitCycleNotFoundError
        If there is no relay switching, too few complete cycles, or fewer than
        `min_cycles` settled cycles.

    Warns
    -----
    NoisySignalWarning
        If the noise std exceeds 20 % of the amplitude (still measured).

    See Also
    --------
    relaytune.relay.simulate_relay_experiment : produces records to measure.

    Notes
    -----
    1. *Switching instants.* With ``u``: the level changes of ``u`` (two-level
       clustering), each timed inside its sample interval where ``y`` crosses
       that direction's switching level; switches closer than a quarter of the
       shorter half period (the time scale from a noise-band Schmitt trigger on
       ``y``) are chatter of one switch and are merged into one event at the
       area-equivalent instant (same input integral as one clean switch).
       Without ``u``: a Schmitt trigger on ``y`` whose band is 4 robust noise
       standard deviations (MAD of second differences), each instant from a
       straight-line fit through the crossing.
    2. *Transient.* A cycle is settled when its period and fundamental
       amplitude are within `settle_tolerance`, and its mean within a quarter
       of it (relative to the amplitude: the biased-relay gain needs the mean
       settled), of the median of the last half of the cycles; the tolerance is
       widened to 3 robust std where noise scatters single cycles, and a median
       of 5 cycles ignores single outliers. Cycles up to the last unsettled one
       are dropped. A drift across the last half larger than twice the
       tolerance (and than 4 standard errors) means not settled at all.
    3. *Folding.* Samples are placed on a phase proportional to the time since
       the last switch (a peak a dead time after each switch stays sharp even
       when noise jitters the switches) and averaged in bins; the bin count
       balances noise averaging against peak rounding. Without ``u`` (and for a
       chattering relay) each half cycle is first time-aligned on the average
       by least squares. The extremes come from a local hinge-plus-quadratic
       least-squares fit (exact for corners, flat tops and smooth peaks alike),
       and the amplitude is half their difference: noise averages out, whereas
       the raw max-min of noisy data is biased upwards by the extreme noise
       samples (+3 ... +14 % at 2-5 % noise, see docs/benchmarks.md).
    4. *Harmonics.* ``Y_k`` by the trapezoid rule over the whole used periods,
       ``U_k`` exactly for a two-level ``u`` (piecewise constant between the
       timed switches); ``G(jkw) = Y_k/U_k`` (Åström & Hägglund 1984; Wang,
       Hang & Bi 1997).
    5. *Hysteresis.* The noise-free ``y`` at each switch, back-extrapolated from
       the samples after it (their noise did not trigger the switch), averaged;
       under noise this effective level is below the relay's setting, because
       noise triggers the switch early (first passage).

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_relay_experiment
    >>> from relaytune.signals import measure_limit_cycle
    >>> exp = simulate_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(1.0), duration=40.0)
    >>> lc = measure_limit_cycle(exp.to_recording())
    >>> round(lc.amplitude, 3), round(lc.period, 3)   # exact: 1 - e^-1 = 0.6321, 2 ln(2e - 1) = 2.9798
    (0.632, 2.98)
    """
    t, yy, uu, r = _parse(data, y, u)
    if relay_height is not None:
        relay_height = check_positive("relay_height", relay_height)
    if relay_bias is not None:
        relay_bias = as_float("relay_bias", relay_bias)
    if hysteresis is not None:
        hysteresis = check_nonnegative("hysteresis", hysteresis)
    settle_tolerance = check_positive("settle_tolerance", settle_tolerance)
    min_cycles = check_int("min_cycles", min_cycles, minimum=1)
    switching = check_choice("switching", switching, SWITCHING)
    if t.size < 16:
        raise LimitCycleNotFoundError(
            f"the record is too short: {t.size} samples (need >= 16, and several relay "
            "cycles). Record longer."
        )
    with np.errstate(all="ignore"):
        from relaytune.signals._measure import measure

        result, messages = measure(t, yy, uu, r, relay_height=relay_height,
                                   relay_bias=relay_bias, hysteresis=hysteresis,
                                   settle_tolerance=settle_tolerance, min_cycles=min_cycles,
                                   switching=switching)
    for text in messages:
        warnings.warn(text, NoisySignalWarning, stacklevel=2)
    return result
