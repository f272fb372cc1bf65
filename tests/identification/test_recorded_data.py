"""Data as real users record it: firmware relays, coarse sampling, reverse action, offsets.

Every record is simulated exactly (relaytune's simulator, a second algorithm from the
identification's step-response engine) and then treated as a firmware log would be: no sidecar,
quantised y, noise, an ambient offset. The references are the true plant parameters.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_logs import firmware_log
from relaytune.exceptions import LimitCycleNotFoundError
from relaytune.identification import compare_models, identify
from relaytune.plants import FOPDT, IPDT, SOPDT, parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording

HEATER = FOPDT(2.5, 60.0, 15.0)  # degC per % of heater power


@pytest.mark.parametrize(("spp", "bits", "noise"), [(20, 8, 0.03), (50, 10, 0.01), (100, 12, 0.005)])
def test_firmware_heater_within_one_percent(spp, bits, noise):
    res = identify(firmware_log(HEATER, spp, bits=bits, noise=noise), operating_point=(0.0, 25.0))
    assert res.switching == "sample"  # told from the response: no sidecar says so
    for name, true in (("K", 2.5), ("T1", 60.0), ("D", 15.0)):
        assert res.parameters[name] == pytest.approx(true, rel=0.01)
        # and the one-sigma covers the error
        assert abs(res.parameters[name] - true) < 3 * res.uncertainty[name] + 1e-9 * true


@pytest.mark.parametrize(("bits", "noise", "seed"), [(8, 0.03, 25), (12, 0.005, 26)])
def test_two_lag_heater_at_twenty_samples_per_period_within_two_percent(bits, noise, seed):
    # at 20 samples per period the stationary cycle hardly separates T2 from D; the start from
    # rest does, so `auto` must see that the record starts at the operating point although its
    # first ten samples already span half a period of the start-up
    plant = SOPDT(3.0, 90.0, 6.0, time_constant2=15.0)
    res = identify(firmware_log(plant, 20, bits=bits, noise=noise, seed=seed, setpoint=145.0),
                   model="sopdt", distinct_poles=True, operating_point=(0.0, 25.0))
    assert res.method == "fit"
    for name, true in (("K", 3.0), ("T1", 90.0), ("T2", 15.0), ("D", 6.0)):
        assert res.parameters[name] == pytest.approx(true, rel=0.02)
        assert abs(res.parameters[name] - true) < 3 * res.uncertainty[name]


def test_a_record_that_starts_mid_cycle_is_not_taken_for_a_start_from_rest():
    log = firmware_log(HEATER, 20)
    late = log.t > 10 * (log.t[-1] / 40)  # cut the first ten periods: no start-up left
    mid = Recording(t=log.t[late] - log.t[late][0], y=log.y[late], u=log.u[late])
    res = identify(mid, operating_point=(0.0, 25.0))
    assert res.method != "fit"
    assert res.parameters["K"] == pytest.approx(2.5, rel=0.02)


@pytest.mark.parametrize("plant", [FOPDT(1.0, 1.0, 0.5), IPDT(0.7, 0.5), SOPDT(2.0, 1.5, 0.4)])
def test_reverse_acting_sign_and_dead_time_exact(plant):
    # a reverse-acting process under a reversed relay is exactly -G under a direct one, y negated
    exp = simulate_relay_experiment(plant, Relay(), dt=0.01, duration=60.0)
    cooling = Recording(t=exp.t, y=-exp.y, u=exp.u, metadata=exp.metadata())
    res = identify(cooling, model=plant.kind)
    assert res.parameters["K"] == pytest.approx(-plant.gain, rel=5e-3)
    assert res.parameters["D"] == pytest.approx(plant.dead_time, rel=5e-3)
    assert any("reverse" in w for w in res.warnings)
    # a negative gain given agrees with the data and is taken as known
    given = identify(cooling, model=plant.kind, gain=-plant.gain)
    assert given.parameters["D"] == pytest.approx(plant.dead_time, rel=5e-3)


def test_integrating_process_is_recognised():
    exp = simulate_relay_experiment(parse_plant_spec("ipdt:K=0.05,D=10"), Relay(), dt=0.1, duration=1500.0)
    cmp = compare_models(exp.to_recording())
    assert cmp.best.structure == "ipdt"
    assert cmp.best.parameters["K"] == pytest.approx(0.05, rel=1e-6)
    assert cmp.best.parameters["D"] == pytest.approx(10.0, rel=1e-6)
    assert "fopdt" in cmp.results  # tried, refused or kept, but not chosen


def test_noise_without_oscillation_is_refused(rng):
    # a relay that switches on a y that is only noise (a scope probe on the wrong node)
    t = np.arange(20000) * 1e-4
    u = np.where(np.sin(2 * np.pi * 5 * t) > 0, 6.0, -6.0)
    y = 1e-6 * rng.standard_normal(t.size)
    with pytest.raises(LimitCycleNotFoundError, match="beyond its noise"):
        identify(Recording(t=t, y=y, u=u), gain=1.0)


def test_hysteresis_nearly_the_amplitude_is_said():
    exp = simulate_relay_experiment(FOPDT(1.0, 10.0, 0.1), Relay(hysteresis=0.07), dt=0.005, duration=60.0)
    res = identify(exp.to_recording(), gain=1.0)
    assert any("barely switches" in w for w in res.warnings)


def test_one_clean_cycle_is_enough_with_a_warning():
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=9.0)
    res = identify(exp.to_recording(), gain=1.0, min_cycles=1)
    assert res.parameters["T1"] == pytest.approx(2.0, rel=1e-3)
    assert any("one more would cut" in w for w in res.warnings)


@pytest.mark.parametrize("method", ["harmonic", "fit"])
def test_a_gain_from_one_cycle_claims_no_precision_it_cannot_have(method):
    # the biased relay's gain is the mean of y over u's: one cycle has no spread to size its error
    log = firmware_log(HEATER, 20)
    short = Recording(t=log.t[:61], y=log.y[:61], u=log.u[:61])  # three periods from rest
    res = identify(short, operating_point=(0.0, 25.0), min_cycles=1, method=method)
    assert res.gain_source == "biased-relay"
    assert res.limit_cycle.cycles_used == 1
    assert math.isnan(res.uncertainty["K"])  # unknown, shown as '-', never a confident 0
    assert any("only 1 settled cycle" in w for w in res.warnings)


def test_exact_on_a_relay_that_drives_one_way_says_which_methods_do():
    from relaytune.exceptions import IdentificationError

    with pytest.raises(IdentificationError, match=r"low level is at the operating input u0 = 0.*harmonic or fit"):
        identify(firmware_log(HEATER, 50), operating_point=(0.0, 25.0), method="exact")


def test_contradicting_sidecar_hysteresis_is_reported_with_the_value_used():
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(hysteresis=0.02), dt=0.01, duration=60.0)
    meta = exp.metadata()
    meta["relay"] = {**meta["relay"], "hysteresis": 0.15}
    res = identify(Recording(t=exp.t, y=exp.y, u=exp.u, r=exp.r, metadata=meta), gain=1.0)
    assert any("0.15" in w and "using the measured" in w for w in res.warnings)
    assert res.parameters["D"] == pytest.approx(1.0, rel=2e-3)


def test_gain_of_the_wrong_sign_is_reported_and_the_data_followed():
    exp = simulate_relay_experiment(FOPDT(2.0, 2.0, 1.0), Relay(), dt=0.01, duration=60.0)
    res = identify(exp.to_recording(), gain=-2.0)
    assert res.parameters["K"] == pytest.approx(2.0, rel=1e-9)
    assert any("opposite sign" in w for w in res.warnings)


def test_identify_a_dataframe_as_a_recording():
    import pandas as pd

    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.01, duration=60.0)
    ref = identify(Recording(t=exp.t, y=exp.y, u=exp.u), gain=1.0)
    frame = pd.DataFrame({"time": exp.t, "y": exp.y, "u": exp.u})
    assert identify(frame, gain=1.0).parameters == ref.parameters
    # timestamps (a logger's wall clock) become seconds since the first sample
    stamped = pd.DataFrame({"y": exp.y, "u": exp.u},
                           index=pd.Timestamp("2026-01-01 12:00") + pd.to_timedelta(exp.t, unit="s"))
    res = identify(stamped, gain=1.0)
    assert res.parameters["T1"] == pytest.approx(2.0, rel=1e-4)
    assert res.parameters["D"] == pytest.approx(1.0, rel=1e-4)


def test_an_operating_point_the_recorded_rest_contradicts_is_reported():
    log = firmware_log(HEATER, 50)  # starts from rest at 25 degC, the heater on from t = 0
    res = identify(log, operating_point=(0.0, 20.0))
    note = [w for w in res.warnings if "starts flat at y =" in w]
    assert len(note) == 1
    # the rest read off the record: 25 degC to within the 10-bit ADC's step of 0.29
    y_rest = float(note[0].split("--operating-point 0,")[1].split(";")[0])
    assert y_rest == pytest.approx(25.0, abs=0.3)
    # with the rest given right, nothing to report, and K is the true one
    right = identify(log, operating_point=(0.0, 25.0))
    assert not any("starts flat" in w for w in right.warnings)
    assert right.parameters["K"] == pytest.approx(2.5, rel=0.01)


def test_a_log_with_jittered_timestamps_keeps_its_relay_levels(tmp_path):
    # Arduino-style millis() timestamps: resampling onto a uniform grid smears each switch over
    # one sample, which is a switch caught mid-way, not a third relay level
    from relaytune.io import read_experiment, write_experiment
    from relaytune.signals import measure_limit_cycle

    exp = simulate_relay_experiment(FOPDT(2.0, 5.0, 1.0), Relay(amplitude=1.0, bias=0.3), dt=0.02,
                                    duration=120.0)
    rng = np.random.default_rng(3)
    t = exp.t + rng.uniform(-0.004, 0.004, exp.t.size) * (np.arange(exp.t.size) > 0)
    path, _ = write_experiment(Recording(t=t, y=exp.y, u=exp.u), tmp_path / "millis.csv")
    with pytest.warns(UserWarning, match="resampled"):
        rec = read_experiment(path)
    lc = measure_limit_cycle(rec)
    assert (lc.u_high, lc.u_low) == pytest.approx((1.3, -0.7), abs=1e-9)
    assert not any("two-level" in w for w in lc.warnings)
    res = identify(rec)
    for name, true in (("K", 2.0), ("T1", 5.0), ("D", 1.0)):
        assert res.parameters[name] == pytest.approx(true, rel=0.01)
