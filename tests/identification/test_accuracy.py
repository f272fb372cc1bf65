"""Accuracy of the default method on simulated experiments (targets of issue 3; full sweep in benchmarks)."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.identification import identify, predict_limit_cycle
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay, simulate_relay_experiment


def experiment(plant, *, noise=0.0, hysteresis_sigmas=0.0, bias=0.0, seed=0, cycles=20):
    """A relay experiment with noise std `noise` x the oscillation amplitude and eps = k sigma."""
    lc = predict_limit_cycle(plant)
    sigma = noise * lc.amplitude
    relay = Relay(amplitude=1.0, hysteresis=hysteresis_sigmas * sigma, bias=bias)
    settle = 5.0 * max([*plant._time_constants(), plant.dead_time])
    return simulate_relay_experiment(plant, relay, dt=lc.period / 487, duration=cycles * lc.period + settle,
                                     noise_std=sigma, rng=seed)


def rel_errors(res, plant):
    return (abs(res.parameters["T1"] / plant.time_constant - 1), abs(res.parameters["D"] / plant.dead_time - 1))


NOISE_FREE = [FOPDT(1.0, r, 1.0) for r in (0.1, 1.0, 10.0, 50.0)] + [SOPDT(1.0, r, 1.0) for r in (0.1, 2.0, 50.0)]


def test_noise_free_default_method_within_0_3_percent_median_1_percent_worst():
    errs = []
    for plant in NOISE_FREE:
        res = identify(experiment(plant).to_recording(), model=plant.kind, gain=1.0)
        assert res.method == "harmonic"
        errs.extend(rel_errors(res, plant))
    assert np.median(errs) < 0.003
    assert max(errs) < 0.01


NOISY = [FOPDT(1.0, 0.5, 1.0), FOPDT(1.0, 5.0, 1.0), FOPDT(1.0, 50.0, 1.0), SOPDT(1.0, 1.0, 1.0),
         SOPDT(1.0, 10.0, 1.0)]


def test_noisy_hysteresis_relay_within_2_percent_median_5_percent_worst():
    errs, z = [], []
    for i, plant in enumerate(NOISY):
        for seed in (11 + i, 101 + i):
            exp = experiment(plant, noise=0.05, hysteresis_sigmas=3.0, seed=seed)
            res = identify(exp.to_recording(), model=plant.kind, gain=1.0)
            errs.extend(rel_errors(res, plant))
            for name, true in (("T1", plant.time_constant), ("D", plant.dead_time)):
                z.append((res.parameters[name] - true) / res.uncertainty[name])
    assert np.median(errs) < 0.02
    assert max(errs) < 0.05
    # the stated 1-sigma uncertainty is honest: normalised errors have about unit spread
    assert 0.4 < np.std(z) < 2.5


@pytest.mark.parametrize("plant", [FOPDT(2.0, 1.0, 1.0), FOPDT(0.7, 5.0, 1.0), SOPDT(1.5, 2.0, 1.0)])
def test_gain_from_a_biased_relay_within_1_percent(plant):
    exp = experiment(plant, bias=0.3)
    res = identify(exp.to_recording(), model=plant.kind)
    assert res.gain_source == "biased-relay"
    assert res.parameters["K"] == pytest.approx(plant.gain, rel=0.01)
    assert res.parameters["T1"] == pytest.approx(plant.time_constant, rel=0.01)


def test_gain_from_a_biased_relay_under_noise():
    plant = FOPDT(1.3, 2.0, 1.0)
    exp = experiment(plant, noise=0.02, hysteresis_sigmas=3.0, bias=0.3, seed=7)
    res = identify(exp.to_recording(), model="fopdt")
    assert res.gain_source == "biased-relay"
    assert res.parameters["K"] == pytest.approx(1.3, rel=0.01)


def test_symmetric_relay_without_gain_fits_the_whole_record():
    plant = FOPDT(1.8, 3.0, 1.0)
    res = identify(experiment(plant).to_recording(), model="fopdt")
    assert res.method == "fit"
    assert res.gain_source == "fit"
    assert res.parameters["K"] == pytest.approx(1.8, rel=0.003)
    assert res.parameters["T1"] == pytest.approx(3.0, rel=0.003)


def test_distinct_pole_sopdt_by_the_harmonic_fit():
    plant = SOPDT(1.0, 2.0, 0.5, time_constant2=0.5)
    res = identify(experiment(plant).to_recording(), model="sopdt", gain=1.0, distinct_poles=True)
    assert res.parameters["T1"] == pytest.approx(2.0, rel=0.003)
    assert res.parameters["T2"] == pytest.approx(0.5, rel=0.003)
    assert res.parameters["D"] == pytest.approx(0.5, rel=0.003)


def test_describing_function_error_is_large_and_visible():
    plant = FOPDT(1.0, 5.0, 1.0)
    rec = experiment(plant).to_recording()
    df = identify(rec, model="fopdt", method="df", gain=1.0)
    exact = identify(rec, model="fopdt", method="exact", gain=1.0)
    assert df.parameters["T1"] / 5.0 - 1 == pytest.approx(-0.188, abs=0.01)  # notes, Table 1
    # exact relations on the measured (folded, binned) amplitude: within the measurement's accuracy
    assert exact.parameters["T1"] == pytest.approx(5.0, rel=5e-3)


def test_ultimate_point_from_model_beats_the_classic_estimate():
    plant = FOPDT(1.0, 5.0, 1.0)
    res = identify(experiment(plant).to_recording(), model="fopdt", gain=1.0)
    ku, pu = plant.ultimate_point()
    assert res.ultimate.ku_model == pytest.approx(ku, rel=1e-4)
    assert res.ultimate.pu_model == pytest.approx(pu, rel=1e-4)
    assert abs(res.ultimate.ku_relay / ku - 1) > 0.1  # 4h/(pi a) is a DF approximation


@pytest.mark.parametrize("plant", [FOPDT(1.7, 0.08, 0.8), FOPDT(1.7, 8.0, 0.8), FOPDT(1.0, 40.0, 0.8),
                                   SOPDT(1.0, 2.0, 0.5), SOPDT(2.0, 3.0, 0.4, time_constant2=1.0)])
def test_default_sampling_is_enough_for_exact_identification(plant):
    # the default record (a few hundred samples per period): harmonic and fit stay exact, as the
    # closed-form limit cycle of the same plant shows; only the switch timing between samples
    # (interpolated, O(dt^2)) is left
    exp = simulate_relay_experiment(plant, Relay())
    distinct = getattr(plant, "time_constant2", None) is not None
    for method in ("harmonic", "fit"):
        res = identify(exp.to_recording(), model=plant.kind, method=method, gain=plant.gain,
                       distinct_poles=distinct)
        assert res.parameters["T1"] == pytest.approx(plant.time_constant, rel=2e-4)
        assert res.parameters["D"] == pytest.approx(plant.dead_time, rel=2e-4)
