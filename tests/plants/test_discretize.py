"""ZOH matrices with the fractional dead-time split against scipy's matrix exponential.

Stiff plants go through scaling and squaring, which costs a few ulps per squaring: 5e-14.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from relaytune.exceptions import InvalidParameterError
from relaytune.plants import (
    FOPDT,
    IPDT,
    SOPDT,
    LagCascade,
    ReferenceCircuit,
    TransferFunctionPlant,
    simulate_response,
)
from relaytune.plants._discretize import discretize, split_delay


def _expm_reference(ss, dt, f):
    n = ss.A.shape[0]

    def phi_gamma(tau):
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = ss.A * tau
        M[:n, n] = ss.B * tau
        E = expm(M)
        return E[:n, :n], E[:n, n]

    phi, gamma = phi_gamma(dt)
    if f == 0.0:
        return phi, np.zeros(n), gamma
    ea, gf = phi_gamma((1 - f) * dt)
    _, gfd = phi_gamma(f * dt)
    return phi, ea @ gfd, gf


@pytest.mark.parametrize("plant", [
    FOPDT(2.0, 3.0, 0.37), SOPDT(1.0, 2.0, 0.1, 0.5), ReferenceCircuit(), IPDT(1.0, 0.3),
    LagCascade(1.0, (0.1, 0.1, 0.1, 0.001, 0.001), 0.8), TransferFunctionPlant([2, 1], [1, 3, 1], 0.5),
], ids=lambda p: p.spec)
@pytest.mark.parametrize("dt", [1e-4, 1e-3, 0.05])
def test_zoh_matrices_match_scipy_expm(plant, dt):
    d = discretize(plant.state_space(), dt)
    phi, g1, g2 = _expm_reference(plant.state_space(), dt, d.f)
    scale = max(np.abs(g2).max(), 1e-300)
    np.testing.assert_allclose(d.Phi, phi, rtol=0, atol=5e-14 * np.abs(phi).max())
    np.testing.assert_allclose(d.G1, g1, rtol=0, atol=5e-14 * scale)
    np.testing.assert_allclose(d.G2, g2, rtol=0, atol=5e-14 * scale)
    assert (d.m + d.f) * dt == pytest.approx(plant.dead_time, abs=1e-12)


def test_split_delay_snaps_whole_samples():
    assert split_delay(0.3, 0.1) == (3, 0.0)
    m, f = split_delay(0.35, 0.1)
    assert m == 3
    assert f == pytest.approx(0.5)


def test_dead_times_beyond_any_record_are_refused_not_overflowed():
    # D / dt = 1e311 overflowed math.floor (OverflowError)
    with pytest.raises(InvalidParameterError, match=r"dead time `D` \(1e\+308 s\)"):
        split_delay(1e308, 1e-3)
    with pytest.raises(InvalidParameterError, match="dead time"):
        discretize(FOPDT(1.0, 5.0, 1e300).state_space(), 1e-10)
    m, f = split_delay(1e6, 1e-3)  # a long but representable delay
    assert m + f == pytest.approx(1e9, rel=1e-15)


def test_a_dead_time_longer_than_the_record_gives_the_rest_response():
    # the delay line is clipped to the record (no input reaches the plant either way)
    t = np.linspace(0.0, 10.0, 1001)
    y = simulate_response(FOPDT(1.0, 1.0, 1e9), t, np.ones_like(t))
    assert np.array_equal(y, np.zeros_like(t))
