"""A fast limit-cycle summary of a *simulated* relay experiment (dataset generation).

Dataset generation needs ~100 000 limit cycles in minutes, and a simulated
experiment already knows its exact switching instants, so this summary uses
them instead of detecting switches in a noisy trace. It produces the same
attributes, with the same definitions, as :class:`relaytune.signals.LimitCycle`
uses for the quantities :func:`relaytune.ml.features.extract_features` reads:
``amplitude`` is the median over cycles of ``(max - min)/2``, harmonics are
taken over whole periods, ``time_to_peak`` is the median time from a switch to
the following extremum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from relaytune.exceptions import LimitCycleNotFoundError

__all__ = ["CycleSummary", "Harmonic", "summarize_experiment"]


@dataclass(frozen=True, slots=True)
class Harmonic:
    """Harmonic ``k`` of the output ``Y`` and input ``U`` over whole periods; ``G = Y/U``."""

    k: int
    omega: float
    Y: complex
    U: complex
    G: complex


@dataclass(frozen=True, slots=True)
class CycleSummary:
    """The subset of ``LimitCycle`` attributes the feature extractor reads."""

    period: float
    half_period_high: float
    half_period_low: float
    amplitude: float
    y_max: float
    y_min: float
    y_mean: float
    u_high: float
    u_low: float
    relay_amplitude: float
    relay_bias: float
    hysteresis: float
    time_to_peak: float
    cycles_used: int
    harmonics: tuple[Harmonic, ...]


def summarize_experiment(
    experiment, *, skip_fraction: float = 0.35, min_cycles: int = 3
) -> CycleSummary:
    """Summarise the settled limit cycle of a simulated :class:`~relaytune.relay.RelayExperiment`.

    Raises
    ------
    LimitCycleNotFoundError
        With fewer than `min_cycles` whole periods after the transient.
    """
    t, y, u = experiment.t, experiment.y, experiment.u
    relay = experiment.relay
    st = np.asarray(experiment.switch_times, dtype=np.float64)
    st = st[(st > t[0]) & (st < t[-1])]
    if st.size < 2 * min_cycles + 2:  # before debouncing: a quick refusal
        raise LimitCycleNotFoundError(
            f"`experiment` has {st.size} relay switches; need at least {2 * min_cycles + 2}. "
            "Simulate longer or check that the loop oscillates."
        )
    mid = 0.5 * (relay.high + relay.low)
    after = u[np.minimum(np.searchsorted(t, st, side="right"), t.size - 1)]
    rising = after > mid
    # noise makes an ideal relay chatter at a crossing: keep the switches that start a
    # real half period, then merge runs of equal direction
    dwell = np.diff(np.append(st, t[-1]))
    keep = dwell > 0.1 * np.quantile(dwell, 0.9)
    st, rising = st[keep], rising[keep]
    if st.size:
        change = np.concatenate([[True], rising[1:] != rising[:-1]])
        st, rising = st[change], rising[change]
    first = int(np.searchsorted(st, t[0] + skip_fraction * (t[-1] - t[0])))
    idx = np.flatnonzero(rising[first:]) + first
    if idx.size < min_cycles + 1:
        raise LimitCycleNotFoundError(
            f"`experiment` has {max(idx.size - 1, 0)} settled cycles; need {min_cycles}. Simulate longer."
        )
    starts = st[idx]
    ncyc = idx.size - 1
    period = float(np.median(np.diff(starts)))
    # switches alternate after the merge, so the one after a rising switch is falling
    t_high = st[idx[:-1] + 1] - st[idx[:-1]]
    th = float(np.median(t_high))
    b = np.searchsorted(t, st[idx[0] : idx[-1] + 1])  # sample index of every used switch
    yw = y[b[0] : b[-1]]
    rel = b - b[0]
    if np.any(np.diff(rel) < 1):
        raise LimitCycleNotFoundError(
            "`experiment` is sampled too coarsely for its limit cycle; use a smaller dt."
        )
    # per cycle (rising to rising, every second switch) extremes
    cyc = rel[::2]
    cmax = np.maximum.reduceat(yw, cyc[:-1])
    cmin = np.minimum.reduceat(yw, cyc[:-1])
    # per half period: time from the switch to the extremum that follows it
    segs = rel[:-1]
    seg_rising = rising[idx[0] : idx[-1]]
    ext = np.where(seg_rising, np.minimum.reduceat(yw, segs), np.maximum.reduceat(yw, segs))
    seg_id = np.repeat(np.arange(segs.size), np.diff(rel))
    hit = np.flatnonzero(yw == ext[seg_id])
    _, first_hit = np.unique(seg_id[hit], return_index=True)
    tw = t[b[0] : b[-1]]
    tpk = tw[hit[first_hit]] - st[idx[0] : idx[-1]][np.unique(seg_id[hit])]
    uw = u[b[0] : b[-1]]
    w0 = 2.0 * np.pi * ncyc / (starts[-1] - starts[0])
    harmonics = []
    for k in (1, 3, 5, 7):
        e = np.exp(-1j * k * w0 * (tw - starts[0]))
        yk = complex(2.0 * np.mean(yw * e))
        uk = complex(2.0 * np.mean(uw * e))
        harmonics.append(
            Harmonic(k=k, omega=k * w0, Y=yk, U=uk, G=yk / uk if uk != 0 else complex("nan"))
        )
    amps = 0.5 * (cmax - cmin)
    ymax, ymin = cmax, cmin
    return CycleSummary(
        period=period,
        half_period_high=th,
        half_period_low=period - th,
        amplitude=float(np.median(amps)),
        y_max=float(np.median(ymax)),
        y_min=float(np.median(ymin)),
        y_mean=float(np.mean(yw)),
        u_high=float(relay.high),
        u_low=float(relay.low),
        relay_amplitude=float(relay.amplitude),
        relay_bias=float(relay.bias),
        hysteresis=float(relay.hysteresis),
        time_to_peak=float(np.median(tpk)) if tpk.size else float("nan"),
        cycles_used=int(ncyc),
        harmonics=tuple(harmonics),
    )
