"""measure_limit_cycle against closed forms of the relay limit cycle (exact simulations).

References: docs/identification.md, sections 1.2-1.4
(FOPDT ideal/hysteresis/asymmetric relay, SOPDT double pole).
"""

from __future__ import annotations

import contextlib
import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from relaytune.exceptions import (
    InvalidDataError,
    InvalidParameterError,
    LimitCycleNotFoundError,
    RelayTuneError,
    RelayTuneWarning,
)
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import LimitCycle, Recording, measure_limit_cycle


def _fopdt_ideal(K, T1, D, h):
    """Exact FOPDT + ideal relay: a = K h (1 - e^{-D/T1}), P = 2 T1 ln(2 e^{D/T1} - 1)."""
    return K * h * (1 - math.exp(-D / T1)), 2 * T1 * math.log(2 * math.exp(D / T1) - 1)


def _fopdt_hyst(K, T1, D, h, eps):
    """Exact FOPDT + hysteresis relay: a = K h - (K h - eps) e^{-D/T1},
    P/2 = D + T1 ln((K h + a)/(K h - eps))."""
    a = K * h - (K * h - eps) * math.exp(-D / T1)
    return a, 2 * (D + T1 * math.log((K * h + a) / (K * h - eps)))


def _experiment(plant, relay, cycles=25, **kw):
    # 5000 samples per period unless a test says otherwise: these tests check the measurement's
    # precision, which for peaks read off samples needs fine sampling
    period = 2 * math.pi / plant.phase_crossover()
    kw.setdefault("dt", period / 5000)
    return simulate_relay_experiment(plant, relay, duration=(cycles + 5) * period, **kw)


@pytest.mark.parametrize(("K", "T1", "D", "h"), [(1.0, 1.0, 1.0, 1.0), (2.0, 10.0, 3.0, 0.5),
                                                  (1.0, 0.1, 1.0, 1.0), (0.5, 50.0, 1.0, 2.0)])
def test_fopdt_ideal_relay_matches_closed_form(K, T1, D, h):
    a, P = _fopdt_ideal(K, T1, D, h)
    lc = measure_limit_cycle(_experiment(FOPDT(K, T1, D), Relay(h)).to_recording())
    assert lc.period == pytest.approx(P, rel=1e-5)
    assert lc.half_period_high == pytest.approx(P / 2, rel=1e-4)
    assert lc.half_period_low == pytest.approx(P / 2, rel=1e-4)
    assert lc.amplitude == pytest.approx(a, rel=5e-5)
    assert lc.y_max == pytest.approx(a, rel=5e-5)
    assert lc.y_min == pytest.approx(-a, rel=5e-5)
    # FOPDT: the extremum follows the switch by exactly the dead time
    assert lc.time_to_peak == pytest.approx(D, rel=1e-3)
    assert lc.relay_amplitude == pytest.approx(h)
    assert lc.relay_bias == pytest.approx(0.0, abs=1e-12)
    assert lc.hysteresis == pytest.approx(0.0, abs=1e-4 * a)
    assert lc.noise_std < 1e-3 * a
    assert lc.cycles_used >= 20
    assert lc.y_mean == pytest.approx(0.0, abs=1e-4 * a)


def test_fopdt_harmonics_equal_plant_frequency_response():
    plant = FOPDT(1.0, 2.0, 1.0)
    lc = measure_limit_cycle(_experiment(plant, Relay(1.0)).to_recording())
    for hk in lc.harmonics:
        if hk.k % 2 == 0:  # a symmetric relay has no even harmonics
            assert math.isnan(hk.G.real)
            continue
        g = complex(plant.frequency_response(hk.omega))
        assert abs(hk.G - g) < 2e-3 * abs(g), hk.k
    # fundamental of a +-h square wave: 4h/pi
    assert abs(lc.harmonics[0].U) == pytest.approx(4 / math.pi, rel=1e-6)
    assert lc.amplitude_fourier == pytest.approx(abs(lc.harmonics[0].Y), rel=1e-12)


def test_fopdt_hysteresis_relay_matches_closed_form():
    K, T1, D, h, eps = 1.0, 1.0, 1.0, 1.0, 0.1
    a, P = _fopdt_hyst(K, T1, D, h, eps)
    exp = _experiment(FOPDT(K, T1, D), Relay(h, hysteresis=eps))
    lc = measure_limit_cycle(exp.to_recording())
    assert lc.period == pytest.approx(P, rel=1e-5)
    assert lc.amplitude == pytest.approx(a, rel=5e-5)
    assert lc.hysteresis == pytest.approx(eps, rel=1e-3)
    # a reverse-acting loop (u goes high while y rises) is the same cycle
    rev = measure_limit_cycle(exp.t, exp.y, -exp.u)
    assert rev.period == pytest.approx(P, rel=1e-5)
    assert rev.hysteresis == pytest.approx(eps, rel=1e-3)
    # any symmetric relay: a = K h tanh(P / (4 T1))
    assert lc.amplitude == pytest.approx(K * h * math.tanh(lc.period / (4 * T1)), rel=2e-4)


def test_sopdt_matches_closed_form():
    # notes 1.4: p = Ph/T1, q = e^-p, c = p q/(1+q), a/(K h) = 2 e^-c/(1+q) - 1
    K, T1, D, h = 1.0, 1.0, 1.0, 1.0
    lc = measure_limit_cycle(_experiment(SOPDT(K, T1, D), Relay(h), cycles=40).to_recording())
    p = lc.period / 2 / T1
    q = math.exp(-p)
    c = p * q / (1 + q)
    assert lc.amplitude == pytest.approx(K * h * (2 * math.exp(-c) / (1 + q) - 1), rel=5e-4)
    # the reference's Table 2 (K = h = D = 1, T1/D = 1): P = 4.7756, Ap = 0.4985
    assert lc.period == pytest.approx(4.7756, abs=1e-3)
    assert lc.amplitude == pytest.approx(0.4985, abs=1e-3)


def test_biased_relay_asymmetric_half_periods_and_gain():
    K, T1, D = 2.0, 2.0, 1.0
    relay = Relay.asymmetric(high=1.3, low=-0.7)
    lc = measure_limit_cycle(_experiment(FOPDT(K, T1, D), relay, cycles=30).to_recording())
    assert lc.u_high == pytest.approx(1.3)
    assert lc.u_low == pytest.approx(-0.7)
    assert lc.relay_amplitude == pytest.approx(1.0)
    assert lc.relay_bias == pytest.approx(0.3)
    # exact asymmetric FOPDT (notes 1.3), eps = 0
    th = D / T1
    ymax = K * 1.3 * (1 - math.exp(-th))
    ymin = -K * 0.7 * (1 - math.exp(-th))
    t_off = D + T1 * math.log((ymax + K * 0.7) / (K * 0.7))
    t_on = D + T1 * math.log((K * 1.3 - ymin) / (K * 1.3))
    assert lc.half_period_low == pytest.approx(t_off, rel=1e-4)
    assert lc.half_period_high == pytest.approx(t_on, rel=1e-4)
    assert lc.y_max == pytest.approx(ymax, rel=5e-4)
    assert lc.y_min == pytest.approx(ymin, rel=5e-4)
    # k = 0 harmonic: K = mean(y) / mean(u) over whole periods (Shen, Wu & Yu 1996)
    assert lc.y_mean / lc.u_mean == pytest.approx(K, rel=1e-3)


def test_digital_relay_and_arrays_without_setpoint():
    # a relay that decides at samples only: the cycle is the exact one to within a sample
    K, T1, D, h = 1.0, 2.0, 1.0, 1.0
    a, P = _fopdt_ideal(K, T1, D, h)
    dt = P / 400
    exp = _experiment(FOPDT(K, T1, D), Relay(h, switching="sample"), dt=dt)
    lc = measure_limit_cycle(exp.t, exp.y, exp.u)
    assert lc.period == pytest.approx(P, abs=2 * dt)
    assert lc.amplitude == pytest.approx(a, rel=5e-3)
    assert lc.hysteresis == pytest.approx(0.0, abs=5e-3 * a)


def test_arrays_without_u_use_y_only():
    K, T1, D, h = 1.0, 1.0, 1.0, 1.0
    a, P = _fopdt_ideal(K, T1, D, h)
    exp = _experiment(FOPDT(K, T1, D), Relay(h))
    lc = measure_limit_cycle(exp.t, exp.y)
    assert lc.period == pytest.approx(P, rel=1e-5)
    assert lc.amplitude == pytest.approx(a, rel=2e-4)
    assert math.isnan(lc.relay_amplitude)
    assert any("no `u`" in w for w in lc.warnings)
    # with the relay height the harmonics are available again
    lc_h = measure_limit_cycle(exp.t, exp.y, relay_height=h)
    g = complex(FOPDT(K, T1, D).frequency_response(lc_h.omega))
    assert abs(lc_h.harmonics[0].G - g) < 2e-3 * abs(g)


def _true_cycle_amplitude(exp, lc):
    """Median over the used cycles of (max - min)/2 of the noise-free output."""
    st = lc.cycle_starts
    m = (exp.t >= st[0]) & (exp.t < st[-1])
    cyc = np.searchsorted(st, exp.t[m], side="right") - 1
    yt = exp.y_true[m]
    return float(np.median([np.ptp(yt[cyc == i]) / 2 for i in range(st.size - 1)]))


def _noisy(plant, relay_of_sigma, noise=0.05, seed=0, cycles=25):
    """An experiment with white noise of `noise` x the clean ideal-relay amplitude."""
    period = 2 * math.pi / plant.phase_crossover()
    dt = period / 1000
    clean = simulate_relay_experiment(plant, Relay(1.0), duration=8 * period, dt=dt)
    tail = clean.y[clean.t > 4 * period]
    sigma = noise * np.ptp(tail) / 2
    exp = simulate_relay_experiment(plant, relay_of_sigma(sigma), duration=(cycles + 5) * period,
                                    dt=dt, noise_std=sigma, rng=seed)
    return exp, sigma


@pytest.mark.parametrize(("plant", "seed"), [(FOPDT(1.0, 1.0, 1.0), 11), (FOPDT(1.0, 10.0, 1.0), 12),
                                             (FOPDT(1.0, 0.1, 1.0), 13), (SOPDT(1.0, 2.0, 1.0), 14)])
def test_noise_5_percent_hysteresis_relay(plant, seed):
    exp, sigma = _noisy(plant, lambda s: Relay(1.0, hysteresis=3 * s), seed=seed)
    lc = measure_limit_cycle(exp.to_recording())
    # the period of what actually happened: the simulator's exact switching instants
    sw = exp.switch_times
    first = sw[np.argmin(np.abs(sw - lc.cycle_starts[0]))]
    last = sw[np.argmin(np.abs(sw - lc.cycle_starts[-1]))]
    assert lc.period == pytest.approx((last - first) / lc.cycles_used, rel=5e-4)
    assert lc.amplitude == pytest.approx(_true_cycle_amplitude(exp, lc), rel=0.01)
    # the raw max-min of the noisy samples is biased far beyond that
    m = (exp.t >= lc.cycle_starts[0]) & (exp.t < lc.cycle_starts[-1])
    assert np.ptp(exp.y[m]) / 2 > lc.amplitude + 2 * sigma
    # the noise itself (not the residual about the fold, which adds the cycle-to-cycle jitter)
    assert lc.noise_std == pytest.approx(sigma, rel=0.03)
    assert lc.cycles_used >= 20
    # noise lowers the effective switching level below the nominal 3 sigma (first passage);
    # the estimate follows the noise-free output at the simulator's switching instants
    sw = sw[sw > lc.cycle_starts[0]]
    y_sw = np.interp(sw, exp.t, exp.y_true)
    went_low = np.interp(sw + 1e-9, exp.t, exp.u) < np.interp(sw - 1e-9, exp.t, exp.u)
    eps_true = (y_sw[went_low].mean() - y_sw[~went_low].mean()) / 2
    assert eps_true < 3 * sigma
    assert lc.hysteresis == pytest.approx(eps_true, abs=0.15 * 3 * sigma)


def test_noise_harmonic_estimate_is_unbiased():
    plant = FOPDT(1.0, 2.0, 1.0)
    exp, _ = _noisy(plant, lambda s: Relay(1.0, hysteresis=3 * s), seed=5)
    lc = measure_limit_cycle(exp.to_recording())
    g = complex(plant.frequency_response(lc.omega))
    assert abs(lc.harmonics[0].G - g) < 0.01 * abs(g)


def test_an_ideal_relay_started_on_its_threshold_is_not_chatter():
    # (1 + 5s)^-3-like lags from rest at y = 0 = the threshold: the first switches come fast while
    # the oscillation builds up, noise-free; they lie before the settled cycles and are no chatter
    from relaytune.plants import TransferFunctionPlant

    plant = TransferFunctionPlant([1.0], [25.0, 32.0, 8.0, 1.0], 0.0)
    pu = 2 * np.pi / plant.phase_crossover()
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=pu / 500)
    gaps = np.diff(exp.switch_times)
    assert gaps[0] < 0.05 * np.median(gaps)  # the start-up does switch in quick succession
    lc = measure_limit_cycle(exp.to_recording())
    assert not any("chattering" in w for w in lc.warnings)
    # and the cycle measured is the biased relay's, near the ultimate period
    assert lc.period == pytest.approx(pu, rel=0.1)


def test_chattering_ideal_relay_under_noise():
    plant = FOPDT(1.0, 1.0, 1.0)
    exp, _ = _noisy(plant, lambda s: Relay(1.0), seed=21)
    n_raw = int(np.count_nonzero(np.diff(exp.u)))
    lc = measure_limit_cycle(exp.to_recording())
    a, P = _fopdt_ideal(1.0, 1.0, 1.0, 1.0)
    assert n_raw > 3 * lc.switch_times.size  # the relay did chatter
    assert any("chattering" in w for w in lc.warnings)
    # one event per genuine switch: the cycle count is duration / P
    assert lc.cycles_total == pytest.approx((exp.t[-1] - lc.switch_times[0]) / P, abs=2)
    assert lc.period == pytest.approx(P, rel=5e-3)
    assert lc.amplitude == pytest.approx(_true_cycle_amplitude(exp, lc), rel=0.01)
    assert lc.hysteresis < 0.1 * a


def test_y_only_under_noise():
    plant = FOPDT(1.0, 1.0, 1.0)
    exp, sigma = _noisy(plant, lambda s: Relay(1.0, hysteresis=3 * s), seed=31)
    lc = measure_limit_cycle(exp.t, exp.y, hysteresis=3 * sigma)
    ref = measure_limit_cycle(exp.to_recording())
    sw = exp.switch_times
    assert lc.period == pytest.approx((sw[-1] - sw[-41]) / 20, rel=5e-3)
    assert lc.amplitude == pytest.approx(_true_cycle_amplitude(exp, ref), rel=0.01)
    # the known hysteresis lets the relay be emulated: its peak follows a dead time later
    assert lc.time_to_peak == pytest.approx(1.0, rel=0.01)


def test_transient_cycles_are_dropped():
    # a biased relay on a slow double lag: period and mean take several cycles to settle
    K, T1, D = 1.0, 10.0, 1.0
    relay = Relay.asymmetric(high=1.0, low=-0.6)
    plant = SOPDT(K, T1, D)
    exp = simulate_relay_experiment(plant, relay, duration=500.0, dt=0.01)
    lc = measure_limit_cycle(exp.to_recording())
    assert lc.cycles_used < lc.cycles_total - 1
    assert lc.settled_at > 2 * T1
    periods = lc.cycle_periods
    assert abs(periods[0] / periods[-1] - 1) > 0.02  # the dropped cycles were unsettled
    assert lc.y_mean / lc.u_mean == pytest.approx(K, rel=0.01)
    # without dropping, the early cycles bias the static gain
    early = exp.t < lc.settled_at
    assert abs(np.mean(exp.y[early]) / np.mean(exp.u[early]) - K) > 0.05


def test_not_settled_raises():
    t = np.linspace(0.0, 60.0, 6001)
    growing = np.exp(t / 15.0) * np.sin(2 * np.pi * t / 3.0)
    with pytest.raises(LimitCycleNotFoundError, match="not settled"):
        measure_limit_cycle(t, growing)


def test_invariances_scale_offset_time_shift_and_mirror():
    exp = _experiment(FOPDT(1.0, 2.0, 1.0), Relay.asymmetric(high=1.2, low=-0.8), cycles=15)
    t, y, u = exp.t, exp.y, exp.u
    base = measure_limit_cycle(t, y, u)
    scaled = measure_limit_cycle(t + 100.0, 3.0 * y + 5.0, 2.0 * u - 1.0)
    assert scaled.period == pytest.approx(base.period, rel=1e-9)
    assert scaled.amplitude == pytest.approx(3.0 * base.amplitude, rel=1e-6)
    assert scaled.y_mean == pytest.approx(3.0 * base.y_mean + 5.0, rel=1e-6)
    assert scaled.relay_amplitude == pytest.approx(2.0 * base.relay_amplitude, rel=1e-9)
    g_scaled, g_base = scaled.harmonics[0].G, base.harmonics[0].G
    assert g_scaled == pytest.approx(1.5 * g_base, rel=1e-6)
    # flipping the signs mirrors the cycle: high and low halves swap (the cycles now start
    # half a period later, hence not to machine precision)
    mirror = measure_limit_cycle(t, -y, -u)
    assert mirror.half_period_high == pytest.approx(base.half_period_low, rel=1e-4)
    assert mirror.half_period_low == pytest.approx(base.half_period_high, rel=1e-4)
    assert mirror.y_max == pytest.approx(-base.y_min, rel=1e-4)


def test_to_dict_is_json_ready():
    lc = measure_limit_cycle(_experiment(FOPDT(1.0, 1.0, 1.0), Relay(1.0)).to_recording())
    d = json.loads(json.dumps(lc.to_dict(), allow_nan=False))
    for key in ("amplitude", "period", "cycles", "half_period_high", "half_period_low",
                "noise_std", "hysteresis", "relay_amplitude", "relay_bias"):
        assert key in d
    assert d["cycles"] == lc.cycles_used
    assert len(d["harmonics"]) == 7
    assert isinstance(lc, LimitCycle)


def test_plot_returns_figure():
    lc = measure_limit_cycle(_experiment(FOPDT(1.0, 1.0, 1.0), Relay(1.0), cycles=8).to_recording())
    fig = lc.plot()
    assert len(fig.axes) >= 3


def test_constant_signal_raises():
    t = np.linspace(0, 10, 500)
    with pytest.raises(LimitCycleNotFoundError, match="No sustained oscillation"):
        measure_limit_cycle(t, np.ones_like(t))
    with pytest.raises(LimitCycleNotFoundError, match="`u` is constant"):
        measure_limit_cycle(t, np.sin(t), np.ones_like(t))
    # the relay switches but the output does not move
    with pytest.raises(LimitCycleNotFoundError, match="measurable oscillation"):
        measure_limit_cycle(t, np.ones_like(t), np.sign(np.sin(3 * t)))


def test_step_signal_raises():
    t = np.linspace(0, 10, 500)
    with pytest.raises(LimitCycleNotFoundError, match="No sustained oscillation"):
        measure_limit_cycle(t, np.where(t > 5, 1.0, 0.0), np.where(t > 5, -1.0, 1.0))


def test_too_short_record_raises():
    exp = simulate_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(1.0), duration=8.0)
    with pytest.raises(LimitCycleNotFoundError, match="Record longer"):
        measure_limit_cycle(exp.to_recording())
    with pytest.raises(LimitCycleNotFoundError, match="too short"):
        measure_limit_cycle(exp.t[:10], exp.y[:10])


def test_bad_arguments():
    t = np.linspace(0, 10, 100)
    with pytest.raises(InvalidParameterError, match="`y` is required"):
        measure_limit_cycle(t)
    with pytest.raises(InvalidDataError, match="`y` must have 100 samples"):
        measure_limit_cycle(t, np.zeros(5))
    with pytest.raises(InvalidParameterError, match="`settle_tolerance` must be > 0"):
        measure_limit_cycle(t, np.sin(t), settle_tolerance=0)
    with pytest.raises(InvalidParameterError, match="`min_cycles` must be >= 1"):
        measure_limit_cycle(t, np.sin(t), min_cycles=0)
    rec = Recording(t=t, y=np.sin(t))
    with pytest.raises(InvalidParameterError, match="either a Recording"):
        measure_limit_cycle(rec, np.sin(t))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    y=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=0, max_size=300),
    with_u=st.booleans(),
)
def test_garbage_never_crashes(y, with_u):
    t = np.arange(len(y), dtype=float)
    u = np.sign(np.asarray(y)) if with_u else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RelayTuneWarning)  # warnings are allowed, crashes not
        with contextlib.suppress(RelayTuneError):
            measure_limit_cycle(t, y, u)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    period=st.floats(0.5, 20.0), amplitude=st.floats(1e-3, 1e3), offset=st.floats(-1e3, 1e3),
    noise=st.floats(0.0, 0.5), n=st.integers(50, 4000), seed=st.integers(0, 2**16),
    with_u=st.booleans(),
)
def test_random_signals_measure_or_raise_relaytune_errors(period, amplitude, offset, noise, n,
                                                           seed, with_u):
    gen = np.random.default_rng(seed)
    t = np.sort(gen.uniform(0.0, 100.0, n))
    t = t[np.concatenate([[True], np.diff(t) > 0])]
    clean = amplitude * np.sin(2 * np.pi * t / period)
    y = offset + clean + noise * amplitude * gen.standard_normal(t.size)
    u = np.where(np.sin(2 * np.pi * (t - period / 8) / period) < 0, 1.0, -1.0) if with_u else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RelayTuneWarning)
        try:
            lc = measure_limit_cycle(t, y, u)
        except RelayTuneError:
            return
    assert lc.period > 0
    assert math.isfinite(lc.amplitude)
    assert lc.cycles_used >= 3


def test_the_peak_of_a_plateau_is_not_overshot():
    """FOPDT T1/D = 0.2: y creeps up to its plateau and turns a dead time after the switch. A
    quadratic through that approach read the peak 0.4 % above the true one (the exact relation
    then gave T1 8 % low)."""
    from relaytune.identification import exact_fopdt
    from relaytune.identification.forward import predict_limit_cycle

    plant = FOPDT(1.0, 0.2, 1.0)
    exact = predict_limit_cycle(plant)
    exp = simulate_relay_experiment(plant, Relay(1.0), dt=exact.period / 487,
                                    duration=20 * exact.period + 5.0)
    lc = measure_limit_cycle(exp.to_recording())
    assert abs(lc.y_max - exact.amplitude) < 5e-4  # the true peak (the cycle is symmetric)
    assert lc.amplitude == pytest.approx(exact.amplitude, rel=1e-3)
    assert exact_fopdt(1.0, lc.amplitude, lc.period).time_constant == pytest.approx(0.2, rel=0.05)
