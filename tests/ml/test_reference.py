"""reference_model: exact on its own structure, optimal on a lag cascade (checked by brute force)."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.ml.reference import reference_cost, reference_frequencies, reference_model
from relaytune.plants import FOPDT, IPDT, SOPDT, parse_plant_spec


def test_fopdt_and_sopdt_plants_are_their_own_reference():
    f = FOPDT(gain=1.7, time_constant=4.0, dead_time=0.6)
    s = SOPDT(gain=0.8, time_constant=2.0, dead_time=0.3, time_constant2=0.5)
    assert reference_model(f, "fopdt") == f
    assert reference_model(s, "sopdt") == s


def test_least_squares_recovers_a_sopdt_through_the_generic_path():
    # a SOPDT written as a lag cascade goes through the optimiser and must come back exactly
    lags = parse_plant_spec("lags:K=2,T=3+0.7,D=0.4")
    ref = reference_model(lags, "sopdt")
    assert ref.gain == pytest.approx(2.0)
    assert ref.time_constant == pytest.approx(3.0, rel=1e-7)
    assert ref.time_constant2 == pytest.approx(0.7, rel=1e-7)
    assert ref.dead_time == pytest.approx(0.4, rel=1e-7)
    one = reference_model(parse_plant_spec("lags:K=1,T=5,D=1.5"), "fopdt")
    assert (one.time_constant, one.dead_time) == pytest.approx((5.0, 1.5), rel=1e-8)


def test_band_is_sixty_log_spaced_points_up_to_w180():
    p = parse_plant_spec("lags:K=1,T=0.1x5,D=0.2")
    w = reference_frequencies(p)
    assert len(w) == 60
    assert w[-1] == pytest.approx(p.phase_crossover())
    assert np.allclose(np.diff(np.log(w)), np.log(100.0) / 59)


def test_lag_cascade_matches_brute_force_grid():
    plant = parse_plant_spec("lags:K=1,T=0.1x3+0.001x5,D=0")
    ref = reference_model(plant, "fopdt")
    w = reference_frequencies(plant)
    g = plant.frequency_response(w)
    # independent search: a dense grid over (T1, D), cost evaluated directly from the definition
    t1 = np.geomspace(0.05, 1.0, 400)[:, None, None]
    d = np.geomspace(0.005, 0.5, 400)[None, :, None]
    gh = np.exp(-1j * w * d) / (1j * w * t1 + 1.0)
    cost = np.sum(np.abs(g - gh) ** 2 / np.abs(g) ** 2, axis=2)
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    assert reference_cost(plant, ref) <= cost[i, j] + 1e-12
    step = np.log(0.05 / 1.0) / 399  # one grid step in log space
    assert abs(np.log(ref.time_constant / t1[i, 0, 0])) <= abs(step)
    assert abs(np.log(ref.dead_time / d[0, j, 0])) <= abs(step)


def test_sopdt_reference_is_better_than_fopdt_on_a_circuit():
    c = parse_plant_spec("circuit:R=10k*5+4.7k*3,C=10u*8")
    f, s = reference_model(c, "fopdt"), reference_model(c, "sopdt")
    assert reference_cost(c, s) < reference_cost(c, f)
    assert f.gain == pytest.approx(1.0)


def test_bad_input_is_refused_with_a_clear_message():
    with pytest.raises(InvalidParameterError, match="structure"):
        reference_model(FOPDT(1, 1, 1), "pid")
    with pytest.raises(InvalidParameterError, match="stable and non-integrating"):
        reference_model(IPDT(1.0, 1.0), "fopdt")


def test_double_pole_reference_recovers_a_double_pole_cascade():
    plant = parse_plant_spec("lags:K=1.5,T=2x2,D=0.7")
    ref = reference_model(plant, "sopdt", double_pole=True)
    assert ref.double_pole
    assert (ref.time_constant, ref.dead_time) == pytest.approx((2.0, 0.7), rel=1e-8)
    # a SOPDT with distinct lags is not its own double-pole reference, but a fit
    distinct = SOPDT(1.0, 3.0, 0.5, time_constant2=1.0)
    fit = reference_model(distinct, "sopdt", double_pole=True)
    assert fit.double_pole
    assert 1.0 < fit.time_constant < 3.0
