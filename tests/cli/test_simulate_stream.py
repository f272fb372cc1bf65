"""`relaytune simulate` streamed: refusals, interrupts, the compile notice and `warmup`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from relaytune.cli.main import main
from relaytune.plants import parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment

CMD = [sys.executable, "-m", "relaytune.cli.main"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        # tracebacks before (OverflowError, MemoryError): one line now, naming the input
        (["--plant", "fopdt:K=1,T1=10,D=1", "--duration", "1e300", "--dt", "1e-300"], "`--duration`/`--dt`"),
        (["--plant", "fopdt:K=1,T1=10,D=1", "--dt", "1e-320"], "`--duration`/`--dt`"),
        (["--plant", "fopdt:K=1,T1=10,D=1", "--duration", "1e308"], "`--duration`/`--dt`"),
        (["--plant", "fopdt:K=1,T1=5,D=1e308"], "`--dt` and `--duration`"),
        (["--plant", "fopdt:K=1,T1=5,D=1e308", "--dt", "0.01", "--duration", "100"], "dead time"),
        (["--plant", "lags:K=1,T=0.1x99999999999,D=1"], "at most 40"),
        # hangs before (minutes, Ctrl-C ignored): refused at once
        (["--plant", "circuit:R=10u,C=10u", "--duration", "20", "--dt", "0.01"], "two samples"),
        (["--plant", "circuit:R=10m,C=1p", "--duration", "20", "--dt", "0.01"], "two samples"),
        (["--plant", "lags:K=1,T=1e-9x3", "--duration", "20", "--dt", "0.01"], "two samples"),
        (["--plant", "circuit:R=1,C=10u", "--duration", "20", "--dt", "0.01"], "two samples"),
        # files with no limit cycle before (exit 0): refused with the option to change
        (["--plant", "fopdt:K=-1,T1=10,D=1"], "negative gain"),
        (["--plant", "fopdt:K=1,T1=10,D=1", "--hysteresis", "5"], "`--hysteresis`"),
        (["--plant", "fopdt:K=1,T1=10,D=1", "--bias", "2"], "`--bias`"),
        (["--plant", "ufopdt:K=1,T1=5,D=4"], "D/T1 = 0.8"),
        (["--plant", "fopdt:K=1,T1=5,D=0"], "`--hysteresis` > 0"),
        (["--plant", "fopdt:K=1,T1=5,D=0.0001", "--switching", "sample", "--dt", "0.01",
          "--duration", "50", "--hysteresis", "0.0001"], "two samples"),
        (["--plant", "fopdt:K=1,T1=10,D=1", "--duration", "8"], "no sustained oscillation"),
    ],
)
def test_refusals_are_one_line_and_write_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "run.csv"
    t0 = time.perf_counter()
    assert main(["simulate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 or err[0].startswith("relaytune simulate: compiling"), err
    assert needle in err[-1]
    assert err[-1].startswith("relaytune simulate: error: ")
    assert list(tmp_path.iterdir()) == []  # no data, no sidecar, no temporary file
    assert time.perf_counter() - t0 < 120.0  # a bound on a hang, not a speed claim


def test_streamed_file_equals_the_experiment_and_reads_back_exactly(tmp_path):
    out = tmp_path / "run.parquet"
    assert main(["simulate", "--plant", "sopdt:K=1,T1=2,T2=0.5,D=0.3", "--hysteresis", "0.02",
                 "--noise", "0.01", "--seed", "5", "--dt", "0.002", "--duration", "300",
                 "--out", str(out)]) == 0
    exp = simulate_relay_experiment(parse_plant_spec("sopdt:K=1,T1=2,T2=0.5,D=0.3"),
                                    Relay(hysteresis=0.02), noise_std=0.01, rng=5, dt=0.002,
                                    duration=300.0)
    frame = pd.read_parquet(out)
    assert len(frame) == exp.t.size > 1 << 17  # more than two windows
    for name in ("t", "u", "y", "y_true", "r"):
        assert np.array_equal(frame[name].to_numpy(), getattr(exp, name)), name
    side = json.loads(out.with_name(out.name + ".json").read_text())
    assert side["n_switches"] == exp.switch_times.size
    assert side["columns"] == ["t", "u", "y", "y_true", "r"]
    csv = tmp_path / "run.csv"
    assert main(["simulate", "--plant", "sopdt:K=1,T1=2,T2=0.5,D=0.3", "--hysteresis", "0.02",
                 "--noise", "0.01", "--seed", "5", "--dt", "0.002", "--duration", "300",
                 "--out", str(csv)]) == 0
    back = pd.read_csv(csv)
    for name in ("t", "u", "y", "y_true", "r"):
        assert np.array_equal(back[name].to_numpy(dtype=float), getattr(exp, name)), name


@pytest.fixture(scope="module")
def cold_cache(tmp_path_factory):
    """An empty numba cache for the subprocess tests (compiled once, by the first of them)."""
    return tmp_path_factory.mktemp("numba-cache")


def _simulate(tmp: Path, cache: Path, *extra: str, out: str = "run.csv") -> subprocess.Popen:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONUNBUFFERED="1")
    return subprocess.Popen([*CMD, "simulate", "--plant", "fopdt:K=1,T1=10,D=1", *extra,
                             "--out", str(tmp / out)], env=env, cwd=tmp, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_the_first_run_says_it_compiles_and_the_second_does_not(tmp_path, cold_cache):
    first = _simulate(tmp_path, cold_cache, "--duration", "60")
    _, err = first.communicate(timeout=600)
    assert first.returncode == 0, err
    assert "compiling simulation kernels, once per install, about" in err
    second = _simulate(tmp_path, cold_cache, "--duration", "60")
    _, err = second.communicate(timeout=600)
    assert second.returncode == 0, err
    assert "compiling" not in err


@pytest.mark.parametrize(("sig", "code", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                   (signal.SIGTERM, 143, "terminated")])
def test_a_signal_stops_simulate_at_once_leaving_no_file(tmp_path, cold_cache, sig, code, word):
    earlier = tmp_path / "run.csv"
    earlier.write_text("t,u,y\n0,1,0\n")  # an earlier result of the same name: kept
    (tmp_path / "run.csv.json").write_text("{}\n")
    # 5e7 samples: tens of seconds of work, written window by window
    proc = _simulate(tmp_path, cold_cache, "--dt", "2e-5", "--duration", "999.9")
    deadline = time.monotonic() + 300
    while not list(tmp_path.glob(".run.csv.*.tmp")):  # writing has begun
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(0.5)
    t0 = time.monotonic()
    proc.send_signal(sig)
    # the command stops and says so (after the compile notice, if the cache was cold) ...
    line = proc.stderr.readline()
    while line.startswith("relaytune simulate: compiling"):
        line = proc.stderr.readline()
    said = time.monotonic() - t0
    _, rest = proc.communicate(timeout=30)  # ... then the interpreter winds down
    gone = time.monotonic() - t0
    assert proc.returncode == code, rest
    assert line.strip() == f"relaytune simulate: {word}"
    assert said < 1.0, said
    # a bound on a hang, not a speed claim: interpreter teardown takes 0.3-2 s on a 2-core
    # machine, 5.5 s was seen at a load of 13
    assert gone < 20.0, gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json"]
    assert earlier.read_text() == "t,u,y\n0,1,0\n"
    assert (tmp_path / "run.csv.json").read_text() == "{}\n"


def test_warmup_lists_and_compiles_with_progress(tmp_path, capsys):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))

    def listed() -> dict:
        out = subprocess.run([*CMD, "warmup", "--list", "--json"], env=env, capture_output=True,
                             text=True, timeout=120, check=True)
        return json.loads(out.stdout)["kernels"]

    rows = listed()
    assert set(rows) >= {"zoh-1", "relay-1-signals", "relay-n", "lanes"}
    assert rows["zoh-1"]["compiled"] is False  # an empty cache
    done = subprocess.run([*CMD, "warmup", "--kernels", "zoh-1", "--json"], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    assert json.loads(done.stdout)["kernels"] == ["zoh-1"]
    assert "compiling 1 simulation kernels, once per install, about" in done.stderr
    assert "[1/1] zoh-1" in done.stderr
    assert listed()["zoh-1"]["compiled"] is True
    # two processes: only the cold one is compiled; then nothing is left to do
    done = subprocess.run([*CMD, "warmup", "--kernels", "zoh-1", "zoh-n", "relay-1-signals",
                           "--jobs", "2", "--json"], env=env, capture_output=True, text=True,
                          timeout=600, check=True)
    summary = json.loads(done.stdout)
    assert sorted(summary["kernels"]) == ["relay-1-signals", "zoh-n"]
    assert summary["jobs"] == 2
    assert "[1/2]" in done.stderr
    assert "[2/2]" in done.stderr
    rows = listed()
    assert [rows[k]["compiled"] for k in ("zoh-1", "zoh-n", "relay-1-signals")] == [True] * 3
    again = subprocess.run([*CMD, "warmup", "--kernels", "zoh-n", "relay-1-signals"], env=env,
                           capture_output=True, text=True, timeout=120, check=True)
    assert again.stdout.strip() == "all 2 simulation kernels are compiled already"
    assert main(["warmup", "--jobs", "0"]) == 2
    assert "`--jobs` must be >= 1; got 0" in capsys.readouterr().err
    assert main(["warmup", "--kernels", "nope"]) == 2
    assert "unknown kernel" in capsys.readouterr().err


def test_demo_says_before_it_starts_that_it_compiles_once_and_for_how_long(tmp_path):
    # an empty cache: one line naming the kernels' count and the estimate of the catalogue
    code = ("from relaytune.cli.demo import _compile_notice\n"
            "from relaytune._engine import catalog\n"
            "print(_compile_notice())\n"
            "print(round(catalog.estimate(['zoh-n', 'relay-n-signals', 'loop-n'])))\n")
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)),
                         capture_output=True, text=True, timeout=120, check=True)
    notice, seconds = out.stdout.strip().splitlines()
    assert notice == (f"relaytune demo: compiling 3 simulation kernels first, once per install, "
                      f"about {seconds} s ('relaytune warmup' does it ahead)")
