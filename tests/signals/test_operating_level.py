"""A limit cycle around a non-zero operating level measures as the same cycle around zero.

Process data (temperatures, levels, pressures) oscillate by a little around a large level:
y = 25 +- 0.4 with u = 0/100 %. The measurement works on deviations, so adding a constant to
y or u must change nothing but y_mean and the relay levels (an invariance, exact up to
rounding).
"""

from __future__ import annotations

import pytest

from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording, measure_limit_cycle


@pytest.fixture(scope="module")
def heater():
    # 0/100 % heater around 25 degC: K = 0.04 degC/%, a few degC of oscillation at most
    exp = simulate_relay_experiment(FOPDT(0.04, 60.0, 5.0), Relay(amplitude=50.0), dt=0.5,
                                    duration=2000.0)
    return exp.to_recording()


@pytest.mark.parametrize("offset", [0.4, 2.5, 25.0, 250.0, -1000.0])
def test_offsets_do_not_change_the_cycle(heater, offset):
    base = measure_limit_cycle(Recording(t=heater.t, y=heater.y, u=heater.u))
    shifted = measure_limit_cycle(Recording(t=heater.t, y=heater.y + offset, u=heater.u + 50.0))
    assert shifted.cycles_used == base.cycles_used
    assert shifted.period == pytest.approx(base.period, rel=1e-12)
    assert shifted.amplitude == pytest.approx(base.amplitude, rel=1e-9)
    assert shifted.y_mean == pytest.approx(base.y_mean + offset, abs=1e-9 * (1 + abs(offset)))
    assert shifted.relay_bias == pytest.approx(base.relay_bias + 50.0, rel=1e-12)
    assert abs(shifted.harmonics[0].G - base.harmonics[0].G) < 1e-9 * abs(base.harmonics[0].G)
