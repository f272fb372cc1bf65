"""Relay experiments that cannot oscillate are refused up front; the bounds match simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError, LimitCycleNotFoundError, SimulationError
from relaytune.plants import (
    FOPDT,
    IPDT,
    SOPDT,
    LagCascade,
    ReferenceCircuit,
    TransferFunctionPlant,
    UnstableFOPDT,
)
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.relay.oscillation import check_relay_oscillation, check_sustained_oscillation


@pytest.mark.parametrize(("plant", "relay", "kwargs", "needle"), [
    (FOPDT(-1.0, 10.0, 1.0), Relay(), {}, "negative gain"),
    (IPDT(-0.5, 1.0), Relay(), {}, "negative gain"),
    (FOPDT(1.0, 10.0, 1.0), Relay(hysteresis=5.0), {}, "high output"),
    (FOPDT(1.0, 10.0, 1.0), Relay(bias=2.0), {}, "low output"),
    (FOPDT(2.0, 10.0, 1.0), Relay(), {"setpoint": 3.0}, "high output"),
    (IPDT(0.5, 1.0), Relay(bias=1.5), {}, "same way"),
    (UnstableFOPDT(1.0, 5.0, 4.0), Relay(), {}, "D/T1 = 0.8"),
    (FOPDT(1.0, 5.0, 0.0), Relay(), {}, "-180 degrees"),
    (SOPDT(1.0, 5.0, 0.0, 1.0), Relay(), {}, "-180 degrees"),
])
def test_predictable_failures_are_refused_with_a_reason(plant, relay, kwargs, needle):
    with pytest.raises(LimitCycleNotFoundError, match=needle):
        check_relay_oscillation(plant, relay, **kwargs)


@pytest.mark.parametrize("plant", [
    ReferenceCircuit(resistances=(10e-6,) * 8, capacitances=(10e-6,) * 8),
    LagCascade(1.0, (1e-9,) * 3, 0.0),
])
def test_a_period_under_two_samples_is_refused_before_the_run(plant):
    period = 2.0 * math.pi / plant.phase_crossover()
    with pytest.raises(InvalidParameterError, match=rf"about {period:.3g} s, shorter than two samples"):
        simulate_relay_experiment(plant, Relay(), dt=0.01, duration=1.0)


@pytest.mark.parametrize(("plant", "relay", "kwargs"), [
    (FOPDT(1.0, 10.0, 1.0), Relay(hysteresis=0.1), {"dt": 0.01}),
    (FOPDT(1.0, 5.0, 0.0), Relay(hysteresis=0.1), {"dt": 0.01}),  # hysteresis: a real cycle
    (IPDT(0.5, 1.0), Relay(bias=0.5), {}),
    (UnstableFOPDT(1.0, 5.0, 1.0), Relay(), {}),
    (ReferenceCircuit(), Relay(), {"dt": 1e-3}),
    # zeros make the response non-monotone: not predictable here, left to the result
    (TransferFunctionPlant([-2.0, 1.0], [1.0, 3.0, 1.0], 0.5), Relay(hysteresis=5.0), {}),
])
def test_experiments_that_oscillate_pass(plant, relay, kwargs):
    check_relay_oscillation(plant, relay, **kwargs)


@pytest.mark.parametrize("eps", [0.0, 0.1])
def test_unstable_bound_is_where_simulation_stops_oscillating(eps):
    # K/(T s - 1) under a relay of height h: a cycle exists iff D/T < ln(2 K h / (K h + eps))
    K, T, h = 1.0, 5.0, 1.0
    bound = math.log(2 * K * h / (K * h + eps))
    relay = Relay(amplitude=h, hysteresis=eps)
    inside = UnstableFOPDT(K, T, 0.93 * bound * T)
    outside = UnstableFOPDT(K, T, 1.07 * bound * T)
    check_relay_oscillation(inside, relay)
    exp = simulate_relay_experiment(inside, relay, dt=0.002, duration=400.0)
    late = exp.switch_times[exp.switch_times > 200.0]
    assert late.size > 10  # sustained
    with pytest.raises(LimitCycleNotFoundError, match="escapes"):
        check_relay_oscillation(outside, relay)
    with pytest.raises(SimulationError, match="diverged"):
        simulate_relay_experiment(outside, relay, dt=0.002, duration=400.0)


def test_threshold_reach_is_exactly_the_steady_state():
    # K h = 1: a hysteresis just below 1 is reached (slowly), at or above 1 never
    plant = FOPDT(1.0, 1.0, 0.5)
    check_relay_oscillation(plant, Relay(hysteresis=0.99))
    with pytest.raises(LimitCycleNotFoundError):
        check_relay_oscillation(plant, Relay(hysteresis=1.0))
    exp = simulate_relay_experiment(plant, Relay(hysteresis=0.9), dt=0.001, duration=60.0)
    check_sustained_oscillation(exp.switch_times, dt=0.001, duration=60.0)


def test_sustained_oscillation_judges_the_record(rng):
    # too few switches after the transient
    with pytest.raises(LimitCycleNotFoundError, match="no sustained oscillation"):
        check_sustained_oscillation([0.5, 1.0, 30.0], dt=0.01, duration=100.0)
    # a switch at every sample
    sw = np.arange(1, 1000) * 0.01
    with pytest.raises(LimitCycleNotFoundError, match="every 1 samples"):
        check_sustained_oscillation(sw, dt=0.01, duration=10.0)
    # noise chatter around each crossing of a real cycle counts once per crossing
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.002, duration=60.0,
                                    noise_std=0.05, rng=rng)
    assert exp.switch_times.size > 2 * 60 / 4.5  # more switches than half periods
    check_sustained_oscillation(exp.switch_times, dt=0.002, duration=60.0)
