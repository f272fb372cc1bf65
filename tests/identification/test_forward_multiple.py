"""Several periodic solutions: the predicted cycle is the one the loop reaches from rest.

python-control's describing-function example H_multiple (4/(s^3 + 2 s^2 + 2 s + 1) times a
4th-order Pade delay of 5 s) has several harmonic-balance intersections; under a relay the exact
periodic solutions are several too, and only one attracts. Reference: relaytune's exact
simulator started from rest (an independent algorithm from the periodic-state solve), and
python-control's own describing-function intersections (more than one).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from relaytune.identification import predict_limit_cycle
from relaytune.plants import plant_from_control
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import measure_limit_cycle


@pytest.fixture(scope="module")
def h_multiple():
    return ct.tf([1], [1, 2, 2, 1]) * ct.tf(*ct.pade(5, 4)) * 4


def test_python_control_sees_several_intersections(h_multiple):
    relay = ct.relay_hysteresis_nonlinearity(1, 1e-6)
    amp = np.linspace(0.01, 6, 400)
    xs = ct.describing_function_response(h_multiple, relay, amp, np.logspace(-2, 2, 2000))
    assert len(xs) >= 2


def test_prediction_is_the_cycle_reached_from_rest(h_multiple):
    plant = plant_from_control(h_multiple)
    lc = predict_limit_cycle(plant)
    exp = simulate_relay_experiment(plant, Relay(), dt=0.005, duration=600.0)
    measured = measure_limit_cycle(exp.to_recording())
    assert lc.period == pytest.approx(measured.period, rel=1e-3)
    assert lc.amplitude == pytest.approx(measured.amplitude, rel=2e-3)
    # the other periodic solutions are listed, none of them the attracting one
    assert lc.other_periods
    assert all(abs(p / lc.period - 1) > 0.1 for p in lc.other_periods)
