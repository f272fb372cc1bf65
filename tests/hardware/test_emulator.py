"""The emulated rig against relaytune's simulator: the same experiment, sample for sample.

ADC and DAC steps of 2**-14 (16 bits over [-2, 2)) put both on one grid, so the firmware's
integer relay and the simulator's sampled relay see identical numbers: the recordings agree
to the last step. The analog comparator of logger mode is checked against the simulator's
exact-crossing relay the same way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from relaytune.hardware import Limits, RigConfig, SerialBackend, acquire
from relaytune.io import read_experiment
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay, simulate_relay_experiment

pytestmark = pytest.mark.cc

Q = 2.0**-14
GRID = (-2.0, -2.0 + 65535 * Q)  # code k stands for -2 + k Q exactly


@pytest.mark.parametrize(("plant", "eps"), [(FOPDT(1.0, 5.0, 1.0), 0.0),
                                            (SOPDT(1.0, 2.0, 0.5, time_constant2=1.0), 0.03)],
                         ids=["fopdt", "sopdt"])
def test_relay_mode_equals_the_sampled_simulation(make_emulator, tmp_path, plant, eps):
    emu = make_emulator(plant, y_range=GRID, u_range=GRID)
    dt, T = 0.005, 20.0
    cfg = RigConfig(mode="relay", sample_period=dt, relay=Relay(1.0, hysteresis=eps), setpoint=0.0,
                    limits=Limits(max_time=T))
    acq = acquire(SerialBackend(emu.port), cfg, tmp_path / "run.csv", cycles=0)
    assert acq.stop_reason == "max_time"
    assert acq.lost_samples == 0
    rec = read_experiment(acq.path)
    sim = simulate_relay_experiment(plant, Relay(1.0, hysteresis=eps, switching="sample"), dt=dt,
                                    duration=T, quantization=Q)
    n = rec.n
    assert n == round(T / dt)
    np.testing.assert_array_equal(rec.t, np.arange(n) * dt)
    np.testing.assert_array_equal(rec.u, sim.u[:n])
    assert np.max(np.abs(rec.y - sim.y[:n])) <= Q  # equal, or one step at a rounding tie
    assert np.count_nonzero(rec.y != sim.y[:n]) <= 2


def test_logger_mode_records_the_analog_comparator(make_emulator, tmp_path):
    plant = FOPDT(1.0, 5.0, 1.0)
    comparator = Relay(1.0, hysteresis=0.02)
    emu = make_emulator(plant, y_range=GRID, u_range=GRID, external_relay=comparator)
    dt, T = 0.005, 15.0
    cfg = RigConfig(mode="logger", sample_period=dt, limits=Limits(max_time=T), u_threshold=0.0)
    acq = acquire(SerialBackend(emu.port), cfg, tmp_path / "run.csv", cycles=0)
    assert acq.setup.switching == "exact"
    rec = read_experiment(acq.path)
    # the comparator ran from the emulator's start; the board's sample 0 is at run_started
    k0 = round(emu.run_started / dt)
    assert math.isclose(k0 * dt, emu.run_started, abs_tol=1e-9)
    sim = simulate_relay_experiment(plant, Relay(1.0, hysteresis=0.02, switching="exact"), dt=dt,
                                    duration=emu.run_started + T, quantization=Q)
    n = rec.n
    np.testing.assert_array_equal(rec.u, sim.u[k0:k0 + n])
    assert np.max(np.abs(rec.y - sim.y[k0:k0 + n])) <= Q


def test_online_mode_matches_the_simulated_online_scheme(make_emulator, tmp_path):
    """The firmware's PID (single precision, output rounded to the DAC) against the simulator's."""
    from relaytune.relay import PID
    from relaytune.signals import measure_limit_cycle

    plant = FOPDT(1.0, 5.0, 1.0)
    pid = PID(kp=0.4, ki=0.1, kd=0.0)
    emu = make_emulator(plant, y_range=GRID, u_range=GRID)
    dt, T = 0.005, 40.0
    cfg = RigConfig(mode="online", sample_period=dt, relay=Relay(1.0), setpoint=0.0, pid=pid,
                    limits=Limits(max_time=T))
    acq = acquire(SerialBackend(emu.port), cfg, tmp_path / "run.csv", cycles=0)
    rec = read_experiment(acq.path)
    sim = simulate_relay_experiment(plant, Relay(1.0, switching="sample"), pid=pid, dt=dt, duration=T,
                                    quantization=Q)
    a = measure_limit_cycle(rec)
    b = measure_limit_cycle(sim.to_recording())
    assert a.period == pytest.approx(b.period, rel=2e-3)
    assert a.amplitude == pytest.approx(b.amplitude, rel=2e-3)
    n = min(rec.n, 2000)
    # before the loops drift apart by a sample at some switch, u agrees to the DAC's step
    assert np.median(np.abs(rec.u[:n] - sim.u[:n])) <= 2 * Q
