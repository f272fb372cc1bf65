"""Ms-constrained IAE optimisation, the 'auto' recommendation and the Tuning result."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from relaytune.exceptions import InvalidParameterError, NotApplicableError
from relaytune.plants import FOPDT, IFOPDT, IPDT, SOPDT
from relaytune.relay import PID
from relaytune.tuning import (
    evaluate_closed_loop,
    optimize_pid,
    recommend_rule,
    robustness,
    tune_all,
    tune_pid,
)

PLANT = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)


def test_pi_optimum_agrees_with_a_search_along_the_ms_boundary():
    # second algorithm: the optimum lies on Ms = 1.6; parametrise that boundary by kp, find ki
    # on it by root finding, and minimise the simulated IAE over kp with a scalar search
    res = optimize_pid(PLANT, ms_max=1.6, controller="pi")
    assert res.success
    assert robustness(PLANT, res.pid()).ms == pytest.approx(1.6, abs=2e-3)

    def iae(pid):
        return evaluate_closed_loop(PLANT, pid, duration=40.0, dt=0.01).iae_load

    def ki_on_boundary(kp):
        return brentq(lambda ki: robustness(PLANT, PID(kp=kp, ki=ki)).ms - 1.6, 0.05, 1.2,
                      xtol=1e-6)

    ref = minimize_scalar(lambda kp: iae(PID(kp=kp, ki=ki_on_boundary(kp))),
                          bounds=(0.2, 0.8), method="bounded", options={"xatol": 1e-3})
    assert iae(res.pid()) == pytest.approx(ref.fun, rel=5e-3)
    assert res.kp == pytest.approx(ref.x, rel=0.05)


def test_pid_beats_pi_and_respects_constraint_on_integrating_plant():
    plant = IPDT(gain=1.0, dead_time=1.0)
    pi = optimize_pid(plant, ms_max=1.6, controller="pi")
    pid = optimize_pid(plant, ms_max=1.6, controller="pid")
    for r in (pi, pid):
        m = robustness(plant, r.pid())
        assert m.stable
        assert m.ms <= 1.6 * 1.003
    assert pid.iae < 0.7 * pi.iae
    assert pid.tf == pytest.approx(pid.kd / (10 * pid.kp))


def test_auto_close_to_optimum_with_reason():
    plant = SOPDT(gain=1.0, time_constant=2.0, time_constant2=0.5, dead_time=0.3)
    best = optimize_pid(plant, ms_max=1.6)
    auto = tune_pid(plant)
    assert auto.rule == "optimal"
    assert auto.form == "parallel"
    # half rule: T = 2.25, L = 0.55 -> tau = 0.196
    assert "lag-dominant" in auto.reason
    assert "Ms <= 1.55" in auto.reason
    assert auto.ms <= 1.55 * 1.003
    iae_auto = evaluate_closed_loop(plant, auto.pid).iae_load
    iae_best = evaluate_closed_loop(plant, best.pid()).iae_load
    assert iae_best <= iae_auto <= 1.3 * iae_best
    assert auto.metrics.iae_load == pytest.approx(iae_auto)


def test_recommend_rule_regimes():
    assert recommend_rule(FOPDT(gain=1.0, time_constant=9.0, dead_time=1.0)).regime == "lag-dominant"
    c = recommend_rule(FOPDT(gain=1.0, time_constant=0.1, dead_time=0.9))
    assert c.regime == "dead-time-dominant"
    assert c.tau == pytest.approx(0.9)
    assert "PI" in c.reason
    assert recommend_rule(IPDT(gain=1.0, dead_time=1.0)).regime == "integrating"
    assert recommend_rule(PLANT, ms_target=1.25).model_ms == pytest.approx(1.2)


def test_auto_falls_back_to_simc(monkeypatch):
    from relaytune.tuning import _designer

    def fail(*args, **kwargs):
        raise NotApplicableError("no feasible start")

    monkeypatch.setattr(_designer, "optimize_pid", fail)
    t = tune_pid(PLANT, controller="pi", evaluate=False)
    assert t.rule == "simc"
    assert "fallback" in t.reason
    assert (t.kp, t.ki) == pytest.approx((0.5, 0.5))
    with pytest.raises(InvalidParameterError, match=r"'optimal' found no controller.*exists"):
        tune_pid(PLANT, "optimal", evaluate=False)


def test_a_wrong_argument_inside_a_design_is_not_taken_for_an_inapplicable_rule(monkeypatch):
    # only NotApplicableError means "fall back / try the next rule": a plain
    # InvalidParameterError from our own call (a bug) must surface unchanged, not be
    # replaced by the SIMC fallback, decorated with suggestions or skipped by tune_all
    from relaytune.tuning import _designer

    def wrong(*args, **kwargs):
        raise InvalidParameterError("`ms_max` must be > 1; got 0.5.")

    monkeypatch.setattr(_designer, "optimize_pid", wrong)
    for call in (lambda: tune_pid(PLANT, controller="pi", evaluate=False),
                 lambda: tune_all(PLANT, controller="pi", evaluate=False, rules=("simc", "auto"))):
        with pytest.raises(InvalidParameterError) as info:
            call()
        assert type(info.value) is InvalidParameterError
        assert str(info.value) == "`ms_max` must be > 1; got 0.5."


def test_refusals_by_the_model_are_not_applicable_errors():
    from relaytune.plants import UnstableFOPDT
    from relaytune.tuning.design import assumed_dead_time
    from relaytune.tuning.rules_model import reduce_model

    refusals = [
        lambda: reduce_model(UnstableFOPDT(gain=1.0, time_constant=2.0, dead_time=0.5)),
        lambda: tune_pid(IPDT(gain=1.0, dead_time=1.0), "imc", evaluate=False),
        lambda: tune_pid(PLANT, "pessen", controller="pi", evaluate=False),
        lambda: tune_pid(PLANT, "auto", controller="p", evaluate=False),
        lambda: tune_pid(FOPDT(gain=1.0, time_constant=1.0), "amigo", evaluate=False),
        lambda: optimize_pid(UnstableFOPDT(gain=1.0, time_constant=1.0, dead_time=1.5),
                             controller="pi", ms_max=1.2),
        lambda: assumed_dead_time(IPDT(gain=1.0), None),
        lambda: FOPDT(gain=1.0, time_constant=1.0).ultimate_point(),   # NoCrossoverError
        # a PID keeps the lag of a delay-free IFOPDT: no dead time for lambda's default
        # (was a ZeroDivisionError, also inside every suggestion list for this model)
        lambda: tune_pid(IFOPDT(gain=1.0, time_constant=1.0), "lambda", evaluate=False),
    ]
    for refuse in refusals:
        with pytest.raises(NotApplicableError):
            refuse()
    assert set(tune_all(IFOPDT(gain=1.0, time_constant=1.0), evaluate=False)) == {"auto"}
    # a bad argument stays a plain InvalidParameterError
    for bad in (lambda: tune_pid(PLANT, "simc", controller="pd"),
                lambda: tune_pid(PLANT, "simc", closed_loop_time=-1.0)):
        with pytest.raises(InvalidParameterError) as info:
            bad()
        assert not isinstance(info.value, NotApplicableError)


def test_tuning_to_dict_is_json_and_consistent():
    t = tune_pid(SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0), "simc")
    d = t.to_dict()
    text = json.dumps(d, allow_nan=True)
    assert json.loads(text)["rule"] == "simc"
    assert d["Ms"] == pytest.approx(robustness(
        SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0), t.pid).ms)
    assert set(d["margins"]) >= {"gm", "pm", "ms"}
    assert set(d["metrics"]) >= {"iae_load", "overshoot", "rise_time", "settling_time"}
    assert d["form"] == "series"
    assert d["stated"]["td"] == pytest.approx(1.0)
    # the parallel gains reproduce the stated series controller
    s = 1j * np.array([0.1, 1.0, 10.0])
    st = d["stated"]
    series = st["kc"] * (1 + 1 / (st["ti"] * s)) * (1 + st["td"] * s)
    np.testing.assert_allclose(d["kp"] + d["ki"] / s + d["kd"] * s, series, rtol=1e-12)
    assert t.plot() is not None
    assert t.margins.plot(SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0),
                          t.pid) is not None


def test_optimize_bad_inputs():
    with pytest.raises(InvalidParameterError, match="`ms_max` must be > 1"):
        optimize_pid(PLANT, ms_max=1.0)
    with pytest.raises(InvalidParameterError, match="`controller` must be one of"):
        optimize_pid(PLANT, controller="pd")
    with pytest.raises(InvalidParameterError, match="needs integral action"):
        optimize_pid(PLANT, initial=(1.0, 0.0, 0.0))
    with pytest.raises(InvalidParameterError, match="tunes 'pi' or 'pid'"):
        tune_pid(PLANT, "auto", controller="p")


def test_open_loop_unstable_plant_is_stabilised():
    # K e^{-Ds}/(T s - 1): the controller sign follows kp K > 1, not G(0) = -K; stability is
    # checked independently on python-control's closed-loop poles with a Padé delay
    import control

    from relaytune.plants import UnstableFOPDT

    plant = UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=1.0)
    t = tune_pid(plant, evaluate=False)
    assert t.kp > 0
    s = control.tf("s")
    c = t.kp + t.ki / s + t.kd * s / (t.tf * s + 1)
    loop = c * plant.to_control(pade_order=8)
    assert np.all(control.poles(control.feedback(loop, 1)).real < 0)
    assert robustness(plant, t.pid).ms <= 1.55 * 1.003


def test_tune_all_skips_inapplicable_rules():
    from relaytune.tuning import tune_all

    got = tune_all(IPDT(gain=1.0, dead_time=1.0), controller="pi", evaluate=False)
    assert "imc" not in got
    assert "cohen-coon" not in got
    assert "pessen" not in got
    assert got["simc"].kp == pytest.approx(0.5)          # 1/(k (tau_c + L)) = 1/2
    assert got["auto"].rule == "optimal"
    with pytest.raises(InvalidParameterError, match="`rules` must be one of"):
        tune_all(PLANT, rules=("simc", "bogus"))
