"""Streamed experiments equal the in-memory ones bit for bit; the closed-loop simulator too."""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError, SimulationError
from relaytune.plants import FOPDT, SOPDT, ReferenceCircuit, UnstableFOPDT
from relaytune.relay import (
    PID,
    ClosedLoopSimulator,
    Relay,
    simulate_relay_experiment,
    stream_relay_experiment,
)

CASES = [
    # (plant, relay, keyword arguments): relay-only loop, noise (white and coloured),
    # quantisation, the general loop (PID, load step, setpoint, operating point)
    (FOPDT(1.0, 2.0, 0.7), Relay(hysteresis=0.05), {"noise_std": 0.02, "rng": 3}),
    (SOPDT(2.0, 1.0, 0.4, 0.3), Relay(amplitude=2.0, bias=0.3),
     {"noise_std": 0.01, "noise_correlation_time": 0.05, "quantization": 0.001, "rng": 7}),
    (ReferenceCircuit(), Relay(switching="sample", hysteresis=0.01), {}),
    (FOPDT(1.0, 3.0, 1.0), Relay(), {"pid": PID(kp=0.5, ki=0.1, kd=0.3),
                                     "load_disturbance": (9.0, 0.2), "noise_std": 0.01, "rng": 1}),
    (SOPDT(1.0, 2.0, 0.5, 0.3), None, {"pid": PID(kp=1.0, ki=0.3, kd=0.1),
                                       "setpoint_step": (1.0, 1.0), "operating_point": (0.5, 2.0)}),
]


@pytest.mark.parametrize(("plant", "relay", "kwargs"), CASES, ids=lambda c: str(c)[:40])
@pytest.mark.parametrize("chunk", [1, 997, 1 << 16])
def test_stream_equals_the_experiment_in_memory(plant, relay, kwargs, chunk):
    opts = dict(dt=0.004, duration=30.0, **kwargs)
    whole = simulate_relay_experiment(plant, relay, **opts)
    stream = stream_relay_experiment(plant, relay, chunk_samples=chunk, **opts)
    assert not stream.done
    chunks = list(stream)
    assert stream.done
    assert [c.start for c in chunks] == list(range(0, whole.t.size, chunk))
    for name in ("t", "u", "y", "y_true", "r"):
        got = np.concatenate([getattr(c, name) for c in chunks])
        assert np.array_equal(got, getattr(whole, name)), name
    assert np.array_equal(stream.switch_times, whole.switch_times)
    assert stream.metadata() == whole.metadata()
    assert stream.n_samples == whole.t.size


def test_stream_is_iterated_once_and_reports_after_the_end():
    stream = stream_relay_experiment(FOPDT(1.0, 1.0, 1.0), Relay(), dt=0.01, duration=10.0)
    with pytest.raises(InvalidParameterError, match="once the stream"):
        _ = stream.switch_times
    it = iter(stream)
    with pytest.raises(InvalidParameterError, match="only once"):
        iter(stream)
    assert sum(c.t.size for c in it) == 1001


def test_stream_raises_when_the_loop_diverges_and_validates_up_front():
    stream = stream_relay_experiment(UnstableFOPDT(1.0, 1.0, 1.0), Relay(), dt=0.01,
                                     duration=200.0, chunk_samples=500)
    with pytest.raises(SimulationError, match="diverged"):
        for _ in stream:
            pass
    with pytest.raises(InvalidParameterError, match="chunk_samples"):
        stream_relay_experiment(FOPDT(1, 1, 1), Relay(), dt=0.01, duration=1.0, chunk_samples=0)
    with pytest.raises(InvalidParameterError, match="samples"):
        stream_relay_experiment(FOPDT(1, 1, 1), Relay(), dt=1e-300, duration=1e300)


@pytest.mark.parametrize("plant", [FOPDT(1.0, 2.0, 0.5), SOPDT(1.0, 2.0, 0.5, 0.3)])
def test_closed_loop_simulator_equals_the_public_experiment(plant):
    pid = PID(kp=1.2, ki=0.4, kd=0.2, output_limits=(-3.0, 3.0))
    sim = ClosedLoopSimulator(plant, 0.01, 20.0)
    for sp, ld in ((1.0, 0.0), (0.0, 0.5), (2.0, -0.3)):
        test = sim.simulate_step(pid, setpoint_step=sp, load_step=ld)
        exp = simulate_relay_experiment(plant, None, pid=pid, dt=0.01, duration=20.0,
                                        setpoint_step=(0.0, sp) if sp else None,
                                        load_disturbance=(0.0, ld) if ld else None)
        assert np.array_equal(test.y, exp.y_true)
        assert np.array_equal(test.u, exp.u)
        assert np.array_equal(test.t, exp.t)
        assert not test.diverged


def test_closed_loop_simulator_reports_divergence_and_bad_input():
    # K kp = 10 with the dead time: unstable; the simulator says so and blanks the rest
    sim = ClosedLoopSimulator(FOPDT(1.0, 1.0, 1.0), 0.01, 200.0)
    test = sim.simulate_step(PID(kp=10.0, ki=0.0, kd=0.0), setpoint_step=1.0)
    assert test.diverged
    assert np.isnan(test.y[-1])
    with pytest.raises(InvalidParameterError, match="pid"):
        sim.simulate_step("PID")
    with pytest.raises(InvalidParameterError, match="samples"):
        ClosedLoopSimulator(FOPDT(1.0, 1.0, 1.0), 1e-300, 1e300)
