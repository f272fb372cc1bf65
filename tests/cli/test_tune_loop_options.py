"""`relaytune tune` for the loop as it runs: the tuning options and what they print."""

from __future__ import annotations

import json

import pytest

from relaytune.cli.main import main
from relaytune.plants import FOPDT
from relaytune.tuning import tune_pid

HEATER = "fopdt:K=2.5,T1=120,D=15"


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_heater_loop_options_reach_the_design(capsys):
    # (the no-overshoot design is tested in tests/tuning; the rule keeps this one quick)
    d = _json(capsys, ["tune", "--plant", HEATER, "--rule", "amigo", "--sample-time", "1",
                       "--output-limits", "0,100", "--noise-std", "0.2", "--goal", "no-overshoot",
                       "--json"])
    ref = tune_pid(FOPDT(gain=2.5, time_constant=120.0, dead_time=15.0), "amigo",
                   sample_time=1.0, output_limits=(0.0, 100.0), noise_std=0.2, goal="no-overshoot")
    assert d["schema_version"] == 2
    assert (d["kp"], d["ki"], d["kd"], d["tf"]) == pytest.approx((ref.kp, ref.ki, ref.kd, ref.tf))
    assert d["tf"] == 1.0                      # AMIGO's td/10 = 0.75 s, raised to the period
    assert d["setpoint_weight"] == ref.setpoint_weight
    assert d["overshoot"] == pytest.approx(ref.overshoot)
    assert d["u_noise"] == pytest.approx(ref.u_noise)
    assert d["conditions"] == {"sample_time": 1.0, "output_limits": [0.0, 100.0],
                               "operating_input": 50.0, "setpoint_weight": None,
                               "noise_std": 0.2, "goal": "no-overshoot", "max_overshoot": 0.02,
                               "noise_share": 0.1}
    # AMIGO overshoots more than 2 % with any setpoint weight here: said, not hidden
    assert any("no setpoint weight keeps the overshoot" in w for w in d["warnings"])


def test_human_output_shows_loop_noise_and_warnings(capsys):
    assert main(["tune", "--plant", "fopdt:K=1,T1=5,D=0", "--sample-time", "0.1",
                 "--noise-std", "0.01", "--max-overshoot", "5", "--goal", "setpoint"]) == 0
    out = capsys.readouterr().out
    assert "loop       sampled every 0.1 s" in out
    assert "overshoot <= 5 %" in out
    assert "u noise    std" in out
    assert "warning    the model has no dead time" in out


def test_ms_target_honoured(capsys):
    d = _json(capsys, ["tune", "--plant", "fopdt:K=1,T1=5,D=1", "--ms-target", "1.1", "--json"])
    assert d["Ms"] <= 1.1


def test_failed_rule_names_a_working_one(capsys):
    assert main(["tune", "--plant", "fopdt:K=1,T1=5,D=0", "--rule", "amigo"]) == 2
    err = capsys.readouterr().err
    assert "rule 'amigo' needs a model with dead time" in err
    assert "'auto'" in err
    assert "--closed-loop-time" in err
    assert main(["tune", "--plant", "fopdt:K=1,T1=5,D=0", "--rule", "imc"]) == 0


@pytest.mark.parametrize(("argv", "message"), [
    (["--noise-std", "0.2"], "--sample-time"),
    (["--output-limits", "1"], "`--output-limits` must be 2 comma-separated numbers"),
    (["--output-limits", "5,1"], "low < high"),
    (["--setpoint-weight", "2"], "`--setpoint-weight` must lie in [0, 1]"),
    (["--setpoint-step", "0"], "`--setpoint-step` must be a non-zero"),
    (["--max-overshoot", "-1"], "--max-overshoot"),
    (["--goal", "fast"], "--goal"),
])
def test_bad_loop_options_exit_2(capsys, argv, message):
    assert main(["tune", "--plant", HEATER, *argv]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
