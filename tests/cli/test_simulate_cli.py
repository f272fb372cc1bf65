"""`relaytune simulate` end to end: run it, read the CSV and sidecar back."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from relaytune.cli.main import main
from relaytune.io import sidecar_path


def test_simulate_writes_csv_and_sidecar(tmp_path, capsys):
    out = tmp_path / "run.csv"
    rc = main(["simulate", "--plant", "fopdt:K=1,T1=2,D=1", "--relay-height", "2",
               "--hysteresis", "0.05", "--seed", "3", "--duration", "40",
               "--out", str(out), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    frame = pd.read_csv(out)
    assert list(frame.columns[:3]) == ["t", "u", "y"]
    assert list(frame.columns) == ["t", "u", "y", "y_true", "r"]
    assert summary["samples"] == len(frame)
    assert set(np.unique(frame["u"])) == {-2.0, 2.0}
    side = json.loads(sidecar_path(out).read_text())
    assert side["plant"] == "fopdt:K=1,T1=2,D=1"
    assert side["relay"]["hysteresis"] == 0.05
    assert side["settings"]["seed"] == 3
    # exact hysteresis limit cycle: a = K h - (K h - eps) e^{-D/T1}
    late = frame[frame["t"] > 20]
    a = (late["y_true"].max() - late["y_true"].min()) / 2
    assert a == pytest.approx(2 - (2 - 0.05) * math.exp(-0.5), rel=1e-3)
    # with noise, the same seed reproduces the file bit for bit and another seed does not
    noisy = ["simulate", "--plant", "fopdt:K=1,T1=2,D=1", "--hysteresis", "0.05", "--noise",
             "0.01", "--duration", "40"]
    paths = [tmp_path / f"n{i}.csv" for i in range(3)]
    for path, seed in zip(paths, ("3", "3", "4"), strict=True):
        assert main([*noisy, "--seed", seed, "--out", str(path)]) == 0
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert paths[0].read_bytes() != paths[2].read_bytes()
    noise = pd.read_csv(paths[0]).eval("y - y_true")
    assert noise.std() == pytest.approx(0.01, rel=0.05)


def test_simulate_online_scheme_and_parquet(tmp_path):
    out = tmp_path / "run.parquet"
    rc = main(["simulate", "--plant", "circuit:R=10k,C=10u", "--scheme", "online", "--pid",
               "0.5,0.2,0.0", "--duration", "20", "--out", str(out)])
    assert rc == 0
    frame = pd.read_parquet(out)
    assert len(frame) > 1000
    assert json.loads(sidecar_path(out).read_text())["pid"]["kp"] == 0.5


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--plant", "fopdt:K=1,T1=-2,D=1"], "T1"),
        (["--plant", "nonsense"], "plant"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--scheme", "online"], "--pid"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--scheme", "online", "--pid", "1,2"], "--pid"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--load-step", "x,1"], "--load-step"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--relay-levels", "0,100", "--relay-height", "2"],
         "drop --relay-height (got both --relay-levels 0,100 and --relay-height)"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--relay-levels", "0,1", "--bias", "1"],
         "drop --bias"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--relay-levels", "100,0"],
         "give the lower level first: --relay-levels 0,100"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--relay-levels", "5"], "`--relay-levels` must be 2"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--operating-point", "0"],
         "`--operating-point` must be 2"),
        # levels 0/100 above a rest at 25 with the setpoint below the rest: y never comes back
        (["--plant", "fopdt:K=1,T1=2,D=1", "--relay-levels", "0,100", "--operating-point", "0,25",
          "--setpoint", "20"], "setpoint"),
    ],
)
def test_simulate_bad_input_exits_2_without_traceback(tmp_path, capsys, args, needle):
    out = tmp_path / "run.csv"
    rc = main(["simulate", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err
    assert "Traceback" not in err
    assert not out.exists()


def test_simulate_usage_errors(tmp_path, capsys):
    assert main(["simulate", "--plant", "fopdt:K=1,T1=2,D=1", "--dt", "-1", "--out", str(tmp_path / "r.csv")]) == 2
    assert "--dt" in capsys.readouterr().err
    assert main(["simulate", "--help"]) == 0
    help_text = capsys.readouterr().out
    for option in ("--relay-height", "--hysteresis", "--bias", "--noise", "--dt", "--duration",
                   "--scheme", "--pid", "--seed", "--out"):
        assert option in help_text
    assert "seconds" in help_text


def test_bad_output_suffix(tmp_path, capsys):
    rc = main(["simulate", "--plant", "fopdt:K=1,T1=2,D=1", "--duration", "10",
               "--out", str(tmp_path / "run.xlsx")])
    assert rc == 2
    assert ".csv or .parquet" in capsys.readouterr().err


HEATER = ["simulate", "--plant", "fopdt:K=2.5,T1=60,D=15", "--relay-levels", "0,100",
          "--switching", "sample", "--setpoint", "125", "--operating-point", "0,25", "--dt", "3",
          "--duration", "2000"]


def test_relay_levels_and_operating_point_record_absolute_signals(tmp_path, capsys):
    # the plant acts on deviations from (U0, Y0) = (0, 25); u is the relay's levels as given
    out = tmp_path / "heater.csv"
    assert main([*HEATER, "--out", str(out)]) == 0
    frame = pd.read_csv(out)
    t, u, y = frame["t"].to_numpy(), frame["u"].to_numpy(), frame["y_true"].to_numpy()
    assert set(np.unique(u)) == {0.0, 100.0}
    assert u[0] == 100.0  # the relay starts high, below the setpoint
    assert (frame["r"] == 125.0).all()
    # by hand: at rest until the dead time, then 25 + K 100 (1 - e^{-(t-D)/T1}) until the
    # first switch (at a sample, the first with y >= 125) reaches the output D later
    k_sw = int(np.argmax(u < 50.0))
    y_ref = 25.0 + 250.0 * (1.0 - np.exp(-np.maximum(t - 15.0, 0.0) / 60.0))
    early = t <= t[k_sw] + 15.0
    np.testing.assert_allclose(y[early], y_ref[early], rtol=0, atol=1e-9)
    assert y_ref[k_sw - 1] < 125.0 <= y_ref[k_sw]
    assert y[t < 15.0].tolist() == [25.0] * int((t < 15.0).sum())
    # the limit cycle sits above the rest: its levels lie between 25 + K * 0 and 25 + K * 100
    late = y[t > 400.0]
    assert 25.0 < late.min() < 125.0 < late.max() < 275.0
    side = json.loads((tmp_path / "heater.csv.json").read_text())
    assert side["settings"]["operating_point"] == [0.0, 25.0]
    assert side["settings"]["setpoint"] == 125.0
    assert (side["relay"]["amplitude"], side["relay"]["bias"]) == (50.0, 50.0)
    # the same run in deviation variables, from the library: the file is it shifted by 25
    from relaytune.plants import FOPDT
    from relaytune.relay import Relay, simulate_relay_experiment

    dev = simulate_relay_experiment(FOPDT(2.5, 60.0, 15.0), Relay(amplitude=50.0, bias=50.0,
                                    switching="sample"), dt=3.0, duration=2000.0, setpoint=100.0)
    np.testing.assert_array_equal(u, dev.u)
    np.testing.assert_allclose(y, 25.0 + dev.y_true, rtol=0, atol=1e-9)


def test_readme_heater_is_identified_from_its_operating_point(tmp_path, capsys):
    out = tmp_path / "heater.csv"
    assert main([*HEATER, "--noise", "0.05", "--quantization", "0.3", "--seed", "1",
                 "--out", str(out)]) == 0
    frame = pd.read_csv(out)
    # a sensor quantises what it reads: the recorded y (25 above zero) on the 0.3 grid
    np.testing.assert_allclose(frame["y"] / 0.3, np.round(frame["y"] / 0.3), atol=1e-9)
    capsys.readouterr()
    for extra in (["--operating-point", "0,25", "--switching", "sample"], []):  # [] = sidecar's
        assert main(["identify", str(out), *extra, "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        assert got["model"] == "fopdt"
        params = got["parameters"]
        assert params["K"] == pytest.approx(2.5, rel=0.03)
        assert params["T1"] == pytest.approx(60.0, rel=0.03)
        assert params["D"] == pytest.approx(15.0, rel=0.03)


def test_negative_pairs_need_no_equals_sign(tmp_path, capsys):
    # `--relay-levels -1,1` is a value, as `--gain -2` is (argparse took it for an option)
    out = tmp_path / "neg.csv"
    assert main(["simulate", "--plant", "fopdt:K=1,T1=10,D=1", "--relay-levels", "-1,1",
                 "--operating-point", "-0.5,-2e-1", "--out", str(out)]) == 0
    frame = pd.read_csv(out)
    assert set(np.unique(frame["u"])) == {-1.0, 1.0}
    side = json.loads((tmp_path / "neg.csv.json").read_text())
    assert side["settings"]["operating_point"] == [-0.5, -0.2]
    # what is not a number stays an error naming the option
    assert main(["simulate", "--plant", "fopdt:K=1,T1=10,D=1", "--relay-levels", "-x,1",
                 "--out", str(out)]) == 2
    assert "--relay-levels" in capsys.readouterr().err
