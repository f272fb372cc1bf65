"""Benchmark: hostile input against the `relaytune` command, and `identify` on 1 M / 5 M-row records.

Part 1 feeds classes of hostile input to the CLI (one worker process running
``relaytune.cli.main.main`` in process, restarted after a hang) and counts, per class, the
inputs tried, those accepted, clear errors (exit 2, exactly one error line), tracebacks
(exit 1 or 3, or a traceback printed), hangs (no answer within the time limit) and files
lost (an input or an earlier output changed, deleted or left half-written, or a temporary
left behind). Part 2 runs scenarios that interrupt or fail writes (SIGTERM during
``dataset --jobs 2`` and ``train``, an unwritable sidecar, an output onto its input) and
checks every earlier file byte for byte.

Part 3 times ``relaytune identify FILE`` on a 1 M and a 5 M-row CSV against
``pandas.read_csv`` of the same file in the same run (each a fresh process: wall time and
peak RSS from ``wait4``; run twice, cold then warm).

Run:  PYTHONPATH=src python benchmarks/robustness.py [--quick] [--rows 1000000,5000000] [--write]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

PREFIX = "@@robustness@@ "


# ------------------------------------------------------------------ the worker
def _worker() -> None:
    """Run one CLI command per line of stdin; answer one prefixed JSON line each."""
    from relaytune.cli.main import main

    for line in sys.stdin:
        job = json.loads(line)
        out, err = io.StringIO(), io.StringIO()
        t0 = time.perf_counter()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                status = main(job["argv"])
        except BaseException as exc:  # noqa: BLE001 - anything escaping main() is a defect
            status, err = 99, io.StringIO(f"escaped main(): {type(exc).__name__}: {exc}")
        result = {"status": status, "stderr": err.getvalue()[-4000:],
                  "seconds": time.perf_counter() - t0}
        sys.__stdout__.write(PREFIX + json.dumps(result) + "\n")
        sys.__stdout__.flush()


class Runner:
    """A worker subprocess; `run(argv)` returns its result or ``{'status': 'hang'}``."""

    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.proc = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                     env=env, start_new_session=True)

    def run(self, argv: list[str]) -> dict[str, Any]:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None
        assert self.proc.stdin is not None
        assert self.proc.stdout is not None
        self.proc.stdin.write(json.dumps({"argv": argv}) + "\n")
        self.proc.stdin.flush()
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        end = time.monotonic() + self.timeout
        try:
            while time.monotonic() < end:
                if not sel.select(timeout=max(0.0, end - time.monotonic())):
                    break
                line = self.proc.stdout.readline()
                if not line:  # the worker died (a crash, not an error message)
                    self.close()
                    return {"status": "crash", "stderr": "", "seconds": math.nan}
                if line.startswith(PREFIX):
                    return json.loads(line[len(PREFIX):])
        finally:
            sel.close()
        self.close()
        return {"status": "hang", "stderr": "", "seconds": self.timeout}

    def close(self) -> None:
        if self.proc is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stdout):
                with contextlib.suppress(OSError):
                    pipe.close()
            self.proc = None


def classify(result: dict[str, Any], command: str) -> str:
    status, err = result["status"], result["stderr"]
    if status in ("hang",):
        return "hang"
    if status in ("crash", 1, 3, 99) or "Traceback" in err or "internal error" in err:
        return "traceback"
    if status == 0:
        return "accepted"
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("relaytune: warning: ")]
    if status == 2 and len(lines) == 1 and lines[0].startswith(f"relaytune {command}: error: "):
        return "clear error"
    return "unclear error"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------ hostile inputs
NUMBERS = ["1", "0.5", "4", "6", "1e308", "1.7976931348623157e308", "5e-324", "1e-300", "2.2e-308",
           "1e-12", "1e12", "-1", "0", "-0", "nan", "inf", "-inf", "1e309", "", "abc", "1,5", "0x10",
           "1_000", "\u00b5", "9" * 400, "1e-400"]


def value_inputs(rng: np.random.Generator, n: int) -> list[list[str]]:
    models = ["fopdt", "sopdt", "ipdt", "ifopdt", "ufopdt"]
    methods = ["df", "df-thesis", "exact", "auto"]
    out = []
    for _ in range(n):
        argv = ["identify", "--amplitude", str(rng.choice(NUMBERS)), "--period", str(rng.choice(NUMBERS)),
                "--relay-height", str(rng.choice(NUMBERS)), "--model", str(rng.choice(models)),
                "--method", str(rng.choice(methods))]
        if rng.random() < 0.5:
            argv += ["--gain", str(rng.choice(NUMBERS))]
        if rng.random() < 0.4:
            argv += ["--hysteresis", str(rng.choice(NUMBERS))]
        out.append(argv)
    return out


def relay_record(rng: np.random.Generator, n: int, *, k: float = 2.0, t1: float = 4.0, d: float = 1.0,
                 dt: float = 0.05, h: float = 1.0, noise: float = 0.01) -> tuple[np.ndarray, ...]:
    """An FOPDT under a relay deciding at the samples (a firmware log): t, u, y."""
    a = math.exp(-dt / t1)
    lag = round(d / dt)
    y = np.zeros(n)
    u = np.zeros(n)
    e = noise * rng.standard_normal(n)
    state = h
    for i in range(n - 1):
        meas = y[i] + e[i]
        state = -h if meas > 0 else h if meas < 0 else state
        u[i] = state
        y[i + 1] = a * y[i] + (1 - a) * k * (u[i - lag] if i >= lag else 0.0)
    u[-1] = u[-2]
    return np.arange(n) * dt, u, y + e


HEADERS_T = ["t", "time", "Time (s)", "t (ms)", "millis", "Time/us", "t_ms", "t [V]", "", "T", "time (ticks)"]
HEADERS_Y = ["y", "pv", "PV (V)", "", "u", "T_oven (\u00b0C)"]
HEADERS_U = ["u", "relay", "", "y", "mv"]


def hostile_file(rng: np.random.Generator, folder: Path, i: int) -> Path:
    """One hostile experiment file: junk, or a relay log with edits, as CSV or Parquet."""
    import pandas as pd

    kind = rng.integers(0, 10)
    if kind == 0:
        p = folder / f"f{i}.csv"
        p.write_bytes(rng.integers(0, 256, int(rng.integers(0, 400)), dtype=np.uint8).tobytes())
        return p
    n = int(rng.choice([5, 25, 400, 2000]))
    t, u, y = relay_record(rng, n, dt=float(rng.choice([0.05, 0.05, 1e-9, 1e6])),
                           noise=float(rng.choice([0.0, 0.01, 1.0])))
    cols = np.column_stack([t, u, y])
    for _ in range(int(rng.integers(0, 4))):
        r, c = int(rng.integers(0, n)), int(rng.integers(0, 3))
        cols[r, c] = rng.choice([np.nan, np.inf, -np.inf, 1.7e308, 5e-324, cols[max(r - 1, 0), c]])
    if rng.random() < 0.15:
        cols[:, 0] = cols[rng.permutation(n), 0]
    names = [str(rng.choice(HEADERS_T)), str(rng.choice(HEADERS_U)), str(rng.choice(HEADERS_Y))]
    if len(set(names)) < 3:
        names = [f"{nm}{j}" if names.count(nm) > 1 else nm for j, nm in enumerate(names)]
    frame = pd.DataFrame(cols, columns=names)
    if kind in (1, 2, 3):
        p = folder / f"f{i}.parquet"
        if kind == 2:
            finite = np.where(np.isfinite(cols[:, 0]) & (np.abs(cols[:, 0]) < 1e9), cols[:, 0], 0.0)
            frame[names[0]] = pd.Timestamp("2024-03-31T00:59", tz="Europe/Berlin") + pd.to_timedelta(finite, "s")
        frame.to_parquet(p, index=False)
        if kind == 3:
            data = p.read_bytes()
            p.write_bytes(data[: int(rng.integers(0, len(data)))])
        return p
    p = folder / f"f{i}.csv"
    sep = str(rng.choice([",", ";", "\t"]))
    text = frame.to_csv(index=False, sep=sep, float_format=str(rng.choice(["%.17g", "%.4g", "%.2e"])))
    if sep == ";" and rng.random() < 0.5:
        text = text.replace(".", ",")
    data = text.encode(str(rng.choice(["utf-8", "utf-16", "cp1252"])), errors="replace")
    if rng.random() < 0.1:
        data = data[: int(rng.integers(0, len(data)))]
    p.write_bytes(data)
    return p


def file_inputs(rng: np.random.Generator, n: int, folder: Path) -> list[list[str]]:
    out = []
    for i in range(n):
        p = hostile_file(rng, folder, i)
        argv = ["identify", str(p)]
        if rng.random() < 0.3:
            argv += ["--columns", str(rng.choice(["t=millis,y=y", "y=pv", "t=,y=", "x=1", "y=T_oven (\u00b0C)"]))]
        if rng.random() < 0.3:
            argv += ["--time-unit", str(rng.choice(["s", "ms", "us", "min", "h"]))]
        if rng.random() < 0.3:
            argv += list(rng.choice([["--model", "sopdt"], ["--method", "exact"], ["--gain", "-2"],
                                     ["--hysteresis", "5"], ["--min-cycles", "1"], ["--switching", "sample"]]))
        out.append(argv)
    return out


SPEC_VALUES = ["1", "10", "0", "-1", "1e308", "5e-324", "nan", "1e-9", "10k", "10u", "1m", "0.1x3",
               "0.1x99999999999", "1x41", "1e3x2", ""]


def spec_inputs(rng: np.random.Generator, n: int, folder: Path) -> list[list[str]]:
    kinds = {"fopdt": ["K", "T1", "D"], "sopdt": ["K", "T1", "T2", "D"], "lags": ["K", "T", "D"],
             "circuit": ["R", "C"], "ipdt": ["K", "D"], "ufopdt": ["K", "T1", "D"], "tf": ["num", "den", "D"],
             "bogus": ["X"]}
    out = []
    for i in range(n):
        kind = str(rng.choice(list(kinds)))
        body = ",".join(f"{key}={rng.choice(SPEC_VALUES)}" for key in kinds[kind] if rng.random() < 0.9)
        out.append(["simulate", "--plant", f"{kind}:{body}", "--duration",
                    str(rng.choice(["20", "1e300", "1e-300", "nan"])), "--dt", str(rng.choice(["0.01", "1e-320", "0.5"])),
                    "--out", str(folder / f"s{i}.csv")])
    return out


def option_inputs(rng: np.random.Generator, n: int, folder: Path) -> list[list[str]]:
    data = folder / "table.csv"
    if not data.exists():
        from relaytune.io.tables import load_thesis_table

        load_thesis_table("5.1").to_csv(data, index=False)
    junk = folder / "junk.parquet"
    junk.write_bytes(b"\x89PNG" + bytes(range(256)))
    out = []
    for i in range(n):
        which = rng.integers(0, 3)
        if which == 0:
            out.append(["dataset", "--n", str(rng.choice(["0", "-1", "1e3", "100000000000", "abc"])),
                        "--jobs", str(rng.choice(["1", "0", "-3", "99999"])), "--no-progress",
                        "--out", str(folder / str(rng.choice(["d.parquet", "d.txt", "", "a\x00b.csv"])))])
        elif which == 1:
            out.append(["train", str(rng.choice([str(data), str(junk), str(folder / "none.parquet")])),
                        "--out", str(rng.choice([str(folder / f"m{i}"), str(folder), str(data)])),
                        "--models", str(rng.choice(["dt", "bogus", "", "all"])),
                        "--cv", str(rng.choice(["0", "-1", "2"])), "--jobs", str(rng.choice(["1", "0"]))])
        else:
            src = hostile_file(rng, folder, 10_000 + i)
            out.append(["import-scope", str(src), "--out",
                        str(rng.choice([str(src), str(folder / f"o{i}.csv"), "", str(folder / "o.json")]))])
    return out


def model_inputs(rng: np.random.Generator, n: int, folder: Path) -> list[list[str]]:
    import hashlib

    from relaytune.io import write_experiment
    from relaytune.ml.api import default_model_dir
    from relaytune.signals import Recording

    t, u, y = relay_record(rng, 4000)
    run = folder / "run.csv"
    write_experiment(Recording(t=t, u=u, y=y), run)
    base = json.loads((default_model_dir() / "manifest.json").read_text())
    values: list[Any] = [None, True, "x", -1, 0, 1e308, [], {}, [1, 2], {"a": 1}, "../x", [float("1e-300"), 1]]
    out = []
    for i in range(n):
        d = folder / f"model{i}"
        shutil.copytree(default_model_dir(), d)
        m = json.loads(json.dumps(base))
        edit = rng.integers(0, 5)
        entry = m["models"]["fopdt"]
        if edit == 0:
            entry[str(rng.choice(list(entry)))] = values[int(rng.integers(0, len(values)))]
        elif edit == 1:
            del entry[str(rng.choice(list(entry)))]
        elif edit == 2:
            key = str(rng.choice(list(entry["domain"])))
            entry["domain"][key] = values[int(rng.integers(0, len(values)))]
        elif edit == 3:
            f = d / "fopdt.xgb.json"
            data = f.read_bytes()
            f.write_bytes(data[: int(rng.integers(0, len(data)))] if rng.random() < 0.5 else b"garbage")
            entry["sha256"] = hashlib.sha256(f.read_bytes()).hexdigest()
        else:
            m["schema_version"] = values[int(rng.integers(0, len(values)))]
        if rng.random() < 0.7:  # re-hashed: the manifest's own hash no longer protects it
            body = {k: v for k, v in m.items() if k != "manifest_sha256"}
            try:
                canon = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
                m["manifest_sha256"] = hashlib.sha256(canon.encode()).hexdigest()
            except ValueError:
                pass
        (d / "manifest.json").write_text(json.dumps(m))
        out.append(["identify", str(run), "--method", "ml", "--ml-model", str(d), "--gain", "2"])
    return out


# ------------------------------------------------------------------ write scenarios
def _cli(args: list[str], **kw: Any) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "relaytune.cli.main", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def _last(err: str) -> str:
    lines = err.strip().splitlines()
    return f"`{lines[-1][:80]}`" if lines else "no message"


def _children(pid: int) -> int:
    n = 0
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            with contextlib.suppress(OSError):
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    n += 1
    return n


def _stop_after(proc: subprocess.Popen, ready: Any, seconds: float, sig: int, group: bool = False
                ) -> tuple[int, str, float]:
    """Signal `proc` `seconds` after `ready()` holds (the command is at work, not importing);
    return its exit status, stderr and the seconds it took to stop."""
    end = time.monotonic() + 300
    while not ready() and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(seconds)
    t0 = time.monotonic()
    if proc.poll() is None:
        if group:
            os.killpg(proc.pid, sig)  # Ctrl-C in a terminal reaches the whole process group
        else:
            proc.send_signal(sig)
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return -999, "did not stop", math.inf
    took = time.monotonic() - t0
    err = proc.stderr.read() if proc.stderr else ""
    if proc.stderr:
        proc.stderr.close()
    return proc.returncode, err, took


def write_scenarios(folder: Path) -> list[tuple[str, int, int, str]]:
    """(scenario, files lost, temporaries left, outcome) for interrupted and failing writes."""
    from relaytune.cli.main import main
    from relaytune.io import sidecar_path

    rows = []

    def check(name: str, keep: dict[str, bytes], where: Path, outcome: str, allowed: set[str]) -> None:
        now = snapshot(where)
        lost = sum(1 for k, v in keep.items() if now.get(k) != v)
        temps = sum(1 for k in now if k not in keep and k not in allowed)
        rows.append((name, lost, temps, outcome))

    quiet = io.StringIO()
    # 1. an output onto its input
    d = folder / "w1"
    d.mkdir()
    src = d / "x.csv"
    t, u, y = relay_record(np.random.default_rng(1), 2000)
    src.write_text("time,CH1,CH2\n" + "".join(f"{a:.6g},{b:.6g},{c:.6g}\n" for a, b, c in zip(t, u, y, strict=True)))
    keep = snapshot(d)
    with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
        status = main(["import-scope", str(src), "--out", str(src)])
    check("import-scope x.csv --out x.csv", keep, d, f"exit {status}", set())
    # 2. the sidecar cannot be written
    d = folder / "w2"
    d.mkdir()
    with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
        main(["simulate", "--plant", "fopdt:K=1,T1=5,D=1", "--duration", "60", "--out", str(d / "victim.csv")])
    sidecar_path(d / "victim.csv").unlink()
    sidecar_path(d / "victim.csv").mkdir()
    keep = snapshot(d)
    with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
        status = main(["simulate", "--plant", "fopdt:K=2,T1=5,D=1", "--duration", "60",
                       "--out", str(d / "victim.csv")])
    check("simulate --out victim.csv, sidecar unwritable", keep, d, f"exit {status}", set())
    # 3. outputs of another format beside an unrelated old.json
    d = folder / "w3"
    d.mkdir()
    (d / "old.json").write_text('{"mine": true}')
    keep = snapshot(d)
    with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
        main(["simulate", "--plant", "fopdt:K=1,T1=5,D=1", "--duration", "30", "--out", str(d / "old.txt")])
        main(["simulate", "--plant", "fopdt:K=1,T1=5,D=1", "--duration", "30", "--out", str(d / "old.parquet")])
    check("simulate --out old.txt / old.parquet beside old.json", keep, d, "exit 0",
          {"old.txt", "old.txt.json", "old.parquet", "old.parquet.json"})
    # 4. SIGTERM / Ctrl-C during dataset --jobs 2 (its Parquet output must not appear half-written)
    for sig in (signal.SIGTERM, signal.SIGINT):
        d = folder / f"w4{sig.name}"
        d.mkdir()
        (d / "old.parquet").write_bytes(b"an earlier dataset")
        keep = snapshot(d)
        proc = _cli(["dataset", "--n", "20000", "--jobs", "2", "--no-progress", "--out", str(d / "old.parquet")])
        code, err, took = _stop_after(proc, lambda p=proc: _children(p.pid) >= 2, 2.0, sig,
                                      group=sig == signal.SIGINT)
        check(f"dataset --n 20000 --jobs 2 over an earlier file, {sig.name} 2 s into the work", keep, d,
              f"exit {code} after {took:.1f} s: {_last(err)}", set())
    # 5. SIGTERM / Ctrl-C while simulate writes 2 M samples over an earlier run
    for sig in (signal.SIGTERM, signal.SIGINT):
        d = folder / f"w5{sig.name}"
        d.mkdir()
        (d / "run.csv").write_text("t,u,y\n0,1,0\n")
        (d / "run.csv.json").write_text('{"earlier": true}')
        keep = snapshot(d)
        proc = _cli(["simulate", "--plant", "fopdt:K=1,T1=5,D=1", "--dt", "0.001", "--duration", "2000",
                     "--out", str(d / "run.csv")])
        code, err, took = _stop_after(proc, lambda d=d: len(list(d.iterdir())) > 2, 0.5, sig,
                                      group=sig == signal.SIGINT)
        check(f"simulate of 2 M samples over an earlier run, {sig.name} during the write", keep, d,
              f"exit {code} after {took:.1f} s: {_last(err)}", set())
    # 6. SIGTERM during train into an existing model folder
    d = folder / "w6"
    d.mkdir()
    with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):
        main(["dataset", "--n", "1600", "--jobs", "2", "--no-progress", "--out", str(d / "data.parquet")])
        main(["train", str(d / "data.parquet"), "--out", str(d / "m"), "--models", "knn", "--cv", "0"])
    keep = snapshot(d)
    proc = _cli(["train", str(d / "data.parquet"), "--out", str(d / "m"), "--models", "all", "--cv", "2"])
    code, err, took = _stop_after(proc, lambda: True, 10.0, signal.SIGTERM)
    check("train into an existing model folder, SIGTERM after 10 s", keep, d,
          f"exit {code} after {took:.1f} s: {_last(err)}", set())
    return rows


# ------------------------------------------------------------------ big records
def _measure(cmd: list[str], timeout: float) -> tuple[float, float, int | str]:
    """Wall seconds, peak RSS (MB) and exit status of a fresh process (stopped after `timeout`)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1"))
    end = t0 + timeout
    status: int | str = "running"
    while True:
        pid, wstatus, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            status = os.waitstatus_to_exitcode(wstatus)
            break
        if time.perf_counter() > end:
            proc.kill()
            _, _, usage = os.wait4(proc.pid, 0)
            status = "stopped"
            break
        time.sleep(0.05)
    proc.returncode = 0  # reaped by wait4
    return time.perf_counter() - t0, usage.ru_maxrss / 1024.0, status


def big_records(rows: list[int], folder: Path, timeout: float) -> list[tuple]:
    import pandas as pd

    out = []
    for n in rows:
        rng = np.random.default_rng(n)
        t, u, y = relay_record(rng, n, dt=0.01, t1=4.0, d=1.0, noise=0.005)
        path = folder / f"big{n}.csv"
        pd.DataFrame({"t": t, "u": u, "y": y}).to_csv(path, index=False, float_format="%.10g")
        size = path.stat().st_size / 1e6
        identify = [sys.executable, "-m", "relaytune.cli.main", "identify", str(path), "--json"]
        baseline = [sys.executable, "-c", f"import pandas; pandas.read_csv({str(path)!r})"]
        for run in ("cold", "warm"):
            a = _measure(identify, timeout)
            b = _measure(baseline, timeout)
            out.append((n, size, run, a, b))
            print(f"  {n} rows {run}: identify {a[0]:.1f} s {a[1]:.0f} MB ({a[2]}); "
                  f"read_csv {b[0]:.1f} s {b[1]:.0f} MB", flush=True)
        path.unlink()
    return out


# ------------------------------------------------------------------ main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--quick", action="store_true", help="a fifth of the inputs, no 5 M-row record")
    ap.add_argument("--rows", default=None,
                    help="record lengths for part 3, or 'none'; default 1000000,5000000")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds an input may take; default 120")
    ap.add_argument("--identify-timeout", type=float, default=900.0,
                    help="seconds identify may take on a big record; default 900")
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--write", action="store_true", help="replace ## robustness in docs/benchmarks.md")
    args = ap.parse_args()
    if args.worker:
        _worker()
        return
    scale = 5 if args.quick else 1
    spec = args.rows or ("1000000" if args.quick else "1000000,5000000")
    rows = [] if spec == "none" else [int(r) for r in spec.split(",") if r]
    rng = np.random.default_rng(args.seed)
    started = time.perf_counter()
    table, examples = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        classes = [
            ("identify from values (--amplitude/--period/--relay-height)", "identify",
             lambda f: value_inputs(rng, 300 // scale)),
            ("identify FILE (hostile CSV/Parquet, options)", "identify", lambda f: file_inputs(rng, 200 // scale, f)),
            ("simulate --plant SPEC --duration --dt", "simulate", lambda f: spec_inputs(rng, 60 // scale, f)),
            ("identify --method ml --ml-model DIR (edited folders)", "identify",
             lambda f: model_inputs(rng, 60 // scale, f)),
            ("dataset / train / import-scope options", None, lambda f: option_inputs(rng, 60 // scale, f)),
        ]
        runner = Runner(args.timeout)
        try:
            for label, command, make in classes:
                sub = folder / f"c{len(table)}"
                sub.mkdir()
                inputs = make(sub)
                counts: Counter[str] = Counter()
                lost = 0
                for argv in inputs:
                    protected = _inputs_of(argv)
                    before = {a: Path(a).read_bytes() for a in protected}
                    res = runner.run(argv)
                    kind = classify(res, command or argv[0])
                    counts[kind] += 1
                    if kind in ("traceback", "hang", "unclear error"):
                        examples.setdefault(label, []).append((kind, argv, res["stderr"].strip()[-300:]))
                    lost += sum(1 for a, b in before.items()
                                if not Path(a).is_file() or Path(a).read_bytes() != b)
                lost += sum(1 for p in sub.rglob(".*") if p.is_file() and p.suffix in (".tmp", ".new", ".old"))
                table.append((label, len(inputs), counts, lost))
                print(f"{label}: {len(inputs)} inputs, {dict(counts)}, files lost {lost}", flush=True)
        finally:
            runner.close()
        scenarios = write_scenarios(folder)
        for row in scenarios:
            print("  ", row, flush=True)
        big = big_records(rows, folder, args.identify_timeout)
    text = _report(table, scenarios, big, examples, time.perf_counter() - started, args)
    print(text)
    if args.write:
        from _doc import write_section

        write_section("robustness", text)


def _is_file(arg: str) -> bool:
    try:
        return "\x00" not in arg and bool(arg) and Path(arg).is_file()
    except OSError:
        return False


def _inputs_of(argv: list[str]) -> list[str]:
    """Existing files a command reads (every file argument but the value of --out, unless it is
    also read): what it must leave byte for byte."""
    out = argv[argv.index("--out") + 1] if "--out" in argv[:-1] else None
    read = [a for i, a in enumerate(argv) if _is_file(a) and not (i > 0 and argv[i - 1] == "--out")]
    return list(dict.fromkeys(read + ([out] if out in read else [])))


def _report(table, scenarios, big, examples, seconds, args) -> str:
    import platform

    lines = [(f"Generated by `benchmarks/robustness.py{' --quick' if args.quick else ''} --write` "
             f"(seed {args.seed}, {seconds / 60:.0f} min; Python {platform.python_version()}, "
             f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end)."), "",
             ("### Hostile input per class (in-process CLI, a fresh worker after a hang; "
             f"time limit {args.timeout:.0f} s an input)"), "",
             "| class | inputs | accepted | clear errors | unclear errors | tracebacks | hangs | files lost |",
             "|---|---|---|---|---|---|---|---|"]
    total: Counter[str] = Counter()
    for label, n, counts, lost in table:
        total.update(counts)
        total["inputs"] += n
        total["lost"] += lost
        lines.append(f"| {label} | {n} | {counts['accepted']} | {counts['clear error']} | "
                     f"{counts['unclear error']} | {counts['traceback']} | {counts['hang']} | {lost} |")
    lines.append(f"| **all** | {total['inputs']} | {total['accepted']} | {total['clear error']} | "
                 f"{total['unclear error']} | {total['traceback']} | {total['hang']} | {total['lost']} |")
    lines += ["", ("A clear error is exit 2 with exactly one line `relaytune CMD: error: ...` after any "
              "warnings; a traceback is exit 1 or 3 or a printed traceback; files lost counts inputs "
              "changed or removed and temporaries left."), ""]
    for label, items in examples.items():
        for kind, argv, err in items[:3]:
            shown = " ".join(repr(a) if (" " in a or not a) else a for a in argv)[:160]
            lines.append(f"* {kind} ({label}): `relaytune {shown}` -> {err.splitlines()[-1][:160] if err else '-'}")
    lines += ["", "### Interrupted and failing writes (earlier files checked byte for byte)", "",
              "| scenario | outcome | files lost | temporaries left |", "|---|---|---|---|"]
    lines += [f"| {name} | {outcome} | {lost} | {temps} |" for name, lost, temps, outcome in scenarios]
    lines += ["", "### `relaytune identify FILE` against `pandas.read_csv` of the same file", "",
              ("Each a fresh process (wall time including start-up, peak RSS from `wait4`); cold is the "
              f"first run after writing the file, warm the second. Stopped after {args.identify_timeout:.0f} s."), "",
              ("| rows | CSV MB | run | identify s | identify peak MB | read_csv s | read_csv peak MB | "
              "time ratio | memory ratio |"), "|---|---|---|---|---|---|---|---|---|"]
    for n, size, run, a, b in big:
        ident = f"{a[0]:.1f}" + ("" if a[2] == 0 else f" ({a[2]})")
        lines.append(f"| {n:,} | {size:.0f} | {run} | {ident} | {a[1]:.0f} | {b[0]:.1f} | {b[1]:.0f} | "
                     f"{a[0] / b[0]:.1f}x | {a[1] / b[1]:.1f}x |")
    if any(a[2] != 0 for *_, a, _ in big):
        lines += ["", ("A run marked stopped had not finished at the limit: its time ratio is a lower bound and "
                  "its peak memory the peak until then. Target: 5 M rows in at most 15 s and 1 GB.")]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
