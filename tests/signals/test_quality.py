"""Data-quality checks: sampling regularity, resampling and clipping detection."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import DataWarning, InvalidDataError, InvalidParameterError
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import check_sampling, detect_clipping, resample_uniform


def test_uniform_sampling_report():
    t = 10.0 + 0.01 * np.arange(500)
    rep = check_sampling(t)
    assert rep.uniform
    assert rep.n == 500
    assert rep.dt == pytest.approx(0.01, rel=1e-12)
    assert rep.jitter < 1e-9
    assert rep.max_gap == pytest.approx(1.0)


def test_jitter_is_measured(rng):
    t = 0.01 * np.arange(300) + rng.uniform(-1e-3, 1e-3, 300)  # +-10 % of dt
    rep = check_sampling(t)
    assert not rep.uniform
    d = np.diff(t)
    assert rep.jitter == pytest.approx(np.max(np.abs(d - np.median(d))) / np.median(d))
    assert rep.dt_min == d.min()
    assert rep.dt_max == d.max()


@pytest.mark.parametrize(("t", "match"), [
    (np.r_[0.0:1.0:0.01][::-1], r"not sorted: it decreases at index 1"),
    (np.repeat(np.arange(30) * 0.1, [1] * 29 + [2]), r"duplicated time stamps: index 29 and index 30"),
    (np.arange(10) * 0.1, r"has 10 samples; at least 20"),
    (np.r_[np.arange(30) * 0.1, 10.0, 10.1], r"gap of 7.1 s \(71.0 x the median"),
    (np.r_[np.arange(30) * 0.1, np.nan], r"NaN or infinite"),
])
def test_bad_time_vectors(t, match):
    with pytest.raises(InvalidDataError, match=match):
        check_sampling(t)


def test_row_labels_in_messages():
    t = np.r_[np.arange(25) * 0.1, 2.0]
    labels = [f"row {i + 1} (line {i + 2})" for i in range(t.size)]
    with pytest.raises(InvalidDataError, match=r"decreases at row 26 \(line 27\)"):
        check_sampling(t, row_labels=labels)


def test_bad_options():
    with pytest.raises(InvalidParameterError, match="`max_gap` must be > 1"):
        check_sampling(np.arange(30.0), max_gap=0.5)


def test_resample_linear_signal_exactly():
    # A linear signal is reproduced exactly by linear interpolation: an independent reference.
    t = np.cumsum(np.r_[0.0, np.tile([0.009, 0.011], 50)])
    y = 3.0 * t - 1.0
    with pytest.warns(DataWarning, match="resampled 101 irregular samples"):
        tu, yu, none = resample_uniform(t, y, None, dt=0.01)
    assert none is None
    np.testing.assert_allclose(np.diff(tu), 0.01, rtol=1e-9)
    assert tu[0] == t[0]
    assert tu[-1] <= t[-1]
    np.testing.assert_allclose(yu, 3.0 * tu - 1.0, rtol=0, atol=1e-12)


def test_resample_refuses_gaps():
    t = np.r_[np.arange(30) * 0.1, 20.0]
    with pytest.raises(InvalidDataError, match="gap"):
        resample_uniform(t, np.zeros(t.size))


def test_smooth_and_quantised_signals_are_not_clipped():
    t = np.linspace(0, 20 * np.pi, 4000)
    assert detect_clipping(np.sin(t)).severity == "none"
    q = 2.0 / 200  # an 8-bit scope trace filling most of the screen
    assert not detect_clipping(np.round(np.sin(t) / q) * q).clipped


def test_a_periodic_log_sampled_in_step_with_its_period_is_not_clipped():
    # a relay decided at the samples locks the cycle to the sample grid: with 19 samples a period
    # the quantised peak value recurs once a cycle, and the record starts flat at the rest level
    k = np.arange(19 * 30)
    y = 25.0 + 28.0 * (1.0 - np.cos(2 * np.pi * k / 19))
    y = np.concatenate([np.full(6, 25.0), y])
    y = np.round(y / 0.3) * 0.3
    rep = detect_clipping(y, action="report")
    assert not rep.clipped
    assert rep.severity == "none"
    # the same log clipped at 80 % of its swing is found: the level is held for samples in a row
    c = np.minimum(y, 25.0 + 0.8 * 56.0)
    assert detect_clipping(c, action="report").high_clipped


@pytest.mark.parametrize("quantum", [0.0, 0.01])
def test_clipped_sine_is_refused(quantum):
    t = np.linspace(0, 20 * np.pi, 4000)
    y = np.sin(t)
    if quantum:
        y = np.round(y / quantum) * quantum
    y = np.clip(y, -2.0, 0.8)
    rep = detect_clipping(y, action="report")
    # the time a sine spends above 0.8: (pi - 2 asin 0.8) / (2 pi) of the period
    expected = (np.pi - 2 * np.arcsin(0.8)) / (2 * np.pi)
    assert rep.high_clipped
    assert not rep.low_clipped
    assert rep.fraction == pytest.approx(expected, abs=0.01)
    with pytest.raises(InvalidDataError, match=r"`y` is clipped: 2\d\.\d % of its samples sit"):
        detect_clipping(y)


def test_mild_clipping_warns():
    t = np.linspace(0, 20 * np.pi, 4000)
    y = np.clip(np.sin(t), -2, 0.995)  # (pi - 2 asin .995)/(2 pi) = 3.2 % of the samples
    with pytest.warns(DataWarning, match="mildly clipped"):
        rep = detect_clipping(y)
    assert rep.severity == "mild"


def test_constant_signal_refused():
    with pytest.raises(InvalidDataError, match="constant"):
        detect_clipping(np.full(100, 0.3))


def test_relay_output_clipped_by_the_instrument_is_found():
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=60, rng=3)
    noisy = exp.y + np.random.default_rng(5).normal(0, 0.02, exp.y.size)
    for y in (exp.y, noisy):
        rep = detect_clipping(np.clip(y, -5, 0.3), action="report")
        assert rep.high_clipped
        assert rep.severity == "severe"
        assert rep.fraction == pytest.approx(np.mean(y >= 0.3), abs=0.01)


def test_settling_plateau_is_not_clipping():
    # Dead-time dominant (T1/D = 0.1) with a coarse sensor: the output settles onto a flat
    # level between switches; it approaches it exponentially, which is not a cut-off.
    exp = simulate_relay_experiment(FOPDT(1.0, 0.1, 1.0), Relay(), dt=0.002, duration=30,
                                    quantization=0.01, rng=1)
    rep = detect_clipping(exp.y, action="report")
    assert rep.severity == "none"
