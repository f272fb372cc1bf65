"""`relaytune tune` end to end (in-process)."""

from __future__ import annotations

import json
import math

import pytest

from relaytune.cli.main import main
from relaytune.plants import FOPDT
from relaytune.tuning import robustness, tune_pid


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_plant_spec_simc_json(capsys):
    d = _json(capsys, ["tune", "--plant", "fopdt:K=1,T1=1,D=1", "--rule", "simc",
                       "--controller", "pi", "--json"])
    # Skogestad (2003): Kc = 0.5, tau_I = 1 -> kp = 0.5, ki = 0.5
    assert (d["kp"], d["ki"], d["kd"], d["tf"]) == pytest.approx((0.5, 0.5, 0.0, 0.0))
    assert d["form"] == "ideal"
    assert d["rule"] == "simc"
    ref = robustness(FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), tune_pid(
        FOPDT(gain=1.0, time_constant=1.0, dead_time=1.0), "simc", controller="pi").pid)
    assert d["Ms"] == pytest.approx(ref.ms)
    assert d["margins"]["gm"] == pytest.approx(ref.gm)
    assert d["margins"]["pm"] == pytest.approx(ref.pm)
    assert d["metrics"]["iae_load"] > 0
    assert "overshoot" in d["metrics"]
    assert d["relay_zn"] is None


def test_from_json_with_limit_cycle_baseline(tmp_path, capsys):
    ident = {"model": "sopdt", "K": 2.0, "T1": 5.0, "T2": 1.0, "D": 1.0,
             "limit_cycle": {"amplitude": 0.5, "period": 8.0}, "relay_height": 1.0}
    path = tmp_path / "ident.json"
    path.write_text(json.dumps(ident))
    d = _json(capsys, ["tune", "--from-json", str(path), "--rule", "amigo", "--json"])
    assert d["model"] == "sopdt:K=2,T1=5,T2=1,D=1"
    # ZN baseline from Ku = 4h/(pi a) = 8/(pi) / 1 ... = 4/(pi 0.5), Pu = 8
    ku = 4.0 / (math.pi * 0.5)
    assert d["relay_zn"]["ku"] == pytest.approx(ku)
    assert d["relay_zn"]["kp"] == pytest.approx(0.6 * ku)
    assert d["relay_zn"]["ki"] == pytest.approx(0.6 * ku / 4.0)
    from relaytune.plants import SOPDT

    exact = SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0).ultimate_point()
    assert (d["ultimate_model"]["ku"], d["ultimate_model"]["pu"]) == pytest.approx(exact)


def test_human_output_auto(capsys):
    assert main(["tune", "--plant", "fopdt:K=1,T1=0.5,D=0.5", "--controller", "pi"]) == 0
    out = capsys.readouterr().out
    assert "reason" in out
    assert "balanced" in out
    assert "kp =" in out
    assert "Ms =" in out
    assert "ideal" in out


@pytest.mark.parametrize(("argv", "message"), [
    (["tune"], "give exactly one model source"),
    (["tune", "run.csv", "--plant", "fopdt:K=1,T1=1,D=1"], "exactly one model source"),
    (["tune", "--plant", "fopdt:K=1,T1=1,D=0", "--rule", "amigo"], "dead time"),
    (["tune", "--plant", "ipdt:K=1,D=1", "--rule", "imc"], "integrating"),
])
def test_bad_inputs_exit_2_without_traceback(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_bad_json_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["tune", "--from-json", str(bad)]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    bad.write_text(json.dumps({"model": "fopdt", "K": 1.0}))
    assert main(["tune", "--from-json", str(bad)]) == 2
    assert "lacks T1, D" in capsys.readouterr().err
    bad.write_text(json.dumps({"model": "sixth-order", "K": 1.0}))
    assert main(["tune", "--from-json", str(bad)]) == 2
    assert "`model`" in capsys.readouterr().err
    assert main(["tune", "--from-json", str(tmp_path / "missing.json")]) == 2
    assert "missing.json" in capsys.readouterr().err


def test_run_csv_identify_then_tune(tmp_path, capsys):
    # end to end: a recorded relay experiment -> identify (SOPDT) -> tune; the tuning
    # must be the same as tuning the identified model directly
    from relaytune.identification import identify
    from relaytune.io import read_experiment, write_experiment
    from relaytune.plants import SOPDT
    from relaytune.relay import Relay, simulate_relay_experiment

    plant = SOPDT(gain=2.0, time_constant=5.0, time_constant2=1.0, dead_time=1.0)
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=0.01,
                                    duration=120.0)
    data_path, _ = write_experiment(exp.to_recording(), tmp_path / "run.csv")
    d = _json(capsys, ["tune", str(data_path), "--model", "best", "--rule", "simc", "--json"])
    # 'best' keeps the structure whose exact response reproduces the cycles: SOPDT for this plant
    ident = d["identification"]
    assert ident["structure"] == "sopdt"
    assert ident["misfits"]["sopdt"] < 0.5 * ident["misfits"]["fopdt"]
    assert d["schema_version"] == 2
    assert isinstance(d["warnings"], list)
    # two different lags: the comparison finds them (an overdamped quadratic) and identifies them
    model = identify(read_experiment(data_path), model="sopdt", distinct_poles=True).model
    assert model.spec == ident["plant"]
    assert (model.gain, model.time_constant, model.time_constant2, model.dead_time) == pytest.approx(
        (2.0, 5.0, 1.0, 1.0), rel=0.02)
    ref = tune_pid(model, "simc")
    assert d["model"] == model.spec
    assert (d["kp"], d["ki"], d["kd"]) == pytest.approx((ref.kp, ref.ki, ref.kd), rel=1e-12)
    # the limit cycle of the recording gives the classic relay baseline
    assert d["relay_zn"]["ku"] > 0
    # (a biased relay oscillates a little away from the ultimate frequency)
    assert d["relay_zn"]["pu"] == pytest.approx(2 * math.pi / plant.phase_crossover(), rel=0.1)


def test_run_csv_of_a_non_minimum_phase_process_is_tuned_robustly(tmp_path, capsys):
    # (1 - s)/(s + 1)^3 (Astrom-Hagglund's P8, alpha = 1): two models reproduce the relay test
    # equally well; the PID tuned on the underdamped one would be fragile on the other, so the
    # command tunes on the SOPDT with a zero and says why. Reference: the true plant's
    # Ms-constrained optimum (python-control-checked margins, exact dead-time-free loop).
    from relaytune.io import write_experiment
    from relaytune.plants import TransferFunctionPlant
    from relaytune.relay import PID, Relay, simulate_relay_experiment
    from relaytune.tuning import evaluate_closed_loop, optimize_pid

    plant = TransferFunctionPlant([-1.0, 1.0], [1.0, 3.0, 3.0, 1.0], 0.0)
    pu = 2 * math.pi / plant.phase_crossover()
    exp = simulate_relay_experiment(plant, Relay(amplitude=1.0, bias=0.3), dt=pu / 500)
    path, _ = write_experiment(exp.to_recording(), tmp_path / "p8.csv")
    d = _json(capsys, ["tune", str(path), "--json"])
    check = d["identification"]["robustness_check"]
    assert check["tuned_on"] == "sopdtz"
    assert d["model"].startswith("sopdtz:")
    assert set(check["on_models"]) == {"usopdt", "sopdtz"}
    assert max(check["on_models"].values()) < 1.8
    assert any("tuned on sopdtz instead" in w for w in d["warnings"])
    pid = PID(kp=d["kp"], ki=d["ki"], kd=d["kd"], tf=d["tf"])
    assert robustness(plant, pid).ms < 1.7
    best = evaluate_closed_loop(plant, optimize_pid(plant, ms_max=1.6).pid()).iae_load
    assert evaluate_closed_loop(plant, pid).iae_load < 1.3 * best


def test_a_named_structure_is_the_one_tuned_on(tmp_path, capsys):
    # an FOPDT heater logged by firmware: `--model sopdt` (a double pole) misfits it by 15 %. It
    # was replaced by a richer structure, a pole-zero-cancelled SOPDT with a zero that the rule
    # then refused with its repr; it is now refused as what was asked for, with the ways out.
    # (The richer structures still serve the named one: on a plain FOPDT record the
    # overdamped quadratic becomes the two-lag SOPDT, README's `tune run.csv --model sopdt`.)
    from relaytune.io import write_experiment
    from relaytune.relay import Relay, simulate_relay_experiment

    plant = FOPDT(2.5, 60.0, 15.0)
    exp = simulate_relay_experiment(plant, Relay(amplitude=50.0, bias=50.0, switching="sample"),
                                    dt=3.0, duration=2000.0, noise_std=0.05, quantization=0.3,
                                    setpoint=125.0, operating_point=(0.0, 25.0), rng=1)
    path, _ = write_experiment(exp.to_recording(), tmp_path / "heater.csv")
    code = main(["tune", str(path), "--model", "sopdt", "--rule", "amigo", "--controller", "pi"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "the named structure sopdt does not reproduce the recorded cycles (misfit 15" in err[0]
    assert "--model best" in err[0]
    assert "--distinct-poles" in err[0]
    d = _json(capsys, ["tune", str(path), "--model", "fopdt", "--rule", "amigo", "--controller",
                       "pi", "--json"])
    assert d["identification"]["structure"] == "fopdt"
    assert d["model"].startswith("fopdt:")
    ident = d["identification"]["parameters"]
    assert (ident["K"], ident["T1"], ident["D"]) == pytest.approx((2.5, 60.0, 15.0), rel=0.02)
    # a symmetric relay on an FOPDT: the named sopdt is found with two lags (T2 -> 0), exact
    sym = simulate_relay_experiment(FOPDT(2.0, 5.0, 1.0), Relay(1.0), dt=0.015, duration=140.0)
    path, _ = write_experiment(sym.to_recording(), tmp_path / "run.csv")
    d = _json(capsys, ["tune", str(path), "--model", "sopdt", "--json"])
    assert d["identification"]["structure"] == "sopdt"
    ident = d["identification"]["parameters"]
    assert (ident["K"], ident["T1"], ident["D"]) == pytest.approx((2.0, 5.0, 1.0), rel=0.01)


def test_what_reading_the_file_warned_of_is_in_the_json_warnings(tmp_path, capsys):
    # an irregularly sampled log is resampled: identify and tune say so in --json, not only on stderr
    import numpy as np

    from relaytune.io import write_experiment
    from relaytune.relay import Relay, simulate_relay_experiment
    from relaytune.signals import Recording

    exp = simulate_relay_experiment(FOPDT(2.0, 5.0, 1.0), Relay(amplitude=1.0, bias=0.3), dt=0.02,
                                    duration=120.0)
    rng = np.random.default_rng(3)
    t = exp.t + rng.uniform(-0.004, 0.004, exp.t.size) * (np.arange(exp.t.size) > 0)
    path, _ = write_experiment(Recording(t=t, y=exp.y, u=exp.u), tmp_path / "jitter.csv")
    for argv in (["identify", str(path), "--json"], ["tune", str(path), "--json"]):
        d = _json(capsys, argv)
        assert any("resampled" in w for w in d["warnings"]), argv[0]


def test_output_limits_that_leave_no_room_name_the_option(tmp_path, capsys):
    # an integrator's relay test runs about u = 0 (its mean is 0 up to rounding, -4e-16 here):
    # limits 0..100 put the loop at a limit; the message speaks of the options, not of
    # `operating_input`, and shows the rounding as 0
    from relaytune.io import write_experiment
    from relaytune.plants import IPDT
    from relaytune.relay import Relay, simulate_relay_experiment

    exp = simulate_relay_experiment(IPDT(0.5, 1.0), Relay(1.0), dt=0.01, duration=60.0)
    path, _ = write_experiment(exp.to_recording(), tmp_path / "ip.csv")
    assert main(["tune", str(path), "--output-limits", "0,100"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "`--output-limits` 0,100" in err[0]
    assert "u = 0 " in err[0]
    assert "operating_input" not in err[0]
    d = _json(capsys, ["tune", str(path), "--output-limits", "-10,10", "--json"])
    assert d["conditions"]["output_limits"] == [-10.0, 10.0]
