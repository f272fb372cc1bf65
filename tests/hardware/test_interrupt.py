"""Ctrl-C and a hard kill of `relaytune acquire`: the rig ends safe, nothing recorded is lost."""

from __future__ import annotations

import signal
import time

import pytest

from relaytune.hardware.protocol import REASONS
from relaytune.hardware.recorder import partial_path
from relaytune.io import read_experiment, sidecar_path
from relaytune.plants import FOPDT
from rig_helpers import cli_process, sidecar

pytestmark = pytest.mark.cc


def _start(emu, out, *extra):
    return cli_process("acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0",
                       "--setpoint", "0", "--sample-period", "0.005", "--out", str(out), *extra)


def _wait_rows(path, rows, proc, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and path.read_text().count("\n") > rows:
            return
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.1)
    pytest.fail(f"{path} did not reach {rows} rows")


def test_ctrl_c_stops_safely_and_finishes_the_file(make_emulator, tmp_path):
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0), speed=1.0)  # real time: a test a person would watch
    out = tmp_path / "run.csv"
    proc = _start(emu, out)
    _wait_rows(partial_path(out), 300, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "interrupted" in err
    assert "Traceback" not in err
    meta = sidecar(out)
    assert meta["stop"]["reason"] == "interrupted"
    assert meta["stop"]["safe_state"].startswith("confirmed by the board")
    rec = read_experiment(out, check_clipping=False)
    assert rec.n == meta["samples"] >= 300
    assert not partial_path(out).exists()
    assert emu.board_state == "done"
    assert REASONS[emu.board_reason][0] == "host_stop"
    assert emu.board_output == emu.safe_output


def test_a_killed_host_leaves_a_readable_partial_file(make_emulator, tmp_path):
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0), speed=1.0)
    out = tmp_path / "run.csv"
    proc = _start(emu, out, "--watchdog", "0.5")
    part = partial_path(out)
    _wait_rows(part, 300, proc)
    proc.kill()  # SIGKILL: no clean-up at all
    proc.communicate(timeout=30)
    assert not out.exists()
    rec = read_experiment(part, check_clipping=False)  # whole rows only, a sidecar beside it
    assert rec.n >= 300
    assert rec.metadata["complete"] is False
    assert rec.metadata["mode"] == "relay"
    assert sidecar_path(part).exists()
    # the board notices the silence and goes safe by itself
    assert emu.wait_until(lambda e: e.board_state == "done", timeout=20.0)
    assert REASONS[emu.board_reason][0] == "host_lost"
    assert emu.board_output == emu.safe_output
