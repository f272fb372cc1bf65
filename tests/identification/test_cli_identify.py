"""``relaytune identify`` end to end: files, values, JSON, and bad input (exit 2, no traceback)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from relaytune.cli.main import main
from relaytune.io import write_experiment
from relaytune.plants import FOPDT
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import Recording


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    exp = simulate_relay_experiment(FOPDT(2.0, 4.0, 1.0), Relay(amplitude=1.5), dt=0.0083, duration=80.0)
    path = tmp_path_factory.mktemp("ident") / "run.csv"
    write_experiment(exp.to_recording(), path)
    return path


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_identify_file_json(run_csv, capsys):
    out = run_json(capsys, ["identify", str(run_csv), "--gain", "2", "--json"])
    assert out["model"] == "fopdt"
    assert out["method"] == "harmonic"
    assert out["gain_source"] == "given"
    assert out["T1"] == pytest.approx(4.0, rel=1e-3)
    assert out["D"] == pytest.approx(1.0, rel=1e-3)
    assert out["limit_cycle"]["cycles"] >= 3
    assert set(out["uncertainty"]) == {"K", "T1", "D"}
    assert out["relay"]["amplitude"] == pytest.approx(1.5)
    for key in ("ku_model", "pu_model", "ku_relay", "pu_relay"):
        assert math.isfinite(out["ultimate"][key])


def test_identify_file_without_gain_fits_it(run_csv, capsys):
    out = run_json(capsys, ["identify", str(run_csv), "--json"])
    assert out["method"] == "fit"
    assert out["gain_source"] == "fit"
    assert out["K"] == pytest.approx(2.0, rel=3e-3)


def test_identify_file_table(run_csv, capsys):
    assert main(["identify", str(run_csv), "--gain", "2", "--method", "exact"]) == 0
    text = capsys.readouterr().out
    assert "method     exact" in text
    assert "T1" in text
    assert "Ku" in text


def test_identify_from_values_reproduces_table_5_1_to_printed_precision(capsys):
    out = run_json(capsys, ["identify", "--amplitude", "0.0655", "--period", "2.5988", "--relay-height", "6",
                            "--gain", "1", "--model", "fopdt", "--method", "df", "--json"])
    assert out["T1"] == pytest.approx(48.241712, rel=1e-4)  # math.pi: 5.9e-5 off the printed 3.1415 value
    assert out["D"] == pytest.approx(0.653227, rel=1e-4)
    lc = out["limit_cycle"]
    assert {k: lc[k] for k in ("amplitude", "period", "cycles")} == {"amplitude": 0.0655, "period": 2.5988,
                                                                     "cycles": None}


def test_identify_columns_mapping(tmp_path, capsys):
    exp = simulate_relay_experiment(FOPDT(1.0, 2.0, 1.0), Relay(), dt=0.0091, duration=50.0)
    path = tmp_path / "odd.csv"
    np.savetxt(path, np.column_stack([exp.t, exp.y, exp.u]), delimiter=",", header="time,out,relay",
               comments="")
    out = run_json(capsys, ["identify", str(path), "--columns", "t=time,y=out,u=relay", "--gain", "1",
                            "--json"])
    assert out["T1"] == pytest.approx(2.0, rel=2e-3)


@pytest.mark.parametrize(("argv", "message"), [
    (["identify"], "FILE"),
    (["identify", "--amplitude", "0.1", "--period", "2"], "relay-height"),
    (["identify", "--amplitude", "5", "--period", "2", "--relay-height", "1", "--gain", "1"], "amplitude < K h"),
    (["identify", "--amplitude", "0.1", "--period", "2", "--relay-height", "1", "--method", "fit"], "waveform"),
    (["identify", "/nonexistent/run.csv"], "run.csv"),
    (["identify", "x.csv", "--amplitude", "0.1", "--period", "2", "--relay-height", "1"], "not both"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_bad_columns_option(run_csv, capsys):
    assert main(["identify", str(run_csv), "--columns", "time"]) == 2
    assert "--columns" in capsys.readouterr().err


def test_method_ml_dispatches_or_explains(run_csv, capsys):
    status = main(["identify", str(run_csv), "--method", "ml", "--json"])
    err = capsys.readouterr().err
    try:
        from relaytune import ml

        available = hasattr(ml, "identify_ml")
    except ImportError:
        available = False
    if not available:
        assert status == 2
        assert "identify_ml" in err
    else:
        assert "Traceback" not in err


def test_usage_errors_exit_2(capsys):
    assert main(["identify", "--amplitude", "-1", "--period", "2", "--relay-height", "1"]) == 2


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10).map(float))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(a=numbers, p=numbers, h=numbers, k=numbers, model=st.sampled_from(["fopdt", "sopdt", "ipdt", "ifopdt",
                                                                           "ufopdt"]),
       method=st.sampled_from(["df", "df-thesis", "exact", "auto"]))
def test_values_path_never_crashes(a, p, h, k, model, method, capsys):
    argv = ["identify", f"--amplitude={a!r}", f"--period={p!r}", f"--relay-height={h!r}", f"--gain={k!r}",
            "--model", model, "--method", method, "--json"]
    status = main(argv)  # argparse's rejections of non-finite numbers are exit 2 too
    out = capsys.readouterr()
    assert status in (0, 2)
    assert "Traceback" not in out.err
    if status == 0:
        json.loads(out.out)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(3, 400), seed=st.integers(0, 2**16), scale=st.floats(1e-6, 1e3), switching=st.booleans())
def test_arbitrary_records_give_a_result_or_a_clear_error(n, seed, scale, switching):
    import warnings

    from relaytune.exceptions import RelayTuneError, RelayTuneWarning
    from relaytune.identification import identify

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, n)) * 0.01
    y = rng.normal(0, scale, n)
    u = np.sign(rng.normal(size=n)) if switching else np.ones(n)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RelayTuneWarning)  # noisy/degraded data may warn
            res = identify(Recording(t=t, y=y, u=u), gain=1.0)
    except RelayTuneError as err:
        message = str(err)
        res = None
    if res is None:
        assert message  # a clear, non-empty message
    else:
        assert all(math.isfinite(v) for v in res.parameters.values())
