"""Ms, Mt, margins and stability against python-control (delay-free) and closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import FOPDT, IPDT, LagCascade, UnstableFOPDT
from relaytune.relay import PID
from relaytune.tuning import robustness


def _control_loop(plant, pid):
    s = control.tf("s")
    c = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1)
    return c * plant.to_control()


@pytest.mark.parametrize(("plant", "pid"), [
    (LagCascade(gain=1.0, time_constants=(1.0, 1.0, 1.0)), PID(kp=2.0, ki=1.0, kd=1.0, tf=0.1)),
    (LagCascade(gain=2.0, time_constants=(2.0, 0.5, 0.1)), PID(kp=1.5, ki=0.6)),
    (LagCascade(gain=1.0, time_constants=(1.0, 1.0, 1.0, 1.0)), PID(kp=1.2, ki=0.45, kd=1.5)),
])
def test_against_python_control_delay_free(plant, pid):
    m = robustness(plant, pid)
    loop = _control_loop(plant, pid)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(loop)
    assert m.gm == pytest.approx(gm, rel=1e-6)
    assert m.pm == pytest.approx(pm, rel=1e-6)
    assert m.phase_crossover == pytest.approx(wpc, rel=1e-6)
    assert m.gain_crossover == pytest.approx(wgc, rel=1e-6)
    # sensitivity peaks from python-control's frequency response on a very dense grid
    w = np.geomspace(1e-3, 1e3, 40_001)
    s_mag = np.abs(control.frequency_response(control.feedback(1, loop), w).complex)
    t_mag = np.abs(control.frequency_response(control.feedback(loop, 1), w).complex)
    assert m.ms == pytest.approx(1.0 / sm, rel=1e-5)
    assert m.ms == pytest.approx(s_mag.max(), rel=1e-5)
    assert m.mt == pytest.approx(t_mag.max(), rel=1e-5)
    stable = bool(np.all(control.poles(control.feedback(loop, 1)).real < 0))
    assert m.stable is stable is True


def test_unstable_loop_detected_like_python_control_poles():
    plant = LagCascade(gain=1.0, time_constants=(1.0, 1.0, 1.0))
    pid = PID(kp=9.0, ki=1.0)                    # beyond Ku = 8
    loop = _control_loop(plant, pid)
    assert np.any(control.poles(control.feedback(loop, 1)).real > 0)
    m = robustness(plant, pid)
    assert m.stable is False
    assert m.gm < 1.0


def test_dead_time_closed_forms():
    # P control k of e^{-s}/(s+1): phase crossover w solves atan(w) + w = pi and
    # gm = sqrt(1 + w^2)/k; gain crossover |L| = 1 at w = sqrt(k^2 - 1)
    k = 1.5
    m = robustness(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), PID(kp=k))
    w180 = 2.0287578381104345
    assert m.phase_crossover == pytest.approx(w180, rel=1e-9)
    assert m.gm == pytest.approx(math.sqrt(1 + w180**2) / k, rel=1e-9)
    wc = math.sqrt(k * k - 1)
    assert m.gain_crossover == pytest.approx(wc, rel=1e-9)
    assert m.pm == pytest.approx(180 - math.degrees(math.atan(wc) + wc), rel=1e-9)
    assert m.delay_margin == pytest.approx(math.radians(m.pm) / wc, rel=1e-12)
    assert m.stable
    # a pure delay loop: L = k e^{-s}/s, Ms by brute force on a very dense grid
    k = 0.5
    m = robustness(IPDT(gain=1.0, dead_time=1.0), PID(kp=k))
    w = np.linspace(1e-3, 20, 2_000_001)
    brute = np.max(1 / np.abs(1 + k * np.exp(-1j * w) / (1j * w)))
    assert m.ms == pytest.approx(brute, rel=1e-9)
    assert m.gm == pytest.approx(math.pi / 2 / k, rel=1e-9)


def test_stability_with_dead_time_matches_ultimate_gain():
    plant = FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0)
    ku, _ = plant.ultimate_point()
    assert robustness(plant, PID(kp=0.99 * ku)).stable
    assert not robustness(plant, PID(kp=1.01 * ku)).stable
    # integrating plant with PI: two poles at the origin in L
    assert robustness(IPDT(gain=1.0, dead_time=1.0), PID(kp=0.4, ki=0.03)).stable
    assert not robustness(IPDT(gain=1.0, dead_time=1.0), PID(kp=1.7, ki=0.03)).stable
    # open-loop unstable plant (one RHP pole): stabilised by a large enough gain only
    up = UnstableFOPDT(gain=1.0, time_constant=5.0, dead_time=1.0)
    assert robustness(up, PID(kp=2.0, ki=0.1)).stable
    assert not robustness(up, PID(kp=0.5, ki=0.1)).stable


def test_bad_arguments():
    with pytest.raises(InvalidParameterError, match=r"`plant` must be a relaytune Plant.*plant_from_control"):
        robustness(3.0, PID(kp=1.0))
    with pytest.raises(InvalidParameterError, match="a fopdt plant needs `T1`"):
        robustness("fopdt", PID(kp=1.0))
    with pytest.raises(InvalidParameterError, match="`pid` must be a relaytune PID"):
        robustness(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), (1, 2, 3))


@settings(max_examples=15, deadline=None)
@given(lags=st.lists(st.floats(0.05, 5.0), min_size=2, max_size=4),
       kp=st.floats(0.2, 3.0), ti=st.floats(0.5, 10.0))
def test_property_margins_match_python_control(lags, kp, ti):
    plant = LagCascade(gain=1.0, time_constants=tuple(lags))
    pid = PID(kp=kp, ki=kp / ti)
    loop = _control_loop(plant, pid)
    stable = bool(np.all(control.poles(control.feedback(loop, 1)).real < 0))
    m = robustness(plant, pid)
    assert m.stable is stable
    if not stable:
        return
    gm, pm, sm, *_ = control.stability_margins(loop)
    assert m.ms == pytest.approx(1.0 / sm, rel=1e-4)
    if math.isfinite(gm):
        assert m.gm == pytest.approx(gm, rel=1e-5)
    if math.isfinite(pm):
        assert m.pm == pytest.approx(pm, rel=1e-5, abs=1e-6)
