"""Data-quality checks on measured traces: sampling regularity, resampling, clipping.

Pure array functions, shared by the file readers (:mod:`relaytune.io`) and the
limit-cycle measurement, so that a trace gets the same verdict wherever it enters.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from relaytune._validation import as_float, as_signal, check_int
from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.signals.switching import estimate_noise_std

__all__ = [
    "MIN_SAMPLES",
    "ClippingReport",
    "SamplingReport",
    "check_sampling",
    "check_spikes",
    "detect_clipping",
    "resample_uniform",
]

#: fewest samples a record may have to be analysed at all
MIN_SAMPLES = 20
#: largest allowed sample interval, in multiples of the median interval
MAX_GAP = 10.0
#: relative jitter of the sample interval up to which sampling counts as uniform; 0.1 % is
#: far above float rounding and printed-digit rounding of a uniform grid, far below a real jitter
UNIFORM_RTOL = 1e-3


@dataclass(frozen=True)
class SamplingReport:
    """Sampling of a time vector, as found by :func:`check_sampling`.

    Attributes
    ----------
    n : int
        Number of samples.
    dt : float
        Median sample interval in seconds.
    dt_min, dt_max : float
        Smallest and largest sample interval in seconds.
    jitter : float
        Largest ``|dt_i - dt| / dt`` (dimensionless).
    uniform : bool
        ``jitter <= rtol``: the record can be analysed as uniformly sampled.
    max_gap : float
        Largest interval in multiples of `dt`.
    gap_index : int
        Index ``i`` of the sample that ends the largest interval ``t[i] - t[i-1]``.
    """

    n: int
    dt: float
    dt_min: float
    dt_max: float
    jitter: float
    uniform: bool
    max_gap: float
    gap_index: int

    def to_dict(self) -> dict[str, float | int | bool]:
        """JSON-ready copy of the fields."""
        return {
            "n": self.n, "dt": self.dt, "dt_min": self.dt_min, "dt_max": self.dt_max,
            "jitter": self.jitter, "uniform": self.uniform, "max_gap": self.max_gap,
            "gap_index": self.gap_index,
        }


@dataclass(frozen=True)
class ClippingReport:
    """Flat tops at the extremes of a signal, as found by :func:`detect_clipping`.

    Attributes
    ----------
    fraction : float
        Fraction of the samples sitting on a flat top or flat bottom (0..1).
    fraction_high, fraction_low : float
        The same for the top and the bottom separately.
    high_clipped, low_clipped : bool
        Whether the top (bottom) is flat, i.e. sits on one level far longer than a smooth
        extremum would.
    level_high, level_low : float
        The extreme values (the clipping levels when clipped).
    severity : str
        ``'none'``, ``'mild'`` (warned) or ``'severe'`` (raised unless ``action='report'``).
    two_level : bool
        Fewer than 2 % of the samples lie between 10 % and 90 % of the range: a square wave,
        such as a relay output recorded as `y` (swapped channels). Counted as severe.
    """

    fraction: float
    fraction_high: float
    fraction_low: float
    high_clipped: bool
    low_clipped: bool
    level_high: float
    level_low: float
    severity: str
    two_level: bool = False

    @property
    def clipped(self) -> bool:
        """True when either extreme is flat-topped."""
        return self.high_clipped or self.low_clipped

    def to_dict(self) -> dict[str, float | bool | str]:
        """JSON-ready copy of the fields."""
        return {
            "fraction": self.fraction, "fraction_high": self.fraction_high,
            "fraction_low": self.fraction_low, "high_clipped": self.high_clipped,
            "low_clipped": self.low_clipped, "level_high": self.level_high,
            "level_low": self.level_low, "severity": self.severity, "two_level": self.two_level,
        }


def check_sampling(t: ArrayLike, *, name: str = "t", min_samples: int = MIN_SAMPLES,
                   max_gap: float = MAX_GAP, rtol: float = UNIFORM_RTOL,
                   row_labels: Sequence[str] | None = None) -> SamplingReport:
    """Check a time vector and describe its sampling.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times in seconds.
    name : str, default 't'
        Name used in error messages.
    min_samples : int, default 20
        Fewest samples accepted.
    max_gap : float, default 10
        Largest sample interval accepted, in multiples of the median interval; a longer gap
        means missing data that no resampling can restore.
    rtol : float, default 1e-3
        Relative jitter of the interval up to which the sampling counts as uniform.
    row_labels : sequence of str, optional
        How to name sample ``i`` in messages (e.g. ``'row 3 (line 5)'`` for a file);
        default ``'index i'``.

    Returns
    -------
    SamplingReport

    Raises
    ------
    InvalidDataError
        If `t` holds NaN or inf, is not strictly increasing (unsorted or duplicated time
        stamps, named by index), has fewer than `min_samples` samples, or has a gap longer
        than `max_gap` median intervals.

    Examples
    --------
    >>> import numpy as np
    >>> rep = check_sampling(np.arange(100) * 0.01)
    >>> rep.uniform, round(rep.dt, 6)
    (True, 0.01)
    """
    min_samples = check_int("min_samples", min_samples, minimum=2)
    max_gap = as_float("max_gap", max_gap)
    rtol = as_float("rtol", rtol)
    if max_gap <= 1.0 or rtol < 0.0:
        raise InvalidParameterError(
            f"`max_gap` must be > 1 and `rtol` >= 0; got max_gap={max_gap!r}, rtol={rtol!r}."
        )
    arr = as_signal(name, t)
    if arr.size < min_samples:
        raise InvalidDataError(
            f"`{name}` has {arr.size} samples; at least {min_samples} are needed to analyse a "
            "record. Record longer or sample faster."
        )
    at = (lambda i: row_labels[i]) if row_labels is not None else (lambda i: f"index {i}")
    d = np.diff(arr)
    nonpos = np.flatnonzero(d <= 0)
    if nonpos.size:
        i = int(nonpos[0])
        dup = np.flatnonzero(d == 0)
        dec = np.flatnonzero(d < 0)
        if dec.size:
            j = int(dec[0])
            raise InvalidDataError(
                f"`{name}` is not sorted: it decreases at {at(j + 1)} ({float(arr[j])!r} then "
                f"{float(arr[j + 1])!r}; {dec.size} decrease(s) in all). Sort the rows by time "
                "(and check that the right column is used as time)."
            )
        raise InvalidDataError(
            f"`{name}` has duplicated time stamps: {at(i)} and {at(i + 1)} both at {float(arr[i])!r} "
            f"({dup.size} duplicate(s) in all). Drop or average the repeated rows; if the time "
            "column was printed with too few digits, export it with more."
        )
    dt = float(np.median(d))
    jitter = float(np.max(np.abs(d - dt)) / dt)
    i_gap = int(np.argmax(d))
    gap = float(d[i_gap] / dt)
    if gap > max_gap:
        raise InvalidDataError(
            f"`{name}` has a gap of {d[i_gap]:.6g} s ({gap:.1f} x the median interval "
            f"{dt:.6g} s) between {at(i_gap)} and {at(i_gap + 1)} (t = {float(arr[i_gap])!r} to "
            f"{float(arr[i_gap + 1])!r}); gaps over {max_gap:g} intervals mean lost data. "
            "Analyse the parts before and after the gap separately."
        )
    return SamplingReport(n=int(arr.size), dt=dt, dt_min=float(d.min()), dt_max=float(d.max()),
                          jitter=jitter, uniform=jitter <= rtol, max_gap=gap,
                          gap_index=i_gap + 1)


def resample_uniform(t: ArrayLike, *signals: ArrayLike | None, dt: float | None = None,
                     max_gap: float = MAX_GAP) -> tuple[NDArray[np.float64] | None, ...]:
    """Resample irregularly sampled signals onto a uniform grid (linear interpolation).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times in seconds, strictly increasing.
    *signals : array_like, shape (n,), or None
        Signals sampled at `t` (``None`` entries are passed through).
    dt : float, optional
        New sample interval in seconds; default the median interval of `t`.
    max_gap : float, default 10
        Refuse gaps longer than this many median intervals (see :func:`check_sampling`).

    Returns
    -------
    tuple of ndarray
        ``(t_uniform, *signals_uniform)``; the grid starts at ``t[0]`` and does not pass
        ``t[-1]``.

    Raises
    ------
    InvalidDataError
        As :func:`check_sampling`, or if a signal has another length than `t`.
    InvalidParameterError
        If `dt` is not a positive number.

    Warns
    -----
    DataWarning
        Always: the data were changed, which the user must know.

    Notes
    -----
    Linear interpolation keeps the signal between samples bounded by its neighbours, so it
    adds no overshoot to a relay square wave (a switch is smeared over one interval).

    Examples
    --------
    >>> import warnings, numpy as np
    >>> t = np.array([0.0, 0.1, 0.25, 0.3])
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     tu, yu = resample_uniform(t, 2 * t, dt=0.1, max_gap=5)
    >>> tu.round(6).tolist(), yu.round(3).tolist()
    ([0.0, 0.1, 0.2, 0.3], [0.0, 0.2, 0.4, 0.6])
    """
    rep = check_sampling(t, min_samples=2, max_gap=max_gap)
    tt = np.asarray(t, dtype=np.float64)
    step = rep.dt if dt is None else as_float("dt", dt, unit="s")
    if step <= 0.0:
        raise InvalidParameterError(f"`dt` must be > 0 s; got {step!r}.")
    n_new = int(np.floor((tt[-1] - tt[0]) / step * (1 + 1e-12))) + 1
    grid = tt[0] + step * np.arange(n_new)
    out: list[NDArray[np.float64] | None] = [grid]
    for k, sig in enumerate(signals):
        if sig is None:
            out.append(None)
            continue
        arr = as_signal(f"signals[{k}]", sig, n=tt.size)
        out.append(np.interp(grid, tt, arr))
    warnings.warn(
        f"resampled {tt.size} irregular samples (interval {rep.dt_min:.6g} to {rep.dt_max:.6g} s, "
        f"jitter {100 * rep.jitter:.3g} % of the median) onto a uniform grid of {n_new} samples "
        f"at dt = {step:.6g} s by linear interpolation",
        DataWarning, stacklevel=2,
    )
    return tuple(out)


def detect_clipping(y: ArrayLike, *, name: str = "y", warn_fraction: float = 0.005,
                    error_fraction: float = 0.05, action: str = "raise") -> ClippingReport:
    """Find flat tops and bottoms (saturation, ADC or screen clipping) in a signal.

    Parameters
    ----------
    y : array_like, shape (n,)
        The measured process output.
    name : str, default 'y'
        Name used in messages.
    warn_fraction : float, default 0.005
        Clipped fraction of samples from which a :class:`DataWarning` is given (mild).
    error_fraction : float, default 0.05
        Clipped fraction from which the signal is refused (severe): an amplitude measured on
        it would be the clipping level, not the oscillation.
    action : {'raise', 'report'}, default 'raise'
        ``'raise'``: raise on severe and warn on mild clipping. ``'report'``: only return the
        report.

    Returns
    -------
    ClippingReport

    Raises
    ------
    InvalidDataError
        With ``action='raise'``, if `y` is constant or the clipped fraction is at least
        `error_fraction`.

    Warns
    -----
    DataWarning
        With ``action='raise'``, if the clipped fraction is at least `warn_fraction` but below
        `error_fraction`.

    Notes
    -----
    An extreme counts as clipped when two tests agree. (1) It is flat: the samples on its
    level (within one quantisation step of the recorded values) outnumber those on the next
    step inwards by more than 4 to 1, and there are at least 3. A smooth extremum, locally
    parabolic, spends about 1.4 to 2.4 times as long on the last step as on the one before
    it, however fine the quantisation (an 8-bit oscilloscope trace is not flagged). (2) It
    is reached abruptly: a quadratic fitted to the approach before each flat run peaks
    beyond the level, i.e. the signal was cut off on its way. A dead-time dominant process
    that really settles onto a plateau between switches approaches it exponentially; the
    fitted peak then stays below the level, so a coarsely quantised plateau is not taken
    for clipping. The fraction counts the samples on flagged extremes only. Independently,
    a signal with fewer than 2 % of its samples between 10 % and 90 % of its range is a
    square wave (``two_level``), refused as severe: a process output does not jump, a relay
    output does.

    Examples
    --------
    >>> import numpy as np
    >>> y = np.sin(np.linspace(0, 20 * np.pi, 2000))
    >>> detect_clipping(y).clipped
    False
    >>> detect_clipping(np.clip(1.3 * y, -1, 1), action="report").severity
    'severe'
    """
    check_choice_action = ("raise", "report")
    if action not in check_choice_action:
        raise InvalidParameterError(f"`action` must be 'raise' or 'report'; got {action!r}.")
    warn_fraction = as_float("warn_fraction", warn_fraction)
    error_fraction = as_float("error_fraction", error_fraction)
    arr = as_signal(name, y)
    if arr.size == 0:
        raise InvalidDataError(f"`{name}` is empty.")
    hi, lo = float(arr.max()), float(arr.min())
    span = hi - lo
    if span <= 0.0:
        if action == "raise":
            raise InvalidDataError(
                f"`{name}` is constant ({hi:.6g} in all {arr.size} samples): nothing was recorded "
                "or the channel is saturated. Check the channel mapping and the probe."
            )
        return ClippingReport(1.0, 1.0, 1.0, True, True, hi, lo, "severe", True)
    q = _quantum(arr, span)
    n_hi, ok_hi = _flat_extreme(arr, hi, -q)
    n_lo, ok_lo = _flat_extreme(arr, lo, q)
    f_hi = n_hi / arr.size if ok_hi else 0.0
    f_lo = n_lo / arr.size if ok_lo else 0.0
    frac = f_hi + f_lo
    inner = np.count_nonzero((arr > lo + 0.1 * span) & (arr < hi - 0.1 * span)) / arr.size
    two_level = bool(inner < 0.02)
    if two_level:
        frac = max(frac, 1.0 - inner)
    if frac >= error_fraction:
        severity = "severe"
    elif frac >= warn_fraction and frac > 0.0:
        severity = "mild"
    else:
        severity = "none"
    report = ClippingReport(frac, f_hi, f_lo, ok_hi, ok_lo, hi, lo, severity, two_level)
    if action == "raise":
        where = " and ".join(s for s, ok in (("top", ok_hi or two_level),
                                             ("bottom", ok_lo or two_level)) if ok)
        if severity == "severe":
            swapped = (" It is a square wave: is it the relay output? Check that the "
                       "channels of u and y are not swapped." if two_level else "")
            raise InvalidDataError(
                f"`{name}` is clipped: {100 * frac:.1f} % of its samples sit flat on the {where} "
                f"(levels {hi:.6g} / {lo:.6g}); the amplitude would be wrong. Reduce the relay "
                "height or the probe/ADC gain (or widen the oscilloscope's vertical range) and "
                "record again." + swapped
            )
        if severity == "mild":
            warnings.warn(
                f"`{name}` is mildly clipped: {100 * frac:.2f} % of its samples sit flat on the "
                f"{where} (levels {hi:.6g} / {lo:.6g}); amplitudes may be slightly low",
                DataWarning, stacklevel=2,
            )
    return report


def check_spikes(y: ArrayLike, *, name: str = "y", row_labels: Sequence[str] | None = None) -> None:
    """Refuse isolated one-sample spikes (a logger's glitch, a bad conversion) in `y`.

    A sample counts as a spike when it departs from the median of its four neighbours by
    more than the whole signal's robust range (0.1 to 99.9 percentiles) and by more than
    20 times its noise (from second differences), while those neighbours agree among
    themselves: a sampled process output cannot jump that far and back within one sample,
    and such a value would be read as clipping or noise. (A record of white noise has no
    such samples: its noise is a good part of its range.)

    Raises
    ------
    InvalidDataError
        Naming the first spikes (row, value) and what to do.

    Examples
    --------
    >>> import numpy as np
    >>> y = np.sin(np.linspace(0, 20, 400))
    >>> check_spikes(y)
    >>> y[100] = 9999.0
    >>> check_spikes(y)
    Traceback (most recent call last):
    ...
    relaytune.exceptions.InvalidDataError: `y` has 1 isolated spike (index 100: 9999); ...
    """
    arr = as_signal(name, y)
    n = arr.size
    if n < 5:
        return
    lo, hi = np.percentile(arr, [0.1, 99.9])
    span = float(hi - lo)
    if not span > 0:
        return
    pad = np.pad(arr, 2, mode="edge")
    neigh = np.stack([pad[0:n], pad[1:n + 1], pad[3:n + 3], pad[4:n + 4]])
    dev = np.abs(arr - np.median(neigh, axis=0))
    noise = estimate_noise_std(arr)
    spikes = np.flatnonzero((dev > span) & (dev > 20.0 * noise) & (np.ptp(neigh, axis=0) < 0.5 * dev))
    if not spikes.size:
        return
    rest = np.delete(arr, spikes)
    lo, hi = float(rest.min()), float(rest.max())
    at = (lambda i: row_labels[i]) if row_labels is not None else (lambda i: f"index {i}")
    shown = ", ".join(f"{at(int(i))}: {arr[i]:.6g}" for i in spikes[:3])
    more = f" and {spikes.size - 3} more" if spikes.size > 3 else ""
    raise InvalidDataError(
        f"`{name}` has {spikes.size} isolated spike{'s' if spikes.size > 1 else ''} ({shown}{more}); "
        f"the rest of it lies within {lo:.6g} .. {hi:.6g}. Remove or repair those rows (a logger "
        "glitch or a bad conversion) and read the file again."
    )


def _quantum(arr: NDArray[np.float64], span: float) -> float:
    """Resolution of the recorded values: smallest step between distinct values."""
    u = np.unique(arr)
    steps = np.diff(u)
    # float noise gives arbitrarily small steps; anything below 1e-9 of the span is "continuous"
    return max(float(steps.min()) if steps.size else span, 1e-9 * span)


def _flat_extreme(arr: NDArray[np.float64], level: float, step: float) -> tuple[int, bool]:
    """Samples on the extreme `level` and whether that extreme is a clipped flat top."""
    q = abs(step)
    dist = np.abs(arr - level)
    on_mask = dist <= 0.5 * q
    # the rest before the test (a run from the first sample) is the operating point, not a clip
    if on_mask[0]:
        on_mask = on_mask.copy()
        on_mask[: int(np.argmin(on_mask)) if not on_mask.all() else on_mask.size] = False
    on = int(np.count_nonzero(on_mask))
    nxt = int(np.count_nonzero((dist > 0.5 * q) & (dist <= 1.5 * q)))
    # a clip holds its level for samples in a row; a quantised periodic signal sampled in step
    # with its period (a relay decided at the samples) meets its peak value in one or two
    # samples a cycle (two where they straddle the peak and round alike)
    runs = int(np.count_nonzero(np.diff(on_mask.astype(np.int8)) == 1)) + int(on_mask[0])
    held = on >= 2.5 * max(runs, 1)
    flat = on >= 3 and on > 4 * max(nxt, 1) and held
    return on, bool(flat and _abrupt(arr, on_mask, level, 1.0 if step < 0 else -1.0, q))


def _abrupt(arr: NDArray[np.float64], on_mask: NDArray[np.bool_], level: float, sign: float,
            q: float) -> bool:
    """Whether the signal runs into its flat level as if cut off (clipping), not settling.

    Before each flat run a quadratic is fitted to the approach; a clipped signal was still
    heading beyond the level (the fitted peak lies above it), while a process settling onto
    a plateau approaches it exponentially, so the fitted peak stays below it (about halfway
    between the window start and the level).
    """
    z = sign * (arr - level)  # <= 0, the extreme at 0
    span = float(np.ptp(arr))
    edges = np.flatnonzero(np.diff(on_mask.astype(np.int8)) == 1) + 1
    ends = np.flatnonzero(np.diff(on_mask.astype(np.int8)) == -1) + 1
    falls = np.flatnonzero(np.diff(z) < 0.0)  # z[i+1] < z[i]
    votes: list[bool] = []
    for s in edges[:200]:
        later = ends[ends > s]
        length = int((later[0] if later.size else arr.size) - s)
        # the approach: the monotonic stretch before the run (no longer than the run)
        k = int(np.searchsorted(falls, s - 1)) - 1
        start = int(falls[k]) + 1 if k >= 0 else 0
        # ...and from where it leaves its starting level (a dead time holds it there first)
        start += int(np.count_nonzero(z[start:s] <= z[start])) - 1 if s > start else 0
        w = int(min(max(length, 10), s - start))
        zw = z[s - w:s]
        # only a clean approach, monotonic over >= 10 samples, can tell settling from
        # clipping; under noise such stretches do not occur and the flat top is reported
        if w < 10 or zw[0] > -0.05 * span:
            continue
        x = np.arange(-w, 0, dtype=np.float64) / w
        c2, c1, c0 = np.polyfit(x, zw, 2)
        if c2 >= 0.0:
            peak = np.inf if c1 > 0.0 else c0
        else:
            xv = -c1 / (2.0 * c2)
            peak = c0 - c1 * c1 / (4.0 * c2) if xv > 0.0 else c0
        votes.append(peak > 0.1 * abs(zw[0]) + 0.5 * q)
    if not votes:
        return True  # nothing to judge by (noisy approach): report the flat top
    return 2 * sum(votes) >= len(votes)
