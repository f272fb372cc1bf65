"""The step-superposition response against a second algorithm and closed forms.

Second algorithm: relaytune.plants.simulate_response (exact zero-order hold with a fractional
dead-time split, state space); closed forms: the step responses written out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.identification.response import InputSteps, free_response_basis, step_response_sum
from relaytune.plants import (
    FOPDT,
    IFOPDT,
    IPDT,
    SOPDT,
    UnderdampedSOPDT,
    ZeroSOPDT,
    simulate_response,
)

CASES = [
    ("fopdt", {"K": 2.0, "T1": 1.7, "D": 0.33}, FOPDT(2.0, 1.7, 0.33)),
    ("sopdt", {"K": -1.5, "T1": 1.2, "D": 0.5}, SOPDT(-1.5, 1.2, 0.5)),
    ("sopdt", {"K": 0.7, "T1": 2.0, "T2": 0.4, "D": 0.05}, SOPDT(0.7, 2.0, 0.05, time_constant2=0.4)),
    ("ipdt", {"K": 0.3, "D": 0.71}, IPDT(0.3, 0.71)),
    ("ifopdt", {"K": 0.9, "T1": 0.8, "D": 0.25}, IFOPDT(0.9, 0.8, 0.25)),
    ("usopdt", {"K": 1.2, "T1": 0.8, "zeta": 0.3, "D": 0.25}, UnderdampedSOPDT(1.2, 0.8, 0.3, 0.25)),
    ("usopdt", {"K": 0.5, "T1": 0.6, "zeta": 1.7, "D": 0.4}, UnderdampedSOPDT(0.5, 0.6, 1.7, 0.4)),
    ("sopdtz", {"K": 1.0, "T1": 1.1, "T0": 0.6, "D": 0.2}, ZeroSOPDT(1.0, 1.1, 0.6, 0.2)),
    ("sopdtz", {"K": 2.0, "T1": 1.5, "T2": 0.3, "T0": -0.4, "D": 0.05},
     ZeroSOPDT(2.0, 1.5, -0.4, 0.05, time_constant2=0.3)),
]


@pytest.mark.parametrize(("structure", "params", "plant"), CASES)
def test_grid_steps_equal_the_zoh_simulation(structure, params, plant, rng):
    # a relay-like input that changes on the sample grid (a firmware relay): both must agree
    dt = 0.05
    t = np.arange(400) * dt
    u = np.where(np.sin(2 * np.pi * t / 3.1 + 0.3) > 0, 1.0, -0.5)
    u[0] = 1.0
    changes = np.flatnonzero(np.diff(u)) + 1
    steps = InputSteps(np.concatenate([[0.0], t[changes]]), np.concatenate([[u[0]], np.diff(u)[changes - 1]]))
    ours = step_response_sum(structure, params, steps, t)
    ref = simulate_response(plant, t, u)
    assert np.max(np.abs(ours - ref)) < 1e-10 * (1 + np.max(np.abs(ref)))


@pytest.mark.parametrize(("structure", "params", "plant"), CASES)
def test_off_grid_steps_match_closed_forms(structure, params, plant):
    # steps between samples (an analog comparator): the response at coarse samples is exact
    k, d = params["K"], params["D"]

    def s(tau):
        tau = np.maximum(tau, 0.0)
        if structure == "fopdt":
            return k * (1 - np.exp(-tau / params["T1"]))
        if structure == "ipdt":
            return k * tau
        if structure == "ifopdt":
            t1 = params["T1"]
            return k * (tau - t1 * (1 - np.exp(-tau / t1)))
        t1, t2 = params["T1"], params.get("T2", params["T1"])
        if t1 == t2:
            return k * (1 - (1 + tau / t1) * np.exp(-tau / t1))
        return k * (1 - (t1 * np.exp(-tau / t1) - t2 * np.exp(-tau / t2)) / (t1 - t2))

    if structure in ("usopdt", "sopdtz"):
        from scipy.linalg import expm

        ss = plant.state_space()  # the step response from the realisation, by matrix exponential
        n = ss.A.shape[0]
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n] = ss.A, ss.B

        def s(tau):
            out = []
            for x in np.maximum(np.atleast_1d(tau), 0.0):
                state = expm(aug * x)[:n, n]
                out.append(float(ss.C @ state + ss.Dff) if x > 0 else 0.0)
            return np.array(out)

    times = np.array([0.013, 1.377, 2.9041, 4.4])
    dv = np.array([1.0, -2.0, 2.0, -2.0])
    t = np.arange(0.0, 7.0, 0.37)  # about 8 samples per half period: coarse on purpose
    ours = step_response_sum(structure, params, InputSteps(times, dv), t)
    ref = sum(a * s(t - b - d) for a, b in zip(dv, times, strict=True))
    assert np.max(np.abs(ours - ref)) < 1e-12 * (1 + np.max(np.abs(ref)))


def test_free_response_spans_an_initial_state():
    # an FOPDT started from y = 3 (not at rest) decays as 3 e^{-t/T1}: one constant, one mode
    t = np.linspace(0.0, 5.0, 51)
    basis = free_response_basis("fopdt", {"K": 1.0, "T1": 1.3, "D": 0.2}, t)
    coef, *_ = np.linalg.lstsq(basis, 3.0 * np.exp(-t / 1.3) + 0.5, rcond=None)
    assert coef == pytest.approx([0.5, 3.0], abs=1e-12)


def test_near_double_pole_is_continuous():
    t = np.linspace(0.0, 6.0, 61)
    steps = InputSteps(np.array([0.0]), np.array([1.0]))
    double = step_response_sum("sopdt", {"K": 1.0, "T1": 1.0, "D": 0.0}, steps, t)
    near = step_response_sum("sopdt", {"K": 1.0, "T1": 1.0 + 1e-4, "T2": 1.0 - 1e-4, "D": 0.0}, steps, t)
    assert np.max(np.abs(double - near)) < 1e-7
    assert double[-1] == pytest.approx(1 - 7 * math.exp(-6), rel=1e-12)
