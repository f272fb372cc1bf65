"""Limit cycles of a batch without signals: closed forms, hand-built switch sequences, and the
measurement of the same records (a consistency check: both use relaytune.signals.segmentation)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from closed_forms import fopdt_asymmetric, fopdt_hysteresis, fopdt_ideal, sopdt_ideal
from relaytune.exceptions import InvalidParameterError, LimitCycleNotFoundError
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
from relaytune.signals import segmentation as seg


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


def test_a_relay_high_a_thirteenth_of_the_time_keeps_every_half_period():
    # +1.95 / -0.05: the high half period is 1/12.7 of the low one. (The former numba
    # segmentation dropped every dwell under 10 % of the 90th-percentile dwell: here all the
    # high ones, which left no cycle at all, NaN.)
    relay = Relay(amplitude=1.0, bias=0.95, hysteresis=0.02)
    ymax, ymin, t_off, t_on = fopdt_asymmetric(1.0, 1.0, 0.2, 1.95, 0.05, 0.02)
    assert t_off / t_on > 12
    res = simulate_limit_cycles([FOPDT(1.0, 1.0, 0.2)], relay, dt=1e-3, duration=200.0)
    assert res.half_period_high[0] == pytest.approx(t_on, rel=1e-6)
    assert res.period[0] == pytest.approx(t_on + t_off, rel=1e-6)
    # sampled extremes: the peaks are corners (a dead time after a switch), off by < dt * slope
    assert res.y_max[0] == pytest.approx(ymax, rel=2e-3)
    assert res.y_min[0] == pytest.approx(ymin, rel=2e-3)
    assert res.cycles[0] >= 50


def test_sopdt_limit_cycle_matches_the_closed_form_once_the_transient_is_excluded():
    # a double lag converges geometrically (the second cycle is 8e-4 short); the default 2 %
    # tolerance keeps it, as measure_limit_cycle does, and biases the mean period by 5e-5; a
    # tolerance of 2e-5 (resolvable at dt = 2e-5) drops the cycles off by 8e-4 and 2e-5
    a, P = sopdt_ideal(1.0, 1.0, 0.5, 1.0)
    plant = SOPDT(1.0, 1.0, 0.5)
    loose = simulate_limit_cycles([plant], Relay(), dt=1e-3, duration=60.0)
    assert loose.period[0] == pytest.approx(P, rel=1e-4)
    assert loose.amplitude[0] == pytest.approx(a, rel=3e-4)
    tight = simulate_limit_cycles([plant], Relay(), dt=2e-5, duration=60.0, settle_tolerance=2e-5)
    assert tight.period[0] == pytest.approx(P, rel=1e-7)
    assert tight.amplitude[0] == pytest.approx(a, rel=3e-7)
    assert 3 <= tight.cycles[0] < loose.cycles[0]


def test_hand_built_switches_merge_chatter_into_area_equivalent_switches():
    # a relay high 0.2 s, low 3 s; a three-switch burst at a falling switch (one switch at
    # its area-equivalent instant) and a two-switch glitch inside a low dwell (dropped)
    t, d = [], []
    for c in range(8):
        t += [3.2 * c, 3.2 * c + 0.2]
        d += [1, -1]
    t, d = np.array(t), np.array(d, dtype=np.int8)
    burst_at = 7  # the falling switch at 3.2 * 3 + 0.2 = 9.8 s chatters: 9.8, 9.81, 9.83
    t = np.insert(t, burst_at + 1, [9.81, 9.83])
    d = np.insert(d, burst_at + 1, [1, -1]).astype(np.int8)
    glitch = int(np.searchsorted(t, 15.0))  # low from 13 s: up at 15.0, down at 15.02
    t = np.insert(t, glitch, [15.0, 15.02])
    d = np.insert(d, glitch, [1, -1]).astype(np.int8)
    scale = seg.half_period_scale(t, d)
    assert scale[0] == pytest.approx(0.2)  # the short half period, chatter notwithstanding
    ev = seg.merge_bursts(t, d, scale)
    assert ev.n_merged == 1  # the glitch is dropped, not merged
    expected = np.array([3.2 * c + s for c in range(8) for s in (0.0, 0.2)])
    expected[7] = 9.83 - (9.81 - 9.8)  # time already spent low inside the burst
    np.testing.assert_allclose(ev.times, expected, rtol=0, atol=1e-12)
    assert np.array_equal(ev.direction, np.tile(np.array([1, -1], dtype=np.int8), 8))
    cyc = seg.find_cycles(ev.times, ev.direction)
    assert cyc.count[0] == 7
    np.testing.assert_allclose(cyc.period, 3.2, atol=1e-12)
    np.testing.assert_allclose(np.delete(cyc.high, 3), 0.2, atol=1e-12)
    assert cyc.high[3] == pytest.approx(9.82 - 9.6)


def test_two_sequences_side_by_side_are_segmented_as_each_alone():
    rng = np.random.default_rng(3)
    parts = []
    for n, high, low in ((30, 0.5, 0.7), (11, 2.0, 0.1)):
        t = np.cumsum(np.tile([high, low], n) * (1 + 0.01 * rng.standard_normal(2 * n)))
        d = np.tile(np.array([-1, 1], dtype=np.int8), n)
        parts.append((t, d))
    t = np.concatenate([p[0] for p in parts])
    d = np.concatenate([p[1] for p in parts])
    group = np.repeat(np.arange(2), [p[0].size for p in parts])
    both = seg.find_cycles(t, d, group, 2)
    for i, (ti, di) in enumerate(parts):
        alone = seg.find_cycles(ti, di)
        assert both.count[i] == alone.count[0]
        assert np.array_equal(both.period[both.group == i], alone.period)
    scale = seg.half_period_scale(t, d, group, 2)
    assert scale[0] == pytest.approx(0.5, rel=0.05)
    assert scale[1] == pytest.approx(0.1, rel=0.05)


def test_settled_from_finds_the_end_of_a_geometric_transient_and_refuses_a_drift():
    k = np.arange(30)
    amps = np.full(30, 0.5)
    means = np.zeros(30)

    def first_within(x, tol=0.02):  # the rule on a monotone transient: |x - ref| / ref <= tol
        ref = np.median(x[15:])
        return int(np.flatnonzero(np.abs(x - ref) / ref > tol)[-1] + 1)

    # period 1 + 0.3 / 2^k: within 2 % from k = 4 on (0.3 / 16 = 0.019)
    periods = 1.0 + 0.3 * 0.5 ** k
    assert first_within(periods) == 4
    assert seg.settled_from(periods, amps, means, 0.02)[0] == 4
    # a slower amplitude transient 0.5 (1 - 0.5 * 0.8^k), against the median of the last half
    slow = 0.5 * (1 - 0.5 * 0.8 ** k)
    assert seg.settled_from(np.ones(30), slow, means, 0.02)[0] == first_within(slow) == 14
    # a mean still moving by 1 % of the amplitude is not settled at 2 % (held 4x tighter)
    drift_mean = 0.5 * 0.01 * np.where(k < 20, 1.0, 0.0)
    assert seg.settled_from(np.ones(30), amps, drift_mean, 0.02)[0] == 20
    # a period drifting by 0.5 % a cycle: 4.5 % across the last half, never settled
    assert seg.settled_from(1.0 + 0.005 * k, amps, means, 0.02)[0] == -1
    # rows are tested independently: a 2-D call is the 1-D calls stacked
    rows = np.stack([periods, np.ones(30), 1.0 + 0.005 * k])
    got = seg.settled_from(rows, np.stack([amps, slow, amps]), np.zeros((3, 30)), 0.02)
    assert got.tolist() == [4, 14, -1]


def _segmented_single_run(exp, tol=0.02, min_cycles=3):
    """The segmentation of one run's stored signals: switches, u's direction, y_true's extremes."""
    st = exp.switch_times
    hi, lo = interval_extremes(exp.y_true, exp.settings.dt, st)
    mid = 0.5 * (exp.relay.high + exp.relay.low)
    after = exp.u[np.minimum(np.searchsorted(exp.t, st, side="right"), exp.t.size - 1)]
    direction = np.where(after > mid, 1, -1).astype(np.int8)
    group = np.zeros(st.size, dtype=np.intp)
    cycles = seg.switch_cycles(st, direction, np.append(hi, np.nan), np.append(lo, np.nan),
                               group, 1)
    return seg.summarise_cycles(cycles, dt=exp.settings.dt, tol=tol, min_cycles=min_cycles)


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_batch_equals_the_segmentation_of_single_runs(noise):
    # the kernel's switch buffers (directions from the final relay state, no extremes after
    # the last switch) carry exactly what a single run's signals give; noise-free analog
    # runs take the lean (unrolled) loops, which must equal the general loop bit for bit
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
        ref = _segmented_single_run(exp)
        assert res.n_switches[i] == exp.switch_times.size
        assert res.cycles[i] == ref.cycles[0] >= 3
        for name in ("period", "half_period_high", "amplitude", "y_max", "y_min"):
            assert getattr(res, name)[i] == getattr(ref, name)[0], name


@pytest.mark.parametrize(("hysteresis", "period_rel"), [(0.0, 1e-6), (0.05, 1e-2)])
def test_noisy_and_chattering_runs_agree_with_the_measured_limit_cycle(hysteresis, period_rel):
    # noise of 5 % of the amplitude: an ideal relay chatters (thousands of switches, merged
    # into the same half periods as measure_limit_cycle merges from u); with hysteresis
    # single cycles scatter and the two settling tests (true extremes here, the noisy
    # output's fundamental there) may keep different cycles: agreement to the scatter
    plants = [FOPDT(1.0, 2.0, 1.0), SOPDT(1.0, 1.0, 0.5)]
    relay = Relay(hysteresis=hysteresis)
    kw = {"dt": 1e-3, "duration": 100.0, "noise_std": 0.02}
    res = simulate_limit_cycles(plants, relay, rng=5, **kw)
    seeds = np.random.SeedSequence(5).spawn(len(plants))
    for i, plant in enumerate(plants):
        exp = simulate_relay_experiment(plant, relay, rng=seeds[i], **kw)
        if hysteresis == 0.0:
            assert exp.switch_times.size > 20 * res.cycles[i]  # it chattered
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # chatter and noise notes
            lc = measure_limit_cycle(exp.to_recording())
        assert res.n_switches[i] == exp.switch_times.size
        assert res.period[i] == pytest.approx(lc.period, rel=period_rel)
        assert res.half_period_high[i] == pytest.approx(lc.half_period_high, rel=2 * period_rel)
        assert res.amplitude[i] == pytest.approx(lc.amplitude, rel=1e-2)
        assert res.cycles[i] >= 20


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
    assert res.cycles.tolist()[1:] == [0, 0]
    assert not res.found.any()
    assert not res.period.flags.writeable
    assert not res.cycles.flags.writeable
    frame = res.to_frame()
    assert list(frame.plant) == [p.spec for p in plants]
    assert res.plot().axes[0].get_xlabel() == "period T [s]"


@pytest.mark.parametrize(("duration", "settled"), [(8.0, 0), (10.0, 3), (12.0, 4)])
def test_a_record_still_converging_keeps_the_cycles_the_measurement_keeps(duration, settled):
    # a slow second lag under a biased relay: cycle periods 1.07, 1.48, 1.66, 1.72, 1.74, ...
    # s; the settling rule is measure_limit_cycle's, so both keep the same cycles, and both
    # refuse (NaN here) the record too short to hold three settled ones
    plant, relay = SOPDT(1.0, 1.0, 0.05, time_constant2=100.0), Relay(bias=0.5)
    res = simulate_limit_cycles([plant], relay, dt=0.01, duration=duration)
    exp = simulate_relay_experiment(plant, relay, dt=0.01, duration=duration)
    if not settled:
        assert np.isnan(res.period[0])
        assert res.cycles[0] < 3
        with pytest.raises(LimitCycleNotFoundError, match="has not settled"):
            measure_limit_cycle(exp.to_recording())
        return
    lc = measure_limit_cycle(exp.to_recording())
    assert res.cycles[0] == lc.cycles_used == settled
    assert res.period[0] == pytest.approx(lc.period, rel=1e-6)


def test_bad_arguments_are_refused_with_the_parameter_named():
    with pytest.raises(InvalidParameterError, match="settle_tolerance"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], settle_tolerance=0.0)
    with pytest.raises(InvalidParameterError, match="min_cycles"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], min_cycles=0)
    with pytest.raises(InvalidParameterError, match="max_switches"):
        simulate_limit_cycles([FOPDT(1, 1, 1)], max_switches=3)
    with pytest.raises(InvalidParameterError, match="duration"):
        simulate_limit_cycles([FOPDT(1, 1, 1)] * 2, duration=[1.0])
