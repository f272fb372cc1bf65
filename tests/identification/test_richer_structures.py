"""The underdamped SOPDT and the SOPDT with a zero: identified, and chosen only when they explain the data.

References are the simulated plants themselves (simulated by the engine, identified
by the response superposition: two independent computations of the same loop).
"""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.identification import identify
from relaytune.identification.selection import compare_models
from relaytune.identification.structures import get_structure
from relaytune.plants import SOPDT, TransferFunctionPlant, UnderdampedSOPDT, ZeroSOPDT
from relaytune.relay import Relay, simulate_relay_experiment

PLANTS = [
    ("usopdt", UnderdampedSOPDT(gain=1.0, time_constant=2.0, damping=0.4, dead_time=0.5), False),
    ("sopdtz", ZeroSOPDT(gain=1.0, time_constant=3.0, zero_time=1.0, dead_time=0.5), False),
    ("sopdtz", ZeroSOPDT(gain=2.0, time_constant=3.0, zero_time=-1.5, dead_time=0.8, time_constant2=1.0), True),
]


@pytest.mark.parametrize(("structure", "plant", "distinct"), PLANTS, ids=[p[1].spec for p in PLANTS])
@pytest.mark.parametrize("method", ["fit", "harmonic"])
def test_parameters_recovered_from_a_record_at_rest(structure, plant, distinct, method):
    rec = simulate_relay_experiment(plant, Relay(), dt=0.002, duration=80.0).to_recording()
    res = identify(rec, model=structure, method=method, gain=plant.gain, distinct_poles=distinct)
    true = get_structure(structure).parameters_of(plant)
    # the fit is exact on the exact-switching simulation; the classic harmonic fit leaves the
    # truncation of the harmonic series (a few 1e-3)
    tol = 1e-4 if method == "fit" else 5e-3
    for name, value in true.items():
        assert res.parameters[name] == pytest.approx(value, rel=tol, abs=tol * plant.dead_time)
        assert np.isfinite(res.uncertainty[name])


@pytest.mark.parametrize(("structure", "plant", "distinct"), PLANTS[:2], ids=[p[1].spec for p in PLANTS[:2]])
def test_the_gain_too_from_a_record_at_rest(structure, plant, distinct):
    # several local minima (a zero trades against dead time): the fit starts from each family member
    rec = simulate_relay_experiment(plant, Relay(), dt=0.002, duration=80.0).to_recording()
    res = identify(rec, model=structure, method="fit", distinct_poles=distinct)
    for name, value in get_structure(structure).parameters_of(plant).items():
        assert res.parameters[name] == pytest.approx(value, rel=1e-4, abs=1e-4)


def test_a_lightly_damped_process_is_recognised():
    # 1/(s^2 + 0.6 s + 1) e^{-0.5 s}: SOPDT leaves 1.75 % and a gain five times too large
    plant = TransferFunctionPlant([1.0], [1.0, 0.6, 1.0], 0.5)
    rec = simulate_relay_experiment(plant, Relay()).to_recording()
    cmp = compare_models(rec)
    assert cmp.best.structure == "usopdt"
    assert cmp.misfits["sopdt"] > 0.01
    p = cmp.best.parameters
    assert (p["K"], p["T1"], p["zeta"], p["D"]) == pytest.approx((1.0, 1.0, 0.3, 0.5), rel=1e-3)
    assert any("were identified too" in w for w in cmp.warnings)


def test_two_lags_are_found_as_a_distinct_pole_sopdt():
    plant = SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0)
    rec = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=0.01, duration=120.0).to_recording()
    cmp = compare_models(rec)
    assert cmp.best.structure == "sopdt"
    p = cmp.best.parameters
    assert (p["K"], p["T1"], p["T2"], p["D"]) == pytest.approx((2.0, 5.0, 1.0, 1.0), rel=0.01)
    assert "usopdt" in cmp.results


def test_a_richer_structure_that_only_fits_a_little_better_is_not_chosen():
    # (s + 1)(s^2 + 1.4 s + 1): an underdamped fit halves the SOPDT misfit but its gain is far off,
    # so the SOPDT (whose uncertainty covers the gain) stays
    plant = TransferFunctionPlant([1.0], [1.0, 2.4, 2.4, 1.0], 0.0)
    cmp = compare_models(simulate_relay_experiment(plant, Relay()).to_recording())
    assert cmp.best.structure == "sopdt"
    assert cmp.misfits["usopdt"] < cmp.misfits["sopdt"]
    k, sk = cmp.best.parameters["K"], cmp.best.uncertainty["K"]
    assert abs(k - 1.0) <= 2.0 * sk
    # passed over for the choice, it is still a model the data allow: advice is checked on it
    assert cmp.plausible[0] == "sopdt"
    assert "usopdt" in cmp.plausible


def test_a_first_order_process_needs_no_richer_structure():
    from relaytune.plants import FOPDT

    cmp = compare_models(simulate_relay_experiment(FOPDT(1.0, 5.0, 1.0), Relay()).to_recording())
    assert cmp.best.structure == "fopdt"
    assert "usopdt" not in cmp.results
    assert "sopdtz" not in cmp.results


def test_a_non_minimum_phase_process_no_sopdt_reproduces_gets_the_sopdt_with_a_zero():
    # (1 - 2s)/(s + 1)^3 under a biased relay: FOPDT and SOPDT miss the cycles by 27-30 %, the
    # SOPDT with a zero reproduces them within 10 %, and its zero is the process's inverse response
    plant = TransferFunctionPlant([-2.0, 1.0], [1.0, 3.0, 3.0, 1.0], 0.0)
    pu = 2 * np.pi / plant.phase_crossover()
    rec = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=pu / 500).to_recording()
    cmp = compare_models(rec)
    assert min(cmp.misfits["fopdt"], cmp.misfits["sopdt"]) > 0.2
    assert cmp.best.structure == "sopdtz"
    assert cmp.reproduces_data
    assert cmp.plausible[0] == "sopdtz"
    p = cmp.best.parameters
    assert p["K"] == pytest.approx(1.0, rel=1e-3)
    assert p["T0"] > 1.0  # a right-half-plane zero (the model's zero is 1/T0)


def test_models_the_data_cannot_tell_apart_are_listed_as_plausible():
    # (1 - s)/(s + 1)^3: the underdamped SOPDT and the SOPDT with a zero fit within 20 % of each other
    plant = TransferFunctionPlant([-1.0, 1.0], [1.0, 3.0, 3.0, 1.0], 0.0)
    pu = 2 * np.pi / plant.phase_crossover()
    rec = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=pu / 500).to_recording()
    cmp = compare_models(rec)
    assert set(cmp.plausible) == {"usopdt", "sopdtz"}
    lo, hi = sorted(cmp.misfits[k] for k in cmp.plausible)
    assert hi <= 1.2 * lo + 0.005
    assert hi <= 0.1
    assert cmp.to_dict()["plausible"] == list(cmp.plausible)
