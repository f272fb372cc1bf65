"""Exact limit-cycle relations: closed forms vs. the state-space forward model vs. the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.exceptions import IdentificationError
from relaytune.identification import (
    exact_fopdt,
    exact_fopdt_asymmetric,
    exact_fopdt_unknown_gain,
    exact_ifopdt,
    exact_ipdt,
    exact_sopdt,
    exact_ufopdt,
    predict_limit_cycle,
)
from relaytune.identification.invert import invert_limit_cycle
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, UnstableFOPDT
from relaytune.relay import Relay, simulate_relay_experiment


@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0, 50.0])
def test_forward_model_matches_fopdt_closed_forms(ratio):
    t1, d = ratio, 1.0
    lc = predict_limit_cycle(FOPDT(1.0, t1, d))
    assert lc.period == pytest.approx(2 * t1 * math.log(2 * math.exp(d / t1) - 1), rel=1e-10)
    assert lc.amplitude == pytest.approx(1 - math.exp(-d / t1), rel=1e-8)
    assert lc.time_to_peak == pytest.approx(d, rel=1e-6)


@pytest.mark.parametrize(("ratio", "period", "amp"), [(2.0, 6.6139, 0.2871), (50.0, 33.8220, 0.0142),
                                                     (0.5, 3.5709, 0.7642)])
def test_forward_model_matches_independent_sopdt_values(ratio, period, amp):
    # identification-methods.md Table 2 (K = h = D = 1), computed by an event-driven simulation
    lc = predict_limit_cycle(SOPDT(1.0, ratio, 1.0))
    assert round(lc.period, 4) == period
    assert round(lc.amplitude, 4) == amp


@pytest.mark.parametrize(("plant", "period", "amp"), [
    (IFOPDT(1.0, 2.0, 1.0), 9.9979, 1.2710), (IFOPDT(1.0, 0.1, 1.0), 4.4000, 1.0307),
    (UnstableFOPDT(1.0, 5.0, 1.0), 4.5026, 0.2214), (UnstableFOPDT(1.0, 50.0, 1.0), 4.0408, 0.0202)])
def test_forward_model_matches_integrating_and_unstable_values(plant, period, amp):
    # identification-methods.md Table 5
    lc = predict_limit_cycle(plant)
    assert round(lc.period, 4) == period
    assert round(lc.amplitude, 4) == amp


@pytest.mark.parametrize("relay", [Relay(), Relay(hysteresis=0.1), Relay.asymmetric(1.0, -0.5, hysteresis=0.05)])
@pytest.mark.parametrize("plant", [FOPDT(1.0, 3.0, 1.0), SOPDT(2.0, 1.5, 0.7, time_constant2=0.4)])
def test_forward_model_matches_the_time_domain_simulator(plant, relay):
    lc = predict_limit_cycle(plant, relay)
    exp = simulate_relay_experiment(plant, relay, dt=lc.period / 1500, duration=18 * lc.period)
    tail = exp.t > 10 * lc.period
    sw = exp.switch_times[exp.switch_times > 10 * lc.period]
    assert np.diff(sw[::2]).mean() == pytest.approx(lc.period, rel=1e-6)
    # a sampled peak can only fall short of the true one (FOPDT peaks are kinks: ~slope*dt)
    assert 0 <= lc.y_max - exp.y_true[tail].max() < 1e-3 * lc.amplitude
    assert 0 <= exp.y_true[tail].min() - lc.y_min < 1e-3 * lc.amplitude


@pytest.mark.parametrize("ratio", [0.1, 0.5, 2.0, 20.0, 50.0])
@pytest.mark.parametrize("eps", [0.0, 0.05])
def test_exact_fopdt_inverts_the_forward_model(ratio, eps):
    plant = FOPDT(1.7, ratio, 1.0)
    lc = predict_limit_cycle(plant, Relay(amplitude=2.0, hysteresis=eps))
    t1, d = exact_fopdt(2.0, lc.amplitude, lc.period, 1.7, hysteresis=eps)
    assert t1 == pytest.approx(ratio, rel=1e-6)
    assert d == pytest.approx(1.0, rel=1e-6)


def test_exact_fopdt_unknown_gain_uses_the_time_to_peak():
    lc = predict_limit_cycle(FOPDT(2.5, 4.0, 1.0))
    k, t1, d = exact_fopdt_unknown_gain(1.0, lc.amplitude, lc.period, lc.time_to_peak)
    assert (k, t1, d) == pytest.approx((2.5, 4.0, 1.0), rel=1e-5)


@pytest.mark.parametrize("ratio", [0.1, 1.0, 5.0])
def test_exact_fopdt_asymmetric(ratio):
    relay = Relay.asymmetric(1.0, -0.5, hysteresis=0.05)
    lc = predict_limit_cycle(FOPDT(1.0, ratio, 1.0), relay)
    t1, d = exact_fopdt_asymmetric(1.0, 0.5, lc.y_max, lc.half_period_low, 1.0, hysteresis=0.05)
    assert t1 == pytest.approx(ratio, rel=1e-6)
    assert d == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("ratio", [0.1, 0.5, 2.0, 50.0])
def test_exact_sopdt_inverts_the_forward_model(ratio):
    lc = predict_limit_cycle(SOPDT(1.0, ratio, 1.0))
    t1, d = exact_sopdt(1.0, lc.amplitude, lc.period)
    # T1/D = 0.1 is ill-conditioned (a/(K h) = 0.9998): a looser but still tight bound
    tol = 1e-4 if ratio < 0.2 else 1e-7
    assert t1 == pytest.approx(ratio, rel=tol)
    assert d == pytest.approx(1.0, rel=tol)


@pytest.mark.parametrize("eps", [0.0, 0.1])
def test_exact_ipdt(eps):
    lc = predict_limit_cycle(IPDT(0.5, 1.0), Relay(hysteresis=eps))
    k, d = exact_ipdt(1.0, lc.amplitude, lc.period, hysteresis=eps)
    assert k == pytest.approx(0.5, rel=1e-7)
    assert d == pytest.approx(1.0, rel=1e-7)


@pytest.mark.parametrize("ratio", [0.1, 1.0, 10.0])
def test_exact_ifopdt(ratio):
    lc = predict_limit_cycle(IFOPDT(1.0, ratio, 1.0))
    t1, d = exact_ifopdt(1.0, lc.amplitude, lc.period)
    assert t1 == pytest.approx(ratio, rel=1e-7)
    assert d == pytest.approx(1.0, rel=1e-7)


@pytest.mark.parametrize("ratio", [2.0, 10.0, 50.0])
def test_exact_ufopdt(ratio):
    lc = predict_limit_cycle(UnstableFOPDT(1.0, ratio, 1.0))
    t1, d = exact_ufopdt(1.0, lc.amplitude, lc.period)
    assert t1 == pytest.approx(ratio, rel=1e-6)
    assert d == pytest.approx(1.0, rel=1e-6)


def test_numerical_inversion_for_sopdt_with_hysteresis():
    relay = Relay(hysteresis=0.05)
    lc = predict_limit_cycle(SOPDT(1.0, 3.0, 1.0), relay)
    p = invert_limit_cycle("sopdt", relay, 1.0, period=lc.period, amplitude=lc.amplitude,
                           start={"K": 1.0, "T1": 2.0, "D": 1.4})
    assert p["T1"] == pytest.approx(3.0, rel=1e-6)
    assert p["D"] == pytest.approx(1.0, rel=1e-6)


def test_unstable_plant_without_limit_cycle_is_a_clear_error():
    with pytest.raises(IdentificationError, match="limit cycle"):
        predict_limit_cycle(UnstableFOPDT(1.0, 1.0, 1.0))  # D/T1 = 1 > ln 2


def test_impossible_values_are_clear_errors():
    with pytest.raises(IdentificationError, match="amplitude < K h"):
        exact_fopdt(1.0, 1.5, 3.0, 1.0)
    with pytest.raises(IdentificationError, match="D < P/2 < 2D"):
        exact_fopdt_unknown_gain(1.0, 0.5, 3.0, 2.0)
    with pytest.raises(IdentificationError, match=r"K h"):
        exact_ufopdt(1.0, 1.5, 3.0, 1.0)
