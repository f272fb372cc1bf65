"""Limit cycles of a batch without signals: closed forms, single runs, the dataset summary."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numba import njit

from closed_forms import fopdt_asymmetric, fopdt_hysteresis, fopdt_ideal
from relaytune._engine.summary import _median, _quantile90
from relaytune.exceptions import InvalidParameterError
from relaytune.plants import (
    FOPDT,
    SOPDT,
    LagCascade,
    ReferenceCircuit,
    UnstableFOPDT,
    parse_plant_spec,
)
from relaytune.relay import Relay, simulate_limit_cycles, simulate_relay_experiment
from relaytune.relay.summary import interval_extremes
from relaytune.signals import measure_limit_cycle


@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0, 50.0])
def test_fopdt_limit_cycles_match_the_closed_forms(ratio):
    # T1/D from 0.1 to 50 with an ideal relay, a hysteresis relay and a biased one
    D = 1.0
    T1 = ratio * D
    plants = [FOPDT(1.5, T1, D)] * 3
    relays = [Relay(amplitude=2.0), Relay(amplitude=2.0, hysteresis=0.1),
              Relay(amplitude=2.0, bias=0.5, hysteresis=0.05)]
    dt = min(T1, D) / 2000
    res = simulate_limit_cycles(plants, relays, dt=dt, duration=40 * (D + T1))
    a, P = fopdt_ideal(1.5, T1, D, 2.0)
    assert res.period[0] == pytest.approx(P, rel=1e-6)
    assert res.amplitude[0] == pytest.approx(a, rel=2e-3)
    a, P = fopdt_hysteresis(1.5, T1, D, 2.0, 0.1)
    assert res.period[1] == pytest.approx(P, rel=1e-6)
    assert res.amplitude[1] == pytest.approx(a, rel=2e-3)
    ymax, ymin, t_off, t_on = fopdt_asymmetric(1.5, T1, D, 2.5, 1.5, 0.05)
    assert res.half_period_high[2] == pytest.approx(t_on, rel=1e-6)
    assert res.period[2] == pytest.approx(t_on + t_off, rel=1e-6)
    assert res.y_max[2] == pytest.approx(ymax, rel=2e-3)
    assert res.y_min[2] == pytest.approx(ymin, rel=2e-3)
    assert np.all(res.cycles >= 3)
    assert res.found.all()


def _summary_from_signals(exp, settle=0.35):
    """A second implementation, in numpy, from the stored signals of a single run."""
    st = exp.switch_times
    hi, lo = interval_extremes(exp.y_true, exp.settings.dt, st)
    mid = 0.5 * (exp.relay.high + exp.relay.low)
    after = exp.u[np.minimum(np.searchsorted(exp.t, st, side="right"), exp.t.size - 1)]
    rising = after > mid
    dwell = np.diff(np.append(st, exp.t[-1]))
    keep = np.flatnonzero(dwell > 0.1 * np.quantile(dwell, 0.9))
    keep = keep[np.concatenate([[True], rising[keep][1:] != rising[keep][:-1]])]
    keep = keep[st[keep] >= settle * exp.t[-1]]
    up = keep[rising[keep]]
    period = np.median(np.diff(st[up]))
    cyc = [(max(hi[a:b]), min(lo[a:b])) for a, b in itertools.pairwise(up)]
    cmax, cmin = np.array(cyc).T
    return period, np.median((cmax - cmin) / 2), np.median(cmax), np.median(cmin), len(cyc)


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_batch_summary_equals_the_summary_of_single_runs(noise):
    # noise-free analog-relay runs without signals take the lean (unrolled) loops, which must
    # reproduce the general loop of a single run bit for bit; with noise the general loop runs
    plants = [FOPDT(1.0, 0.7, 0.3), SOPDT(2.0, 1.0, 0.4, 0.3), ReferenceCircuit(),
              LagCascade(1.0, (0.3, 0.2, 0.1), 0.2), ReferenceCircuit(resistances=[5e3] * 8),
              LagCascade(1.0, (0.2,) * 9, 0.1)]
    relays = [Relay(), Relay(amplitude=2.0, hysteresis=0.05, bias=0.4),
              Relay(switching="sample", hysteresis=0.02), Relay(hysteresis=0.03), Relay(),
              Relay(bias=0.2)]
    kw = {"dt": 0.002, "duration": 30.0, "noise_std": noise, "rng": 7}
    res = simulate_limit_cycles(plants, relays, **kw)
    seeds = np.random.SeedSequence(7).spawn(len(plants))
    for i, (plant, relay) in enumerate(zip(plants, relays, strict=True)):
        exp = simulate_relay_experiment(plant, relay, dt=0.002, duration=30.0, noise_std=noise,
                                        rng=seeds[i])
        period, amp, ymax, ymin, ncyc = _summary_from_signals(exp)
        assert res.n_switches[i] == exp.switch_times.size
        assert res.cycles[i] == ncyc
        assert res.period[i] == period
        assert res.amplitude[i] == amp
        assert (res.y_max[i], res.y_min[i]) == (ymax, ymin)


def test_noise_free_summary_agrees_with_the_measured_limit_cycle():
    # measure_limit_cycle (what identify and the ML datasets use) finds the same cycle from
    # the recorded signals; the biproper transfer function (feed-through) takes the batch's
    # path through full signals
    biproper = parse_plant_spec("tf:num=0.5;1;0.2,den=1;3;1,D=0.5")
    for plant, relay in [(SOPDT(1.0, 2.0, 0.5), Relay(hysteresis=0.05)),
                         (ReferenceCircuit(), Relay(switching="sample")),
                         (biproper, Relay(hysteresis=0.05))]:
        exp = simulate_relay_experiment(plant, relay, dt=0.001, duration=40.0)
        ref = measure_limit_cycle(exp.to_recording(),
                                  switching="sample" if relay.switching == "sample" else "analog")
        res = simulate_limit_cycles([plant], relay, dt=0.001, duration=40.0)
        assert res.period[0] == pytest.approx(ref.period, rel=1e-4)
        # sampled extremes against the measured cycle's refined extremes; with a feed-through
        # y jumps at each switch and its extremum sits on that jump, which the two resolve
        # to within a few samples' change
        tol = 1e-2 if plant is biproper else 5e-4
        assert res.amplitude[0] == pytest.approx(ref.amplitude, rel=tol)
        assert res.half_period_high[0] == pytest.approx(ref.half_period_high, rel=1e-3)
        assert res.cycles[0] >= 3


def test_no_cycle_divergence_and_full_buffers_give_nan_not_errors():
    plants = [FOPDT(1.0, 1.0, 0.5), UnstableFOPDT(1.0, 1.0, 2.0), FOPDT(1.0, 1.0, 0.5)]
    res = simulate_limit_cycles(plants, Relay(), dt=0.001, duration=[1.0, 30.0, 30.0],
                                max_switches=8)
    # too short for three settled cycles; diverging (D/T1 > ln 2); more switches than kept
    assert res.cycles[0] < 3
    assert np.isnan(res.period[0])
    assert res.diverged[1]
    assert np.isnan(res.amplitude[1])
    assert res.truncated[2]
    assert np.isnan(res.period[2])
    assert not res.found.any()
    assert not res.period.flags.writeable
    assert not res.cycles.flags.writeable
    frame = res.to_frame()
    assert list(frame.plant) == [p.spec for p in plants]
    assert res.plot().axes[0].get_xlabel() == "period T [s]"


def test_bad_arguments_are_refused_with_the_parameter_named():
    with pytest.raises(InvalidParameterError, match="settle_fraction"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], settle_fraction=1.0)
    with pytest.raises(InvalidParameterError, match="min_cycles"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], min_cycles=0)
    with pytest.raises(InvalidParameterError, match="max_switches"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], max_switches=3)
    with pytest.raises(InvalidParameterError, match="duration"):
        simulate_limit_cycles([FOPDT(1, 1, 1)] * 2, duration=[1.0])


@njit
def _numba_reference(x):
    return np.median(x), np.quantile(x, 0.9)


@njit
def _engine_versions(x):
    return _median(x), _quantile90(x)


def test_summary_order_statistics_equal_numbas_median_and_quantile(rng):
    # the summary sorts once instead of compiling numba's generic np.median / np.quantile;
    # the results must be those functions' bit for bit (ties, infinities, one element)
    for n in [*range(1, 40), 101, 1000]:
        x = np.round(rng.normal(size=n), int(rng.integers(0, 3)))
        if n > 3:
            x[int(rng.integers(n))] = np.inf
            x[int(rng.integers(n))] = -np.inf
        assert np.array_equal(_engine_versions(x), _numba_reference(x), equal_nan=True), n
