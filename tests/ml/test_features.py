"""Closed-form features against the exact FOPDT limit cycle and the harmonic G(jw)."""

from __future__ import annotations

import math

import pytest

from relaytune.ml.features import FEATURE_NAMES, closed_form_estimates, experiment_features
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment


def test_exact_inversion_with_hysteresis_is_exact():
    k, t1, d, h, eps = 1.5, 4.0, 1.2, 2.0, 0.1
    # exact FOPDT cycle with hysteresis (identification-methods note, section 1.2)
    a = k * h - (k * h - eps) * math.exp(-d / t1)
    half = d + t1 * math.log((k * h + a) / (k * h - eps))
    est = closed_form_estimates(h, a, 2 * half, gain=k, hysteresis=eps)
    assert est["fopdt_exact_T1"] == pytest.approx(t1, rel=1e-12)
    assert est["fopdt_exact_D"] == pytest.approx(d, rel=1e-12)


def test_features_of_a_simulated_fopdt_cycle():
    plant = FOPDT(gain=1.0, time_constant=3.0, dead_time=1.0)
    relay = Relay(8.0)
    exp = simulate_relay_experiment(plant, relay, dt=0.01, duration=120.0)
    f = experiment_features(exp.to_recording(), gain=1.0)
    assert set(FEATURE_NAMES) <= set(f)
    # for an FOPDT the peak comes exactly D after the switch, and G(jw) gives the plant back
    assert f["peak_time_ratio"] * f["T"] == pytest.approx(1.0, abs=0.011)
    assert f["fopdt_harmonic_T1"] == pytest.approx(3.0, rel=2e-3)
    assert f["fopdt_harmonic_D"] == pytest.approx(1.0, rel=2e-3)
    assert f["fopdt_exact_T1"] == pytest.approx(3.0, rel=5e-3)
    assert abs(f["asymmetry"]) < 1e-3
