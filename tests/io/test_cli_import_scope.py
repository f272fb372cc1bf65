"""``relaytune import-scope``: converts exports, and fails cleanly (exit 2, no output) on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from relaytune.cli.main import main
from relaytune.io import read_experiment, read_scope

DATA = Path(__file__).resolve().parents[2] / "examples" / "scope"


def test_import_then_read_back(tmp_path, capsys):
    out = tmp_path / "run.csv"
    status = main(["import-scope", str(DATA / "rigol_ds1054z.csv"), "--u", "CH1", "--y", "CH2",
                   "--y-scale", "2", "--out", str(out), "--json"])
    assert status == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["style"] == "rigol"
    assert summary["samples"] == 2500
    assert summary["t0"] == -5.0
    rec = read_experiment(out)
    ref = read_scope(DATA / "rigol_ds1054z.csv")
    assert np.array_equal(rec.t, ref.t)
    assert np.array_equal(rec.u, ref.u)
    assert np.array_equal(rec.y, 2.0 * ref.y)
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["scope_style"] == "rigol"
    assert side["scale"] == {"u": 1.0, "y": 2.0}
    assert side["channels"] == {"u": "CH1", "y": "CH2"}


def test_tektronix_two_files_and_text_output(tmp_path, capsys):
    out = tmp_path / "tek.parquet"
    files = [str(DATA / "tektronix_tbs1052b_ch1.csv"), str(DATA / "tektronix_tbs1052b_ch2.csv")]
    assert main(["import-scope", *files, "--out", str(out)]) == 0
    assert "tektronix export, u = CH1, y = CH2" in capsys.readouterr().out
    assert read_experiment(out).n == 2500


@pytest.mark.parametrize(("args", "match"), [
    (["--y", "CH7"], "asks for 'CH7'"),
    (["--style", "rigol"], "does not look like a rigol export"),
    (["--u", "CH2"], "same channel"),
])
def test_bad_options_exit_2_without_output(tmp_path, capsys, args, match):
    out = tmp_path / "run.csv"
    status = main(["import-scope", str(DATA / "keysight_dsox1204g.csv"), *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert match in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content", [b"", b"\x00\x01\x02PK\x03\x04" * 50, "t;°C\n".encode("cp1252")])
def test_bad_files_exit_2_without_output(tmp_path, capsys, content):
    src = tmp_path / "scope.csv"
    src.write_bytes(content)
    out = tmp_path / "out" / "run.csv"
    assert main(["import-scope", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("relaytune import-scope: error: ")
    assert "Traceback" not in err
    assert not out.parent.exists() or list(out.parent.iterdir()) == []


def test_missing_file_exit_2(tmp_path, capsys):
    assert main(["import-scope", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_zero_scale_is_a_usage_error(tmp_path, capsys):
    assert main(["import-scope", str(DATA / "generic_daq.csv"), "--y-scale", "0",
              "--out", str(tmp_path / "o.csv")]) == 2
    assert "finite non-zero" in capsys.readouterr().err


def test_bench_to_model(tmp_path, capsys):
    # The samples record a relay test on K e^{-0.3 s}/(1 s + 1) with a +-6 V relay (see
    # examples/scope/README.md): importing then identifying must recover that plant through
    # 8-bit quantisation and probe noise.
    out = tmp_path / "run.csv"
    assert main(["import-scope", str(DATA / "keysight_dsox1204g.csv"), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["identify", str(out), "--model", "fopdt", "--gain", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["T1"] == pytest.approx(1.0, rel=0.02)
    assert res["D"] == pytest.approx(0.3, rel=0.02)
