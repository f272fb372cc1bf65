"""Limit cycles of many relay experiments without storing their signals.

A sweep over thousands of plants rarely needs the signals themselves, only the
limit cycle each one settles into. :func:`simulate_limit_cycles` runs the same
compiled relay kernel as :func:`~relaytune.relay.simulate_relay_batch` (so the
switching instants are bit for bit those of single runs) with the signal
output switched off: per switch it keeps the extremes of the true plant output
until the next switch. Memory no longer grows with the record length and the
simulation does no per-sample memory traffic, which is what a batch of 10 000
experiments of 50 000 steps is bound by otherwise.

The summary follows the definitions of :class:`relaytune.signals.LimitCycle`
(and of the dataset's fast summary): switches that start no real half period
(noise chatter: a dwell under 10 % of the 90th-percentile dwell) are dropped,
runs of one direction merged, the first ``settle_fraction`` of the record is
skipped, and period, high half period and amplitude ``(max - min)/2`` are the
medians over whole cycles (rising switch to rising switch). Unlike the
measurement of a recording, the extremes are those of the noise-free plant
output ``y_true`` at the samples: the summary describes the oscillation of the
process, the noise acting through the switching instants.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from relaytune._engine import layout as slots
from relaytune._engine.layout import AMPLITUDE, CYCLES, N_COLUMNS, PERIOD, THIGH, YMAX, YMIN
from relaytune._validation import as_float, check_int
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import Plant
from relaytune.plants._discretize import discretize
from relaytune.relay._runner import limits, run_single
from relaytune.relay.batch import group_jobs, kernel_inputs, prepare_jobs
from relaytune.relay.elements import Relay
from relaytune.relay.experiment import _Job

__all__ = ["LimitCycleBatch", "simulate_limit_cycles"]

#: bytes of switch buffers (times and extremes) held at once per kernel call
CHUNK_BYTES = 128 * 2**20


@dataclass(frozen=True, slots=True)
class LimitCycleBatch:
    """Settled limit cycles of a batch of relay experiments (one entry per plant).

    Entries without ``min_cycles`` settled cycles (no oscillation, a record too
    short, a diverging loop, switch buffers too small) are NaN, with the reason
    in `cycles`, `diverged` and `truncated`.

    Attributes
    ----------
    plants : tuple of Plant
    relays : tuple of Relay
    period, half_period_high : ndarray
        Median cycle period and median time the relay spends high (s).
    amplitude : ndarray
        Median over cycles of ``(max - min)/2`` of the true output.
    y_max, y_min : ndarray
        Median per-cycle extremes of the true output.
    cycles : ndarray of int
        Whole settled cycles the medians use.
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

    def plot(self, ax: Any = None) -> Any:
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
    settle_fraction: float = 0.35,
    min_cycles: int = 3,
    max_switches: int = 4096,
    progress: Callable[[int], Any] | None = None,
) -> LimitCycleBatch:
    """Simulate offline relay experiments and keep only their settled limit cycles.

    The experiments are those of :func:`simulate_relay_batch` with the same
    arguments (same seeds, same switching instants); see the module docstring
    for what is measured.

    Parameters
    ----------
    plants, relays, dt, duration, noise_std, noise_correlation_time, quantization, setpoint, rng
        As for :func:`~relaytune.relay.simulate_relay_batch`.
    settle_fraction : float
        Leading fraction of each record skipped as transient, in [0, 1).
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
    settle = as_float("settle_fraction", settle_fraction)
    if not 0.0 <= settle < 1.0:
        raise InvalidParameterError(
            f"`settle_fraction` must be in [0, 1); got {settle_fraction!r}."
        )
    min_cycles = check_int("min_cycles", min_cycles, minimum=1)
    max_switches = check_int("max_switches", max_switches, minimum=2 * min_cycles + 2)
    jobs = prepare_jobs(plants, relays, dt=dt, duration=duration, noise_std=noise_std,
                        noise_correlation_time=noise_correlation_time, quantization=quantization,
                        setpoint=setpoint, rng=rng, max_switches=max_switches)
    from relaytune._engine import runs  # numba only once a kernel runs

    n = len(jobs)
    rows = np.full((n, N_COLUMNS), np.nan)
    nsw = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    per_chunk = max(16, CHUNK_BYTES // (24 * max_switches))
    # one set of switch buffers for every chunk: fresh ones fault in new pages each time
    buffers = np.empty((3, min(per_chunk, n), max_switches))
    for key, idx in group_jobs(jobs).items():
        # kernel calls of bounded work, so that Ctrl-C is honoured between them
        step = per_chunk if key[0] < 0 else min(per_chunk, runs.batch_size(key[0], key[1]))
        for c0 in range(0, len(idx), step):
            chunk = idx[c0: c0 + step]
            if key[0] < 0:
                sw, hi, lo, ns, st, high = _signals_path(jobs[chunk[0]], max_switches)
            else:
                sw, hi, lo, ns, st, high = _kernel_path([jobs[i] for i in chunk],
                                                        buffers[:, :len(chunk)])
            t_end = np.array([(jobs[i].n_steps - 1) * jobs[i].dt for i in chunk])
            out = runs.summarise_switches(sw, hi, lo, ns, high, t_end, settle, min_cycles)
            rows[chunk] = out
            nsw[chunk] = ns
            status[chunk] = st
            if progress is not None:
                progress(len(chunk))
    diverged = status == slots.DIVERGED
    # a run that outran its samples stopped early: its switches are too few to trust
    truncated = (nsw > max_switches) | (status == slots.UNRESOLVED)
    rows[diverged | truncated] = np.nan
    cycles = np.where(np.isfinite(rows[:, CYCLES]), rows[:, CYCLES], 0).astype(np.int64)
    rows[cycles < min_cycles] = np.nan
    arrays = {
        "period": rows[:, PERIOD], "half_period_high": rows[:, THIGH],
        "amplitude": rows[:, AMPLITUDE], "y_max": rows[:, YMAX], "y_min": rows[:, YMIN],
        "cycles": cycles, "n_switches": nsw, "diverged": diverged, "truncated": truncated,
        "dt": np.array([j.dt for j in jobs]),
        "duration": np.array([(j.n_steps - 1) * j.dt for j in jobs]),
    }
    arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    for a in arrays.values():
        a.setflags(write=False)  # a frozen result: its arrays too
    return LimitCycleBatch(plants=tuple(j.plant for j in jobs),
                           relays=tuple(j.relay for j in jobs),  # type: ignore[misc]
                           **arrays)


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
