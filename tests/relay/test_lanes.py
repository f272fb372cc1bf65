"""The lane pool of the batch kernel equals single runs bit for bit, edge cases included."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from relaytune._engine import lanes, runs
from relaytune._engine import layout as slots
from relaytune._engine._lean import LANES, lanes4
from relaytune._engine.layout import DIVERGED
from relaytune.plants import FOPDT, IPDT, UnstableFOPDT
from relaytune.relay import Relay, simulate_limit_cycles
from relaytune.relay.batch import kernel_inputs, prepare_jobs

DT = 1e-3


def _jobs(plants, relays, duration, setpoint=0.0):
    return prepare_jobs(plants, relays, dt=DT, duration=duration, noise_std=0.0,
                        noise_correlation_time=0.0, quantization=0.0, setpoint=setpoint,
                        rng=None, max_switches=4096)


def _pooled_and_single(jobs, max_sw=4096):
    mats, ipar, fpar, noise = kernel_inputs(jobs)
    N = len(jobs)
    sw, hi, lo = (np.full((N, max_sw), -7.0) for _ in range(3))
    ist = runs.run_batch(mats, ipar, fpar, noise=noise, sig=None, sw=(sw, hi, lo))
    st, ns, high = ist[:, slots.STATUS], ist[:, slots.N_SW], ist[:, slots.HIGH] != 0
    singles = []
    e = np.zeros(0)
    for j in range(N):
        s1, h1, l1 = (np.full(max_sw, -7.0) for _ in range(3))
        # a single run storing no signals: the kernel variant a limit-cycle sweep runs alone
        run = runs.Run(tuple(a[j] for a in mats), ipar[j], fpar[j], general=False,
                       max_switches=max_sw, sw=(s1, h1, l1))
        run.advance(int(ipar[j, slots.N_STEPS]), noise=e, sig=None)
        singles.append(((run.status, run.n_switches, run.high), s1, h1, l1))
    return (sw, hi, lo, st, ns, high), singles, ipar[:, slots.M]


def _assert_same(pooled, singles):
    sw, hi, lo, st, ns, high = pooled
    for j, ((status, n_sw, hi_end), s1, h1, l1) in enumerate(singles):
        assert (st[j], ns[j], high[j]) == (status, n_sw, hi_end), j
        # every stored switch instant and per-switch extreme, to the last bit
        assert np.array_equal(sw[j], s1), j
        assert np.array_equal(hi[j], h1, equal_nan=True), j
        assert np.array_equal(lo[j], l1, equal_nan=True), j


def test_pooled_lanes_equal_single_runs_on_mixed_plants_and_relays():
    rng = np.random.default_rng(11)
    plants = [FOPDT(rng.uniform(0.5, 2.0), rng.uniform(0.05, 5.0), rng.uniform(0.0, 1.0))
              for _ in range(9)]
    relays = [Relay(amplitude=rng.uniform(0.5, 2.0), hysteresis=rng.uniform(0.0, 0.1),
                    bias=rng.uniform(-0.3, 0.3)) for _ in range(9)]
    # dead times under one, two and three samples (the pool needs two), none at all,
    # an integrator (phi = 1), an unstable plant that oscillates and one that diverges,
    # a relay clipped by output limits, and positive feedback that never switches back
    plants += [FOPDT(1.0, 0.5, 0.4 * DT), FOPDT(1.0, 0.5, 1.5 * DT), FOPDT(1.0, 0.5, 2.3 * DT),
               FOPDT(2.0, 0.3, 0.0), IPDT(0.5, 0.3), UnstableFOPDT(1.0, 5.0, 1.0),
               UnstableFOPDT(1.0, 1.0, 1.0), FOPDT(1.0, 1.0, 0.5), FOPDT(-1.0, 1.0, 0.5),
               FOPDT(1.0, 0.2, 0.35)]
    relays += [Relay(), Relay(hysteresis=0.02), Relay(bias=0.1), Relay(), Relay(hysteresis=0.05),
               Relay(), Relay(), Relay(amplitude=2.0, output_limits=(-1.0, 1.5)), Relay(),
               Relay(amplitude=1.0, hysteresis=0.01)]
    assert len(plants) % LANES != 0  # a last, partly filled group
    pooled, singles, m = _pooled_and_single(_jobs(plants, relays, duration=40.0))
    assert {0, 1, 2} <= set(m.tolist())
    assert pooled[3][15] == DIVERGED  # the unstable plant with D/T1 = 1 > ln 2
    _assert_same(pooled, singles)
    sw_counts = pooled[4]
    assert sw_counts[17] == 0  # positive feedback: no switch after the first
    assert (sw_counts[:9] > 10).all()


def test_pooled_lanes_with_a_setpoint_and_records_shorter_than_the_dead_time():
    plants = [FOPDT(1.0, 1.0, 0.8), FOPDT(1.0, 2.0, 0.3), FOPDT(1.0, 0.1, 0.9)]
    pooled, singles, _ = _pooled_and_single(_jobs(plants, Relay(hysteresis=0.01), duration=0.5,
                                                  setpoint=0.25))
    _assert_same(pooled, singles)
    pooled, singles, _ = _pooled_and_single(_jobs(plants, Relay(), duration=12.0, setpoint=-0.4))
    _assert_same(pooled, singles)


def test_diverging_lane_is_reported_like_a_single_run():
    res = simulate_limit_cycles([FOPDT(1.0, 1.0, 0.5), UnstableFOPDT(1.0, 1.0, 1.0)] * 3, Relay(),
                                dt=DT, duration=60.0)
    assert list(res.diverged) == [False, True] * 3
    assert np.isnan(res.period[1::2]).all()
    assert np.isfinite(res.period[0::2]).all()


@njit
def _lanes4(n_iter, b, phi, c, y0, sth, sgn, x, yt, hi, lo, stop):
    # the engine's inner kernels have no Python wrapper: call them from a jitted function
    return lanes4(n_iter, b, phi, c, y0, sth, sgn, x, yt, hi, lo, stop)


@njit
def _record_change(j, idx, ist, chg):
    lanes.record_change(j, idx, ist, chg)


def _lanes_reference(n_iter, b, phi, c, y0, thr, sgn, x, yt, hi, lo):
    """Plain per-step loop of what `lanes4` computes (every sample in the extremes)."""
    x, yt, hi, lo = x.copy(), yt.copy(), hi.copy(), lo.copy()
    stop = np.zeros(len(b), dtype=np.int64)
    i = 0
    while i < n_iter:
        hi = np.maximum(hi, yt)
        lo = np.minimum(lo, yt)
        xn = b + phi * x
        yn = y0 + c * xn
        cross = sgn * ((0.0 + yn) - thr) > 0.0
        large = ~(np.abs(yn) < 1e12)
        if (cross | large).any():
            stop = np.where(cross, 1, np.where(large, 2, 0))
            break
        x, yt = xn, yn
        i += 1
    return i, x, yt, hi, lo, stop


@pytest.mark.parametrize("seed", range(6))
def test_generated_lanes_equal_a_plain_loop(seed):
    # the lanes take the extremes from a run's end samples (monotone for phi >= 0) and test
    # sgn y > sgn thr: both must give the plain loop's numbers exactly
    rng = np.random.default_rng(seed)
    b = rng.uniform(-1e-3, 1e-3, LANES)
    phi = rng.uniform(0.9, 1.0, LANES)
    phi[0] = 1.0 if seed % 2 else 0.0
    c = rng.choice([-1.0, 1.0], LANES) * rng.uniform(0.5, 2.0, LANES)
    y0 = rng.uniform(-0.5, 0.5, LANES)
    x = rng.uniform(-1.0, 1.0, LANES)
    yt = y0 + c * x
    sgn = rng.choice([-1.0, 1.0], LANES)
    thr = np.where(rng.random(LANES) < 0.5, sgn * np.inf, y0 + sgn * rng.uniform(0.05, 2.0, LANES))
    thr = np.where(sgn * yt > sgn * thr, yt, thr)  # no lane starts beyond its threshold
    hi = rng.uniform(-3, 3, LANES)
    lo = hi - rng.uniform(0, 3, LANES)
    n_iter = int(rng.integers(1, 5000))
    ref = _lanes_reference(n_iter, b, phi, c, y0, thr, sgn, x, yt, hi, lo)
    lx, lyt, lhi, llo = x.copy(), yt.copy(), hi.copy(), lo.copy()
    stop = np.zeros(LANES, dtype=np.int64)
    done = _lanes4(n_iter, b, phi, c, y0, sgn * thr, sgn, lx, lyt, lhi, llo, stop)
    assert done == ref[0]
    for got, want in zip((lx, lyt, lhi, llo, stop), ref[1:], strict=True):
        assert np.array_equal(got, want)


def test_line_change_memory_overflow_sends_the_lane_alone():
    ist = np.zeros((1, slots.N_IST), dtype=np.int64)
    ist[0, slots.CH_LAST] = -1
    chg = np.zeros((1, lanes.CHG), dtype=np.int64)
    for idx in range(lanes.CHG):
        _record_change(0, 10 + idx, ist, chg)
        _record_change(0, 10 + idx, ist, chg)  # a repeat is recorded once
    assert ist[0, slots.CH_LEN] == lanes.CHG
    assert ist[0, slots.ALONE] == 0
    assert chg[0].tolist() == list(range(10, 10 + lanes.CHG))
    _record_change(0, 99, ist, chg)
    assert ist[0, slots.ALONE] == 1
