"""The static gain's reported uncertainty covers its error; an assumed gain does not look measured.

Firmware-style heater logs: a 0/100 % relay decided at the samples about a 25 degC ambient,
coarse sampling, an ADC of 8-10 bits, a little noise. The true plant is known, so every
assertion is against its K.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from relaytune.identification import compare_models, identify
from relaytune.plants import parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording

AMBIENT = 25.0


def heater_log(spec: str, spp: int, bits: int, noise: float, duty: float, cut: float, seed: int, *,
               with_u: bool = True, mid_test: bool = True) -> tuple[Recording, float]:
    """A firmware log; `mid_test` starts it while the loop already oscillates (no rest)."""
    plant = parse_plant_spec(spec)
    period = 2 * math.pi / plant.phase_crossover()
    lags = plant.time_constant + (getattr(plant, "time_constant2", None) or 0.0)
    start = 3 * lags + (6 + cut) * period if mid_test else 0.0
    exp = simulate_relay_experiment(
        plant, Relay.asymmetric(high=100.0, low=0.0, switching="sample"), dt=period / spp,
        duration=(3 * lags + (6 + cut) * period) + 25 * period, noise_std=noise * 15.0 * plant.static_gain,
        quantization=300.0 / 2**bits, setpoint=AMBIENT + duty * 100.0 * plant.static_gain,
        operating_point=(0.0, AMBIENT), rng=seed)
    i = int(np.searchsorted(exp.t, start))
    t, y = exp.t[i:] - exp.t[i], exp.y[i:]
    return Recording(t=t, y=y, u=exp.u[i:] if with_u else None), float(plant.static_gain)


def _identify(rec: Recording, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(rec, **kw)


# records whose K the reported one-sigma missed by 6.1 and 3.4 sigma (two-lag heaters, 8-10 bit,
# little noise: the quantisation error repeats every cycle and the fit's valley along K is flat)
@pytest.mark.parametrize(("spec", "spp", "bits", "noise", "duty", "cut", "seed"), [
    ("sopdt:K=1.2,T1=60,T2=30,D=12", 30, 10, 0.002, 0.3893, 0.2376, 1006),
    ("sopdt:K=3,T1=90,T2=15,D=6", 25, 8, 0.002, 0.3638, 0.0820, 1011),
])
def test_a_log_cut_mid_test_reports_a_gain_uncertainty_that_covers_its_error(spec, spp, bits, noise, duty,
                                                                             cut, seed):
    rec, k_true = heater_log(spec, spp, bits, noise, duty, cut, seed)
    res = _identify(rec, model="sopdt", distinct_poles=True)
    assert res.gain_source == "fit"
    k, sigma = abs(res.parameters["K"]), res.uncertainty["K"]
    assert abs(k - k_true) > 0.1 * k_true  # K itself is poorly determined from such a log...
    assert abs(k - k_true) < 2.0 * sigma  # ...and the uncertainty says so


def test_a_well_determined_gain_from_a_log_cut_mid_test_stays_tight():
    # a dead-time-dominant heater: the harmonics' shape fixes K, and the profile keeps it tight
    rec, k_true = heater_log("fopdt:K=4,T1=30,D=20", 25, 10, 0.01, 0.5729, 0.7472, 1023)
    res = _identify(rec, model="fopdt")
    k, sigma = abs(res.parameters["K"]), res.uncertainty["K"]
    assert abs(k / k_true - 1) < 0.005
    assert sigma < 0.01 * k_true
    assert abs(k - k_true) < 2.0 * sigma


def test_the_biased_relay_gain_uncertainty_includes_the_quantisation_of_the_cycle_means():
    # an 8-bit log locked to the sample grid: its cycles repeat, so their spread is ~0 while the
    # mean of each carries the quantisation error (before: K 0.03 % off at 5.3 sigma)
    rec, k_true = heater_log("sopdt:K=1.2,T1=60,T2=30,D=12", 40, 8, 0.002, 0.4695, 0.0115, 1027)
    res = _identify(rec, model="sopdt", distinct_poles=True, operating_point=(0.0, AMBIENT))
    assert res.gain_source == "biased-relay"
    k, sigma = abs(res.parameters["K"]), res.uncertainty["K"]
    assert abs(k / k_true - 1) < 0.002
    assert abs(k - k_true) < 2.0 * sigma
    # the quantisation term: (300/256)/sqrt(12 * 40) over the mean input step (47 % of 100)
    q_term = 300.0 / 256 / math.sqrt(12 * 40) / (0.47 * 100)
    assert sigma == pytest.approx(q_term, rel=0.3)


@pytest.mark.parametrize("mid_test", [False, True])
def test_a_y_only_log_of_a_heater_shows_its_gain_as_assumed_with_no_uncertainty(mid_test):
    rec, _ = heater_log("fopdt:K=2.5,T1=60,D=15", 40, 10, 0.005, 0.4, 0.3, 7, with_u=False,
                        mid_test=mid_test)
    res = _identify(rec, model="fopdt", relay_height=50.0)
    assert res.gain_source == "assumed"
    assert res.parameters["K"] == 1.0
    assert math.isnan(res.uncertainty["K"])
    assert res.to_dict()["uncertainty"]["K"] != res.to_dict()["uncertainty"]["K"]  # NaN: null in JSON
    note = next(w for w in res.warnings if "K = 1 is assumed" in w)
    assert "no plant input `u`" in note
    assert "--gain" in note


def test_exact_on_a_biased_relay_with_no_rest_point_says_which_option_gives_k():
    rec, _ = heater_log("fopdt:K=2.5,T1=60,D=15", 40, 10, 0.005, 0.4, 0.3, 8)
    res = _identify(rec, model="fopdt", method="exact")
    assert res.gain_source == "assumed"
    assert math.isnan(res.uncertainty["K"])
    note = next(w for w in res.warnings if "K = 1 is assumed" in w)
    assert "--operating-point" in note


# what `relaytune tune RUN.CSV` identifies on: before, the repeated-pole SOPDT of these two-lag
# heaters gave K 47 % and 29 % low at -20.6 and -8.0 sigma (9 % and more low since the peak fit
# no longer overshoots the highest bin)
@pytest.mark.parametrize(("spec", "spp", "bits", "noise", "duty", "cut", "seed"), [
    ("sopdt:K=3,T1=90,T2=15,D=6", 50, 10, 0.002, 0.5615, 0.8144, 1018),
    ("sopdt:K=2,T1=40,T2=10,D=8", 30, 12, 0.005, 0.5762, 0.6257, 1033),
])
def test_the_structure_comparison_cut_mid_test_covers_the_gain_every_fitting_structure_reads(
        spec, spp, bits, noise, duty, cut, seed):
    rec, k_true = heater_log(spec, spp, bits, noise, duty, cut, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        best = compare_models(rec).best
    assert best is not None
    k, sigma = abs(best.parameters["K"]), best.uncertainty["K"]
    assert abs(k - k_true) > 0.05 * k_true  # the chosen structure reads K well off...
    assert abs(k - k_true) < 2.0 * sigma  # ...and its uncertainty now says so
    assert any("K rests on the cycles' shape alone" in w for w in best.warnings)


def test_the_structure_comparison_keeps_a_well_determined_gain_tight():
    rec, k_true = heater_log("fopdt:K=4,T1=30,D=20", 25, 10, 0.01, 0.5729, 0.7472, 1023)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        best = compare_models(rec).best
    assert best is not None
    assert abs(abs(best.parameters["K"]) / k_true - 1) < 0.005
    assert best.uncertainty["K"] < 0.01 * k_true
