"""The simulator reproduces the exact relay limit cycles.

The amplitude is read off the samples (the peak of a kinked waveform falls between samples),
so these tests sample finely: FINE samples per period. The default step (a few hundred per
period) is checked by the identification, which is exact at any sampling.
"""

from __future__ import annotations

import numpy as np
import pytest

from closed_forms import (
    fopdt_asymmetric,
    fopdt_hysteresis,
    fopdt_ideal,
    ifopdt_amplitude,
    ipdt_ideal,
    sopdt_ideal,
    ufopdt_ideal,
)
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT, ReferenceCircuit, UnstableFOPDT
from relaytune.relay import Relay, simulate_relay_experiment

FINE = 5000  # samples per period


def fine(plant):
    """A sample interval of 1/FINE of the plant's estimated relay period."""
    return 2 * np.pi / plant.phase_crossover() / FINE


def measured(exp, cycles=6):
    """(amplitude, period, ymax, ymin) over the last `cycles` periods of the noise-free output."""
    sw = exp.switch_times
    assert sw.size >= 2 * cycles + 4, "too few relay switches to measure"
    period = (sw[-1] - sw[-1 - 2 * cycles]) / cycles
    mask = exp.t >= sw[-1 - 2 * cycles]
    ymax, ymin = exp.y_true[mask].max(), exp.y_true[mask].min()
    return (ymax - ymin) / 2, period, ymax, ymin


@pytest.mark.parametrize("ratio", [0.1, 0.3, 1.0, 3.0, 10.0, 50.0])
def test_fopdt_ideal_relay_within_0p1_percent(ratio):
    K, D, h = 1.7, 0.8, 2.0
    T1 = ratio * D
    exp = simulate_relay_experiment(FOPDT(K, T1, D), Relay(amplitude=h), dt=fine(FOPDT(K, T1, D)))
    a, period, _, _ = measured(exp)
    a_ref, p_ref = fopdt_ideal(K, T1, D, h)
    assert period == pytest.approx(p_ref, rel=1e-6)
    assert a == pytest.approx(a_ref, rel=1e-3)


@pytest.mark.parametrize(("ratio", "eps"), [(0.5, 0.05), (2.0, 0.1), (10.0, 0.02)])
def test_fopdt_hysteresis_relay(ratio, eps):
    K, D, h = 1.0, 1.0, 1.0
    exp = simulate_relay_experiment(FOPDT(K, ratio * D, D), Relay(amplitude=h, hysteresis=eps),
                                    dt=fine(FOPDT(K, ratio * D, D)))
    a, period, _, _ = measured(exp)
    a_ref, p_ref = fopdt_hysteresis(K, ratio * D, D, h, eps)
    assert period == pytest.approx(p_ref, rel=1e-6)
    assert a == pytest.approx(a_ref, rel=1e-3)


def test_fopdt_biased_relay_half_periods_and_extremes():
    K, T1, D, h, bias, eps = 2.0, 3.0, 1.0, 1.0, 0.3, 0.05
    exp = simulate_relay_experiment(FOPDT(K, T1, D), Relay(amplitude=h, bias=bias, hysteresis=eps))
    _, _, ymax, ymin = measured(exp)
    ref_max, ref_min, t_off, t_on = fopdt_asymmetric(K, T1, D, h + bias, h - bias, eps)
    assert ymax == pytest.approx(ref_max, rel=1e-3)
    assert ymin == pytest.approx(ref_min, rel=1e-3)
    sw = exp.switch_times[-12:]
    u_after = exp.u[np.searchsorted(exp.t, sw, side="right")]  # first sample after each switch
    lengths = np.diff(sw)
    high_first = u_after[:-1] > bias
    assert np.median(lengths[high_first]) == pytest.approx(t_on, rel=1e-6)
    assert np.median(lengths[~high_first]) == pytest.approx(t_off, rel=1e-6)


@pytest.mark.parametrize("ratio", [0.2, 1.0, 5.0, 20.0])
def test_sopdt_double_pole_ideal_relay(ratio):
    K, D, h = 1.0, 1.0, 1.5
    exp = simulate_relay_experiment(SOPDT(K, ratio * D, D), Relay(amplitude=h))
    a, period, _, _ = measured(exp)
    a_ref, p_ref = sopdt_ideal(K, ratio * D, D, h)
    assert period == pytest.approx(p_ref, rel=1e-6)
    assert a == pytest.approx(a_ref, rel=1e-4)


def test_reference_circuit_limit_cycle():
    # eight 0.1 s lags (eq. 4.3 with 10 kOhm, 10 uF): T = 1.510725 s, a = 0.679765 h
    exp = simulate_relay_experiment(ReferenceCircuit(), Relay(amplitude=9.0), dt=fine(ReferenceCircuit()))
    a, period, _, _ = measured(exp)
    assert period == pytest.approx(1.510725, abs=2e-6)
    assert a / 9.0 == pytest.approx(0.679765, abs=2e-6)


def test_integrating_and_unstable_plants():
    a, period, _, _ = measured(simulate_relay_experiment(IPDT(0.5, 1.2), Relay(amplitude=2.0)))
    a_ref, p_ref = ipdt_ideal(0.5, 1.2, 2.0)
    assert (a, period) == pytest.approx((a_ref, p_ref), rel=1e-3)
    a, period, _, _ = measured(simulate_relay_experiment(UnstableFOPDT(1.0, 2.0, 1.0), Relay()))
    a_ref, p_ref = ufopdt_ideal(1.0, 2.0, 1.0, 1.0)
    assert period == pytest.approx(p_ref, rel=1e-6)
    assert a == pytest.approx(a_ref, rel=1e-3)
    # IFOPDT, T1/D = 1 (K = h = D = 1): P = 7.5004 in identification-methods.md Table 5
    a, period, _, _ = measured(simulate_relay_experiment(IFOPDT(1.0, 1.0, 1.0), Relay()))
    assert period == pytest.approx(7.5004, abs=1e-4)
    assert a == pytest.approx(ifopdt_amplitude(1.0, 1.0, 1.0, period), rel=1e-3)


def test_sample_switching_is_a_digital_relay():
    # a relay deciding at samples switches late by up to one step: the period grows by ~dt
    plant, dt = FOPDT(1.0, 2.0, 1.0), 0.01
    exp = simulate_relay_experiment(plant, Relay(switching="sample"), dt=dt, duration=80.0)
    sw = exp.switch_times
    np.testing.assert_allclose(sw / dt, np.round(sw / dt), atol=1e-9)  # on the sample grid
    _, period, _, _ = measured(exp)
    _, p_ref = fopdt_ideal(1.0, 2.0, 1.0, 1.0)
    assert p_ref < period < p_ref + 2 * 2 * dt


@pytest.mark.parametrize("dt", [0.0008, 0.003, 0.01])
def test_ipdt_switches_exactly_at_the_crossing(dt):
    # y = K h (t - D) from rest: the first switch is placed at the start of the sample
    # interval in which y leaves 0 (within one step of D); from then on the relay switches
    # every 2 D exactly, at the crossing inside the sample
    exp = simulate_relay_experiment(IPDT(0.5, 1.0), Relay(), dt=dt, duration=12.0)
    sw = exp.switch_times
    assert 1.0 - dt - 1e-12 <= sw[0] <= 1.0 + 1e-12
    np.testing.assert_allclose(np.diff(sw[1:7]), 2.0, atol=1e-9)


def test_stiff_transfer_function_matches_the_exact_forward_model():
    # eight widely spread poles in companion form: the propagator must not need ||A|| dt sub-steps
    from relaytune.identification import predict_limit_cycle
    from relaytune.plants import parse_plant_spec

    plant = parse_plant_spec("tf:num=1,den=1e-08;1.2e-06;5.8e-05;0.00147;0.0213;0.179;0.83;1.8;1")
    exp = simulate_relay_experiment(plant, Relay(amplitude=10.0), duration=20.0)
    _, period, _, _ = measured(exp)
    ref = predict_limit_cycle(plant, Relay(amplitude=10.0),
                              period_guess=2 * np.pi / plant.phase_crossover())
    assert period == pytest.approx(ref.period, rel=1e-5)
