"""Every injected fault ends in the safe state, with the reason reported and the samples kept."""

from __future__ import annotations

import pytest

from relaytune.hardware import Fault, Limits, RigConfig, SerialBackend, acquire
from relaytune.hardware.protocol import REASONS
from relaytune.identification import identify
from relaytune.io import read_experiment
from relaytune.plants import FOPDT
from relaytune.relay import Relay
from rig_helpers import sidecar

pytestmark = pytest.mark.cc

PLANT = FOPDT(1.0, 5.0, 1.0)  # period 3.7 s, amplitude 0.18 with h = 1
DT = 0.005


def _run(make_emulator, tmp_path, faults, *, cycles=0, max_time=40.0, noise=0.0, **limits):
    emu = make_emulator(PLANT, faults=faults, noise_std=noise, rng=3)
    cfg = RigConfig(mode="relay", sample_period=DT, relay=Relay(1.0), setpoint=0.0,
                    limits=Limits(max_time=max_time, **limits))
    acq = acquire(SerialBackend(emu.port, link_timeout=2.0), cfg, tmp_path / "run.csv", cycles=cycles)
    return emu, acq


def _safe(emu):
    """The board has ended its run and its output is the safe value (a welded actuator may
    still drive the plant: that is the runaway fault)."""
    return emu.board_state == "done" and emu.board_output == emu.safe_output


def _kept(acq, t_fault):
    """The file is complete and holds the samples up to the fault (and a little after)."""
    rec = read_experiment(acq.path, check_clipping=False)
    assert rec.n == acq.samples
    assert sidecar(acq.path)["complete"] is True
    assert rec.t[-1] >= t_fault - 1.0
    return rec


@pytest.mark.parametrize(("fault", "limits", "reason"), [
    ("stuck", {"frozen": 0.5}, "frozen"),
    ("saturate", {}, "saturated"),
    ("runaway", {"watch": (2.0, 0.05)}, "runaway"),
    ("runaway", {"process_value": (-1.0, 1.0)}, "pv_high"),
])
def test_sensor_and_actuator_faults_trip_a_limit(make_emulator, tmp_path, fault, limits, reason):
    emu, acq = _run(make_emulator, tmp_path, [Fault(fault, start=10.0)], noise=1e-3, **limits)
    assert acq.stop_reason == "limit"
    assert acq.limit == reason
    assert reason in acq.message
    assert acq.safe_state.startswith("confirmed by the board")
    assert _safe(emu)
    assert REASONS[emu.board_reason][0] == reason
    meta = sidecar(acq.path)
    assert meta["stop"]["limit"] == reason
    rec = _kept(acq, 10.0 - emu.run_started)
    assert rec.u[-1] == emu.safe_output  # the tripping sample already has the safe output


def test_a_host_that_stops_talking(make_emulator, tmp_path):
    emu, acq = _run(make_emulator, tmp_path, [Fault("host-silent", start=8.0)], watchdog=1.0)
    assert acq.stop_reason == "limit"
    assert acq.limit == "host_lost"
    assert _safe(emu)
    _kept(acq, 8.0 - emu.run_started)


def test_a_pulled_cable(make_emulator, tmp_path):
    emu, acq = _run(make_emulator, tmp_path, [Fault("disconnect", start=8.0)], watchdog=1.0)
    assert acq.stop_reason == "link_lost"
    assert "not confirmed" in acq.safe_state  # the host cannot reach the board any more...
    assert emu.wait_until(_safe, timeout=20.0)  # ...its watchdog makes it safe by itself
    assert REASONS[emu.board_reason][0] == "host_lost"
    assert sidecar(acq.path)["stop"]["reason"] == "link_lost"
    _kept(acq, 8.0 - emu.run_started)


def test_a_noisy_link_loses_nothing(make_emulator, tmp_path):
    """Dropped and corrupted bytes both ways: frames are resent from the board's history."""
    faults = [Fault("drop", rate=0.002), Fault("corrupt", rate=0.002)]
    emu, acq = _run(make_emulator, tmp_path, faults, cycles=8)
    assert acq.stop_reason == "converged", acq.message
    assert acq.lost_samples == 0
    assert _safe(emu)
    rec = read_experiment(acq.path)  # regular sampling: no gap to resample over
    res = identify(rec, model="fopdt", gain=1.0)
    assert res.parameters["T1"] == pytest.approx(5.0, rel=0.01)
    assert res.parameters["D"] == pytest.approx(1.0, rel=0.01)
