"""relaytune report / demo / examples on the command line: success and clean failures."""

from __future__ import annotations

import json

import pytest

from relaytune.cli.main import main
from relaytune.io import write_experiment


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory, small_experiment):
    d = tmp_path_factory.mktemp("cli")
    data, _ = write_experiment(small_experiment.to_recording(), d / "run.csv")
    return data


def test_report_json(run_csv, tmp_path, capsys):
    out = tmp_path / "rep.html"
    status = main(["report", str(run_csv), "--gain", "1", "--plant", "fopdt:K=1,T1=2,D=1",
                   "--methods", "exact", "--rules", "simc", "--out", str(out), "--json",
                   "--png-dir", str(tmp_path / "png"), "--figures", "nyquist,step"])
    assert status == 0
    d = json.loads(capsys.readouterr().out)
    assert d["report"] == str(out)
    assert out.exists()
    assert (tmp_path / "png" / "nyquist.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == ["nyquist.png", "step.png"]
    assert d["identifications"]["exact"]["T1"] == pytest.approx(2.0, rel=1e-3)
    assert set(d["tunings"]) == {"auto", "simc", "zn-relay"}
    assert d["true"]["simc"]["ms"] == pytest.approx(d["tunings"]["simc"]["Ms"], rel=1e-3)


@pytest.mark.parametrize(("args", "needle"), [
    (["report", "no-such-file.csv", "--out", "r.html"], "does not exist"),
    (["report", "{csv}", "--plant", "bogus:K=1"], "plant"),
    (["report", "{csv}", "--out", "{tmp}/missing/r.html"], "does not exist"),
    (["report", "{csv}", "--out", "{tmp}/r.txt"], ".html"),
    (["report", "{csv}", "--methods", "magic", "--out", "{tmp}/r.html"], "methods"),
    (["report", "{csv}", "--rules", "best", "--out", "{tmp}/r.html"], "rules"),
    (["report", "{csv}", "--figures", "pie", "--methods", "exact", "--rules", "simc",
      "--out", "{tmp}/r.html"], "figures"),
])
def test_report_errors_exit_2_without_traceback(run_csv, tmp_path, capsys, args, needle):
    argv = [a.format(csv=run_csv, tmp=tmp_path) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.startswith("relaytune report: error:")
    assert needle in err
    assert len(err.strip().splitlines()) == 1


def test_report_no_limit_cycle_exits_2(tmp_path, capsys):
    import numpy as np

    from relaytune.signals import Recording

    t = np.linspace(0.0, 10.0, 1001)
    rec = Recording(t=t, y=np.sin(0.1 * t) * 0.0 + 1.0 + 0.01 * np.cos(t), u=np.ones_like(t))
    data, _ = write_experiment(rec, tmp_path / "flat.csv")
    assert main(["report", str(data), "--out", str(tmp_path / "r.html"), "--no-clip-check"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "error" in err


@pytest.mark.parametrize("argv", [["demo", "--seed", "-1"], ["demo", "--seed", "x"],
                                  ["report"], ["examples", "--bogus"]])
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_demo_out_is_a_file_exits_2(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("x")
    assert main(["demo", "--out", str(f), "--no-progress"]) == 2
    assert "out_dir" in capsys.readouterr().err
