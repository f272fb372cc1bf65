"""Every injected fault ends in the safe state, with the reason reported and the samples kept.

Each test runs the real `relaytune acquire` in a subprocess against an emulator with the fault
(the emulator in this process, so the test can read the board's own state afterwards; fault
times count from the test's first sample, however long the command takes to start).
"""

from __future__ import annotations

import json

import pytest

from relaytune.hardware import Fault
from relaytune.hardware.protocol import REASONS
from relaytune.identification import identify
from relaytune.io import read_experiment
from relaytune.plants import FOPDT
from rig_helpers import run_cli, sidecar

pytestmark = pytest.mark.cc

PLANT = FOPDT(1.0, 5.0, 1.0)  # period 3.67 s, amplitude 0.18 with h = 1
DT = 0.005


def _run(make_emulator, tmp_path, faults, *options, cycles=0, max_time=40.0, noise=0.0):
    """The fault injected, the command run with `options`: (emulator, process, JSON summary)."""
    emu = make_emulator(PLANT, faults=faults, fault_origin="run", noise_std=noise, rng=3)
    out = tmp_path / "run.csv"
    proc = run_cli("acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0", "--setpoint",
                   "0", "--sample-period", str(DT), "--cycles", str(cycles), "--max-time",
                   str(max_time), "--out", str(out), "--json", *options)
    assert "Traceback" not in proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["out"] == str(out)
    return emu, proc, doc


def _stopped_on(proc, doc, reason_text):
    """Exit 2 and the reason on stderr, in the one line the command ends with."""
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("relaytune acquire: stopped before convergence: ")
    assert reason_text in last
    assert doc["converged"] is False


def _safe(emu):
    """The board has ended its run and its output is the safe value (a welded actuator may
    still drive the plant: that is the runaway fault)."""
    return emu.board_state == "done" and emu.board_output == emu.safe_output


def _kept(doc, t_fault):
    """The file is complete and holds the samples up to the fault (and a little after)."""
    rec = read_experiment(doc["out"], check_clipping=False)
    assert rec.n == doc["samples"]
    assert sidecar(doc["out"])["complete"] is True
    assert rec.t[-1] >= t_fault - 1.0
    return rec


@pytest.mark.parametrize(("fault", "options", "reason"), [
    ("stuck", ("--frozen", "0.5"), "frozen"),
    ("saturate", (), "saturated"),
    ("runaway", ("--watch", "2,0.05"), "runaway"),
    ("runaway", ("--pv-limits=-1,1",), "pv_high"),
])
def test_sensor_and_actuator_faults_trip_a_limit(make_emulator, tmp_path, fault, options, reason):
    emu, proc, doc = _run(make_emulator, tmp_path, [Fault(fault, start=10.0)], *options, noise=1e-3)
    _stopped_on(proc, doc, reason)
    assert doc["stop_reason"] == "limit"
    assert doc["limit"] == reason
    assert doc["safe_state"].startswith("confirmed by the board")
    assert _safe(emu)
    assert REASONS[emu.board_reason][0] == reason
    assert sidecar(doc["out"])["stop"]["limit"] == reason
    rec = _kept(doc, 10.0)
    assert rec.u[-1] == emu.safe_output  # the tripping sample already has the safe output


def test_a_host_that_stops_talking(make_emulator, tmp_path):
    emu, proc, doc = _run(make_emulator, tmp_path, [Fault("host-silent", start=8.0)],
                          "--watchdog", "1")
    _stopped_on(proc, doc, "host_lost")
    assert doc["limit"] == "host_lost"
    assert _safe(emu)
    _kept(doc, 8.0)


def test_a_pulled_cable(make_emulator, tmp_path):
    emu, proc, doc = _run(make_emulator, tmp_path, [Fault("disconnect", start=8.0)], "--watchdog", "1")
    assert doc["message"]
    _stopped_on(proc, doc, doc["message"])
    assert doc["stop_reason"] == "link_lost"
    assert "not confirmed" in doc["safe_state"]  # the host cannot reach the board any more...
    assert emu.wait_until(_safe, timeout=20.0)  # ...its watchdog makes it safe by itself
    assert REASONS[emu.board_reason][0] == "host_lost"
    assert sidecar(doc["out"])["stop"]["reason"] == "link_lost"
    _kept(doc, 8.0)


def test_a_noisy_link_loses_nothing(make_emulator, tmp_path):
    """Dropped and corrupted bytes both ways: frames are resent from the board's history."""
    faults = [Fault("drop", rate=0.002), Fault("corrupt", rate=0.002)]
    emu, proc, doc = _run(make_emulator, tmp_path, faults, cycles=8)
    assert proc.returncode == 0, proc.stderr
    assert doc["stop_reason"] == "converged", doc["message"]
    assert doc["lost_samples"] == 0
    assert _safe(emu)
    rec = read_experiment(doc["out"])  # regular sampling: no gap to resample over
    res = identify(rec, model="fopdt", gain=1.0)
    assert res.parameters["T1"] == pytest.approx(5.0, rel=0.01)
    assert res.parameters["D"] == pytest.approx(1.0, rel=0.01)
