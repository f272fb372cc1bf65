"""PlantStepper: interval-by-interval stepping against simulate_response and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import (
    FOPDT,
    SOPDT,
    LagCascade,
    PlantStepper,
    parse_plant_spec,
    simulate_response,
)

PLANTS = [
    FOPDT(2.0, 1.5, 0.37),                       # fractional dead time
    SOPDT(1.0, 2.0, 0.5, time_constant2=0.7),    # two lags
    LagCascade(1.3, (0.4, 0.4, 0.1), 1.0),       # whole samples of dead time
    parse_plant_spec("tf:num=1;1,den=1;2,D=0.05"),  # feed-through, dead time below one sample
    FOPDT(1.0, 3.0, 0.0),
]


@pytest.mark.parametrize("plant", PLANTS, ids=lambda p: p.spec)
def test_steps_equal_simulate_response(plant, rng):
    dt = 0.1
    n = 400
    t = np.arange(n) * dt
    # a piecewise-constant input with runs of random length, like a relay plus noise
    u = np.repeat(rng.normal(size=n // 8), 8)
    ref = simulate_response(plant, t, u)
    s = PlantStepper(plant, dt)
    got = [s.output]
    for k in range(n - 1):
        got.append(s.step(u[k]))
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-12)
    assert s.k == n - 1
    assert math.isclose(s.t, (n - 1) * dt)


def test_fopdt_step_closed_form():
    # K (1 - exp(-(t - D)/T)) for t > D, 0 before; D = 0.37 is 3.7 samples
    K, T, D, dt = 2.0, 1.5, 0.37, 0.1
    s = PlantStepper(FOPDT(K, T, D), dt, operating_point=(0.5, 20.0))
    for k in range(1, 60):
        y = s.step(1.5)  # a step of 1 above u0 = 0.5
        t = k * dt
        want = 20.0 + (K * (1 - math.exp(-(t - D) / T)) if t > D else 0.0)
        assert y == pytest.approx(want, abs=1e-13)


@pytest.mark.parametrize("plant", PLANTS[:3], ids=lambda p: p.spec)
def test_change_inside_an_interval_equals_a_finer_grid(plant):
    # a change at 0.3 of an interval of 0.1 s is a change at a whole sample of 0.01 s
    coarse = PlantStepper(plant, 0.1)
    fine = PlantStepper(plant, 0.01)
    for k in range(80):
        level = 1.0 if (k // 7) % 2 == 0 else -1.0
        coarse.change_input(-level, at=0.0)
        coarse.change_input(level, at=0.3)
        for j in range(10):
            fine.change_input(-level if j < 3 else level)
            if j == 5:
                # probing half way through matches the fine grid there
                assert coarse.output_at(0.5) == pytest.approx(fine.output, abs=1e-12)
            fine.step()
        assert coarse.step() == pytest.approx(fine.output, abs=1e-12)


def test_probe_does_not_advance():
    s = PlantStepper(FOPDT(1.0, 1.0, 0.0), 0.1)
    s.change_input(1.0)
    y_half = s.output_at(0.5)
    assert y_half == pytest.approx(1 - math.exp(-0.05), abs=1e-14)
    assert s.output == 0.0
    assert s.k == 0
    assert s.step() == pytest.approx(1 - math.exp(-0.1), abs=1e-14)


def test_errors():
    with pytest.raises(InvalidParameterError, match="`dt`"):
        PlantStepper(FOPDT(1, 1, 0), 0.0)
    with pytest.raises(InvalidParameterError, match="`plant`"):
        PlantStepper("fopdt", 0.1)
    with pytest.raises(InvalidParameterError, match="`operating_point`"):
        PlantStepper(FOPDT(1, 1, 0), 0.1, operating_point=1.0)
    s = PlantStepper(FOPDT(1, 1, 0), 0.1)
    with pytest.raises(InvalidParameterError, match="`at`"):
        s.change_input(1.0, at=1.0)
    s.change_input(1.0, at=0.5)
    with pytest.raises(InvalidParameterError, match="time order"):
        s.change_input(0.0, at=0.2)
    with pytest.raises(InvalidParameterError, match="`fraction`"):
        s.output_at(0.0)
