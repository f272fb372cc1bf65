"""The ngspice twin of the reference rig against closed forms and relaytune's own simulator."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess

import numpy as np
import pandas as pd
import pytest

from relaytune.cli.main import main
from relaytune.exceptions import (
    ExternalToolError,
    InvalidParameterError,
    LimitCycleNotFoundError,
)
from relaytune.io import sidecar_path
from relaytune.plants import ReferenceCircuit, parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import measure_limit_cycle
from relaytune.spice import (
    CircuitParameters,
    parse_wrdata,
    run_spice,
    run_spice_batch,
    spice_table,
)

pytestmark = pytest.mark.spice

# exact limit cycle of 1/(0.1 s + 1)^8 under an ideal relay of height h (project notes, ecosystem.md;
# derived independently of both simulators)
EXACT_PERIOD = 1.510725
EXACT_AMPLITUDE_PER_H = 0.679765
DURATION = 20.0  # s of circuit time: ~13 cycles, settled after ~4 s


def cycle(t, u, y):
    """Period and amplitude of the settled limit cycle (relaytune.signals.measure_limit_cycle)."""
    lc = measure_limit_cycle(np.asarray(t), np.asarray(y), np.asarray(u))
    assert lc.cycles_used >= 5, f"only {lc.cycles_used} settled cycles"
    return lc.period, lc.amplitude


def own_cycle(plant, relay):
    exp = simulate_relay_experiment(plant, relay, duration=DURATION)
    return cycle(exp.t, exp.u, exp.y)


@pytest.fixture(scope="module")
def default_run():
    return run_spice(CircuitParameters(vsat=10.0), duration=DURATION)


def test_default_circuit_matches_exact_eight_lag_limit_cycle(default_run):
    period, amp = cycle(default_run.t, default_run.u, default_run.y)
    assert period == pytest.approx(EXACT_PERIOD, rel=5e-3)
    assert amp / 10.0 == pytest.approx(EXACT_AMPLITUDE_PER_H, rel=5e-3)
    # much tighter in fact: the ideal comparator reproduces the ideal relay to ~1e-4
    assert period == pytest.approx(EXACT_PERIOD, rel=5e-4)
    assert amp / 10.0 == pytest.approx(EXACT_AMPLITUDE_PER_H, rel=5e-4)


def test_default_circuit_matches_relaytune_simulation(default_run):
    ref_period, ref_amp = own_cycle(ReferenceCircuit(), Relay(amplitude=10.0))
    period, amp = cycle(default_run.t, default_run.u, default_run.y)
    assert period == pytest.approx(ref_period, rel=5e-3)
    assert amp == pytest.approx(ref_amp, rel=5e-3)


def test_recording_is_an_experiment(default_run):
    rec = default_run
    meta = rec.metadata
    assert meta["source"] == "ngspice"
    assert meta["ngspice_version"] != "unknown"
    assert meta["plant"] == "circuit:R=10k*8,C=10u*8"
    assert CircuitParameters.from_dict(dict(meta["circuit"])) == CircuitParameters(vsat=10.0)
    assert rec.u.max() == pytest.approx(10.0, abs=1e-4)
    assert rec.u.min() == pytest.approx(-10.0, abs=1e-4)
    assert rec.t[-1] == pytest.approx(DURATION, rel=1e-3)
    assert rec.y_true is None  # no noise requested


def test_swept_components_move_the_limit_cycle_as_the_transfer_function_predicts():
    slow = CircuitParameters(vsat=8.0, resistances=[47e3] + [10e3] * 7)
    fast = CircuitParameters(vsat=8.0, resistances=[10e3] * 5 + [4.7e3] * 3,
                             capacitances=[10e-6] * 4 + [2.2e-6] + [10e-6] * 3)
    runs = run_spice_batch([slow, fast], n_jobs=2, progress=False, duration=DURATION)
    base_period, base_amp = EXACT_PERIOD, EXACT_AMPLITUDE_PER_H * 8.0
    measured = [cycle(r.t, r.u, r.y) for r in runs]
    for params, (period, amp) in zip([slow, fast], measured, strict=True):
        ref_period, ref_amp = own_cycle(params.plant, Relay(amplitude=8.0))
        assert period == pytest.approx(ref_period, rel=5e-3)
        assert amp == pytest.approx(ref_amp, rel=5e-3)
    # the direction of each change is the one G(s) predicts through the describing function:
    # period ~ Pu = 2 pi/w180 and amplitude ~ (4h/pi)|G(j w180)| = 4h/(pi Ku)
    def df(plant):
        ku, pu = plant.ultimate_point()
        return pu, 4.0 * 8.0 / (np.pi * ku)

    base_df = df(ReferenceCircuit())
    for params, (period, amp) in zip([slow, fast], measured, strict=True):
        pred = df(params.plant)
        assert np.sign(period - base_period) == np.sign(pred[0] - base_df[0]) != 0
        assert np.sign(amp - base_amp) == np.sign(pred[1] - base_df[1]) != 0
        assert period / base_period == pytest.approx(pred[0] / base_df[0], rel=0.02)
        assert amp / base_amp == pytest.approx(pred[1] / base_df[1], rel=0.02)
    p_slow, p_fast = measured[0][0], measured[1][0]
    assert p_slow > base_period > p_fast
    table = spice_table(runs)
    assert table.loc[0, "R1"] == 47e3
    assert table.loc[0, "T"] == pytest.approx(p_slow, rel=2e-3)


def test_hysteresis_matches_a_hysteresis_relay():
    params = CircuitParameters(vsat=10.0, hysteresis=0.5)
    rec = run_spice(params, duration=DURATION)
    period, amp = cycle(rec.t, rec.u, rec.y)
    ref_period, ref_amp = own_cycle(params.plant, Relay(amplitude=10.0, hysteresis=0.5))
    assert period == pytest.approx(ref_period, rel=5e-3)
    assert amp == pytest.approx(ref_amp, rel=5e-3)
    assert period > EXACT_PERIOD * 1.01  # the hysteresis is visible, not lost in the model


def test_real_op_amps_shift_the_amplitude_by_the_buffer_gain(default_run):
    """AD8031 followers have DC gain A0/(1+A0); seven of them scale G(s) and thus the amplitude."""
    params = CircuitParameters.realistic(vsat=10.0)
    rec = run_spice(params, duration=DURATION)
    period, amp = cycle(rec.t, rec.u, rec.y)
    ideal_period, ideal_amp = cycle(default_run.t, default_run.u, default_run.y)
    g = params.buffer_gain / (1.0 + params.buffer_gain)
    assert amp / ideal_amp == pytest.approx(g**7, abs=1e-4)
    # slewing adds about vsat/SR = 20 µs per switch: below 0.1 % of the period
    assert period == pytest.approx(ideal_period, rel=1e-3)


def test_noise_is_seeded_and_leaves_the_clean_trace():
    params = CircuitParameters(vsat=10.0, noise_std=0.05)
    a = run_spice(params, duration=8.0, rng=7)
    b = run_spice(params, duration=8.0, rng=7)
    np.testing.assert_array_equal(a.y, b.y)
    resid = a.y - a.y_true
    assert resid.std() == pytest.approx(0.05, rel=0.05)


def test_low_comparator_gain_does_not_oscillate():
    # 8 equal lags: |G(j w180)| = 0.53, so a linear gain of 1 < Ku = 1.88 gives a damped loop
    with pytest.raises(LimitCycleNotFoundError, match="does not oscillate"):
        run_spice(CircuitParameters(comparator_gain=1.0), duration=10.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"vsat": -1.0}, r"`vsat` must be > 0"),
        ({"resistances": [10e3] * 7}, r"`resistances` must hold 8 values"),
        ({"capacitances": [10e-6] * 7 + ["big"]}, r"`capacitances\[7\]` must be a real number"),
        ({"resistances": [10e3] * 7 + [0.0]}, r"`resistances\[7\]` must be > 0"),
        ({"hysteresis": 12.0}, r"`hysteresis` must be below `vsat`"),
        ({"slew_rate": float("nan")}, r"`slew_rate` must be finite"),
        ({"initial_output": 0.0}, r"`initial_output` must be non-zero"),
        ({"buffer_gbw": 80e6}, r"`buffer_gbw` needs `buffer_gain`"),
    ],
)
def test_malformed_parameters_are_named(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        CircuitParameters(**kwargs)


def test_missing_ngspice_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ExternalToolError, match=r"sudo apt-get install ngspice"):
        run_spice(CircuitParameters(), duration=1.0)


def _fake_ngspice(tmp_path, body):
    exe = tmp_path / "ngspice"
    exe.write_text("#!/bin/sh\n" + body)
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return str(exe)


def test_failing_ngspice_reports_the_end_of_its_log(monkeypatch, tmp_path):
    _fake_ngspice(tmp_path, "echo 'Circuit: fake'\necho 'Error: unknown subckt xq1'\nexit 1\n")
    monkeypatch.setenv("PATH", str(tmp_path) + os.pathsep + os.environ["PATH"])
    with pytest.raises(ExternalToolError, match=r"(?s)exit status 1.*unknown subckt xq1"):
        run_spice(CircuitParameters(), duration=1.0)


def test_garbage_output_is_an_external_tool_error(monkeypatch, tmp_path):
    _fake_ngspice(tmp_path, "echo ' time v(u) v(y)' > relaytune_spice.dat\n"
                            "echo ' 0.0 1.0 oops' >> relaytune_spice.dat\necho done\n")
    monkeypatch.setenv("PATH", str(tmp_path) + os.pathsep + os.environ["PATH"])
    with pytest.raises(ExternalToolError, match=r"(?s)not numeric.*Last lines of the ngspice log"):
        run_spice(CircuitParameters(), duration=1.0)


def test_bad_netlist_fails_in_real_ngspice(tmp_path):
    """A netlist ngspice rejects (a node name with a typo in .ic) gives a clear error too."""
    from relaytune.spice.run import _run_ngspice, find_ngspice

    cir = tmp_path / "bad.cir"
    cir.write_text("* bad\nR1 a 0 1k\nX1 a b nosuchmodel\n.tran 1m 10m\n.end\n")
    with pytest.raises(ExternalToolError, match=r"ngspice failed"):
        _run_ngspice(find_ngspice(), cir, tmp_path, 60.0)


def test_netlist_only_writes_a_netlist_ngspice_runs(tmp_path, capsys):
    cir = tmp_path / "rig.cir"
    status = main(["spice", "--vsat", "6", "--R", "10k*5+4.7k*3", "--C", "10u*8",
                   "--duration", "3", "--netlist-only", str(cir)])
    assert status == 0
    assert "wrote" in capsys.readouterr().out
    text = cir.read_text()
    assert "R6 b5 n6 4700.0" in text
    assert ".param vsat=6.0" in text
    subprocess.run(["ngspice", "-b", cir.name], cwd=tmp_path, capture_output=True, check=True,
                   timeout=120)
    t, u, _y = parse_wrdata(tmp_path / "spice.dat")
    assert t[-1] == pytest.approx(3.0, rel=1e-3)
    assert np.abs(u).max() == pytest.approx(6.0, rel=1e-6)


def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "run.csv"
    status = main(["spice", "--vsat", "6", "--R", "10k*5+4.7k*3", "--duration", str(DURATION),
                   "--noise", "0.01", "--seed", "3", "--out", str(out), "--json"])
    assert status == 0
    summary = json.loads(capsys.readouterr().out)
    frame = pd.read_csv(out)
    assert list(frame.columns) == ["t", "u", "y", "y_true"]
    side = json.loads(sidecar_path(out).read_text())
    assert side["source"] == "ngspice"
    assert side["circuit"]["vsat"] == 6.0
    assert side["circuit"]["resistances"][5:] == [4700.0] * 3
    plant = parse_plant_spec(side["plant"])
    ref_period, ref_amp = own_cycle(plant, Relay(amplitude=6.0))
    period, amp = cycle(frame["t"], frame["u"], frame["y_true"])
    assert period == pytest.approx(ref_period, rel=5e-3)
    assert amp == pytest.approx(ref_amp, rel=5e-3)
    assert summary["period"] == pytest.approx(period, rel=2e-3)
    assert (frame["y"] - frame["y_true"]).std() == pytest.approx(0.01, rel=0.1)


def test_cli_bad_components_exit_2_without_traceback(tmp_path, capsys):
    status = main(["spice", "--R", "10k*3", "--out", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert status == 2
    assert "`--R` must be 1 or 8 component values" in err
    assert "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_keep_files_leaves_netlist_log_and_data(tmp_path):
    rec = run_spice(CircuitParameters(vsat=6.0), duration=8.0, dt=2e-3, keep_files=True,
                    workdir=tmp_path / "run")
    kept = {p.name for p in (tmp_path / "run").iterdir()}
    assert {"relaytune_rig.cir", "ngspice.log", "relaytune_spice.dat"} <= kept
    assert rec.metadata["step"] == 2e-3
    assert np.diff(rec.t).max() == pytest.approx(2e-3, rel=1e-6)
    tmp = run_spice(CircuitParameters(vsat=6.0), duration=8.0, keep_files=True)
    kept_dir = tmp.metadata["spice_dir"]
    assert os.path.isfile(os.path.join(kept_dir, "relaytune_rig.cir"))
    shutil.rmtree(kept_dir)
    with pytest.raises(InvalidParameterError, match="not both"):
        run_spice(CircuitParameters(), step=1e-3, dt=1e-3)


def test_unbuffered_ladder_matches_its_transfer_function():
    """Without process buffers the stages load each other; SPICE must follow the ladder's G(s)."""
    params = CircuitParameters(vsat=10.0, process_buffers=False)
    rec = run_spice(params, duration=DURATION)
    period, amp = cycle(rec.t, rec.u, rec.y)
    ref_period, ref_amp = own_cycle(params.plant, Relay(amplitude=10.0))
    assert period == pytest.approx(ref_period, rel=5e-3)
    assert amp == pytest.approx(ref_amp, rel=5e-3)
    # loading changes the loop markedly: slower and a third of the buffered amplitude
    assert period > 1.2 * EXACT_PERIOD
    assert amp / 10.0 < 0.5 * EXACT_AMPLITUDE_PER_H
