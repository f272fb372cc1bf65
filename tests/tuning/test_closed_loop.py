"""Closed-loop metrics against python-control responses and closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError, NotApplicableError
from relaytune.plants import FOPDT, IPDT, LagCascade
from relaytune.relay import PID, simulate_relay_experiment
from relaytune.tuning import evaluate_closed_loop


def _reference(plant, pid, horizon):
    """Load and setpoint responses of the continuous loop from python-control."""
    s = control.tf("s")
    c = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1)
    g = plant.to_control()
    t = np.linspace(0.0, horizon, 8_001)
    y_load = control.step_response(control.feedback(g, c), t).outputs
    y_sp = control.step_response(control.feedback(c * g, 1), t).outputs
    return t, np.squeeze(y_load), np.squeeze(y_sp)


def test_load_response_matches_python_control_pid():
    # derivative on the measurement: the load response is G/(1 + C G) for any setpoint weights
    plant = LagCascade(gain=1.0, time_constants=(1.0, 0.5, 0.25))
    pid = PID(kp=2.0, ki=1.2, kd=0.8, tf=0.08)
    m = evaluate_closed_loop(plant, pid, duration=40.0, dt=1e-3)
    t, y_load, _ = _reference(plant, pid, 40.0)
    assert m.iae_load == pytest.approx(np.trapezoid(np.abs(y_load), t), rel=2e-3)
    assert m.ise_load == pytest.approx(np.trapezoid(y_load**2, t), rel=2e-3)
    assert m.peak_load == pytest.approx(np.max(np.abs(y_load)), rel=2e-3)


def test_setpoint_response_matches_python_control_pi():
    plant = LagCascade(gain=1.0, time_constants=(1.0, 1.0))
    pid = PID(kp=2.0, ki=1.0)
    m = evaluate_closed_loop(plant, pid, duration=30.0, dt=1e-3)
    t, _, y_sp = _reference(plant, pid, 30.0)
    info = control.step_info(y_sp, t, SettlingTimeThreshold=0.02, RiseTimeLimits=(0.1, 0.9))
    assert m.overshoot == pytest.approx(info["Overshoot"] / 100.0, rel=5e-3)
    assert m.rise_time == pytest.approx(info["RiseTime"], rel=5e-3)
    assert m.settling_time == pytest.approx(info["SettlingTime"], rel=1e-2)
    assert m.iae_setpoint == pytest.approx(np.trapezoid(np.abs(1 - y_sp), t), rel=2e-3)
    # peak control effort of a PI on a unit step: kp at t = 0+
    assert m.peak_control == pytest.approx(max(2.0, float(np.max(np.abs(m.setpoint.u)))))
    assert m.setpoint.u[0] == pytest.approx(2.0)


def test_closed_form_iae_with_dead_time():
    # G = e^{-s}/s with P control k after a unit setpoint step: y'(t) = k e(t - 1), so
    # 1 = y(inf) = k * integral of e; for k D < 1/e (here k = 0.3) e(t) >= 0, so IAE = 1/k
    from relaytune.plants import IPDT

    # (the loop is sampled: the held-input identity gives sum(e) dt = 1/k, the continuous
    # integral differs by dt/2, hence the small dt)
    m = evaluate_closed_loop(IPDT(gain=1.0, dead_time=1.0), PID(kp=0.3), dt=1e-3, duration=60.0)
    assert m.iae_setpoint == pytest.approx(1.0 / 0.3, rel=2e-4)
    assert m.overshoot == 0.0


def test_matches_public_simulator_and_reports_instability():
    plant = FOPDT(gain=1.0, time_constant=1.0, dead_time=0.5)
    pid = PID(kp=1.0, ki=1.0, kd=0.2)
    m = evaluate_closed_loop(plant, pid, duration=20.0, dt=0.01)
    exp = simulate_relay_experiment(plant, None, pid=pid, dt=0.01, duration=20.0,
                                    load_disturbance=(0.0, 1.0))
    np.testing.assert_array_equal(m.load.y, exp.y_true)
    bad = evaluate_closed_loop(plant, PID(kp=5.0, ki=5.0))
    assert bad.stable is False
    assert math.isinf(bad.iae_load)
    assert bad.to_dict()["stable"] is False


def test_output_limits_and_setpoint_weight():
    plant = FOPDT(gain=1.0, time_constant=1.0, dead_time=0.2)
    pid = PID(kp=3.0, ki=2.0)
    free = evaluate_closed_loop(plant, pid)
    lim = evaluate_closed_loop(plant, pid, output_limits=(-1.5, 1.5))
    assert free.peak_control > 3.0            # kp e(0+) = 3, then the integral adds
    assert lim.peak_control == pytest.approx(1.5)
    assert lim.iae_setpoint > free.iae_setpoint
    weighted = evaluate_closed_loop(plant, pid, setpoint_weight=0.0)
    assert weighted.overshoot < free.overshoot
    # the load response does not depend on the setpoint weight
    assert weighted.iae_load == pytest.approx(free.iae_load, rel=1e-12)


def test_plots_and_bad_inputs():
    m = evaluate_closed_loop(FOPDT(gain=1.0, time_constant=1.0, dead_time=0.5), PID(kp=0.5, ki=0.5))
    assert m.plot() is not None
    assert m.load.plot() is not None
    with pytest.raises(InvalidParameterError, match="must be non-zero"):
        evaluate_closed_loop(FOPDT(gain=1.0, time_constant=1.0), PID(kp=1.0), load_step=0.0)
    with pytest.raises(InvalidParameterError, match="`duration` must be > 0"):
        evaluate_closed_loop(FOPDT(gain=1.0, time_constant=1.0), PID(kp=1.0), duration=-1.0)
    with pytest.raises(InvalidParameterError, match="`pid` must be a relaytune PID"):
        evaluate_closed_loop(FOPDT(gain=1.0, time_constant=1.0), 1.0)


def test_a_sample_time_that_does_not_fit_the_loops_own_test_does_not_apply():
    # no lag, dead time or integral action: the default test is 1e-9 s long, so a sample
    # time cannot be simulated on it; tune_all leaves such a rule out (tune_pid says why)
    from relaytune.tuning import LoopConditions, tune_all, tune_pid

    plant, pid = IPDT(gain=0.5), PID(kp=1.0)
    with pytest.raises(NotApplicableError, match=r"no time scale of its own"):
        evaluate_closed_loop(plant, pid, sample_time=0.05)
    m = evaluate_closed_loop(plant, pid, sample_time=0.05, duration=1.0)
    assert m.stable
    assert m.setpoint.t[1] == pytest.approx(0.05)
    with pytest.raises(InvalidParameterError) as info:   # a duration given too short is bad input
        evaluate_closed_loop(plant, pid, sample_time=0.05, duration=0.05)
    assert not isinstance(info.value, NotApplicableError)
    cond = LoopConditions(sample_time=0.05)
    with pytest.raises(NotApplicableError, match=r"no time scale of its own"):
        tune_pid(plant, "zn", controller="p", conditions=cond)
    assert "zn" not in tune_all(plant, controller="p", conditions=cond)
