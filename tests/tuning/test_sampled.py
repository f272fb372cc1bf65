"""The sampled loop: ZOH plant response, discrete margins and the noise in u."""

from __future__ import annotations

import control
import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, IPDT, SOPDT, UnstableFOPDT, simulate_response
from relaytune.relay import PID, simulate_relay_experiment
from relaytune.tuning import robustness, sampled_frequency_response, u_noise_std


def _c2d(plant, h, m):
    num, den = plant._polynomials()
    g = control.c2d(control.tf(num.tolist(), den.tolist()), h, "zoh")
    return g * control.tf([1.0], [1.0] + [0.0] * m, h)


def test_sampled_response_is_the_zoh_discretisation():
    h = 0.2
    plant = SOPDT(gain=2.0, time_constant=3.0, time_constant2=0.7, dead_time=3 * h)
    w = np.array([0.01, 0.3, 1.0, 5.0, np.pi / h])
    ref = _c2d(plant, h, 3)(np.exp(1j * w * h))
    np.testing.assert_allclose(sampled_frequency_response(plant, h, w), ref, rtol=1e-12)


def test_fractional_dead_time_against_the_simulated_pulse_response():
    # the DTFT of the sampled response to a one-sample pulse is G_d(e^{jwh}), whatever the
    # fraction of a sample the dead time ends in (modified z-transform)
    h = 0.2
    plant = SOPDT(gain=2.0, time_constant=3.0, time_constant2=0.7, dead_time=0.67)
    t = np.arange(0.0, 80.0, h)
    u = np.zeros_like(t)
    u[0] = 1.0
    y = simulate_response(plant, t, u)
    w = np.array([0.05, 0.5, 2.0, 10.0])
    ref = np.array([np.sum(y * np.exp(-1j * wk * t)) for wk in w])
    np.testing.assert_allclose(sampled_frequency_response(plant, h, w), ref, atol=1e-9)


def test_hold_adds_half_a_sample_of_delay_at_low_frequency():
    plant = FOPDT(gain=1.0, time_constant=10.0, dead_time=1.0)
    for h in (0.1, 0.5, 1.0):
        w = 1e-3
        g = sampled_frequency_response(plant, h, w)
        assert -np.angle(g / plant.frequency_response(w)) / w == pytest.approx(h / 2, rel=2e-2)


def test_out_of_band_frequency_is_refused():
    with pytest.raises(InvalidParameterError, match="pi/sample_time"):
        sampled_frequency_response(FOPDT(gain=1.0, time_constant=1.0), 0.1, 40.0)


@pytest.mark.parametrize(("plant", "pid"), [
    (FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=0.5, ki=0.5)),
    (FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=1.6, ki=1.2)),   # Ms 12.5
    (FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=2.5, ki=1.2)),   # unstable
    (IPDT(gain=1.0, dead_time=0.5), PID(kp=0.6, ki=0.05, kd=0.2, tf=0.1)),
    (UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=0.5), PID(kp=2.0, ki=0.1)),
    (UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=0.5), PID(kp=0.6, ki=0.1)),  # unstable
])
def test_sampled_stability_and_margins_match_python_control(plant, pid):
    h = 0.1
    m = int(round(plant.dead_time / h))
    loop = pid.to_control(sample_time=h) * _c2d(plant, h, m)
    stable = bool(np.all(np.abs(control.poles(control.feedback(loop, 1))) < 1.0))
    got = robustness(plant, pid, sample_time=h)
    assert got.stable is stable
    if stable:
        gm, pm, *_ = control.stability_margins(loop)
        # Ms on a dense uniform grid of the unit circle (python-control's own grid is coarse
        # for a sharp peak)
        z = np.exp(1j * np.linspace(1e-4, np.pi, 400_001))
        assert got.ms == pytest.approx(np.max(1.0 / np.abs(1.0 + loop(z))), rel=1e-6)
        assert got.gm == pytest.approx(gm, rel=1e-6)
        assert got.pm == pytest.approx(pm, rel=1e-6)


def test_u_noise_is_the_closed_loop_impulse_response_energy():
    # independent references: the impulse response of -C_d/(1 + C_d G_d) from python-control,
    # and the std of u in a long simulation with white measurement noise
    h = 1.0
    plant = FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0)
    pid = PID(kp=1.87, ki=0.054, kd=11.3, tf=0.6)
    got = u_noise_std(plant, pid, sample_time=h, noise_std=0.2)
    cd = pid.to_control(sample_time=h)
    t_nu = control.feedback(cd, _c2d(plant, h, 15))
    _, imp = control.impulse_response(t_nu, T=np.arange(4000) * h)
    # (python-control's discrete impulse response is the pulse response divided by dt)
    ref = 0.2 * float(np.sqrt(np.sum((np.squeeze(imp) * h) ** 2)))
    assert got == pytest.approx(ref, rel=1e-4)
    exp = simulate_relay_experiment(plant, None, pid=pid, dt=h, duration=200_000.0,
                                    noise_std=0.2, rng=7)
    assert float(np.std(exp.u[1000:])) == pytest.approx(got, rel=0.01)


def test_u_noise_bad_arguments():
    with pytest.raises(InvalidParameterError, match="`noise_std`"):
        u_noise_std(FOPDT(), PID(kp=1.0), sample_time=0.1, noise_std=-1.0)
    with pytest.raises(InvalidParameterError, match="`sample_time`"):
        u_noise_std(FOPDT(), PID(kp=1.0), sample_time=0.0, noise_std=1.0)
