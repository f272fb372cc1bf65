"""ZOH matrices with the fractional dead-time split against scipy's matrix exponential.

Stiff plants go through scaling and squaring, which costs a few ulps per squaring: 5e-14.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from relaytune.plants import FOPDT, IPDT, SOPDT, LagCascade, ReferenceCircuit, TransferFunctionPlant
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
