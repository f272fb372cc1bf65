"""Inputs that crashed relaytune before (issue 14), pinned: each is now one line and exit 2."""

from __future__ import annotations

import json
import shutil

import pytest

from fuzz_strategies import assert_clean_exit, rehash, run_cli

VALUES = ["identify", "--amplitude", "1", "--period", "4", "--relay-height", "1e308"]


@pytest.mark.parametrize("model", ["sopdt", "ifopdt", "ufopdt"])
def test_df_with_a_relay_height_of_1e308(model):
    status, _, err = run_cli([*VALUES, "--model", model, "--method", "df"])
    assert status == 2
    assert err.strip().splitlines()[-1].startswith(
        f"relaytune identify: error: the DF {'unstable-FOPDT' if model == 'ufopdt' else model.upper()} "
        "relation cannot be evaluated in floating point for relay_height=1e+308, amplitude=1.0, "
        "period=4.0")


@pytest.mark.parametrize(("a", "period", "h"), [("1", "1e-300", "1e-300"), ("5e-324", "5e-324", "5e-324")])
def test_exact_ipdt_with_tiny_period_and_height(a, period, h):
    argv = ["identify", "--amplitude", a, "--period", period, "--relay-height", h, "--model", "ipdt",
            "--method", "exact"]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "identify", argv)
    assert status == 2
    assert "the exact IPDT relation cannot be evaluated in floating point for relay_height=" in err


@pytest.mark.parametrize(("a", "period", "h", "gain", "eps"), [
    ("1.0923661585297345e+68", "6.920286947525228e+16", "220095.20458063006", "1.0923661585297345e+68",
     "5203984405159843.0"),
    ("4.210224779241943e+16", "2.444566387319475e+97", "830229.2980713095", "2.5", "1.192092896e-07"),
])
def test_ifopdt_with_huge_values(a, period, h, gain, eps):
    argv = ["identify", "--amplitude", a, "--period", period, "--relay-height", h, "--gain", gain,
            "--hysteresis", eps, "--model", "ifopdt"]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "identify", argv)
    assert status == 2


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    from relaytune.io import write_experiment
    from relaytune.plants import parse_plant_spec
    from relaytune.relay import Relay, simulate_relay_experiment

    exp = simulate_relay_experiment(parse_plant_spec("lags:K=1,T=1x4,D=0.5"), Relay(8.0), dt=0.05,
                                    duration=200.0)
    path = tmp_path_factory.mktemp("run") / "run.csv"
    write_experiment(exp.to_recording(), path)
    return path


def _folder(tmp_path, change):
    from relaytune.ml.api import default_model_dir

    d = tmp_path / "m"
    shutil.copytree(default_model_dir(), d)
    manifest = json.loads((d / "manifest.json").read_text())
    change(manifest, d)
    (d / "manifest.json").write_text(json.dumps(rehash(manifest)))
    return d


def _garbage_xgb(manifest, d):
    import hashlib

    (d / "fopdt.xgb.json").write_text("garbage")
    manifest["models"]["fopdt"]["sha256"] = hashlib.sha256(b"garbage").hexdigest()


def _fewer_features(manifest, d):
    e = manifest["models"]["fopdt"]
    e["params"]["features"] = e["feature_names"] = e["feature_names"][:5]
    e["domain"] = {f: e["domain"][f] for f in e["feature_names"]}


def _deep(manifest, d):
    (d / "manifest.json").write_text("[" * 100000 + "]" * 100000)
    raise _Written


class _Written(Exception):
    pass


@pytest.mark.ml
@pytest.mark.parametrize(("change", "expected"), [
    (lambda m, d: m["models"]["fopdt"].update(domain={}),
     "`models.fopdt.domain` must give a [min, max] range for every feature name; got {}."),
    (lambda m, d: m["models"].update(fopdt="a string"), "`models.fopdt` must be an object; got str."),
    (_fewer_features, "fopdt.xgb.json expects 26 features but `models.fopdt.feature_names` lists 5"),
    (lambda m, d: m["models"]["fopdt"].update(model="knn", format="skops"),
     "`models.fopdt.file` must be a plain file name ending in .skops"),
    (_garbage_xgb, "fopdt.xgb.json is not a readable XGBoost JSON model (Check failed: str[0] == '{'"),
    (_deep, "manifest.json is nested too deeply to be a manifest; it is corrupt."),
])
def test_identify_with_a_broken_ml_model_folder(tmp_path, run_csv, change, expected):
    try:
        d = _folder(tmp_path, change)
    except _Written:
        d = tmp_path / "m"
    argv = ["identify", str(run_csv), "--method", "ml", "--ml-model", str(d), "--gain", "1"]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "identify", argv)
    assert status == 2
    assert expected in err.strip().splitlines()[-1]


def test_import_scope_of_a_file_starting_with_an_empty_comment(tmp_path):
    src = tmp_path / "scope.csv"
    src.write_text("# \nt,u,y\n" + "".join(f"{i / 100},1,{i % 7}\n" for i in range(40)))
    argv = ["import-scope", str(src), "--out", str(tmp_path / "out.csv")]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "import-scope", argv)


def test_time_that_overflows_in_seconds_names_the_row(tmp_path):
    from relaytune.exceptions import InvalidDataError
    from relaytune.io import read_experiment

    p = tmp_path / "run.csv"
    p.write_text("t,y\n1.7e+308,0\n" + "".join(f"{i},{i % 5}\n" for i in range(1, 40)))
    with pytest.raises(InvalidDataError, match=r"the time column 't' holds 1.7e\+308 min at row 1 \(line 2\), "
                       r"beyond the range of double precision in seconds"):
        read_experiment(p, time_unit="min")


@pytest.mark.parametrize(("args", "expected"), [
    (["--duration", "1e300", "--dt", "1e-300"], "asks for inf samples, more than the 5e+07"),
    (["--dt", "1e-320"], "asks for inf samples, more than the 5e+07"),
    (["--duration", "1e308"], "asks for inf samples, more than the 5e+07"),
    (["--duration", "2e6", "--dt", "0.01"], "asks for 2e+08 samples, more than the 5e+07"),
    (["--duration", "0.01", "--dt", "0.01"], "must span at least 2 steps of `--dt`"),
])
def test_simulate_step_counts_are_checked_before_converting(tmp_path, args, expected):
    argv = ["simulate", "--plant", "fopdt:K=1,T1=5,D=1", *args, "--out", str(tmp_path / "a.csv")]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "simulate", argv)
    assert status == 2
    assert expected in err
    assert "`--dt`" in err  # the remedy in CLI terms
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("plant", "args", "expected"), [
    ("fopdt:K=1,T1=5,D=1e308", [], "give `--dt` and `--duration`"),
    ("fopdt:K=1,T1=5,D=1e308", ["--duration", "100", "--dt", "0.1"], "is inf steps of `--dt` (0.1 s)"),
])
def test_simulate_dead_time_at_the_edge_of_double_precision(tmp_path, plant, args, expected):
    argv = ["simulate", "--plant", plant, *args, "--out", str(tmp_path / "a.csv")]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "simulate", argv)
    assert status == 2
    assert expected in err
    assert "overflow" not in err  # no numpy warning leaks out


@pytest.mark.parametrize(("plant", "period"), [
    ("circuit:R=10u,C=10u", 1.517e-09), ("circuit:R=10m,C=1p", 1.517e-13),
    ("lags:K=1,T=1e-9x3", 3.628e-09), ("circuit:R=1,C=10u", 1.517e-04),
])
def test_simulate_plant_far_faster_than_dt_is_refused_not_run(tmp_path, plant, period):
    """These ran for minutes (and ignored Ctrl-C) switching many times inside every step."""
    import math

    from relaytune.plants import parse_plant_spec

    # the period named is the describing-function one, 2 pi / w180
    p = 2 * math.pi / parse_plant_spec(plant).phase_crossover()
    assert math.isclose(p, period, rel_tol=1e-3)
    argv = ["simulate", "--plant", plant, "--duration", "20", "--dt", "0.01", "--out", str(tmp_path / "a.csv")]
    status, _, err = run_cli(argv)
    assert_clean_exit(status, err, "simulate", argv)
    assert status == 2
    assert f"with a period of about {p:.3g} s, shorter than two samples of `--dt` (0.01 s)" in err
    assert f"of at most {p / 20:.3g} s" in err
