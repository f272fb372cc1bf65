"""python-control systems in, python-control controllers out: checked against python-control."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import (
    FOPDT,
    IFOPDT,
    IPDT,
    SOPDT,
    LagCascade,
    TransferFunctionPlant,
    UnstableFOPDT,
    as_plant,
    plant_from_control,
)
from relaytune.relay import PID
from relaytune.tuning import robustness, tune_pid

W = np.geomspace(1e-3, 1e2, 200)


def _delayed(sys, delay, w):
    return sys(1j * w) * np.exp(-1j * w * delay)


@pytest.mark.parametrize(("num", "den", "delay", "expected"), [
    ([2.5], [120, 1], 15.0, FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0)),
    ([-3.0], [4.0, 2.0], 0.5, FOPDT(gain=-1.5, time_constant=2.0, dead_time=0.5)),
    ([1.0], [5.0, -1.0], 1.0, UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=1.0)),
    ([2.0], [-5.0, 1.0], 0.0, UnstableFOPDT(gain=-2.0, time_constant=5.0)),
    ([2.0], [1.0, 0.0], 1.0, IPDT(gain=2.0, dead_time=1.0)),
    ([1.0], [2.0, 1.0, 0.0], 0.2, IFOPDT(gain=1.0, time_constant=2.0, dead_time=0.2)),
    ([1.0], [1.0, 2.0, 1.0], 0.0, SOPDT(gain=1.0, time_constant=1.0)),
    ([3.0], [2.0, 3.0, 1.0], 0.3, SOPDT(gain=3.0, time_constant=2.0, time_constant2=1.0,
                                        dead_time=0.3)),
])
def test_structure_recognised_from_coefficients(num, den, delay, expected):
    sys = control.tf(num, den)
    got = plant_from_control(sys, dead_time=delay)
    assert type(got) is type(expected)
    assert got.spec == expected.spec
    np.testing.assert_allclose(got.frequency_response(W), _delayed(sys, delay, W), rtol=1e-10)


def test_lag_cascade_and_generic_forms():
    lags = control.tf([2.0], np.polymul(np.polymul([1.0, 1.0], [0.5, 1.0]), [0.1, 1.0]))
    got = plant_from_control(lags, dead_time=0.4)
    assert isinstance(got, LagCascade)
    assert got.time_constants == pytest.approx((1.0, 0.5, 0.1), rel=1e-9)
    np.testing.assert_allclose(got.frequency_response(W), _delayed(lags, 0.4, W), rtol=1e-9)
    # a zero or complex poles: no standard structure, the generic rational plant
    for sys in (control.tf([-0.5, 1.0], [1.0, 3.0, 3.0, 1.0]), control.tf([1.0], [1.0, 0.6, 1.0])):
        got = plant_from_control(sys)
        assert isinstance(got, TransferFunctionPlant)
        np.testing.assert_allclose(got.frequency_response(W), sys(1j * W), rtol=1e-10)


def test_state_space_unspecified_timebase_and_dead_time_attribute():
    ss = control.ss(control.tf([2.5], [120.0, 1.0]))
    assert isinstance(plant_from_control(ss, dead_time=15.0), FOPDT)
    free = control.tf([1.0], [2.0, 1.0], None)  # dt=None: timebase left unspecified
    assert plant_from_control(free).spec == "fopdt:K=1,T1=2,D=0"
    exported = SOPDT(gain=1.0, time_constant=2.0, time_constant2=0.3, dead_time=0.5).to_control()
    back = plant_from_control(exported)
    assert isinstance(back, SOPDT)
    assert back.lags == pytest.approx((2.0, 0.3), rel=1e-12)
    assert back.dead_time == 0.5


@pytest.mark.parametrize(("sys", "message"), [
    (control.tf([1.0], [1.0, 1.0], 0.1), "continuous-time"),
    (control.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]]), "SISO"),
    (control.tf([1.0, 0.0, 0.0], [1.0, 1.0]), "proper"),
    (control.tf([2.0], [1.0]), "dynamics"),
])
def test_bad_systems_are_refused(sys, message):
    with pytest.raises(InvalidParameterError, match=message):
        plant_from_control(sys)


def test_as_plant_accepts_every_plant_form_and_names_the_converter():
    p = FOPDT(gain=1.0, time_constant=2.0, dead_time=0.5)
    assert as_plant(p) is p
    assert as_plant("fopdt:K=1,T1=2,D=0.5") == p
    assert as_plant(control.tf([1.0], [2.0, 1.0]), dead_time=0.5) == p
    with pytest.raises(InvalidParameterError, match="plant_from_control"):
        as_plant([1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="already holds its dead time"):
        as_plant(p, dead_time=1.0)


def test_tune_pid_takes_a_transfer_function():
    tf = control.tf([2.5], [120.0, 1.0])
    tf.dead_time = 15.0
    a = tune_pid(tf, "amigo", evaluate=False)
    b = tune_pid(FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0), "amigo", evaluate=False)
    assert a.model == "fopdt:K=2.5,T1=120,D=15"
    assert (a.kp, a.ki, a.kd) == (b.kp, b.ki, b.kd)


@pytest.mark.parametrize("pid", [
    PID(kp=2.0, ki=0.5, kd=1.0, tf=0.1), PID(kp=2.0, ki=0.5), PID(kp=1.5),
    PID(kp=1.0, kd=0.4, tf=0.05), PID(kp=1.0, ki=0.2, kd=0.3, tf=0.0),
])
def test_pid_to_control_frequency_response(pid):
    c = pid.to_control()
    np.testing.assert_allclose(c(1j * W), pid.frequency_response(W), rtol=1e-12)


def test_pid_margins_against_python_control_on_delay_free_plant():
    plant = LagCascade(gain=2.0, time_constants=(1.0, 0.4, 0.1))
    pid = PID(kp=1.2, ki=0.6, kd=0.3, tf=0.03)
    loop = pid.to_control() * plant.to_control()
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(loop)
    m = robustness(plant, pid)
    assert m.gm == pytest.approx(gm, rel=1e-6)
    assert m.pm == pytest.approx(pm, rel=1e-6)
    assert m.phase_crossover == pytest.approx(wpc, rel=1e-6)
    assert m.gain_crossover == pytest.approx(wgc, rel=1e-6)
    assert m.ms == pytest.approx(1.0 / sm, rel=1e-4)


def test_discrete_pid_is_the_simulated_controller():
    # python-control's discrete loop (ZOH plant, z^-m delay, the PID's own z-domain form) and
    # the simulator's sampled loop give the same load response at the samples
    from relaytune.tuning import evaluate_closed_loop

    h, m = 0.25, 3
    plant = SOPDT(gain=1.5, time_constant=2.0, time_constant2=0.5, dead_time=m * h)
    pid = PID(kp=1.1, ki=0.45, kd=0.6, tf=0.3)
    num, den = plant._polynomials()
    gd = control.c2d(control.tf(num.tolist(), den.tolist()), h, "zoh")
    gd = gd * control.tf([1.0], [1.0] + [0.0] * m, h)
    cd = pid.to_control(sample_time=h)
    assert cd.dt == h
    sim = evaluate_closed_loop(plant, pid, sample_time=h, duration=40.0)
    n = sim.load.t.size
    _, y = control.step_response(control.feedback(gd, cd), T=np.arange(n) * h)
    np.testing.assert_allclose(sim.load.y, np.squeeze(y), atol=1e-11)
    # and the sampled-loop margins are python-control's on the same discrete loop
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(cd * gd)
    mg = robustness(plant, pid, sample_time=h)
    assert mg.phase_crossover == pytest.approx(wpc, rel=1e-6)
    assert mg.gain_crossover == pytest.approx(wgc, rel=1e-6)
    assert mg.gm == pytest.approx(gm, rel=1e-6)
    assert mg.pm == pytest.approx(pm, rel=1e-6)
    assert mg.ms == pytest.approx(1.0 / sm, rel=1e-4)
    assert mg.stable == bool(np.all(np.abs(control.poles(control.feedback(cd * gd, 1))) < 1))
    assert math.isfinite(mg.delay_margin)
