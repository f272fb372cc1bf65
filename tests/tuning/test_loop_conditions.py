"""Tuning for the loop as it runs: sample time, output limits, setpoint weight, noise, goal."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import PID
from relaytune.tuning import (
    LoopConditions,
    evaluate_closed_loop,
    robustness,
    tune_pid,
    u_noise_std,
)

#: the heater of docs/benchmarks.md ## autotune: 2.5 degC per % of power, 120 s lag, 15 s dead
#: time, a 0-100 % actuator at 40 % for the operating point, read every second with 0.2 degC noise
HEATER = FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0)
HEATER_LOOP = {"sample_time": 1.0, "output_limits": (0.0, 100.0), "operating_input": 40.0,
               "noise_std": 0.2}


def _reference_loop(K, T, m, h, pid, u0, limits, sp, n):
    """Pure-Python sampled loop: ZOH first-order plant with an m-sample dead time and the
    PID's documented difference equations (P on b r - y, integral of past errors,
    backward-Euler derivative on -y, back-calculation anti-windup)."""
    a = math.exp(-h / T)
    x = 0.0
    ring = [0.0] * m
    i_term = d_term = 0.0
    y_prev = 0.0
    tt = pid.effective_tracking_time
    ys, us = [], []
    for k in range(n):
        y = x
        if k == 0:
            y_prev = y
        d_term = (pid.tf * d_term - pid.kd * (y - y_prev)) / (pid.tf + h)
        v_unsat = u0 + pid.kp * (pid.setpoint_weight * sp - y) + i_term + d_term
        v = min(max(v_unsat, limits[0]), limits[1])
        i_term += pid.ki * h * (sp - y) + h / tt * (v - v_unsat)
        y_prev = y
        ring.append(v - u0)
        x = a * x + K * (1 - a) * ring.pop(0)
        ys.append(y)
        us.append(v)
    return np.array(ys), np.array(us)


def test_saturating_setpoint_step_matches_a_reference_with_anti_windup():
    pid = PID(kp=4.0, ki=0.8, kd=1.0, tf=0.2, setpoint_weight=0.6)
    h, m = 0.1, 5
    plant = FOPDT(gain=1.0, time_constant=2.0, dead_time=m * h)
    got = evaluate_closed_loop(plant, pid, setpoint_step=2.0, output_limits=(0.0, 3.0),
                               operating_input=1.0, sample_time=h, duration=30.0)
    y, u = _reference_loop(1.0, 2.0, m, h, pid, 1.0, (0.0, 3.0), 2.0, got.setpoint.t.size)
    np.testing.assert_allclose(got.setpoint.y, y, atol=1e-12)
    np.testing.assert_allclose(got.setpoint.u, u, atol=1e-12)
    assert got.saturated
    assert got.setpoint.u.max() == pytest.approx(3.0)
    assert got.setpoint.u_limits == (0.0, 3.0)
    # the limits do matter: the unlimited loop is faster
    free = evaluate_closed_loop(plant, pid, setpoint_step=2.0, sample_time=h, duration=30.0)
    assert not free.saturated
    assert got.iae_setpoint > 1.05 * free.iae_setpoint


def test_loop_conditions_validate_and_derive():
    c = LoopConditions(output_limits=(0.0, 100.0), operating_input=30.0)
    assert c.deviation_limits == (-30.0, 70.0)
    # more headroom above: the load pushes u up-side, the set-point step asks for +20 %
    sp, ld = c.steps(FOPDT(gain=2.5, time_constant=1.0))
    assert (sp, ld) == pytest.approx((2.5 * 20.0, -10.0))
    sp, _ = c.steps(FOPDT(gain=-2.5, time_constant=1.0))
    assert sp == pytest.approx(-50.0)
    assert LoopConditions().steps(FOPDT()) == (1.0, 1.0)
    assert LoopConditions(goal="no-overshoot").overshoot_bound == 0.02
    for kwargs, message in [
        ({"output_limits": (1.0, 0.0)}, "low < high"),
        ({"output_limits": (0.0, 1.0), "operating_input": 1.0}, "inside `output_limits`"),
        ({"setpoint_weight": 1.5}, r"\[0, 1\]"),
        ({"noise_std": 0.1}, "give `sample_time`"),
        ({"goal": "fast"}, "`goal` must be one of"),
        ({"sample_time": -1.0}, "`sample_time`"),
        ({"setpoint_step": 0.0}, "non-zero"),
    ]:
        with pytest.raises(InvalidParameterError, match=message):
            LoopConditions(**kwargs)
    with pytest.raises(InvalidParameterError, match="not both"):
        tune_pid(HEATER, conditions=LoopConditions(), sample_time=1.0)


def test_sampled_design_meets_ms_where_the_continuous_one_does_not():
    # coarse sampling (D = 4 h): the continuous design run by a digital controller loses its
    # robustness; the design of the sampled loop keeps it, checked on python-control's
    # discrete loop (ZOH plant, z^-4, the controller's own z-domain form)
    h = 0.25
    plant = SOPDT(gain=1.0, time_constant=3.0, time_constant2=0.5, dead_time=4 * h)
    cont = tune_pid(plant)
    samp = tune_pid(plant, sample_time=h)
    num, den = plant._polynomials()
    gd = control.c2d(control.tf(num.tolist(), den.tolist()), h, "zoh") * control.tf(
        [1.0], [1.0, 0.0, 0.0, 0.0, 0.0], h)
    z = np.exp(1j * np.linspace(1e-4, np.pi, 200_001))

    def ms(t):
        return float(np.max(1.0 / np.abs(1.0 + (t.pid.to_control(sample_time=h) * gd)(z))))

    assert ms(cont) > 1.62
    assert ms(samp) <= 1.55 * 1.001
    assert samp.ms == pytest.approx(ms(samp), rel=1e-4)
    assert samp.tf >= h
    assert "sampled loop" in " ".join(samp.notes)


def test_filter_never_faster_than_the_sampling():
    for rule in ("auto", "amigo", "zn"):
        t = tune_pid(HEATER, rule, sample_time=1.0, evaluate=False)
        assert t.tf >= 1.0
        assert t.kd > 0
    # and the continuous design of the issue had tf = 0.62 s < 1 s
    assert tune_pid(HEATER, evaluate=False).tf < 1.0


@pytest.fixture(scope="module")
def heater():
    """The heater tuned for each goal (one optimisation each, shared by the tests)."""
    return {g: tune_pid(HEATER, goal=g, **HEATER_LOOP) for g in ("load", "setpoint", "no-overshoot")}


@pytest.mark.parametrize("goal", ["load", "setpoint", "no-overshoot"])
def test_goals_are_honoured_on_the_heater(heater, goal):
    t = heater[goal]
    loop = t.conditions
    sp, ld = loop.steps(HEATER)
    # an independent run of the public simulator with the same discrete PID and limits
    m = evaluate_closed_loop(HEATER, t.pid, setpoint_step=sp, load_step=ld, sample_time=1.0,
                             output_limits=(0.0, 100.0), operating_input=40.0)
    assert m.overshoot == pytest.approx(t.overshoot, abs=1e-9)
    assert robustness(HEATER, t.pid, sample_time=1.0).ms <= 1.55 * 1.001
    assert t.tf >= 1.0
    if goal == "no-overshoot":
        assert t.overshoot <= 0.02 + 1e-4
    if goal == "setpoint":
        assert t.overshoot <= 0.10 + 1e-4
        assert m.iae_setpoint < heater["load"].metrics.iae_setpoint
    assert t.warnings == ()
    assert t.u_noise == pytest.approx(u_noise_std(HEATER, t.pid, sample_time=1.0, noise_std=0.2))
    assert t.u_noise_share == pytest.approx(t.u_noise / 100.0)


def test_load_goal_has_the_least_load_iae(heater):
    iae = {g: t.metrics.iae_load for g, t in heater.items()}
    assert iae["load"] <= min(iae.values()) * 1.001


def test_noise_above_the_budget_warns_and_the_optimiser_keeps_within_it(heater):
    loop = dict(HEATER_LOOP, noise_std=2.0)
    zn = tune_pid(HEATER, "zn", **loop)
    assert zn.u_noise_share > 0.10
    assert any("noise in u" in w for w in zn.warnings)
    auto = tune_pid(HEATER, **loop)
    assert auto.u_noise_share <= 0.10 * 1.001
    assert not any("noise in u" in w for w in auto.warnings)
    # the budget costs load IAE: the design without noise is faster
    assert auto.metrics.iae_load > heater["load"].metrics.iae_load


def test_rule_with_no_overshoot_goal_picks_the_setpoint_weight():
    t = tune_pid(SOPDT(gain=1.0, time_constant=2.0, time_constant2=0.5, dead_time=0.3), "simc",
                 goal="no-overshoot")
    assert 0.0 <= t.setpoint_weight < 1.0
    assert t.overshoot <= 0.02 + 1e-4
    plain = tune_pid(SOPDT(gain=1.0, time_constant=2.0, time_constant2=0.5, dead_time=0.3), "simc")
    assert (t.kp, t.ki, t.kd) == (plain.kp, plain.ki, plain.kd)
    assert plain.overshoot > 0.02


def test_to_dict_carries_the_loop_and_the_new_predictions(heater):
    import json

    t = heater["no-overshoot"]
    d = json.loads(json.dumps(t.to_dict()))
    assert d["schema_version"] == 2
    assert d["conditions"]["sample_time"] == 1.0
    assert d["conditions"]["output_limits"] == [0.0, 100.0]
    assert d["conditions"]["goal"] == "no-overshoot"
    assert d["overshoot"] == pytest.approx(t.metrics.overshoot)
    assert d["u_noise"] == pytest.approx(t.u_noise)
    assert d["setpoint_weight"] == pytest.approx(t.setpoint_weight)
    assert d["warnings"] == []
