"""A host-decided relay over a read/write pair of callables (a DAQ or PLC), on a simulated oven.

No compiler and no port: the "instrument" is a PlantStepper driven by a simulated clock.
"""

from __future__ import annotations

import numpy as np
import pytest

from relaytune.exceptions import InvalidParameterError
from relaytune.hardware import HostRelay, HostRelayBackend, Limits, RigConfig, acquire
from relaytune.identification import identify
from relaytune.io import read_experiment
from relaytune.plants import FOPDT, PlantStepper
from relaytune.relay import Relay


class SimulatedOven:
    """Heater power u in %, temperature y in degC; time passes only when the loop sleeps."""

    def __init__(self, plant, dt, *, ambient=25.0, noise=0.0, rng=None):
        self.stepper = PlantStepper(plant, dt, operating_point=(0.0, ambient))
        self.dt = dt
        self.t = 0.0
        self.u = 0.0
        self.noise = noise
        self.rng = np.random.default_rng(rng)
        self.writes = []

    def clock(self):
        return self.t

    def sleep(self, seconds):
        # the clock moves by `seconds`; the plant steps at each whole sample it passes
        self.t += seconds
        while self.stepper.t + self.dt <= self.t + 1e-9:
            self.stepper.step(self.u)

    def read(self):
        assert abs(self.t - self.stepper.t) < 1e-6  # the loop reads on its sample grid
        return self.stepper.output + self.noise * self.rng.standard_normal()

    def write(self, u):
        self.u = u
        self.writes.append((self.t, u))


def test_oven_at_10_hz_identified_within_one_percent(tmp_path):
    plant = FOPDT(0.8, 120.0, 20.0)  # degC per %, s, s
    oven = SimulatedOven(plant, 0.1, noise=0.02, rng=11)
    backend = HostRelayBackend(oven.read, oven.write, output_range=(0.0, 100.0), safe_output=0.0,
                               y_range=(0.0, 300.0), name="oven", clock=oven.clock, sleep=oven.sleep)
    cfg = RigConfig(sample_period=0.1, relay=Relay(amplitude=50.0, bias=50.0, hysteresis=0.1),
                    setpoint=60.0, rest=30.0, limits=Limits(max_time=4000.0, process_value=(0.0, 95.0),
                                                          watch=(90.0, 0.5), watchdog=0.0))
    acq = acquire(backend, cfg, tmp_path / "oven.csv", cycles=8, clock=oven.clock)
    assert acq.stop_reason == "converged"
    assert oven.writes[-1][1] == 0.0  # the heater is off at the end
    rec = read_experiment(acq.path, check_clipping=False)
    assert rec.metadata["settings"]["operating_point"] == pytest.approx([0.0, 25.0], abs=0.01)
    assert rec.metadata["relay"]["switching"] == "sample"
    fig = acq.plot()
    assert len(fig.axes) == 2
    assert "converged" in fig.axes[0].get_title()
    res = identify(rec, model="fopdt")
    assert res.gain_source == "biased-relay"
    assert res.parameters["K"] == pytest.approx(0.8, rel=0.01)
    assert res.parameters["T1"] == pytest.approx(120.0, rel=0.01)
    assert res.parameters["D"] == pytest.approx(20.0, rel=0.01)


def test_limits_end_the_loop_safely(tmp_path):
    """The heater's thermostat fails (full power whatever we write): the watch catches it."""
    plant = FOPDT(0.8, 120.0, 20.0)
    oven = SimulatedOven(plant, 0.5)
    welded = {"on": False}

    def write(u):
        oven.write(100.0 if welded["on"] else u)

    def read():
        welded["on"] = oven.t > 600.0
        return oven.read()

    backend = HostRelayBackend(read, write, output_range=(0.0, 100.0), safe_output=0.0,
                               clock=oven.clock, sleep=oven.sleep)
    cfg = RigConfig(sample_period=0.5, relay=Relay(amplitude=50.0, bias=50.0), setpoint=60.0,
                    limits=Limits(max_time=4000.0, watch=(90.0, 0.5), watchdog=0.0))
    acq = acquire(backend, cfg, tmp_path / "fail.csv", cycles=0, clock=oven.clock)
    assert acq.stop_reason == "limit"
    assert acq.limit == "runaway"
    assert acq.safe_state == "the safe output was written to the actuator"
    assert read_experiment(acq.path, check_clipping=False).u[-1] == 0.0


def test_a_read_that_fails_ends_the_run(tmp_path):
    calls = {"n": 0}
    t = {"now": 0.0}

    def read():
        calls["n"] += 1
        if calls["n"] > 50:
            raise OSError("Modbus timeout")
        return 20.0

    backend = HostRelayBackend(read, lambda u: None, output_range=(0.0, 1.0), safe_output=0.0,
                               clock=lambda: t["now"], sleep=lambda s: t.__setitem__("now", t["now"] + s))
    acq = acquire(backend, RigConfig(sample_period=1.0, relay=Relay(0.5, bias=0.5), setpoint=30.0,
                                     limits=Limits(watchdog=0.0)),
                  tmp_path / "err.csv", clock=lambda: t["now"])
    assert acq.stop_reason == "error"
    assert "Modbus timeout" in acq.message
    assert acq.samples == 50


def test_host_relay_pattern_and_errors():
    relay = HostRelay(Relay(amplitude=1.0), setpoint=0.0, limits=Limits(max_time=5.0, watchdog=0.0))
    outs = [relay(np.sin(t), t) for t in np.arange(0.0, 10.0, 0.5)]
    assert not relay.running
    assert relay.reason == "max_time"
    assert outs[-1] == relay.safe_output
    rec = relay.recording()
    assert rec.n == 11
    with pytest.raises(InvalidParameterError, match="within the output"):
        HostRelay(Relay(amplitude=2.0), limits=Limits(output=(-1.0, 1.0)))
    with pytest.raises(InvalidParameterError, match="mode 'relay'"):
        HostRelayBackend(lambda: 0.0, lambda u: None, output_range=(0, 1), safe_output=0).configure(
            RigConfig(mode="logger"))
