"""Plant frequency responses against python-control (delay as the exact factor e^{-jwD})."""

from __future__ import annotations

import control
import numpy as np
import pytest

from relaytune.plants import (
    FOPDT,
    IFOPDT,
    IPDT,
    SOPDT,
    HigherOrderPDT,
    LagCascade,
    ReferenceCircuit,
    TransferFunctionPlant,
    UnderdampedSOPDT,
    UnstableFOPDT,
    ZeroSOPDT,
    plant_from_control,
    simulate_response,
    step_response,
)

W = np.logspace(-2, 2, 200)


def _control_response(num, den, delay, w=W):
    g = control.frequency_response(control.tf(num, den), w)
    return g.complex.ravel() * np.exp(-1j * w * delay)


CASES = [
    (FOPDT(2.0, 3.0, 0.5), [2.0], [3.0, 1.0], 0.5),
    (UnstableFOPDT(1.5, 5.0, 1.0), [1.5], [5.0, -1.0], 1.0),
    (SOPDT(2.0, 3.0, 0.5), [2.0], np.polymul([3.0, 1.0], [3.0, 1.0]), 0.5),
    (SOPDT(1.0, 2.0, 0.3, 0.5), [1.0], np.polymul([2.0, 1.0], [0.5, 1.0]), 0.3),
    (HigherOrderPDT(1.2, 1.0, 3, 0.4, 0.2), [-0.4 * 1.2, 1.2], np.polymul(np.polymul([1, 1], [1, 1]), [1, 1]), 0.2),
    (IPDT(0.5, 1.0), [0.5], [1.0, 0.0], 1.0),
    (UnderdampedSOPDT(1.5, 2.0, 0.3, 0.4), [1.5], [4.0, 1.2, 1.0], 0.4),
    (ZeroSOPDT(2.0, 3.0, 1.0, 0.5), [-2.0, 2.0], np.polymul([3.0, 1.0], [3.0, 1.0]), 0.5),
    (ZeroSOPDT(1.0, 2.0, -0.5, 0.1, time_constant2=0.4), [0.5, 1.0], np.polymul([2.0, 1.0], [0.4, 1.0]), 0.1),
    (IFOPDT(1.0, 2.0, 0.5), [1.0], [2.0, 1.0, 0.0], 0.5),
    (LagCascade(1.0, (0.1, 0.1, 0.1, 0.001), 0.8), [1.0],
     np.polymul(np.polymul(np.polymul([0.1, 1], [0.1, 1]), [0.1, 1]), [0.001, 1]), 0.8),
    (TransferFunctionPlant([2.0, 1.0], [1.0, 3.0, 1.0], 0.5), [2.0, 1.0], [1.0, 3.0, 1.0], 0.5),
]


@pytest.mark.parametrize(("plant", "num", "den", "delay"), CASES, ids=lambda c: getattr(c, "spec", ""))
def test_frequency_response_matches_python_control(plant, num, den, delay):
    expected = _control_response(num, den, delay)
    np.testing.assert_allclose(plant.frequency_response(W), expected, rtol=1e-10, atol=1e-14)


def test_reference_circuit_is_eight_rc_lags_eq_4_3():
    # eqs. 4.1-4.3: every buffered RC stage is 1/(R C s + 1); default 10 kOhm, 10 uF -> 0.1 s
    circ = ReferenceCircuit()
    den = np.poly1d([1.0])
    for _ in range(8):
        den = den * np.poly1d([0.1, 1.0])
    np.testing.assert_allclose(circ.frequency_response(W), _control_response([1.0], den.coeffs, 0.0),
                               rtol=1e-9)
    mixed = ReferenceCircuit(resistances=[10e3] * 5 + [4.7e3] * 3)
    assert mixed.time_constants == pytest.approx((0.1,) * 5 + (0.047,) * 3)


def test_phase_crossover_and_ultimate_point_fopdt():
    # FOPDT w180 solves w D + atan(w T1) = pi; Ku = sqrt(1 + (w T1)^2)/K
    p = FOPDT(2.0, 3.0, 0.5)
    w = p.phase_crossover()
    assert w * 0.5 + np.arctan(w * 3.0) == pytest.approx(np.pi, rel=1e-12)
    ku, pu = p.ultimate_point()
    assert ku == pytest.approx(np.sqrt(1 + (w * 3.0) ** 2) / 2.0, rel=1e-10)
    assert pu == pytest.approx(2 * np.pi / w, rel=1e-12)


def test_to_control_keeps_delay_and_round_trips():
    p = SOPDT(1.0, 2.0, 0.3, 0.5)
    sys = p.to_control()
    assert sys.dead_time == pytest.approx(0.3)
    back = plant_from_control(sys)
    np.testing.assert_allclose(back.frequency_response(W), p.frequency_response(W), rtol=1e-10)
    pade = p.to_control(pade_order=5)
    assert pade.poles().size == 2 + 5


def test_step_response_matches_python_control_and_exact_delay():
    p = SOPDT(1.0, 2.0, 0.0, 0.5)
    t, y = step_response(p, 10.0)
    _, yc = control.step_response(control.tf([1.0], [1.0, 2.5, 1.0]), t)
    np.testing.assert_allclose(y, yc, atol=1e-12)
    # the same plant delayed by 0.37 s is the shifted response (delay split inside a sample)
    pd = SOPDT(1.0, 2.0, 0.37, 0.5)
    t = np.linspace(0, 10, 1001)
    yd = simulate_response(pd, t, np.ones_like(t))
    shifted = np.interp(t - 0.37, t, simulate_response(p, t, np.ones_like(t)), left=0.0)
    # linear interpolation of a smooth curve: error ~ dt^2 y''/8
    np.testing.assert_allclose(yd, shifted, atol=2e-5)
