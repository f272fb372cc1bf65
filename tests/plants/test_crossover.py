"""The phase crossover found without scipy.optimize equals brentq's and the closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from relaytune.plants import parse_plant_spec
from relaytune.plants.base import bracketed_root

SPECS = ["fopdt:K=1,T1=10,D=1", "fopdt:K=1,T1=0.1,D=1", "sopdt:K=1,T1=5,D=0.5", "lags:K=1,T=1x8,D=0",
         "tf:num=-2;1,den=1;3;3;1,D=0", "usopdt:K=1,T1=2,zeta=0.3,D=0.5", "ifopdt:K=1,T1=0.9,D=0.1",
         "sopdtz:K=1,T1=3,T0=1,D=0.5", "ufopdt:K=1,T1=5,D=1", "fopdt:K=1,T1=1e4,D=1e-3"]


@pytest.mark.parametrize("spec", SPECS)
def test_phase_crossover_equals_brentq(spec):
    plant = parse_plant_spec(spec)
    w = plant.phase_crossover()
    grid = np.geomspace(1e-4 / plant._slowest_time(), 1e4 / plant._fastest_time(), 6000)
    i = int(np.flatnonzero(plant.phase(grid) + np.pi <= 0)[0])
    ref = brentq(lambda x: float(plant.phase(x)[()]) + np.pi, grid[i - 1], grid[i], xtol=1e-15,
                 rtol=8.9e-16)
    assert w == pytest.approx(ref, rel=1e-14)


def test_phase_crossover_closed_forms():
    # n equal lags: n atan(w T) = pi; an integrator with dead time: w D = pi / 2
    assert parse_plant_spec("lags:K=1,T=1x8,D=0").phase_crossover() == pytest.approx(
        math.tan(math.pi / 8), rel=1e-15)
    assert parse_plant_spec("ipdt:K=1,D=2").phase_crossover() == pytest.approx(math.pi / 4, rel=1e-15)


def test_bracketed_root_on_a_stiff_bracket():
    # a root near one end of a wide bracket: the Illinois step keeps regula falsi from stalling
    root = bracketed_root(lambda x: math.expm1(50.0 * (x - 0.999)), 0.0, math.expm1(-49.95),
                          1.0, math.expm1(0.05))
    assert root == pytest.approx(0.999, rel=1e-14)
