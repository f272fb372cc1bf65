"""`relaytune simulate` end to end: run it, read the CSV and sidecar back."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from relaytune.cli.main import main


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
    side = json.loads((tmp_path / "run.json").read_text())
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
    assert json.loads(out.with_suffix(".json").read_text())["pid"]["kp"] == 0.5


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--plant", "fopdt:K=1,T1=-2,D=1"], "T1"),
        (["--plant", "nonsense"], "plant"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--scheme", "online"], "--pid"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--scheme", "online", "--pid", "1,2"], "--pid"),
        (["--plant", "fopdt:K=1,T1=2,D=1", "--load-step", "x,1"], "--load-step"),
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
