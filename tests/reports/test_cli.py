"""relaytune report / demo / examples on the command line: success and clean failures."""

from __future__ import annotations

import json
import re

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
    assert d["schema_version"] == 1
    assert d["figures"] == {"nyquist": str(tmp_path / "png" / "nyquist.png"),
                            "step": str(tmp_path / "png" / "step.png")}


def test_report_json_units_warnings_and_progress_on_stderr_only(run_csv, tmp_path, capsys):
    argv = ["report", str(run_csv), "--gain", "1", "--methods", "exact,df-thesis", "--rules", "simc",
            "--figures", "step", "--units", "y=°C, u=%", "--out", str(tmp_path / "r.html"), "--json"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)  # stdout is the JSON object alone
    assert "relaytune report" in cap.err  # the tqdm bar went to stderr
    assert d["units"] == {"t": "s", "y": "°C", "u": "%"}
    groups = d["warning_groups"]
    # df-thesis refuses an FOPDT: its failure is one warning, with its source
    failed = [g for g in groups if "identification df-thesis" in g["sources"]]
    assert len(failed) == 1
    assert failed[0]["message"].startswith("failed: ")
    assert len({g["message"] for g in groups}) == len(groups)  # each message once
    assert "Re G(jω) [°C/%]" not in (tmp_path / "r.html").read_text(encoding="utf-8")  # no nyquist
    assert "kp [%/°C]" in (tmp_path / "r.html").read_text(encoding="utf-8")


def test_report_summary_lists_each_warning_once_with_its_source(run_csv, tmp_path, capsys):
    argv = ["report", str(run_csv), "--gain", "1", "--methods", "exact,df-thesis", "--rules", "simc",
            "--figures", "", "--out", str(tmp_path / "r.html"), "--no-progress"]
    assert main(argv) == 0
    cap = capsys.readouterr()
    assert "relaytune report" not in cap.err  # --no-progress: no bar
    assert "all in the report" not in cap.out
    line = next(ln for ln in cap.out.splitlines() if "[identification df-thesis]" in ln)
    assert line.lstrip().startswith("W1 ")
    assert "warning" in cap.out


def test_report_json_is_documented(run_csv, tmp_path, capsys):
    from pathlib import Path

    assert main(["report", str(run_csv), "--gain", "1", "--methods", "exact", "--rules", "simc",
                 "--figures", "", "--out", str(tmp_path / "r.html"), "--json", "--no-progress"]) == 0
    d = json.loads(capsys.readouterr().out)
    doc = (Path(__file__).resolve().parents[2] / "docs" / "report-json.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([a-z_]+)` \|", doc, re.MULTILINE))
    assert set(d) == documented, set(d) ^ documented  # every key documented, none invented
    assert "schema_version" in documented
    assert f"currently {d['schema_version']}" in doc


@pytest.mark.parametrize(("args", "needle"), [
    (["report", "no-such-file.csv", "--out", "r.html"], "does not exist"),
    (["report", "{csv}", "--plant", "bogus:K=1"], "plant"),
    (["report", "{csv}", "--out", "{tmp}/missing/r.html"], "does not exist"),
    (["report", "{csv}", "--out", "{tmp}/r.txt"], ".html"),
    (["report", "{csv}", "--methods", "magic", "--out", "{tmp}/r.html"], "methods"),
    (["report", "{csv}", "--rules", "best", "--out", "{tmp}/r.html"], "rules"),
    (["report", "{csv}", "--figures", "pie", "--methods", "exact", "--rules", "simc",
      "--out", "{tmp}/r.html"], "figures"),
    (["report", "{csv}", "--units", "T=degC", "--out", "{tmp}/r.html"], "--units"),
    (["report", "{csv}", "--units", "y=<b>", "--out", "{tmp}/r.html"], "units"),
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
