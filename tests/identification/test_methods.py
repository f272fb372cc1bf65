"""Harmonic fit, waveform fit, online scheme, result type and API errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from relaytune.exceptions import IdentificationError, InvalidParameterError, LimitCycleNotFoundError
from relaytune.identification import identify, identify_from_values, predict_limit_cycle
from relaytune.identification.fit import simulate_model
from relaytune.identification.harmonic import cycle_harmonics, fit_harmonics, model_response
from relaytune.identification.online import online_frequency_point
from relaytune.identification.response import InputSteps, step_response_sum
from relaytune.plants import FOPDT, IFOPDT, SOPDT, UnstableFOPDT
from relaytune.relay import PID, Relay, simulate_relay_experiment
from relaytune.signals import Recording, measure_limit_cycle


@pytest.mark.parametrize("plant", [FOPDT(1.5, 4.0, 0.7), SOPDT(1.0, 2.0, 1.0), SOPDT(2.0, 3.0, 0.4, time_constant2=1.0),
                                   IFOPDT(0.8, 2.0, 1.0), UnstableFOPDT(1.0, 5.0, 1.0)])
def test_model_response_equals_the_plant_frequency_response(plant):
    w = np.array([0.3, 1.0, 2.7])
    p = {"K": plant.gain, "T1": plant.time_constant, "D": plant.dead_time}
    if getattr(plant, "time_constant2", None):
        p["T2"] = plant.time_constant2
    assert np.allclose(model_response(plant.kind, p, w), plant.frequency_response(w), rtol=1e-12)


@pytest.mark.parametrize(("plant", "gain"), [(FOPDT(1.0, 0.5, 1.0), None), (SOPDT(1.0, 1.0, 1.0), None),
                                             (SOPDT(1.0, 2.0, 0.5, time_constant2=0.5), 1.0)])
def test_fit_harmonics_recovers_parameters_from_exact_harmonics(plant, gain):
    # harmonics of the exact periodic response: Y_k = G(jkw) U_k with the square wave's U_k
    lc = predict_limit_cycle(plant)
    w = 2 * math.pi / lc.period
    ks = (1, 3, 5, 7)
    U = np.array([4 / (math.pi * k) for k in ks], dtype=complex)
    Y = plant.frequency_response(w * np.array(ks)) * U
    distinct = plant.kind == "sopdt" and plant.time_constant2 is not None
    p, res = fit_harmonics(plant.kind, w, Y, U, ks, gain=gain, distinct_poles=distinct)
    assert p["K"] == pytest.approx(plant.gain, rel=1e-6)
    assert p["T1"] == pytest.approx(plant.time_constant, rel=1e-6)
    assert p["D"] == pytest.approx(plant.dead_time, rel=1e-6)
    assert res < 1e-8


def _switches(lc):
    """(times, level after each change, level before the first) of a measured two-level relay."""
    sw = lc.switches
    levels = np.where(sw.direction > 0, lc.u_high, lc.u_low)
    return sw.time, levels, (lc.u_low if sw.direction[0] > 0 else lc.u_high)


def test_relay_switches_are_located_between_samples():
    plant = FOPDT(1.0, 2.0, 1.0)
    exp = simulate_relay_experiment(plant, Relay(hysteresis=0.05), dt=0.0173, duration=40.0)
    lc = measure_limit_cycle(exp.to_recording())
    times, levels, _ = _switches(lc)
    n = min(times.size, exp.switch_times.size)
    # sub-sample accuracy: far better than the sample interval
    assert np.max(np.abs(times[:n] - exp.switch_times[:n])) < 0.05 * 0.0173
    assert set(np.unique(levels)) == {-1.0, 1.0}


def test_switches_at_the_samples_are_the_samples():
    # a relay decided by firmware: each change is at the first sample showing the new level
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(switching="sample"), dt=0.05, duration=40.0)
    lc = measure_limit_cycle(exp.to_recording(), switching="sample")
    sw = lc.switches
    assert np.array_equal(sw.time, exp.t[sw.sample])
    assert np.all(exp.u[sw.sample] != exp.u[sw.sample - 1])
    n = min(sw.time.size, exp.switch_times.size)
    assert np.max(np.abs(sw.time[:n] - exp.switch_times[:n])) < 1e-9


def test_cycle_harmonics_of_the_simulated_cycle_match_the_plant():
    plant = SOPDT(1.0, 2.0, 1.0)
    lc0 = predict_limit_cycle(plant)
    exp = simulate_relay_experiment(plant, Relay(), dt=lc0.period / 613, duration=30 * lc0.period)
    lc = measure_limit_cycle(exp.to_recording())
    ch = cycle_harmonics(exp.t, exp.y, exp.u, lc.cycle_starts, (1, 3), switches=_switches(lc))
    w, Y, U = ch.pooled()
    g = plant.frequency_response(w * np.array([1, 3]))
    assert abs(Y[0] / U[0] - g[0]) < 2e-4 * abs(g[0])
    assert abs(Y[1] / U[1] - g[1]) < 1e-3 * abs(g[1])  # 3rd harmonic: 3x fewer samples per period


def test_exact_response_matches_the_relay_simulator():
    # the simulator's exact switch instants as steps: the response equals its noise-free y
    plant = SOPDT(1.3, 1.5, 0.77, time_constant2=0.4)
    exp = simulate_relay_experiment(plant, Relay(), dt=0.01, duration=30.0)
    st = exp.switch_times
    levels = np.where(np.arange(st.size) % 2 == 0, -1.0, 1.0)  # the relay starts high, then alternates
    steps = InputSteps(np.concatenate([[0.0], st]), np.concatenate([[1.0], np.diff(np.concatenate([[1.0], levels]))]))
    y = step_response_sum("sopdt", {"K": 1.3, "T1": 1.5, "T2": 0.4, "D": 0.77}, steps, exp.t)
    assert np.max(np.abs(y - exp.y_true)) < 1e-9 * np.ptp(exp.y_true)
    held = simulate_model("sopdt", {"K": 1.3, "T1": 1.5, "T2": 0.4, "D": 0.77}, exp.t, exp.u[:-1])
    # the input held between samples is a different input: within a sample's timing of the true one
    assert np.max(np.abs(held - exp.y_true)) < 0.02 * np.ptp(exp.y_true)


def test_fit_recovers_distinct_poles_and_gain():
    plant = SOPDT(1.3, 1.5, 0.77, time_constant2=0.4)
    exp = simulate_relay_experiment(plant, Relay(), dt=0.01, duration=40.0)
    res = identify(exp.to_recording(), model="sopdt", method="fit", distinct_poles=True)
    # analog switch instants interpolated between samples (O(dt^2)): the only error left
    for name, true in (("K", 1.3), ("T1", 1.5), ("T2", 0.4), ("D", 0.77)):
        assert res.parameters[name] == pytest.approx(true, rel=2e-5)
    assert res.residual < 1e-4


def test_exact_response_rejects_irregular_sampling():
    t = np.sort(np.random.default_rng(1).uniform(0, 10, 200))
    with pytest.raises(IdentificationError, match="uniformly"):
        step_response_sum("fopdt", {"K": 1.0, "T1": 1.0, "D": 1.0}, InputSteps(np.zeros(1), np.ones(1)), t)


def test_online_frequency_point_against_the_loop_equation():
    pid = PID(kp=0.4, ki=0.1, kd=0.2, tf=0.05)
    g = online_frequency_point(1.0, 0.3, 5.0, pid)
    w = 2 * math.pi / 5.0
    n = 4 / (math.pi * 0.3)
    assert g * (n + complex(pid.frequency_response(w))) == pytest.approx(-1.0, abs=1e-12)


def test_online_scheme_identified_from_a_recording():
    plant, pid = FOPDT(1.0, 5.0, 1.0), PID(kp=0.5, ki=0.05, kd=0.0)
    exp = simulate_relay_experiment(plant, Relay(), pid=pid, dt=0.0061, duration=150.0)
    res = identify(exp.to_recording(), model="fopdt", gain=1.0, pid=pid)
    assert res.method == "harmonic"
    assert res.parameters["T1"] == pytest.approx(5.0, rel=2e-3)
    assert res.parameters["D"] == pytest.approx(1.0, rel=2e-3)


def test_identify_from_values_thesis_row_and_json_object():
    res = identify_from_values(0.0655, 2.5988, 6.0, gain=1.0, model="fopdt", method="df")
    d = res.to_dict()
    for key in ("model", "method", "K", "T1", "D", "limit_cycle", "uncertainty", "warnings", "gain_source",
                "reason", "ultimate"):
        assert key in d
    assert d["limit_cycle"]["amplitude"] == 0.0655
    json.dumps(d, allow_nan=True)
    assert math.isnan(d["uncertainty"]["T1"])  # two numbers carry no spread


def test_identify_from_values_sopdt_df_thesis_warns_in_the_result():
    res = identify_from_values(0.0655, 2.5988, 6.0, model="sopdt", method="df-thesis")
    assert res.parameters["T1"] == pytest.approx(0.996853, rel=1e-5)
    assert any("not a valid" in w for w in res.warnings)


def test_identify_from_values_assumes_unit_gain_loudly():
    res = identify_from_values(0.0655, 2.5988, 6.0, gain=None)
    assert res.gain_source == "assumed"
    assert res.warnings


@pytest.fixture(scope="module")
def small_recording():
    return simulate_relay_experiment(FOPDT(1.0, 3.0, 1.0), Relay(), dt=0.0071, duration=60.0).to_recording()


def test_identification_plot_and_ultimate(small_recording):
    res = identify(small_recording, gain=1.0)
    fig = res.plot()
    assert fig.axes
    assert res.to_dict()["limit_cycle"]["cycles"] >= 3


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "thirdorder"}, "model"), ({"method": "magic"}, "method"), ({"gain": 0.0}, "gain"),
    ({"model": "fopdt", "distinct_poles": True}, "distinct_poles"),
    ({"method": "df-thesis", "model": "fopdt", "gain": 1.0}, "df-thesis"),
])
def test_identify_bad_options(kwargs, match, small_recording):
    with pytest.raises(InvalidParameterError, match=match):
        identify(small_recording, **kwargs)


def test_identify_rejects_other_data_types():
    with pytest.raises(InvalidParameterError, match="Recording, a RelayExperiment, a pandas DataFrame or a LimitCycle"):
        identify([1, 2, 3])


def test_no_oscillation_is_a_clear_error():
    t = np.linspace(0, 10, 1001)
    rec = Recording(t=t, y=np.zeros_like(t), u=np.ones_like(t))
    with pytest.raises(LimitCycleNotFoundError):
        identify(rec, gain=1.0)


def test_harmonic_needs_a_waveform(small_recording):
    lc = measure_limit_cycle(small_recording)
    with pytest.raises(IdentificationError, match="harmonic"):
        identify(lc, method="harmonic", gain=1.0)
    assert identify(lc, gain=1.0).method == "exact"


def test_relay_switches_tolerate_a_slightly_noisy_logged_relay_output(rng):
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.0173, duration=40.0)
    u = exp.u + rng.normal(0, 0.002, exp.u.size)
    lc = measure_limit_cycle(Recording(t=exp.t, y=exp.y, u=u, r=exp.r))
    times, levels, _ = _switches(lc)
    n = min(times.size, exp.switch_times.size)
    assert np.max(np.abs(times[:n] - exp.switch_times[:n])) < 0.05 * 0.0173
    assert np.allclose(np.unique(levels), [-1.0, 1.0], atol=1e-3)


def test_a_describing_function_estimate_says_how_far_the_exact_relation_is():
    """FOPDT T1/D = 0.1 from a clean record: DF reads T1 +168 % with a 1-sigma of 1e-6 from the
    cycles' spread alone. The exact relation of the same cycle is the truth here; the DF
    uncertainty now covers the difference and a warning gives it."""
    import warnings as _w

    plant = FOPDT(1.0, 0.1, 1.0)
    rec = simulate_relay_experiment(plant, Relay(1.0), dt=0.004, duration=60.0).to_recording()
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        res = identify(rec, model="fopdt", method="df", gain=1.0)
        exact = identify(rec, model="fopdt", method="exact", gain=1.0)
    t1, sigma = res.parameters["T1"], res.uncertainty["T1"]
    assert t1 / 0.1 - 1 > 1.5  # the DF formula's known error on a delay-dominant process
    assert exact.parameters["T1"] == pytest.approx(0.1, rel=0.05)
    assert abs(t1 - exact.parameters["T1"]) <= sigma <= 1.01 * abs(t1 - 0.1) + 1e-3
    assert abs(res.parameters["D"] - 1.0) <= 1.01 * res.uncertainty["D"]
    assert any("exact limit-cycle relation" in w and "% in T1" in w for w in res.warnings)
