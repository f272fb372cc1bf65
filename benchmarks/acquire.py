"""Benchmark: a long acquisition at 1 kHz through the emulator and a pty, in real time.

What it shows: `relaytune.hardware.acquire` over the serial backend keeps up with a board
streaming 1000 samples/s for ten minutes, loses no sample, and its memory stays flat; its cost
per sample is compared with a named baseline in the same run, a bare pyserial reader of the
same byte stream (read, unframe, count; no ordering, no file, no measurement).

The emulator runs as a separate process (``relaytune emulate``), paced to real time, so the
numbers belong to the acquiring process alone. Run:
``PYTHONPATH=src python benchmarks/acquire.py [--minutes 10] [--baseline-seconds 60]``
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from relaytune.hardware import Limits, RigConfig, SerialBackend, acquire
from relaytune.hardware import protocol as P
from relaytune.io import read_experiment
from relaytune.relay import Relay

PERIOD = 0.001


def _rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return math.nan


class _RssSampler(threading.Thread):
    def __init__(self, every: float) -> None:
        super().__init__(daemon=True)
        self.every, self.samples, self.stop = every, [], threading.Event()
        self.t0 = time.monotonic()

    def run(self) -> None:
        while not self.stop.wait(self.every):
            self.samples.append((time.monotonic() - self.t0, _rss_mb()))


def _emulator(link: Path) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "relaytune.cli.main", "emulate", "--plant", "fopdt:K=1,T1=5,D=1",
         "--y-range=-2,2", "--u-range=-2,2", "--link", str(link)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    if not line.startswith("port "):
        proc.kill()
        raise SystemExit("the emulator did not start (needs make and a C compiler)")
    return proc


def _config(seconds: float) -> RigConfig:
    return RigConfig(mode="relay", sample_period=PERIOD, relay=Relay(1.0), setpoint=0.0,
                     limits=Limits(max_time=seconds))


def run_relaytune(port: str, seconds: float, out: Path) -> dict:
    sampler = _RssSampler(5.0)
    rss0 = _rss_mb()
    sampler.start()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    first = {}

    def status(s):
        if s.samples and "t" not in first:
            first["t"] = time.perf_counter() - wall0

    acq = acquire(SerialBackend(port), _config(seconds), out, cycles=0, on_status=status,
                  status_interval=1.0)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    sampler.stop.set()
    rec = read_experiment(out)
    gaps = int(np.count_nonzero(np.abs(np.diff(rec.t) - PERIOD) > 1e-9))
    return {"samples": acq.samples, "expected": round(seconds / PERIOD), "lost": acq.lost_samples,
            "gaps": gaps, "file_rows": rec.n, "stop": acq.stop_reason, "cpu": cpu, "wall": wall,
            "first_sample": first.get("t", math.nan), "rss0": rss0, "rss": sampler.samples,
            "safe": acq.safe_state}


def run_baseline(port: str, seconds: float) -> dict:
    """Bare pyserial: the same commands, then read and unframe the stream, count samples."""
    import serial

    ser = serial.Serial(port, 500_000, timeout=0.05)
    dec = P.FrameDecoder()
    board = None

    def send(msg):
        ser.write(P.encode_frame(msg.payload()))

    send(P.Hello(tag=1))
    end = time.monotonic() + 3
    while board is None and time.monotonic() < end:
        for p in dec.feed(ser.read(4096)):
            m = P.decode_message(p)
            if isinstance(m, P.HelloAck):
                board = m
    # the CONFIGURE the session sends for _config() on this emulator (y, u in -2..2 on 16 bits)
    wire = {"mode": 0, "flags": 0, "period_us": 1000, "setpoint_q8": 32767 * 256 + 128,
            "hysteresis_q8": 0, "out_high": 49151, "out_low": 16384, "out_min": 0, "out_max": 65535,
            "safe": 32768, "pv_min": 0, "pv_max": 65535, "max_samples": round(seconds / PERIOD),
            "rest": 0, "host_timeout": 2000, "watch": 0, "watch_delta": 0, "cycle_timeout": 0,
            "saturation": 0, "u_mid": 0, "samples_per_frame": 8}
    send(P.Configure(tag=2, **wire))
    send(P.SimpleCommand(P.T_START, 3))
    rss0 = _rss_mb()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    n, nxt, gaps, tag, done, last_ka = 0, 0, 0, 4, False, 0.0
    while not done:
        data = ser.read(max(1, ser.in_waiting))
        for p in dec.feed(data):
            m = P.decode_message(p)
            if isinstance(m, P.Samples):
                gaps += m.first != nxt
                nxt = m.first + len(m.codes)
                n += len(m.codes)
            elif isinstance(m, P.Event) and P.EVENTS.get(m.kind) == "done":
                done = True
        if time.monotonic() - last_ka > 0.25:
            tag = tag % 255 + 1
            send(P.SimpleCommand(P.T_STATUS, tag))
            last_ka = time.monotonic()
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    ser.close()
    return {"samples": n, "expected": round(seconds / PERIOD), "gaps": gaps, "cpu": cpu, "wall": wall,
            "rss0": rss0, "rss1": _rss_mb()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--baseline-seconds", type=float, default=60.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        link = Path(d) / "rig.pty"
        emu = _emulator(link)
        try:
            base = run_baseline(str(link), args.baseline_seconds)
            warm = run_relaytune(str(link), 5.0, Path(d) / "warm.csv")  # imports done: warm start
            ours = run_relaytune(str(link), args.minutes * 60.0, Path(d) / "run.csv")
        finally:
            emu.terminate()
            emu.wait(timeout=10)
    rss = ours["rss"]
    mid = [r for t, r in rss if t > 60.0]
    growth = (max(mid) - min(mid)) if mid else math.nan
    print(f"acquire: {args.minutes:g} min at {1 / PERIOD:.0f} Hz through the emulator on a pty, "
          f"real time; baseline: bare pyserial reader, {args.baseline_seconds:g} s")
    print("| | samples | expected | lost | gaps | CPU s | CPU us/sample | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in (("relaytune acquire", ours), ("bare pyserial (baseline)", base)):
        print(f"| {name} | {r['samples']} | {r['expected']} | {r.get('lost', '-')} | {r['gaps']} | "
              f"{r['cpu']:.1f} | {1e6 * r['cpu'] / max(r['samples'], 1):.1f} | {r['wall']:.1f} |")
    ratio = (ours["cpu"] / ours["samples"]) / (base["cpu"] / base["samples"])
    print(f"CPU per sample, relaytune / baseline: {ratio:.2f}x")
    print(f"file rows {ours['file_rows']}, stop '{ours['stop']}', safe state: {ours['safe']}")
    print(f"time to the first sample: {warm['first_sample']:.2f} s warm")
    print(f"RSS MB: start {ours['rss0']:.1f}; " + ", ".join(
        f"{t / 60:.0f} min {r:.1f}" for t, r in rss if abs(t % 120) < 5.0) +
          f"; range after the first minute {growth:.2f} MB (peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.1f} MB)")
    print(f"load average during the run: {os.getloadavg()[0]:.1f} (2 cores)")


if __name__ == "__main__":
    main()
