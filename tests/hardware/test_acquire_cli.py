"""End to end: the emulated rig, `relaytune acquire` as a user runs it, `relaytune identify`.

Each test runs the real command in a subprocess against the emulator's pty (fast: the
emulator advances as fast as the command reads), then identifies the model from the file with
the `identify` command (in this process) and checks it against the plant within 1 %.
"""

from __future__ import annotations

import json
import re

import pytest

from closed_forms import fopdt_ideal
from relaytune.cli.main import main
from relaytune.hardware.protocol import REASONS
from relaytune.io import read_experiment
from relaytune.plants import FOPDT, SOPDT
from relaytune.relay import Relay
from rig_helpers import run_cli, run_cli_on_a_terminal, sidecar

pytestmark = pytest.mark.cc

#: an FOPDT and a two-lag plant, with the options that identify each
PLANTS = {
    "fopdt": (FOPDT(1.0, 5.0, 1.0), ()),   # period 3.67 s: 730 samples a period at 5 ms
    "two-lag": (SOPDT(1.0, 2.0, 0.5, time_constant2=1.0), ("--model", "sopdt", "--distinct-poles")),
}
#: the live view's numbers: "period P ± S s, amplitude A ± S"
LIVE = re.compile(r"(\d+) cycles \((\d+) settled\)  period ([0-9.e+-]+) ± ([0-9.e+-]+) s, "
                  r"amplitude ([0-9.e+-]+) ± ([0-9.e+-]+)  (converg\w+) (\d+)/(\d+) \[ *(\d+) %\]")


def _identify(capsys, path, *args):
    capsys.readouterr()
    status = main(["identify", str(path), "--json", *args])
    out = capsys.readouterr()
    assert status == 0, out.err
    return json.loads(out.out)


def _check_sidecar(path, *, mode, switching="sample"):
    meta = sidecar(path)
    assert meta["source"] == "relaytune.acquire"
    assert meta["complete"] is True
    assert meta["mode"] == mode
    assert meta["relay"]["switching"] == switching
    assert meta["switching"] == switching
    assert meta["firmware_version"] == "1.0.0"
    assert meta["protocol_version"] == 1
    assert meta["rig"]["board"] == "emulator"
    for key in ("output", "safe_output", "process_value", "max_time", "watchdog", "watch",
                "cycle_timeout", "saturation"):
        assert key in meta["limits"]
    return meta


def test_fopdt_relay_test_identified_within_one_percent(make_emulator, tmp_path, capsys):
    plant = FOPDT(1.0, 5.0, 1.0)   # period 3.7 s: 740 samples a period at 5 ms
    emu = make_emulator(plant)
    out = tmp_path / "run.csv"
    proc = run_cli("acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0",
                   "--setpoint", "0", "--sample-period", "0.005", "--cycles", "8", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "stopped: converged" in proc.stdout
    # the live view ends with the converged limit cycle, next to the exact one
    views = [LIVE.search(line) for line in proc.stderr.splitlines()]
    last = [m for m in views if m][-1]
    cycles, settled, period, period_sd, amp, amp_sd = (float(x) for x in last.groups()[:6])
    a_exact, p_exact = fopdt_ideal(1.0, 5.0, 1.0, 1.0)
    assert cycles >= settled >= 8
    assert period == pytest.approx(p_exact, rel=0.01)
    assert amp == pytest.approx(a_exact, rel=0.01)
    assert 0 <= period_sd < 0.01 * period
    assert 0 <= amp_sd < 0.01 * amp
    # at most the cycles asked for: a run that stops a cycle late still shows 8/8
    assert last.group(7, 8, 9, 10) == ("converged", str(min(int(settled), 8)), "8", "100")
    meta = _check_sidecar(out, mode="relay")
    assert meta["stop"]["reason"] == "converged"
    assert meta["stop"]["safe_state"].startswith("confirmed by the board")
    assert meta["lost_samples"] == 0
    assert meta["settings"]["dt"] == 0.005
    rec = read_experiment(out)
    assert rec.n == meta["samples"]
    # the board is in its safe state: the run is over and the output is the operating point's
    assert emu.wait_until(lambda e: e.board_state == "done")
    assert emu.plant_input == emu.safe_output
    assert REASONS[emu.board_reason][0] == "host_stop"
    res = _identify(capsys, out, "--gain", "1")
    p = res["parameters"]
    assert p["T1"] == pytest.approx(5.0, rel=0.01)
    assert p["D"] == pytest.approx(1.0, rel=0.01)


def test_two_lag_plant_identified_within_one_percent(make_emulator, tmp_path, capsys):
    """Run as in a shell: the live view is one line rewritten in place on the terminal."""
    plant = SOPDT(1.0, 2.0, 0.5, time_constant2=1.0)  # period 3.8 s
    emu = make_emulator(plant)
    out = tmp_path / "lag2.csv"
    status, stdout, term = run_cli_on_a_terminal(
        "acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0", "--setpoint", "0",
        "--sample-period", "0.004", "--cycles", "8", "--out", str(out))
    assert status == 0, term
    assert "stopped: converged" in stdout
    term = term.replace("\r\n", "\n")                         # the terminal's own newline
    views = [v for v in term.split("\r") if v.strip()]
    assert all("\n" not in v for v in views[:-1])          # rewritten in place...
    assert views[-1].endswith("\n")                        # ...and the last one kept
    assert "converged 8/8 [100 %]" in views[-1]
    progress = [int(m.group(10)) for m in map(LIVE.search, views) if m]
    assert progress == sorted(progress)                    # convergence only moves forward
    _check_sidecar(out, mode="relay")
    res = _identify(capsys, out, "--gain", "1", "--model", "sopdt", "--distinct-poles")
    p = res["parameters"]
    assert sorted((p["T1"], p["T2"])) == pytest.approx([1.0, 2.0], rel=0.01)
    assert p["D"] == pytest.approx(0.5, rel=0.01)


def test_biased_relay_with_rest_gives_the_gain(make_emulator, tmp_path, capsys):
    """A rest phase records the operating point; a biased relay then measures K as well."""
    plant = FOPDT(2.0, 5.0, 1.0)
    emu = make_emulator(plant, operating_point=(0.5, 1.0), y_range=(-6.0, 6.0))
    out = tmp_path / "biased.csv"
    proc = run_cli("acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0.8",
                   "--setpoint", "1.5", "--rest", "2", "--sample-period", "0.005", "--cycles", "8",
                   "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    meta = sidecar(out)
    u0, y0 = meta["settings"]["operating_point"]
    assert u0 == pytest.approx(emu.safe_output, abs=1e-12)
    assert y0 == pytest.approx(1.0, abs=2e-4)
    # the flat rest before the relay reads as a clipped bottom to the clipping check
    res = _identify(capsys, out, "--no-clip-check")
    p = res["parameters"]
    assert res["gain_source"] == "biased-relay"
    assert p["K"] == pytest.approx(2.0, rel=0.01)
    assert p["T1"] == pytest.approx(5.0, rel=0.01)
    assert p["D"] == pytest.approx(1.0, rel=0.01)


def _check_parameters(res, name):
    p = res["parameters"]
    if name == "fopdt":
        assert p["T1"] == pytest.approx(5.0, rel=0.01)
    else:
        assert sorted((p["T1"], p["T2"])) == pytest.approx([1.0, 2.0], rel=0.01)
    assert p["D"] == pytest.approx(PLANTS[name][0].dead_time, rel=0.01)


@pytest.mark.parametrize("name", PLANTS)
def test_online_mode_identified_within_one_percent(make_emulator, tmp_path, capsys, name):
    plant, options = PLANTS[name]
    emu = make_emulator(plant)
    out = tmp_path / "online.csv"
    proc = run_cli("acquire", "--port", emu.port, "--mode", "online", "--pid", "0.4,0.1,0",
                   "--relay-height", "1", "--bias", "0", "--setpoint", "0", "--sample-period",
                   "0.005", "--cycles", "8", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    meta = _check_sidecar(out, mode="online")
    assert meta["pid"]["kp"] == 0.4
    assert meta["settings"]["scheme"] == "online"
    _check_parameters(_identify(capsys, out, "--gain", "1", "--pid", "0.4,0.1,0", *options), name)


@pytest.mark.parametrize("name", PLANTS)
def test_logger_mode_on_the_comparator_rig(make_emulator, tmp_path, capsys, name):
    """The reference's rig: an analog comparator closes the loop; the board only records."""
    plant, options = PLANTS[name]
    emu = make_emulator(plant, external_relay=Relay(1.0))
    out = tmp_path / "scope.csv"
    proc = run_cli("acquire", "--port", emu.port, "--mode", "logger", "--sample-period", "0.005",
                   "--cycles", "8", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    _check_sidecar(out, mode="logger", switching="exact")
    _check_parameters(_identify(capsys, out, "--gain", "1", *options), name)


def test_identify_tune_and_report_straight_on(make_emulator, tmp_path):
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0))
    out = tmp_path / "run.csv"
    proc = run_cli("acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0", "--setpoint",
                   "0", "--sample-period", "0.005", "--cycles", "6", "--out", str(out), "--identify",
                   "--gain", "1", "--tune", "--report", "--model", "fopdt")
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    # in order: the acquisition, the identified model, the tuning, the report
    at = [text.index(s) for s in ("stopped: converged", "\nT1 ", "parallel   kp =", "report:")]
    assert at == sorted(at), text
    t1 = float(re.search(r"^T1 +([0-9.e+-]+)", text, re.MULTILINE).group(1))
    assert t1 == pytest.approx(5.0, rel=0.01)
    html = out.with_suffix(".html")
    assert f"report:  {html}" in text
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") or page.lstrip().lower().startswith("<!doctype html")
    assert "</html>" in page


def test_json_summary(make_emulator, tmp_path, capsys):
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0))
    out = tmp_path / "run.csv"
    status = main(["acquire", "--port", emu.port, "--relay-height", "1", "--bias", "0", "--setpoint",
                   "0", "--sample-period", "0.005", "--cycles", "4", "--out", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert status == 0
    assert doc["schema_version"] == 1
    assert doc["stop_reason"] == "converged"
    assert doc["rig"]["protocol_version"] == 1
    assert doc["samples"] == read_experiment(out).n


def test_bad_options_are_one_line(make_emulator, tmp_path, capsys):
    emu = make_emulator(FOPDT(1.0, 5.0, 1.0), speed=1.0)
    # a relay level beyond the output range: one line naming the option, exit 2, no file
    assert main(["acquire", "--port", emu.port, "--relay-height", "5", "--out", str(tmp_path / "b.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "relay-height" in err
    assert not (tmp_path / "b.csv").exists()
    assert not (tmp_path / "b.partial.csv").exists()
    assert emu.board_state in ("idle", "ready")  # nothing was started
    assert main(["acquire", "--port", str(tmp_path / "no-such-port"), "--out", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert "cannot open the port" in err
    assert err.count("\n") == 1
    # the real command: no traceback either
    proc = run_cli("acquire", "--port", emu.port, "--mode", "online", "--out", str(tmp_path / "d.csv"))
    assert proc.returncode == 2
    assert proc.stderr.strip() == "relaytune acquire: error: `--mode online` needs `--pid KP,KI,KD`."
