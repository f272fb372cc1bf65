"""Limit cycles of many relay experiments without storing their signals.

A sweep over thousands of plants rarely needs the signals themselves, only the
limit cycle each one settles into. :func:`simulate_limit_cycles` runs the same
compiled relay kernel as :func:`~relaytune.relay.simulate_relay_batch` (so the
switching instants are bit for bit those of single runs) with the signal
output switched off: per switch it keeps the extremes of the true plant output
until the next switch. Memory no longer grows with the record length and the
simulation does no per-sample memory traffic, which is what a batch of 10 000
experiments of 50 000 steps is bound by otherwise.

The switch sequences are segmented by the rules of
:func:`relaytune.signals.measure_limit_cycle`, from one home
(:mod:`relaytune.signals.segmentation`): chatter bursts (switches closer than a
quarter of the shorter half period) merged into one switch, whole cycles from a
rising switch to the next, the settled cycles those whose period and amplitude
are within `settle_tolerance` of the final cycles; the period is the
span of the settled cycles over their count, the high half period and the
extremes their means over the settled cycles, the amplitude ``(y_max - y_min)/2``.
Unlike the measurement of a recording, the extremes are those of the noise-free
plant output ``y_true`` at the samples: the summary describes the oscillation of
the process, the noise acting through the switching instants.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from relaytune._engine import layout as slots
from relaytune._validation import check_int, check_positive
from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay._runner import limits, run_single
from relaytune.relay.batch import group_jobs, kernel_inputs, prepare_jobs
from relaytune.relay.elements import Relay
from relaytune.relay.experiment import _Job
from relaytune.signals.segmentation import SwitchCycles, summarise_cycles, switch_cycles

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["LimitCycleBatch", "simulate_limit_cycles"]

#: bytes of switch buffers (times and extremes) held at once per kernel call
CHUNK_BYTES = 128 * 2**20
#: cycles of finished chunks held for one settling test (32 bytes each)
PENDING_CYCLES = 2**20


@dataclass(frozen=True, slots=True)
class LimitCycleBatch:
    """Settled limit cycles of a batch of relay experiments (one entry per plant).

    Entries without ``min_cycles`` settled cycles (no oscillation, a record too
    short or still drifting, a diverging loop, switch buffers too small) are NaN,
    with the reason in `cycles`, `diverged` and `truncated`.

    Attributes
    ----------
    plants : tuple of Plant
    relays : tuple of Relay
    period, half_period_high : ndarray
        Mean period and mean time the relay spends high over the settled cycles (s).
    amplitude : ndarray
        ``(y_max - y_min)/2``.
    y_max, y_min : ndarray
        Mean over the settled cycles of each cycle's extremes of the true output.
    cycles : ndarray of int
        Whole settled cycles the means use.
    n_switches : ndarray of int
        Relay switches over the whole record.
    diverged, truncated : ndarray of bool
        The loop diverged; more switches than `max_switches` occurred.
    dt, duration : ndarray
        Sample interval and record length of each experiment (s).
    """

    plants: tuple[Plant, ...]
    relays: tuple[Relay, ...]
    period: NDArray[np.float64]
    half_period_high: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    y_max: NDArray[np.float64]
    y_min: NDArray[np.float64]
    cycles: NDArray[np.int64]
    n_switches: NDArray[np.int64]
    diverged: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    dt: NDArray[np.float64]
    duration: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.plants)

    @property
    def found(self) -> NDArray[np.bool_]:
        """Entries with a settled limit cycle."""
        return np.isfinite(self.period)

    def to_frame(self) -> Any:
        """One row per experiment (pandas DataFrame; plant and relay as spec strings)."""
        import pandas as pd

        return pd.DataFrame({
            "plant": [p.spec for p in self.plants],
            "relay_high": [r.high for r in self.relays],
            "relay_low": [r.low for r in self.relays],
            "hysteresis": [r.hysteresis for r in self.relays],
            "period": self.period, "half_period_high": self.half_period_high,
            "amplitude": self.amplitude, "y_max": self.y_max, "y_min": self.y_min,
            "cycles": self.cycles, "n_switches": self.n_switches, "diverged": self.diverged,
            "truncated": self.truncated, "dt": self.dt, "duration": self.duration,
        })

    def plot(self, ax: Any = None) -> Figure:
        """Scatter of amplitude against period, one point per experiment; the Figure."""
        from relaytune._style import MEASURED_COLOR, axis_label, figure_with_axes

        fig, ax, made = figure_with_axes(ax, "small")
        ok = self.found
        ax.scatter(self.period[ok], self.amplitude[ok], s=10, alpha=0.6, color=MEASURED_COLOR,
                   edgecolors="none")
        ax.set_xlabel(axis_label("period T", "s"))
        ax.set_ylabel(axis_label("amplitude a", None))
        ax.set_title(f"limit cycles of {int(ok.sum())} of {len(self)} experiments",
                     fontsize="medium")
        ax.grid(True, alpha=0.3)
        if made:
            fig.tight_layout()
        return fig


def simulate_limit_cycles(
    plants: Sequence[Plant],
    relays: Relay | Sequence[Relay] | None = None,
    *,
    dt: float | Sequence[float] | None = None,
    duration: float | Sequence[float] | None = None,
    noise_std: float | Sequence[float] = 0.0,
    noise_correlation_time: float = 0.0,
    quantization: float | Sequence[float] = 0.0,
    setpoint: float = 0.0,
    rng: None | int | np.random.Generator | np.random.SeedSequence = None,
    settle_tolerance: float = 0.02,
    min_cycles: int = 3,
    max_switches: int = 4096,
    progress: Callable[[int], Any] | None = None,
) -> LimitCycleBatch:
    """Simulate offline relay experiments and keep only their settled limit cycles.

    The experiments are those of :func:`simulate_relay_batch` with the same
    arguments (same seeds, same switching instants); see the module docstring
    for what is measured. The cycles are segmented, and judged settled, by the
    rules of :func:`~relaytune.signals.measure_limit_cycle` (its Notes 1 and 2).

    Parameters
    ----------
    plants, relays, dt, duration, noise_std, noise_correlation_time, quantization, setpoint, rng
        As for :func:`~relaytune.relay.simulate_relay_batch`.
    settle_tolerance : float
        Relative change of period and amplitude below which a cycle counts as
        settled, as for :func:`~relaytune.signals.measure_limit_cycle` (which also
        holds the mean of a recording); default 0.02. A record whose final cycles
        still drift, or scatter by more than that under noise with few cycles, is
        NaN. (This replaces ``settle_fraction``, a fixed leading share of the record
        skipped as transient, whose medians were reported whether the rest had
        settled or not.)
    min_cycles : int
        Settled whole cycles needed for an entry (else it is NaN).
    max_switches : int
        Switches kept per experiment; an experiment with more is `truncated`
        (NaN). Chattering noise on an ideal relay can need more: raise it, or
        add hysteresis.
    progress : callable, optional
        Called with the number of experiments just finished (e.g. ``tqdm.update``).

    Returns
    -------
    LimitCycleBatch

    Examples
    --------
    >>> import numpy as np
    >>> from relaytune.plants import FOPDT
    >>> from relaytune.relay import Relay, simulate_limit_cycles
    >>> res = simulate_limit_cycles([FOPDT(1.0, t1, 1.0) for t1 in (0.5, 2.0, 8.0)], Relay(),
    ...                             dt=0.001, duration=60.0)
    >>> exact = [2 * t1 * np.log(2 * np.exp(1 / t1) - 1) for t1 in (0.5, 2.0, 8.0)]
    >>> bool(np.allclose(res.period, exact, rtol=1e-4))
    True
    >>> [round(float(a), 4) for a in res.amplitude]   # exact: 1 - e^{-D/T1}
    [0.8645, 0.3934, 0.1175]
    """
    tol = check_positive("settle_tolerance", settle_tolerance)
    min_cycles = check_int("min_cycles", min_cycles, minimum=1)
    max_switches = check_int("max_switches", max_switches, minimum=2 * min_cycles + 2)
    jobs = prepare_jobs(plants, relays, dt=dt, duration=duration, noise_std=noise_std,
                        noise_correlation_time=noise_correlation_time, quantization=quantization,
                        setpoint=setpoint, rng=rng, max_switches=max_switches)
    from relaytune._engine import runs  # numba only once a kernel runs

    n = len(jobs)
    out = {name: np.full(n, np.nan) for name in _FIELDS}
    cycles = np.zeros(n, dtype=np.int64)
    nsw = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    per_chunk = max(16, CHUNK_BYTES // (24 * max_switches))
    # one set of switch buffers for every chunk: fresh ones fault in new pages each time
    buffers = np.empty((3, min(per_chunk, n), max_switches))
    pending: list[tuple[NDArray[np.intp], SwitchCycles]] = []

    def settle() -> None:
        # the settling test runs once per cycle count over every pending experiment
        rows = np.concatenate([r for r, _ in pending])
        summary = summarise_cycles(SwitchCycles.concatenate([c for _, c in pending]),
                                   dt=np.array([jobs[i].dt for i in rows]), tol=tol,
                                   min_cycles=min_cycles)
        for name in _FIELDS:
            out[name][rows] = getattr(summary, name)
        cycles[rows] = summary.cycles
        pending.clear()

    for key, idx in group_jobs(jobs).items():
        # kernel calls of bounded work, so that Ctrl-C is honoured between them
        step = per_chunk if key[0] < 0 else min(per_chunk, runs.batch_size(key[0], key[1]))
        for c0 in range(0, len(idx), step):
            chunk = np.asarray(idx[c0: c0 + step], dtype=np.intp)
            if key[0] < 0:
                sw, hi, lo, ns, st, high = _signals_path(jobs[chunk[0]], max_switches)
            else:
                sw, hi, lo, ns, st, high = _kernel_path([jobs[i] for i in chunk],
                                                        buffers[:, :len(chunk)])
            pending.append((chunk, _cycles(sw, hi, lo, ns, high)))
            if sum(c.cycles.start.size for _, c in pending) > PENDING_CYCLES:
                settle()
            nsw[chunk] = ns
            status[chunk] = st
            if progress is not None:
                progress(len(chunk))
    if pending:
        settle()
    diverged = status == slots.DIVERGED
    # a run that outran its samples stopped early: its switches are too few to trust
    truncated = (nsw > max_switches) | (status == slots.UNRESOLVED)
    lost = diverged | truncated
    for name in _FIELDS:
        out[name][lost] = np.nan
    cycles[lost] = 0
    arrays = {
        **out, "cycles": cycles, "n_switches": nsw, "diverged": diverged, "truncated": truncated,
        "dt": np.array([j.dt for j in jobs]),
        "duration": np.array([(j.n_steps - 1) * j.dt for j in jobs]),
    }
    arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    for a in arrays.values():
        a.setflags(write=False)  # a frozen result: its arrays too
    return LimitCycleBatch(plants=tuple(j.plant for j in jobs),
                           relays=tuple(j.relay for j in jobs),  # type: ignore[misc]
                           **arrays)


#: the float fields of a LimitCycleBatch that the segmentation gives
_FIELDS = ("period", "half_period_high", "amplitude", "y_max", "y_min")


def _cycles(sw: NDArray[np.float64], hi: NDArray[np.float64], lo: NDArray[np.float64],
            nsw: NDArray[np.int64], high_end: NDArray[np.bool_]) -> SwitchCycles:
    """The cycles of a chunk from its switch buffers (one row per experiment).

    Row ``j`` holds ``min(nsw[j], width)`` switching instants and the extremes of the true
    output from each to the next; every switch toggles the relay, so the direction of
    each follows from the relay state at the end (`high_end`).
    """
    rows, width = sw.shape
    # a truncated run (more switches than kept) is NaN whatever its cycles: none segmented
    k = np.where(nsw > width, 0, nsw)
    cols = np.arange(int(k.max()) if rows else 0)
    valid = cols[None, :] < k[:, None]
    group = np.repeat(np.arange(rows, dtype=np.intp), k)
    # switch j of n went high if the relay ended high and n - 1 - j is even (or low and odd)
    up = (((nsw[:, None] - 1 - cols[None, :]) & 1) == 1) != high_end[:, None]
    direction = np.where(up, 1, -1).astype(np.int8)[valid]
    # the interval after the last switch has no recorded extremes (it never ended)
    last = np.minimum(k, nsw - 1)
    ext = cols[None, :] < last[:, None]
    span = slice(0, cols.size)
    ext_hi = np.where(ext, hi[:, span], np.nan)[valid]
    ext_lo = np.where(ext, lo[:, span], np.nan)[valid]
    return switch_cycles(sw[:, span][valid], direction, ext_hi, ext_lo, group, rows)


def _kernel_path(jobs: list[_Job], buffers: NDArray[np.float64]) -> tuple[Any, ...]:
    """Switches and per-switch extremes from the relay kernel, no signals stored.

    `buffers` (3, len(jobs), max_switches) receives switch instants, maxima and minima.
    """
    from relaytune._engine import runs

    sw, hi, lo = buffers[0], buffers[1], buffers[2]
    mats, ipar, fpar, noise = kernel_inputs(jobs)
    ist = runs.run_batch(mats, ipar, fpar, noise=noise, sig=None, sw=(sw, hi, lo))
    return (sw, hi, lo, ist[:, slots.N_SW].copy(), ist[:, slots.STATUS].copy(),
            ist[:, slots.HIGH] != 0)


def _signals_path(job: _Job, max_sw: int) -> tuple[Any, ...]:
    """The same quantities from a full single run (plants the relay kernel does not take)."""
    disc = discretize(job.ss, job.dt)
    _y, y_true, u, sw, status, n_sw, _ = run_single(
        disc, job.n_steps, job.relay, None, job.u0, job.y0, job.setpoint, None, None,
        job.noise(), job.quantization, max_sw)
    hi, lo = interval_extremes(y_true, job.dt, sw)
    relay = job.relay
    assert relay is not None
    umin, umax = limits(relay, None)
    u_hi = min(max(job.u0 + relay.high, umin), umax)
    u_lo = min(max(job.u0 + relay.low, umin), umax)
    high = bool(u[-1] > 0.5 * (u_hi + u_lo)) if u.size and np.isfinite(u[-1]) else False

    def row(a: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.full((1, max_sw), np.nan)
        out[0, : a.size] = a
        return out

    return (row(sw), row(hi), row(lo), np.array([n_sw]), np.array([status]),
            np.array([high]))


def interval_extremes(y_true: NDArray[np.float64], dt: float,
                      switch_times: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Max and min of `y_true` from each switch to the next (the kernel's definition).

    Sample ``k`` (at ``k dt``) belongs to the interval of the last switch at or
    before it; an interval holding no sample gives ``(-inf, +inf)``.
    """
    t = np.arange(y_true.size) * dt
    b = np.searchsorted(t, switch_times, side="left")
    hi = np.full(max(switch_times.size - 1, 0), -np.inf)
    lo = np.full_like(hi, np.inf)
    for j in range(hi.size):
        seg = y_true[b[j]: b[j + 1]]
        if seg.size:
            hi[j] = seg.max()
            lo[j] = seg.min()
    return hi, lo
