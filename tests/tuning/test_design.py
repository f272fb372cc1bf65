"""Tuning that never crashes and never hides a warning: sign, delay-free and integrating
models, the Ms target, failing rules, and the benchmark batch."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, IFOPDT, IPDT, UnstableFOPDT, parse_plant_spec
from relaytune.relay import PID
from relaytune.tuning import (
    BENCHMARK_BATCH,
    RULES,
    LoopConditions,
    evaluate_closed_loop,
    optimize_pid,
    robustness,
    tune_pid,
)
from relaytune.tuning.objective import DesignProblem


@pytest.mark.parametrize(("direct", "reverse"), [
    (FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0),
     FOPDT(gain=-1.0, time_constant=5.0, dead_time=1.0)),
    (IPDT(gain=0.05, dead_time=10.0), IPDT(gain=-0.05, dead_time=10.0)),
])
def test_reverse_acting_plants_tune_to_the_mirror(direct, reverse):
    for rule in (r for r in RULES if r != "optimal"):   # ('optimal' is 'auto''s own path)
        try:
            a = tune_pid(direct, rule, evaluate=False)
        except InvalidParameterError:
            with pytest.raises(InvalidParameterError):
                tune_pid(reverse, rule, evaluate=False)
            continue
        b = tune_pid(reverse, rule, evaluate=False)
        assert (b.kp, b.ki, b.kd) == (-a.kp, -a.ki, -a.kd), rule
        assert b.tf == a.tf


def test_mirror_holds_with_asymmetric_actuator_headroom():
    # the controller of -G moves u the other way: its headroom is mirrored about u_op
    direct = FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0)
    reverse = FOPDT(gain=-1.0, time_constant=5.0, dead_time=1.0)
    loop = {"sample_time": 0.5, "output_limits": (0.0, 10.0), "operating_input": 3.0}
    a = tune_pid(direct, goal="no-overshoot", **loop)
    b = tune_pid(reverse, goal="no-overshoot", **loop)
    assert (b.kp, b.ki, b.kd) == pytest.approx((-a.kp, -a.ki, -a.kd), rel=1e-12)
    assert b.setpoint_weight == pytest.approx(a.setpoint_weight, abs=1e-12)
    assert b.ms == pytest.approx(a.ms, rel=1e-9)
    assert b.overshoot == pytest.approx(a.overshoot, abs=1e-9)


def test_reverse_acting_loop_is_stable_and_rejects_the_load():
    plant = FOPDT(gain=-2.0, time_constant=3.0, dead_time=0.5)
    t = tune_pid(plant)
    assert t.kp < 0
    assert t.ki < 0
    m = evaluate_closed_loop(plant, t.pid)
    assert m.stable
    assert abs(m.load.y[-1]) < 1e-4      # integral action brings the output back
    assert "reverse-acting" in " ".join(t.notes)


def test_delay_free_model_gets_a_controller_and_says_why():
    plant = FOPDT(gain=1.0, time_constant=5.0, dead_time=0.0)
    t = tune_pid(plant)
    assert t.rule == "optimal"
    assert t.design_model == "fopdt:K=1,T1=5,D=0.5"       # 10 % of the lag, assumed
    assert any("assumed dead time of 0.5 s" in w for w in t.warnings)
    assert t.margins.stable
    assert t.ms <= 1.6
    # the design is the one for the assumed dead time, and it is robust on the model
    ref = tune_pid(FOPDT(gain=1.0, time_constant=5.0, dead_time=0.5))
    assert (t.kp, t.ki, t.kd) == pytest.approx((ref.kp, ref.ki, ref.kd), rel=1e-9)
    # a sample time supplies part of the delay: h/2 is subtracted from the assumption
    s = tune_pid(plant, sample_time=0.4, evaluate=False)
    assert s.design_model == "fopdt:K=1,T1=5,D=0.3"


def test_delay_free_rules_name_the_rules_that_work():
    plant = FOPDT(gain=1.0, time_constant=5.0, dead_time=0.0)
    with pytest.raises(InvalidParameterError) as info:
        tune_pid(plant, "amigo")
    msg = str(info.value)
    assert msg.startswith("rule 'amigo' needs a model with dead time")
    assert "'auto'" in msg
    assert "'imc'" in msg
    assert "'lambda'" in msg
    assert "'simc' with `closed_loop_time`" in msg
    assert "'amigo'" not in msg.split("work for this model")[1]
    # and each named rule does work
    for rule in ("auto", "imc", "lambda"):
        assert tune_pid(plant, rule, evaluate=False).kp > 0
    assert tune_pid(plant, "simc", closed_loop_time=1.0, evaluate=False).kp == pytest.approx(5.0)


def test_rule_not_for_integrating_models_suggests_working_ones():
    with pytest.raises(InvalidParameterError) as info:
        tune_pid(IPDT(gain=1.0, dead_time=1.0), "imc")
    msg = str(info.value)
    assert "'imc'" in msg.split(";")[0]
    for rule in ("'simc'", "'amigo'", "'lambda'", "'auto'", "'zn'"):
        assert rule in msg
    assert "'cohen-coon'" not in msg


@pytest.mark.parametrize("target", [1.1, 1.3, 2.0])
def test_ms_target_is_met_on_the_model(target):
    for plant in (FOPDT(gain=1.0, time_constant=5.0, dead_time=1.0), IPDT(gain=1.0, dead_time=1.0)):
        t = tune_pid(plant, ms_target=target)
        assert t.ms <= target
        assert robustness(plant, t.pid).ms <= target * (1 + 1e-6)


def test_unreachable_ms_target_is_an_error_with_the_reachable_value():
    plant = UnstableFOPDT(gain=1.0, time_constant=2.0, dead_time=0.5)
    with pytest.raises(InvalidParameterError, match=r"most robust PID found has Ms = 1\.4"):
        tune_pid(plant, ms_target=1.3)
    assert tune_pid(plant, ms_target=2.0).ms <= 2.0


@pytest.mark.parametrize("plant", [IPDT(gain=0.05, dead_time=10.0),
                                   IFOPDT(gain=1.0, time_constant=2.0, dead_time=1.0)])
def test_integrating_plants(plant):
    # the rules stated for integrating processes apply; the self-regulating ones refuse
    for rule in ("simc", "simc-improved", "amigo", "lambda", "zn", "tl", "auto"):
        t = tune_pid(plant, rule)
        assert t.margins.stable, rule
        m = t.metrics
        # a load step at the input of an integrating process is rejected by the integral
        # action: the integrated error of a unit load is exactly -1/ki, so IAE >= 1/ki
        e = -m.load.y
        assert np.trapezoid(e, m.load.t) == pytest.approx(-1.0 / t.ki, rel=2e-3)
        assert m.iae_load >= 1.0 / t.ki * (1 - 2e-3)
    # the optimum beats every rule that is at least as robust
    auto = tune_pid(plant)
    for rule in ("simc", "simc-improved", "amigo", "lambda", "zn", "tl"):
        t = tune_pid(plant, rule)
        if t.ms <= auto.ms:
            assert auto.metrics.iae_load < t.metrics.iae_load, rule


def _grid_best(plant, ms_max, controller, n=14):
    """Brute force: the feasible point of least load IAE on a log grid around the optimum."""
    res = optimize_pid(plant, ms_max=ms_max, controller=controller)
    horizon = 1.0
    from relaytune.tuning.closed_loop import loop_horizon

    horizon = loop_horizon(plant, PID(kp=res.kp, ki=res.ki, kd=res.kd))
    prob = DesignProblem(plant, LoopConditions(), controller, 10.0, ms_max, horizon, None, 5000)
    x_opt = np.log(np.abs([res.kp, res.ki, res.kd][: prob.n_gains]))
    axes = [np.linspace(v - 1.2, v + 0.6, n) for v in x_opt]
    best = math.inf
    for x in itertools.product(*axes):
        x = np.array(x)
        if prob.feasible(x, rtol=0.0):
            best = min(best, prob.evaluate(x).iae_load)
    return res, prob.evaluate(x_opt).iae_load, best


@pytest.mark.parametrize("spec", [BENCHMARK_BATCH["P8 a=2"], BENCHMARK_BATCH["osc zeta=0.3"],
                                  BENCHMARK_BATCH["P6 L=0.5"]])
def test_optimum_is_not_beaten_by_a_grid_search(spec):
    plant = parse_plant_spec(spec)
    res, iae_opt, iae_grid = _grid_best(plant, 1.6, "pi", n=22)
    assert res.success
    assert iae_opt <= iae_grid * 1.005
    res, iae_opt, iae_grid = _grid_best(plant, 1.6, "pid", n=10)
    assert iae_opt <= iae_grid * 1.005


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BENCHMARK_BATCH))
def test_auto_is_robust_on_the_benchmark_batch(name):
    plant = parse_plant_spec(BENCHMARK_BATCH[name])
    t = tune_pid(plant, evaluate=False)
    assert t.rule == "optimal"
    assert t.warnings == ()
    m = robustness(plant, t.pid)
    assert m.stable
    assert m.ms <= 1.55 * 1.001


@pytest.mark.slow
@pytest.mark.parametrize("name", ["P1 T=50", "P2 T=20", "P6 L=0.1", "P8 a=2", "P9 T=2"])
def test_auto_is_close_to_the_optimum_for_the_target(name):
    # the 0.05 of Ms that 'auto' keeps for model error costs up to 17 % of load IAE on the
    # lag-dominant members (IAE falls steeply with Ms there), little elsewhere; the
    # benchmark (docs/benchmarks.md, autotune) shows every member
    plant = parse_plant_spec(BENCHMARK_BATCH[name])
    t = tune_pid(plant)
    best = optimize_pid(plant, ms_max=1.6)
    assert t.metrics.iae_load <= 1.2 * evaluate_closed_loop(plant, best.pid()).iae_load
