"""Controller export: each target's own discrete update, written out here as its project's code
does it, must reproduce relaytune's continuous parallel PID (per-second gains, output scale)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT
from relaytune.relay import PID
from relaytune.tuning import robustness, tune_pid
from relaytune.tuning.export import MARLIN_PID_K1, export_gains

# a heater tuned in percent of full power: kp %/degC, ki %/(degC s), kd % s/degC
G = {"kp": 2.0, "ki": 0.05, "kd": 10.0, "tf": 2.0}
SPAN = 100.0
E0, RAMP = 3.0, 0.2     # a constant error of 3 degC, then the temperature rising at 0.2 degC/s


def _ours(n_const, dt):
    """Our continuous PID on those signals: P and I exactly, D at steady state of the ramp."""
    p_i = G["kp"] * E0 + G["ki"] * E0 * n_const * dt
    d_ramp = -G["kd"] * RAMP
    return p_i, d_ramp


def _signals(dt, n_const=40, n_ramp=400):
    y_const = np.full(n_const, 20.0)          # setpoint 23: error 3
    y_ramp = 20.0 + RAMP * dt * np.arange(1, n_ramp + 1)
    return 23.0, y_const, y_ramp


def test_marlin_m301_through_marlins_update():
    dt = 0.16384
    e = export_gains(G, "marlin", output_range=(0, SPAN), sample_period=dt)
    assert e.text.startswith("M301 P")
    P, I, D = e.gains["P"], e.gains["I"], e.gains["D"]
    # PID_t::get_pid_output: Ki, Kd stored scaled by PID_dT; error summed per sample; the
    # derivative of the measurement filtered with PID_K2 = 1 - PID_K1
    ki_int, kd_int, k2 = I * dt, D / dt, 1.0 - MARLIN_PID_K1
    target, y_const, y_ramp = _signals(dt)
    i_state, work_d, prev = 0.0, 0.0, y_const[0]
    for y in y_const:
        err = target - y
        i_state += err
        work_d += k2 * (kd_int * (prev - y) - work_d)
        prev = y
    out = P * err + ki_int * i_state + work_d
    p_i, d_ramp = _ours(len(y_const), dt)
    assert out * SPAN / 255 == pytest.approx(p_i, rel=1e-12)
    for y in y_ramp:
        work_d += k2 * (kd_int * (prev - y) - work_d)
        prev = y
    assert work_d * SPAN / 255 == pytest.approx(d_ramp, rel=1e-6)


def test_klipper_section_through_klippers_control_pid():
    dt = 0.3
    e = export_gains(G, "klipper", output_range=(0, SPAN), sample_period=dt)
    assert e.text.splitlines()[:2] == ["[extruder]", "control: pid"]
    # ControlPID: gains / PID_PARAM_BASE (255), trapezoidal integral, smoothed -dT/dt
    kp, ki, kd = (e.gains[k] / 255.0 for k in ("pid_Kp", "pid_Ki", "pid_Kd"))
    smooth = 1.0 + e.gains["smooth_time"] / dt
    target, y_const, y_ramp = _signals(dt)
    int_sum, prev_err, prev_der, prev_temp = 0.0, target - y_const[0], 0.0, y_const[0]
    for y in y_const:
        err = target - y
        i = int_sum + (prev_err + err) / 2 * dt
        dc = ((smooth - 1) * prev_der + (-(y - prev_temp) / dt)) / smooth
        o = kp * err + ki * i + kd * dc
        int_sum, prev_err, prev_der, prev_temp = i, err, dc, y
    p_i, d_ramp = _ours(len(y_const), dt)
    assert o * SPAN == pytest.approx(p_i, rel=1e-12)
    for y in y_ramp:
        prev_der = ((smooth - 1) * prev_der + (-(y - prev_temp) / dt)) / smooth
        prev_temp = y
    assert kd * prev_der * SPAN == pytest.approx(d_ramp, rel=1e-6)
    # Klipper's smoothing is a first-order filter of time constant smooth_time = our tf
    assert e.gains["smooth_time"] == G["tf"]


def test_esphome_block_through_esphomes_pid_controller():
    dt = 1.0
    e = export_gains(G, "esphome", output_range=(0, SPAN), sample_period=dt, setpoint=60.0)
    assert "  - platform: pid" in e.text
    assert "default_target_temperature: 60" in e.text
    kp, ki, kd, n = (e.gains[k] for k in ("kp", "ki", "kd", "derivative_averaging_samples"))
    assert n == 5  # a moving average of 1 + 2 tf/dt samples delays like the tf filter
    # PIDController::update: kp e, accumulated ki e dt, kd de/dt averaged over n samples
    target, y_const, y_ramp = _signals(dt)
    acc, prev_e, window = 0.0, target - y_const[0], []
    for y in y_const:
        err = target - y
        acc += err * dt * ki
        window = ([*window, (err - prev_e) / dt])[-n:]
        prev_e = err
    out = kp * err + acc + kd * sum(window) / len(window)
    p_i, d_ramp = _ours(len(y_const), dt)
    assert out * SPAN == pytest.approx(p_i, rel=1e-12)
    for y in y_ramp:
        err = target - y
        window = ([*window, (err - prev_e) / dt])[-n:]
        prev_e = err
    assert kd * sum(window) / len(window) * SPAN == pytest.approx(d_ramp, rel=1e-6)


def test_arduino_pid_v1_through_its_compute():
    dt = 0.5
    e = export_gains(G, "arduino-pid", output_range=(0, SPAN), sample_period=dt)
    assert "myPID.SetSampleTime(500);" in e.text
    # SetTunings: ki = Ki * SampleTimeInSec, kd = Kd / SampleTimeInSec; Compute: outputSum += ki
    # error; output = kp error + outputSum - kd dInput
    Kp, Ki, Kd = e.gains["Kp"], e.gains["Ki"], e.gains["Kd"]
    ki, kd = Ki * dt, Kd / dt
    target, y_const, y_ramp = _signals(dt)
    output_sum, last = 0.0, y_const[0]
    for y in y_const:
        err = target - y
        output_sum += ki * err
        out = Kp * err + output_sum - kd * (y - last)
        last = y
    p_i, d_ramp = _ours(len(y_const), dt)
    assert out * SPAN / 255 == pytest.approx(p_i, rel=1e-12)
    y = y_ramp[0]
    assert -kd * (y - last) * SPAN / 255 == pytest.approx(d_ramp, rel=1e-6)


def test_json_and_robustness_as_run():
    model = FOPDT(0.8, 120.0, 20.0)
    tuning = tune_pid(model, "simc")
    e = export_gains(tuning, "json", model=model, output_range=(0, 100))
    doc = json.loads(e.text)
    assert doc["gains"]["kp"] == tuning.kp
    assert doc["per_unit_output"]["ki"] == pytest.approx(tuning.ki / 100)
    ms = robustness(model, PID(kp=tuning.kp, ki=tuning.ki, kd=tuning.kd, tf=tuning.tf)).ms
    assert e.ms_continuous == pytest.approx(ms)
    # a slow controller on a fast loop: half a sample of delay costs robustness, and says so
    slow = export_gains(tuning, "esphome", model=model, output_range=(0, 100), sample_period=15.0)
    assert slow.ms_as_run > 1.1 * slow.ms_continuous
    assert any("less robust" in n for n in slow.notes)
    fast = export_gains(tuning, "marlin", model=model, output_range=(0, 100))
    assert fast.ms_as_run == pytest.approx(fast.ms_continuous, rel=0.05)


def test_errors_and_assumptions():
    with pytest.raises(InvalidParameterError, match="`format`"):
        export_gains(G, "smoothieware")
    with pytest.raises(InvalidParameterError, match="`output_range`"):
        export_gains(G, "marlin", output_range="100,0")
    with pytest.raises(InvalidParameterError, match="whole milliseconds"):
        export_gains(G, "arduino-pid", sample_period=0.0005)
    with pytest.raises(InvalidParameterError, match="`gains`"):
        export_gains(3.0, "marlin")
    e = export_gains(G, "marlin")
    assert any("fraction of full output" in n for n in e.notes)
    assert math.isnan(e.ms_continuous)


def test_cli_tune_export(capsys):
    from relaytune.cli.main import main

    assert main(["tune", "--plant", "fopdt:K=0.8,T1=120,D=20", "--rule", "simc", "--export", "marlin",
                 "--export-output-range", "0,100"]) == 0
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("M301 "))
    tuning = tune_pid(FOPDT(0.8, 120.0, 20.0), "simc")
    assert line == export_gains(tuning, "marlin", output_range=(0, 100)).text
    assert main(["tune", "--plant", "fopdt:K=0.8,T1=120,D=20", "--export", "klipper", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["export"]["format"] == "klipper"
    assert doc["export"]["text"].startswith("[extruder]")
